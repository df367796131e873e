#!/usr/bin/env bash
# The test suite: set up, then format check, lints and every test (GPU tests on lavapipe,
# the window test under Xvfb), then the Python package's pytest suite. With CI set, a missing
# GPU adapter fails the GPU tests.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh

# A private X server and runtime dir for the window tests.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"
if [ -z "${DISPLAY:-}" ] && command -v Xvfb >/dev/null 2>&1; then
  Xvfb :99 -screen 0 1280x800x24 -nolisten tcp >/dev/null 2>&1 &
  XVFB_PID=$!
  trap 'kill $XVFB_PID 2>/dev/null || true' EXIT
  export DISPLAY=:99
fi

cargo fmt --all --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace "$@"
# The Python package (PyO3 + maturin), tested with pytest.
bash scripts/python_tests.sh
# The Blender add-on in headless Blender (downloads bpy, ~400 MB): on request.
if [ "${BUBBLE_BLENDER_TESTS:-}" = 1 ]; then
  bash scripts/blender_tests.sh
fi
