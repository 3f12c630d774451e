#!/usr/bin/env bash
# The GPU check of issue 14 (the paper preset's steps/s, the network kernels on a GPU), prepared
# for a session lent a device machine. That machine has an NVIDIA GPU and its driver but none of
# our Debian packages, takes at most 64 MiB a call, and stays warm 30 s after one. tuv and
# tuv_tests with every library they load (glibc aside) are 297 MB, 85 MB as xz, so they travel
# in parts, one a call, into /root/tuv-device on the warm machine:
#
#   here    benchmarks/device/gpu_check.sh pack
#           -> .device/part1/, .device/part2/, ... (ignored by git; each under 48 MiB)
#   there   one call per part, back to back (carry: [".device/partN"]):
#             bash benchmarks/device/gpu_check.sh unpack .device/partN
#           then, in the call of the last part, or the next:
#             bash benchmarks/device/gpu_check.sh run [SECONDS]
#
# `run` finds libnvidia-opencl.so.1 and gives the ICD loader a vendor file for it, lists the
# devices, runs the network tests on the GPU, makes a synthetic run (tuv run --synth: every
# stage on the GPU), then trains the paper and the cpu presets for SECONDS each (default 120) on
# it, and writes what it saw to $OUT (or ./device-out): devices.txt, tests.txt, run.txt,
# train-paper.txt, train-cpu.txt, summary.txt.
# Here, `run` works the same on PoCL (no NVIDIA library: the loader's own vendors), which is how
# the script itself is tested.
set -euo pipefail
cd "$(dirname "$0")/../.."

usage() {
  sed -n '2,21p' "$0" >&2
  exit 2
}

# The shared libraries a binary loads, glibc's own left to the machine it runs on.
closure() {
  ldd "$@" | awk '$3 ~ /^\// {print $3}' | sort -u |
    grep -v -E '/(libc|libm|libpthread|libdl|librt|libresolv|ld-linux-x86-64)\.so'
}

pack() {
  local stage=.device/stage part_bytes=$((48 * 1024 * 1024))
  if [ ! -x build/tuv ] || [ ! -x build/tuv_tests ]; then
    echo "gpu_check: build/tuv and build/tuv_tests first (./setup.sh)" >&2
    exit 1
  fi
  rm -rf .device && mkdir -p "$stage/lib" "$stage/bin"
  grep -qx '/.device/' .git/info/exclude 2>/dev/null || echo '/.device/' >>.git/info/exclude
  cp build/tuv build/tuv_tests "$stage/bin/"
  closure build/tuv build/tuv_tests | xargs -I{} cp -L {} "$stage/lib/"
  echo "gpu_check: compressing $(du -sh "$stage" | cut -f1)" >&2
  tar -C "$stage" -cf - . | xz -6 -T0 >.device/bundle.tar.xz
  sha256sum .device/bundle.tar.xz | cut -d' ' -f1 >.device/bundle.sha256
  split -b "$part_bytes" -d -a 1 .device/bundle.tar.xz .device/bundle.part
  local n=0
  for p in .device/bundle.part*; do
    n=$((n + 1))
    mkdir -p ".device/part$n"
    mv "$p" ".device/part$n/bundle.part$((n - 1))"
    cp .device/bundle.sha256 ".device/part$n/"
  done
  for i in $(seq 1 "$n"); do echo "$n" >".device/part$i/part-count"; done
  # xz itself, for a machine without it (its liblzma beside it).
  mkdir -p .device/part1/tools
  cp -L /usr/bin/xz "$(ldd /usr/bin/xz | awk '/liblzma/ {print $3}')" .device/part1/tools/
  rm -rf "$stage" .device/bundle.tar.xz
  echo "gpu_check: $n parts:" >&2
  du -sh .device/part* >&2
}

bundle=/root/tuv-device
unpack() {
  local part=${1:?unpack needs a part folder}
  mkdir -p "$bundle/parts"
  cp "$part"/bundle.part* "$bundle/parts/"
  cp "$part/bundle.sha256" "$part/part-count" "$bundle/"
  [ -d "$part/tools" ] && cp -r "$part/tools" "$bundle/"
  local have want
  have=$(find "$bundle/parts" -name 'bundle.part*' | wc -l)
  want=$(cat "$bundle/part-count")
  echo "gpu_check: $have of $want parts in $bundle"
  [ "$have" -lt "$want" ] && return 0
  cat "$bundle"/parts/bundle.part* >"$bundle/bundle.tar.xz"
  [ "$(sha256sum "$bundle/bundle.tar.xz" | cut -d' ' -f1)" = "$(cat "$bundle/bundle.sha256")" ] || {
    echo "gpu_check: the parts do not make the packed bundle (sha256)" >&2
    exit 1
  }
  local xz=xz
  command -v xz >/dev/null || xz="env LD_LIBRARY_PATH=$bundle/tools $bundle/tools/xz"
  mkdir -p "$bundle/root" && $xz -dc "$bundle/bundle.tar.xz" | tar -C "$bundle/root" -xf -
  rm -rf "$bundle/parts" "$bundle/bundle.tar.xz"
  echo "gpu_check: unpacked into $bundle/root"
}

