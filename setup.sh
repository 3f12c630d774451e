#!/usr/bin/env bash
# Installs the Debian packages TemporalUV needs (only those missing: a no-op when all are
# there), then configures and builds into build/. Safe to run again at any time.
set -euo pipefail
cd "$(dirname "$0")"

packages=(cmake make g++ pkg-config
  ocl-icd-opencl-dev opencl-c-headers opencl-clhpp-headers pocl-opencl-icd clinfo
  libclblast-dev libceres-dev libopencv-dev zlib1g-dev
  catch2 libcli11-dev nlohmann-json3-dev
  python3-numpy   # the tests check that numpy opens our .npy files; `tuv import densepose` reads with it
  python3-torch)  # the tests make detectron2-style dumps with torch.save (tuv itself needs no torch)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
