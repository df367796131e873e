#!/bin/bash
# One Bubble render split over a Slurm job array: task i of N renders its share of the
# frames into the shared output folder. The simulation is deterministic and each frame
# has its own random stream, so the parts together are byte-identical to one whole run;
# `--resume` lets a requeued task skip the frames it already wrote.
#
#   sbatch --array=0-7 deploy/slurm/render_array.sh SCENE.toml OUT_DIR FRAMES [render options]
#
# e.g. sbatch --array=0-7 deploy/slurm/render_array.sh assets/scenes/foam.toml /scratch/foam 96 --spp 256
# Run it from the repository root of a checkout built with `cargo build --release -p bubble-app`
# (or set BUBBLE to the binary). The GPU line is optional: without a GPU the CPU tracer runs.
#SBATCH --job-name=bubble-render
#SBATCH --cpus-per-task=8
#SBATCH --mem=8G
#SBATCH --time=04:00:00
#SBATCH --output=bubble-render-%A_%a.log
##SBATCH --gres=gpu:1
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: sbatch --array=0-N deploy/slurm/render_array.sh SCENE OUT_DIR FRAMES [render options]" >&2
  exit 2
fi
scene=$1 out=$2 frames=$3
shift 3
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# Under sbatch the script is a copy in Slurm's spool; the submit directory has the checkout.
[ -x "$here/frame_range.sh" ] || here="${SLURM_SUBMIT_DIR:-.}/deploy"
bubble=${BUBBLE:-${SLURM_SUBMIT_DIR:-.}/target/release/bubble}
index=${SLURM_ARRAY_TASK_ID:?run this as a job array: sbatch --array=0-N}
count=${SLURM_ARRAY_TASK_COUNT:?run this as a job array: sbatch --array=0-N}
range=$(sh "$here/frame_range.sh" "$index" "$count" "$frames")
if [ -z "$range" ]; then
  echo "task $index of $count: no frames (more tasks than frames)"
  exit 0
fi
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"
mkdir -p "$out"
echo "task $index of $count: frames $range of $frames"
exec "$bubble" render "$scene" --out "$out" --frame-range "$range" --resume "$@"
