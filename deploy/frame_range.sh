#!/bin/sh
# Prints the frames of part INDEX (0-based) of COUNT near-equal parts of a FRAMES-frame
# sequence, as `bubble render --frame-range` takes them ("A..B", end exclusive), or
# nothing when the part is empty (more parts than frames). The Slurm array script and the
# Kubernetes Indexed Job both split with it, and tests/cli_render.rs renders a sequence in
# the parts it gives and checks the bytes against one whole run.
set -eu
if [ $# -ne 3 ]; then
  echo "usage: frame_range.sh INDEX COUNT FRAMES" >&2
  exit 2
fi
index=$1 count=$2 frames=$3
for v in "$index" "$count" "$frames"; do
  case $v in
    ''|*[!0-9]*) echo "frame_range.sh: '$v' is not a non-negative integer" >&2; exit 2 ;;
  esac
done
if [ "$count" -eq 0 ] || [ "$index" -ge "$count" ]; then
  echo "frame_range.sh: part $index of $count does not exist" >&2
  exit 2
fi
a=$((index * frames / count))
b=$(((index + 1) * frames / count))
if [ "$b" -gt "$a" ]; then
  echo "$a..$b"
fi
