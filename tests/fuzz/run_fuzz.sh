#!/usr/bin/env bash
# Builds the file readers' libFuzzer harnesses (tests/fuzz/fuzz_<reader>.cpp) in build-fuzz/
# with clang-15, AddressSanitizer and UBSan, runs each in turn for EXECUTIONS inputs from its
# seed corpus (tests/fuzz/corpus/<reader>/) and prints a table. Exits 1 if any harness crashed;
# the input that did is kept in build-fuzz/crashes/<reader>/. `ctest --test-dir build-fuzz` then
# replays the inputs of tests/data/fuzz/ under the sanitizers.
#   tests/fuzz/run_fuzz.sh [EXECUTIONS (default 100000)] [READER...]
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-100000}
shift || true
readers=("$@")
[ ${#readers[@]} -gt 0 ] || readers=(iuv_png npy flo atlas checkpoint run_config)
build=build-fuzz

# clang-15 and its libFuzzer runtime (libclang-common-15-dev on Debian 12, libclang-rt-15-dev later)
if ! command -v clang++-15 >/dev/null ||
  [ ! -f "$(clang++-15 -print-resource-dir 2>/dev/null)/lib/linux/libclang_rt.fuzzer-x86_64.a" ]; then
  echo "fuzz: installing clang-15 and libFuzzer" >&2
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -q
  packages=(clang-15 libclang-common-15-dev)
  if apt-cache show libclang-rt-15-dev >/dev/null 2>&1; then packages+=(libclang-rt-15-dev); fi
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${packages[@]}"
fi

cmake -S . -B "$build" -DTUV_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++-15 -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
targets=()
for r in "${readers[@]}"; do targets+=("fuzz_$r"); done
make -C "$build" -j2 --no-print-directory "${targets[@]}" >"$build/fuzz-build.log" 2>&1 ||
  { tail -n 40 "$build/fuzz-build.log"; exit 2; }

# The readers write their inputs under $TMPDIR (tests/fuzz/fuzz_input.hpp).
export TMPDIR="$PWD/$build/tmp"
mkdir -p "$TMPDIR"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
table="| harness | executions | crashes | seconds |\n|---|---|---|---|\n"
failed=0
for r in "${readers[@]}"; do
  # Each run starts from the seeds alone, so a table can be reproduced; what it learns goes into
  # a folder of its own, the committed seeds stay as they are.
  corpus="$build/corpus/$r"
  crashes="$build/crashes/$r"
  rm -rf "$corpus"
  mkdir -p "$corpus" "$crashes"
  log="$build/fuzz-$r.log"
  before=$(find "$crashes" -type f | wc -l)
  start=$(date +%s%N)
  status=0
  # Sequential and one process: the machine's cores are shared. A "huge allocation" is one
  # above 2 GB; a hang one input above 10 s.
  "$build/fuzz_$r" -runs="$runs" -seed=1 -max_len=4096 -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$crashes/" "$corpus" "tests/fuzz/corpus/$r" >"$log" 2>&1 || status=$?
  seconds=$(awk -v ns="$(($(date +%s%N) - start))" 'BEGIN { printf "%.1f", ns / 1e9 }')
  executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  found=$(($(find "$crashes" -type f | wc -l) - before))
  if [ "$status" -ne 0 ] && [ "$found" -eq 0 ]; then found=1; fi  # died before writing its input
  if [ "$found" -gt 0 ]; then
    failed=1
    echo "fuzz: fuzz_$r crashed (exit $status): $log, inputs in $crashes/" >&2
    grep -m 3 -E "ERROR:|runtime error|SUMMARY|terminate called|==ERROR" "$log" >&2 || tail -n 5 "$log" >&2
  fi
  table+="| fuzz_$r | ${executed:-?} | $found | $seconds |\n"
done
printf "%b" "$table"
exit "$failed"
