#!/usr/bin/env bash
# The main job: set up, build, and render the built-in default scene (a bubble relaxing
# in front of a shipped HDR environment) as an image sequence in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
# Mesa's drivers complain without a runtime dir on headless machines.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"
cargo build --release -p bubble-app
exec "${CARGO_TARGET_DIR:-target}/release/bubble" render --out out "$@"