# The ICD loader reads vendor files from OCL_ICD_VENDORS: one for NVIDIA's library if there is one.
use_nvidia_opencl() {
  local lib
  lib=$( (ldconfig -p 2>/dev/null | awk '/libnvidia-opencl\.so\.1/ {print $NF}'
    find /usr/local/nvidia /usr/lib /usr/lib64 -name 'libnvidia-opencl.so.1' 2>/dev/null) | head -1 || true)
  if [ -z "$lib" ]; then
    echo "gpu_check: no libnvidia-opencl.so.1 on this machine; the loader's own vendors" | tee -a "$out/summary.txt"
    return 0
  fi
  mkdir -p "$bundle/vendors"
  echo "$lib" >"$bundle/vendors/nvidia.icd"
  export OCL_ICD_VENDORS=$bundle/vendors
  echo "gpu_check: NVIDIA OpenCL: $lib" | tee -a "$out/summary.txt"
}

# Trains `preset` for `seconds` and gives its steps/s after the first step (the kernel builds and
# the first step's allocations left out), from the rows loss.csv gains (one per step).
train_for() {
  local preset=$1 seconds=$2 model="$bundle/model-$1" log="$out/train-$1.txt"
  rm -rf "$model"
  "$root/bin/tuv" train --run "$bundle/run" --out "$model" --preset "$preset" --variant v2 --log-every 1 \
    --sample-every 1000000 --checkpoint-every 1000000 >"$log" 2>&1 &
  local pid=$! begin=$SECONDS first_time="" first_rows=0 rows=0
  while kill -0 "$pid" 2>/dev/null && [ $((SECONDS - begin)) -lt "$seconds" ]; do
    sleep 1
    [ -f "$model/loss.csv" ] && rows=$(($(wc -l <"$model/loss.csv") - 1))
    if [ -z "$first_time" ] && [ "$rows" -ge 1 ]; then
      first_time=$(date +%s.%N)
      first_rows=$rows
    fi
  done
  local end_time
  end_time=$(date +%s.%N)
  kill -TERM "$pid" 2>/dev/null || true  # not INT: a background job ignores it
  wait "$pid" 2>/dev/null || true
  local rate="no step done"
  [ -n "$first_time" ] && [ "$rows" -gt "$first_rows" ] &&
    rate=$(awk -v n=$((rows - first_rows)) -v a="$first_time" -v b="$end_time" \
      'BEGIN {printf "%.4g steps/s (%d steps in %.1f s after the first)", n / (b - a), n, b - a}')
  echo "train --preset $preset --variant v2, $seconds s: $rows steps; $rate" | tee -a "$out/summary.txt"
}

run() {
  local seconds=${1:-120}
  root=$bundle/root
  out=${OUT:-$PWD/device-out}
  [ -x "$root/bin/tuv" ] || {
    echo "gpu_check: nothing unpacked in $bundle (unpack each part first)" >&2
    exit 1
  }
  mkdir -p "$out" && : >"$out/summary.txt"
  export LD_LIBRARY_PATH=$root/lib TUV_CACHE_DIR=$bundle/cache
  use_nvidia_opencl
  "$root/bin/tuv" devices | tee "$out/devices.txt"
  # The network layers against their C++ references, on the first device.
  (cd "$root" && timeout 180 bin/tuv_tests "[nn]" >"$out/tests.txt" 2>&1) && tests=passed || tests="failed or timed out"
  echo "tuv_tests [nn]: $tests ($(tail -2 "$out/tests.txt" | tr '\n' ' '))" | tee -a "$out/summary.txt"
  # A finished synthetic run to train on (frames, raw IUV, P^f, T_o): the whole pipeline on the GPU.
  local start=$SECONDS
  "$root/bin/tuv" run --synth --out "$bundle/run" >"$out/run.txt" 2>&1 || {
    echo "tuv run --synth failed: $(tail -1 "$out/run.txt")" | tee -a "$out/summary.txt"
    return 1
  }
  echo "tuv run --synth: $((SECONDS - start)) s" | tee -a "$out/summary.txt"
  train_for paper "$seconds"
  train_for cpu "$seconds"
}

case "${1:-}" in
pack) pack ;;
unpack) unpack "${2:-}" ;;
run) run "${2:-}" ;;
*) usage ;;
esac
