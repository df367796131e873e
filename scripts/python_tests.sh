#!/usr/bin/env bash
# The Python package's tests: numpy and pytest in a virtual environment under target/,
# the extension module built by cargo (with the features of the workspace's test build,
# so after `cargo test --workspace` nothing recompiles) and put beside the package's
# Python sources, then pytest against the CLI built in the same step. `pip install
# ./python` (maturin) builds the same module for users.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-target}
export BUBBLE_BIN="${BUBBLE_BIN:-$target/debug/bubble}"
venv=$target/pyvenv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q "numpy>=1.21" "pytest>=7" usd-core
cargo build -q --workspace --lib --bins --tests
cp "$target/debug/lib_native.so" python/bubble/_native.abi3.so
PYTHONPATH=python "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests
