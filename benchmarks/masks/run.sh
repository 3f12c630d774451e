#!/usr/bin/env bash
# The person-mask benchmark (issue 18): composites of the UBC clip over natural backgrounds
# (composites.py), `tuv masks` with the defaults on each, and the table of scores (score.py).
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
/usr/bin/python3 benchmarks/masks/composites.py "$work"
specs=()
for b in building fruits aero1 home messi5 baboon vtest pan; do
  start=$(date +%s%N)
  build/tuv masks --quiet --frames "$work/$b/frames" --iuv "$work/$b/iuv" --out "$work/masks-$b" >/dev/null
  echo "masks bench: $b: $((($(date +%s%N) - start) / 1000000)) ms for the clip" >&2
  specs+=("$b=$work/masks-$b")
done
/usr/bin/python3 benchmarks/masks/score.py "$work/truth" "${specs[@]}" --iuv ../shared/data/ubc-fashion-1/iuv
