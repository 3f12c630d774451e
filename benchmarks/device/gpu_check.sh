#!/usr/bin/env bash
# The GPU check of issue 14 (the paper preset's steps/s, the network kernels on a GPU), prepared
# for a session lent a device machine. That machine has an NVIDIA GPU and its driver but none of
# our Debian packages, takes at most 64 MiB a call, and stays warm 30 s after one. tuv and
# tuv_tests with every library they load (glibc aside) are 297 MB, 85 MB as xz, so they travel
# in parts, one a call, into /root/tuv-device on the warm machine:
#
#   here    benchmarks/device/gpu_check.sh pack
#           -> .device/part1/, .device/part2/, ... (ignored by git; each under 48 MiB)
#   there   one call per part, back to back (carry: [".device/partN"]; the machine keeps /root
#           only while warm, 30 s), the last one with the run:
#             bash benchmarks/device/gpu_check.sh unpack .device/part1
#             bash benchmarks/device/gpu_check.sh unpack .device/part2 && bash benchmarks/device/gpu_check.sh run 90
#
# `run` finds libnvidia-opencl.so.1 and gives the ICD loader a vendor file for it, lists the
# devices, runs the network tests on the GPU, makes a synthetic run (tuv run --synth: every
# stage on the GPU), then trains the paper and the cpu presets for SECONDS each (default 120) on
# it, and writes what it saw to $OUT (or ./device-out): devices.txt, tests.txt, run.txt,
# train-paper.txt, train-cpu.txt, summary.txt. Every step has a time limit: the whole run stays
# under about 5 + 240 + 240 + 2 x SECONDS s (8 min at 90).
# Here, `run` works the same on PoCL (no NVIDIA library: the loader's own vendors), which is how
# the script itself is tested.
set -euo pipefail
cd "$(dirname "$0")/../.."

usage() {
  sed -n '2,23p' "$0" >&2
  exit 2
}

# The shared libraries a binary loads, glibc's own left to the machine it runs on.
closure() {
  if ldd "$@" | grep -q 'not found'; then
    ldd "$@" | grep 'not found' >&2
    exit 1
  fi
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
  rm -rf "$stage" .device/bundle.tar.xz .device/bundle.sha256
  echo "gpu_check: $n parts:" >&2
  du -sh .device/part* >&2
}

bundle=/root/tuv-device
unpack() {
  local part=${1:?unpack needs a part folder}
  # Parts of another pack (another sha256) start over.
  if [ -f "$bundle/bundle.sha256" ] && ! cmp -s "$bundle/bundle.sha256" "$part/bundle.sha256"; then
    rm -rf "$bundle"
  fi
  mkdir -p "$bundle/parts"
  cp "$part"/bundle.part* "$bundle/parts/"
  cp "$part/bundle.sha256" "$part/part-count" "$bundle/"
  [ -d "$part/tools" ] && cp -r "$part/tools" "$bundle/" && chmod +x "$bundle/tools/xz"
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
  rm -rf "$bundle/root" && mkdir -p "$bundle/root"
  $xz -dc "$bundle/bundle.tar.xz" | tar -C "$bundle/root" -xf -
  rm -rf "$bundle/parts" "$bundle/bundle.tar.xz"
  echo "gpu_check: unpacked into $bundle/root"
}

# The ICD loader reads vendor files from OCL_ICD_VENDORS: one for NVIDIA's library if there is
# one, the mounted driver's first (/usr/local/nvidia), a 64-bit one. Its folder goes on the
# library path too: the library loads libcuda.so.1 and others beside it by name.
nvidia_dir=""
use_nvidia_opencl() {
  local candidates lib
  candidates=$( (find -L /usr/local/nvidia /usr/lib/x86_64-linux-gnu /usr/lib64 /usr/lib \
    -name 'libnvidia-opencl.so.1' \( -type f -o -type l \) -readable 2>/dev/null
    ldconfig -p 2>/dev/null | awk '/libnvidia-opencl\.so\.1 .*x86-64/ {print $NF}') | awk '!seen[$0]++' || true)
  echo "gpu_check: libnvidia-opencl.so.1 found: ${candidates:-none}" | tr '\n' ' ' | tee -a "$out/summary.txt"
  echo | tee -a "$out/summary.txt"
  lib=$(echo "$candidates" | head -1)
  if [ -z "$lib" ]; then
    echo "gpu_check: the loader's own vendors then" | tee -a "$out/summary.txt"
    return 0
  fi
  mkdir -p "$bundle/vendors"
  echo "$lib" >"$bundle/vendors/nvidia.icd"
  export OCL_ICD_VENDORS=$bundle/vendors
  nvidia_dir=$(dirname "$lib")
  echo "gpu_check: NVIDIA OpenCL: $lib" | tee -a "$out/summary.txt"
}

