#!/usr/bin/env bash
# Sets up everything and runs every gate and test of hfmc (Rust and Python) on a fresh
# machine; .ci/run calls exactly this. In order, stopping at the first failure:
#   1. a venv (.venv, or $HFMC_VENV) with maturin (the build backend of pyproject.toml),
#      and, in the background from here to step 4, the packages of pyproject's test extra;
#   2. cargo fmt --check, cargo clippy on every target (hfmc-py included, built against
#      the venv's python through PYO3_PYTHON) with warnings as errors, and cargo doc with
#      warnings as errors;
#   3. cargo test --profile test-ci (release optimisation without LTO: see Cargo.toml;
#      workspace default members; hfmc-py is tested through pytest);
#   4. the wheel, built by maturin and installed into the venv together with the `test`
#      extra of pyproject.toml (the one list of the Python test dependencies);
#   5. pytest (which also runs `python -m mypy.stubtest hfmc`, the .pyi stubs against the
#      built module: python/tests/test_inputs.py::test_stubs_match_module).
# EXAMPLE_ROBOT_DATA_DIR points at the installed example-robot-data's robots/ folder (the
# UR5 and Panda tests need it; under CI=true they fail without it instead of skipping).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${HFMC_VENV:-.venv}
case $VENV in /*) ;; *) VENV="$PWD/$VENV" ;; esac
PY=${PYTHON:-python3}
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check)
step() { printf '\n== %s\n' "$*"; }

step "venv $VENV"
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"${PIP[@]}" install --quiet "maturin>=1.7,<2"
# pyo3's build script of hfmc-py (clippy, doc) uses this interpreter
export PYO3_PYTHON="$VENV/bin/python"

# The test extra's packages (pyproject.toml's list: ray, mujoco, pin, dask, scipy, ...)
# download and install in the background while the Rust gates and the wheel build, which
# use the CPU; step 4 waits for it before it installs the wheel with the same extra.
deps_log=$(mktemp)
deps_pid=
reqs=$(mktemp)
if "$VENV/bin/python" - >"$reqs" <<'PY'
import tomllib
with open("pyproject.toml", "rb") as f:
    print("\n".join(tomllib.load(f)["project"]["optional-dependencies"]["test"]))
PY
then
  "${PIP[@]}" install --quiet -r "$reqs" >"$deps_log" 2>&1 &
  deps_pid=$!
fi
wheels=$(mktemp -d)
cleanup() {
  [ -n "$deps_pid" ] && kill "$deps_pid" 2>/dev/null || true
  rm -rf "$wheels" "$deps_log" "$reqs"
}
trap cleanup EXIT

step "cargo fmt --all --check"
cargo fmt --all --check

step "cargo clippy --workspace --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

step "cargo doc --workspace --no-deps (RUSTDOCFLAGS=-D warnings)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

step "the wheel and the test extra"
"$VENV/bin/maturin" build --release --quiet --interpreter "$VENV/bin/python" --out "$wheels"
wheel=$(ls "$wheels"/hfmc-*.whl)
if [ -n "$deps_pid" ]; then
  # a failed background install is not fatal: the install of the extra below retries it
  # and fails here, in the foreground, if it still cannot
  if ! wait "$deps_pid"; then
    echo "the background install of the test extra failed; retrying in the foreground:" >&2
    cat "$deps_log" >&2
  fi
  deps_pid=
fi
"${PIP[@]}" install --quiet --force-reinstall --no-deps "$wheel"
"${PIP[@]}" install --quiet "$wheel[test]"

site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
export EXAMPLE_ROBOT_DATA_DIR="$site/cmeel.prefix/share/example-robot-data/robots"
if [ ! -d "$EXAMPLE_ROBOT_DATA_DIR" ]; then
  echo "example-robot-data's robots/ folder not found at $EXAMPLE_ROBOT_DATA_DIR" >&2
  exit 1
fi
echo "EXAMPLE_ROBOT_DATA_DIR=$EXAMPLE_ROBOT_DATA_DIR"

step "cargo test --profile test-ci --workspace --exclude hfmc-py"
cargo test --profile test-ci --workspace --exclude hfmc-py

step "pytest python/tests"
"$VENV/bin/python" -m pytest python/tests -q -p no:cacheprovider

step "all gates and tests passed"
