#!/usr/bin/env bash
# The Python package's tests: builds `bubble` (python/, maturin) into a virtual
# environment under target/ and runs pytest against the CLI built beside it.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/pyvenv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q "maturin>=1.5,<2" "numpy>=1.21" "pytest>=7"
cargo build -q -p bubble-app
(cd python && VIRTUAL_ENV="$PWD/../$venv" PATH="$PWD/../$venv/bin:$PATH" maturin develop -q)
"$venv/bin/python" -m pytest -q python/tests
