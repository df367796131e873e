#!/usr/bin/env bash
# The Blender add-on's tests in headless Blender: `pip install bpy` (Blender as a Python
# module; Blender 5 needs Python 3.13, taken from BUBBLE_BLENDER_PYTHON or python3.13) in
# a virtual environment under target/, then pytest on blender/tests. About 400 MB to
# download once, so the test command runs it only with BUBBLE_BLENDER_TESTS=1.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-target}
export BUBBLE_BIN="${BUBBLE_BIN:-$target/debug/bubble}"
py=${BUBBLE_BLENDER_PYTHON:-$(command -v python3.13 || true)}
if [ -z "$py" ]; then
  echo "blender tests: no Python 3.13 (set BUBBLE_BLENDER_PYTHON); bpy needs it" >&2
  exit 1
fi
venv=$target/bpyvenv
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q bpy numpy "pytest>=7"
cargo build -q --workspace --lib --bins --tests
"$venv/bin/python" -m pytest -q blender/tests
