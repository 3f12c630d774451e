#!/usr/bin/env bash
# The person-mask benchmark: composites of the UBC clip over natural backgrounds (composites.py)
# and the hard cases, its dress recoloured over dark, cluttered, moving and shaking scenes
# (hard_cases.py); `tuv masks` with the defaults on each, and a table of scores per set
# (score.py), the DensePose support's row first: the floor no frame may go under.
#   benchmarks/masks/run.sh [WORK_DIR, default build/masks-bench]
# Needs ../shared/data, and Debian's opencv-doc (the backgrounds) and python3-opencv: installed
# here when missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
work=${1:-build/masks-bench}
if [ ! -d ../shared/data/ubc-fashion-1 ]; then
  echo "masks bench: skipped: ../shared/data/ubc-fashion-1 not found" >&2
  exit 0
fi
missing=()
for p in opencv-doc python3-opencv python3-numpy; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
# One set: its frames made by $1 into $2, then `tuv masks` on each case and the table.
bench() {
  local maker=$1 dir=$2 specs=() c start
  /usr/bin/python3 "benchmarks/masks/$maker" "$dir"
  for c in $(ls "$dir" | grep -v '^truth$' | grep -v '^masks-'); do
    start=$(date +%s%N)
    build/tuv masks --quiet --frames "$dir/$c/frames" --iuv "$dir/$c/iuv" --out "$dir/masks-$c" >/dev/null
    echo "masks bench: $c: $((($(date +%s%N) - start) / 1000000)) ms for the clip" >&2
    specs+=("$c=$dir/masks-$c")
  done
  /usr/bin/python3 benchmarks/masks/score.py "$dir/truth" "${specs[@]}" --iuv ../shared/data/ubc-fashion-1/iuv
}
bench composites.py "$work/natural"
bench hard_cases.py "$work/hard"
