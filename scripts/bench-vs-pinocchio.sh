#!/usr/bin/env bash
# hfmc against Pinocchio, side by side on this machine, in one go.
#
#   scripts/bench-vs-pinocchio.sh [--rounds N] [--native] [--no-readme]
#
# - installs pin, example-robot-data, cmeel-eigen and cmeel-urdfdom-headers into the venv
#   ($HFMC_VENV, default .venv) and builds the C++ harness benches/pinocchio/bench.cpp
#   against the headers and libraries under <site-packages>/cmeel.prefix, with the compile
#   definitions Pinocchio's installed CMake config gives its targets (read from it, not
#   hard-coded) and -O3 for baseline x86-64 (no -march), as cargo builds hfmc; the timed
#   algorithms themselves are the wheel's precompiled ones (libpinocchio_default: the harness
#   calls them with the argument types of its explicit instantiations). The binary is cached
#   under the target dir, keyed by a hash of sources, compiler, flags and Pinocchio version;
# - builds hfmc's criterion benchmarks (cargo bench --no-run);
# - runs N rounds (default 3), each: Pinocchio harness, hfmc's benches, Pinocchio harness
#   again, and takes per round the ratio hfmc / (faster of the two Pinocchio runs);
# - writes the table (median ratio over rounds, min–max spread) to
#   target/bench-vs-pinocchio.md and into README.md between the markers
#   `<!-- bench-vs-pinocchio:begin -->` and `<!-- bench-vs-pinocchio:end -->`.
# --native adds a second column: hfmc with -C target-cpu=native, the harness with
# -march=native (Pinocchio's precompiled algorithms stay as the wheel built them).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
ROUNDS=3
NATIVE=0
README=1
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds) ROUNDS=$2; shift 2 ;;
    --native) NATIVE=1; shift ;;
    --no-readme) README=0; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
VENV=${HFMC_VENV:-.venv}
PY=${PYTHON:-python3}
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
OUT=$TARGET/bench-vs-pinocchio
mkdir -p "$OUT"

if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
  pin example-robot-data cmeel-eigen cmeel-urdfdom-headers
site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
PREFIX=$site/cmeel.prefix
export EXAMPLE_ROBOT_DATA_DIR="$PREFIX/share/example-robot-data/robots"
PIN_VERSION=$("$VENV/bin/python" -c "import pinocchio; print(pinocchio.__version__)")

# Pinocchio's own compile definitions, from its installed CMake targets: the headers target
# (boost MPL / fusion limits) and the parsers target (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION,
# PINOCCHIO_WITH_URDFDOM and the urdfdom headers version). With the template instantiation
# on, the double-precision algorithms come precompiled from the wheel's libpinocchio_default
# (as a user of the wheel gets them); compiling them all from the headers instead takes
# gigabytes and many minutes of g++ here.
targets=$PREFIX/lib/cmake/pinocchio/pinocchioTargets.cmake
defs=$("$VENV/bin/python" - "$targets" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
out = []
for target in ("pinocchio_headers", "pinocchio_parsers"):
    block = re.search(r"set_target_properties\(pinocchio::%s PROPERTIES(.*?)\n\)" % target, text, re.S)
    m = re.search(r'INTERFACE_COMPILE_DEFINITIONS "([^"]*)"', block.group(1))
    for d in m.group(1).split(";"):
        if d and not d.startswith("$") and d not in out:
            out.append(d)
print(" ".join("-D" + d for d in out))
PY
)
urdf_cflags=$(PKG_CONFIG_PATH=$PREFIX/lib/pkgconfig pkg-config --cflags urdfdom_headers)
CXX=${CXX:-g++}
SRC=$ROOT/benches/pinocchio
# The harness is built once per (sources, compiler, flags, Pinocchio) and cached under the
# target dir, keyed by a hash of all of them: the first build takes minutes of g++ on a loaded
# machine (Pinocchio's headers are heavy even when the algorithms come precompiled), every
# later run of the script reuses the binary. Two translation units (setup.cpp: the URDF
# parser; bench.cpp: the timing), compiled in parallel.
build_pin() { # $1 = output, $2.. = extra flags
  local out=$1; shift
  local flags=(-std=c++17 -O3 -DNDEBUG "$@" $defs $urdf_cflags -I"$PREFIX/include" -I"$PREFIX/include/eigen3")
  local key
  key=$( { cat "$SRC/bench.cpp" "$SRC/setup.cpp" "$SRC/setup.hpp"; "$CXX" --version | head -1;
           echo "${flags[*]} $PIN_VERSION $PREFIX"; } | sha256sum | cut -c1-16)
  local cached=$OUT/cache/$(basename "$out")-$key
  if [ ! -x "$cached" ]; then
    mkdir -p "$OUT/cache"
    echo "building $cached ($CXX ${flags[*]:0:3} $*), a few minutes" >&2
    local t0=$SECONDS
    "$CXX" "${flags[@]}" -c "$SRC/setup.cpp" -o "$cached-setup.o" &
    local setup_pid=$!
    "$CXX" "${flags[@]}" -c "$SRC/bench.cpp" -o "$cached-bench.o"
    wait $setup_pid
    "$CXX" "$cached-bench.o" "$cached-setup.o" -o "$cached.tmp" \
      -L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" \
      -lpinocchio_parsers -lpinocchio_default -lurdfdom_model
    mv "$cached.tmp" "$cached"
    rm -f "$cached-bench.o" "$cached-setup.o"
    echo "built in $((SECONDS - t0)) s" >&2
  fi
  ln -sf "$cached" "$out"
}
build_pin "$OUT/pin-bench-baseline"
[ $NATIVE = 1 ] && build_pin "$OUT/pin-bench-native" -march=native