# A bundled program: the bundle's libraries first, then the driver's, then the machine's.
# tuv_env_exec replaces the (sub)shell it runs in, so that its pid becomes the program's.
tuv_env_exec() {
  exec env LD_LIBRARY_PATH="$root/lib${nvidia_dir:+:$nvidia_dir}${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" \
    TUV_CACHE_DIR="$bundle/cache" "$@"
}
tuv_env() { (tuv_env_exec "$@"); }

# What to look at when no device comes up.
diagnose() {
  {
    set +e # each line says what it can
    echo "--- no OpenCL device: diagnosis"
    tuv_env env OCL_ICD_DEBUG=15 "$root/bin/tuv" devices 2>&1 | tail -20
    [ -n "$nvidia_dir" ] && ldd "$(cat "$bundle/vendors/nvidia.icd")" 2>&1 | grep -E 'not found|cuda' | head
    find /usr/local/nvidia -maxdepth 2 \( -iname '*opencl*' -o -iname 'libcuda*' \) 2>/dev/null | head
    nvidia-smi -L 2>&1 | head -3
    cat /etc/OpenCL/vendors/*.icd 2>/dev/null
    true
  } | tee -a "$out/summary.txt"
}

# The steps a model folder has logged (loss.csv's rows), 0 before its first.
loss_rows() {
  if [ -f "$1/loss.csv" ]; then echo $(($(wc -l <"$1/loss.csv") - 1)); else echo 0; fi
}

# Trains `preset` for `seconds` and gives its steps/s after the first step (the kernel builds and
# the first step's allocations left out), from the rows loss.csv gains (one per step).
train_for() {
  local preset=$1 seconds=$2 model="$bundle/model-$1" log="$out/train-$1.txt"
  rm -rf "$model"
  # $! is tuv itself (the subshell execs env, env execs tuv), so the signals below reach it.
  (tuv_env_exec "$root/bin/tuv" train --run "$bundle/run" --out "$model" --preset "$preset" --variant v2 \
    --log-every 1 --sample-every 1000000 --checkpoint-every 1000000 >"$log" 2>&1) &
  local pid=$! begin=$SECONDS first_time="" first_rows=0 rows=0
  while kill -0 "$pid" 2>/dev/null && [ $((SECONDS - begin)) -lt "$seconds" ]; do
    sleep 1
    rows=$(loss_rows "$model")
    if [ -z "$first_time" ] && [ "$rows" -ge 1 ]; then
      first_time=$(date +%s.%N)
      first_rows=$rows
    fi
  done
  rows=$(loss_rows "$model")
  local end_time
  end_time=$(date +%s.%N)
  kill -TERM "$pid" 2>/dev/null || true # not INT: a background job ignores it
  for _ in $(seq 10); do kill -0 "$pid" 2>/dev/null && sleep 1; done
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  local rate="too few steps to time"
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
  use_nvidia_opencl
  if ! tuv_env "$root/bin/tuv" devices >"$out/devices.txt" 2>&1; then
    tee -a "$out/summary.txt" <"$out/devices.txt"
    diagnose
    exit 1
  fi
  cat "$out/devices.txt"
  # The network layers against their C++ references, on the first device.
  local tests="failed or timed out"
  (cd "$root" && tuv_env timeout -k 10 240 bin/tuv_tests "[nn]" >"$out/tests.txt" 2>&1) && tests=passed
  echo "tuv_tests [nn]: $tests ($(tail -2 "$out/tests.txt" | tr '\n' ' '))" | tee -a "$out/summary.txt"
  # A finished synthetic run to train on (frames, raw IUV, P^f, T_o): the whole pipeline on the GPU.
  local start=$SECONDS
  if ! tuv_env timeout -k 10 240 "$root/bin/tuv" run --synth --out "$bundle/run" >"$out/run.txt" 2>&1; then
    echo "tuv run --synth failed or timed out: $(tail -1 "$out/run.txt")" | tee -a "$out/summary.txt"
    exit 1
  fi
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
