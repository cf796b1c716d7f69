#!/usr/bin/env bash
# Loads every C3D handpose writes in the `c3d` Python package and ezc3d
# (see check_c3d.py). Skips with one line when Python 3 or PyPI is unavailable.
# Usage: crates/io/tests/python/run.sh [VENV_DIR]   (default target/venv-c3d-check)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../../.." && pwd)"
venv="${1:-$root/target/venv-c3d-check}"
if ! command -v python3 >/dev/null 2>&1; then
    echo "skipping the c3d / ezc3d check: python3 not found"
    exit 0
fi
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv" || { echo "skipping the c3d / ezc3d check: python3 -m venv failed"; exit 0; }
fi
if ! "$venv/bin/pip" install -q -r "$here/requirements.txt"; then
    echo "skipping the c3d / ezc3d check: could not install $here/requirements.txt from PyPI"
    exit 0
fi
cd "$root"
exec "$venv/bin/python" "$here/check_c3d.py"