# hfmc's criterion benches (baseline: cargo's default x86-64 target), built once; the rounds
# run these executables directly, so that an edit of the sources during the run cannot
# rebuild hfmc between two benchmarks of one table
BENCHES=(dynamics control simulate batch_speedup)
bench_exes() { # $1 = target dir; prints "name path" per bench; RUSTFLAGS from the caller
  CARGO_TARGET_DIR=$1 cargo bench --no-run --message-format=json "${BENCHES[@]/#/--bench=}" |
    "$VENV/bin/python" -c '
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and "bench" in m["target"]["kind"]:
        print(m["target"]["name"], m["executable"])'
}
declare -A EXE
while read -r name path; do EXE[baseline/$name]=$path; done < <(bench_exes "$TARGET")
if [ $NATIVE = 1 ]; then
  while read -r name path; do EXE[native/$name]=$path; done \
    < <(RUSTFLAGS="-C target-cpu=native" bench_exes "$TARGET/native")
fi

# criterion with shortened times: 0.3 s warm-up, 1 s of samples (2 s and 10 samples for
# the whole-run benchmarks)
run_hfmc() { # $1 = variant, $2 = round, $3 = target dir
  local variant=$1 round=$2 tdir=$3 b
  for b in "${BENCHES[@]}"; do
    if [ "$b" = batch_speedup ]; then
      # run_batch's 2-thread speed-up: alternating 1- and 2-thread batches (not criterion)
      HFMC_ROUNDS=5 "${EXE[$variant/$b]}" --bench | tee /dev/stderr |
        awk '/^pair / {print $2, $3}' >"$OUT/batch-$variant-$round.txt"
      continue
    fi
    local flags=(--warm-up-time 0.3 --measurement-time 1 --noplot)
    case "$b" in
      simulate) flags=(--warm-up-time 0.3 --measurement-time 2 --sample-size 10 --noplot) ;;
    esac
    # as cargo bench runs it: from the package root, criterion's output under the target dir
    CARGO_TARGET_DIR=$tdir "${EXE[$variant/$b]}" --bench "${flags[@]}" >&2
  done
  # criterion's median of each benchmark, in ns
  "$VENV/bin/python" - "$tdir/criterion" >"$OUT/hfmc-$variant-$round.txt" <<'PY'
import json, pathlib, sys
root = pathlib.Path(sys.argv[1])
for est in sorted(root.glob("**/new/estimates.json")):
    bench = json.loads((est.parent / "benchmark.json").read_text())["full_id"]
    print(bench, json.loads(est.read_text())["median"]["point_estimate"])
PY
}

variants=(baseline)
[ $NATIVE = 1 ] && variants+=(native)
for round in $(seq 1 "$ROUNDS"); do
  for variant in "${variants[@]}"; do
    tdir=$TARGET
    [ "$variant" = native ] && tdir=$TARGET/native
    echo "round $round/$ROUNDS ($variant): Pinocchio, hfmc, Pinocchio" >&2
    "$OUT/pin-bench-$variant" "$EXAMPLE_ROBOT_DATA_DIR" "$ROOT/models/paper_arm.urdf" 1 \
      >"$OUT/pin-$variant-$round-a.txt"
    run_hfmc "$variant" "$round" "$tdir"
    "$OUT/pin-bench-$variant" "$EXAMPLE_ROBOT_DATA_DIR" "$ROOT/models/paper_arm.urdf" 1 \
      >"$OUT/pin-$variant-$round-b.txt"
  done
done

MACHINE="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo)"
"$VENV/bin/python" "$ROOT/scripts/bench-vs-pinocchio-table.py" "$OUT" "$ROUNDS" "$NATIVE" \
  "$MACHINE" "$PIN_VERSION" "$("$CXX" --version | head -1)" "$(rustc --version)" \
  >"$OUT/table.md"
cat "$OUT/table.md"
if [ $README = 1 ]; then
  "$VENV/bin/python" - "$ROOT/README.md" "$OUT/table.md" <<'PY'
import sys
readme, table = sys.argv[1], open(sys.argv[2]).read()
text = open(readme).read()
begin, end = "<!-- bench-vs-pinocchio:begin -->", "<!-- bench-vs-pinocchio:end -->"
i, j = text.index(begin) + len(begin), text.index(end)
open(readme, "w").write(text[:i] + "\n" + table + text[j:])
PY
  echo "README.md: speed table updated" >&2
fi
