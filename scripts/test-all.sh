#!/usr/bin/env bash
# Sets up everything and runs every test of hfmc (Rust and Python) on a fresh machine.
#   - a venv (.venv, or $HFMC_VENV) with the test dependencies from PyPI,
#   - the wheel built by maturin through pyproject.toml and installed into it,
#   - EXAMPLE_ROBOT_DATA_DIR pointing at example-robot-data's robots/ folder,
#   - cargo test (workspace default members) and pytest on the installed wheel.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${HFMC_VENV:-.venv}
PY=${PYTHON:-python3}

if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
  "maturin>=1.7,<2" numpy scipy pytest pin example-robot-data matplotlib mcap mypy
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps .

site=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
export EXAMPLE_ROBOT_DATA_DIR="$site/cmeel.prefix/share/example-robot-data/robots"
if [ ! -d "$EXAMPLE_ROBOT_DATA_DIR" ]; then
  echo "example-robot-data's robots/ folder not found at $EXAMPLE_ROBOT_DATA_DIR" >&2
  exit 1
fi
echo "EXAMPLE_ROBOT_DATA_DIR=$EXAMPLE_ROBOT_DATA_DIR"

cargo test --release --workspace --exclude hfmc-py
"$VENV/bin/python" -m pytest python/tests -q -p no:cacheprovider
