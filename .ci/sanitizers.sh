#!/usr/bin/env bash
# Issue 16: the test suite under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/),
# then every kernel of kernels/*.cl under Oclgrind (memory errors and data races). Run by
# .ci/run after the normal tests; by hand, after ./setup.sh:
#   .ci/sanitizers.sh            both passes
#   .ci/sanitizers.sh asan       the ASan + UBSan build and ctest only
#   .ci/sanitizers.sh oclgrind   the Oclgrind pass only (uses build/tuv_tests); its checks are
#                                $TUV_OCLGRIND_CHECKS, by default --data-races (memory is always checked)
# Any report fails the script. No suppressions are needed today (PoCL 3.1, ocl-icd 2.3.1, OpenCV,
# Ceres, CLBlast gave no report); one for a third-party library goes in a file named by
# suppressions= in LSAN_OPTIONS or UBSAN_OPTIONS below, with a comment naming the library.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)

asan_pass() {
  local start=$SECONDS
  # -O1 -g1: fast enough to run the whole suite, with file:line in the reports.
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
    "-DCMAKE_CXX_FLAGS=-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" \
    "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined" >/dev/null
  # The environment reaches the test discovery at build time, the tests and the tuv they run.
  # intercept_tls_get_addr=0: GCC 12's sanitizer runtime takes a malloc'd dynamic-TLS block that
  # happens to sit at a page offset of 16 for a pre-2.25 glibc header, and LeakSanitizer's tracer
  # then crashes at exit ("Tracer caught signal 11", a bogus DTLS range; PoCL's kernel builds
  # hit it). Leaks are still found (static TLS, stacks, globals and the heap are scanned).
  export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:strict_init_order=1:intercept_tls_get_addr=0
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  cmake --build build-asan -j"$jobs" --target tuv_tests
  echo "sanitizers: asan build $((SECONDS - start)) s"
  local tests=$SECONDS
  # Explicit: `set -e` does not reach a function run on the left of && (the "all" case).
  if ! ctest --test-dir build-asan --output-on-failure -j"$jobs"; then
    echo "sanitizers: the ASan + UBSan suite failed" >&2
    exit 1
  fi
  echo "sanitizers: asan tests $((SECONDS - tests)) s"
}

oclgrind_pass() {
  local start=$SECONDS
  if ! command -v oclgrind >/dev/null; then
    echo "sanitizers: installing oclgrind" >&2
    local sudo_cmd=()
    [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
    if ! { "${sudo_cmd[@]}" apt-get update -q &&
      DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends oclgrind; }; then
      echo "sanitizers: oclgrind pass SKIPPED: oclgrind is not installed and apt-get could not install it" >&2
      return 0
    fi
  fi
  [ -x build/tuv_tests ] || { echo "sanitizers: build/tuv_tests missing: run ./setup.sh first" >&2; exit 1; }
  local out
  out=$(mktemp -d /tmp/tuv-oclgrind.XXXXXX)
  mapfile -t names < <(grep -v '^\s*\(#\|$\)' .ci/sanitizers/oclgrind_tests.txt)
  # One process per test case, $jobs at a time. TUV_CACHE_DIR=off: every kernel built fresh by
  # Oclgrind, none from PoCL's cache. --inst-counts names each kernel run (checked below).
  run_one() {
    local i=$1 name=$2 rc=0
    # Catch2 reads ',' in a test spec as "or".
    # shellcheck disable=SC2086
    (cd build && TUV_CACHE_DIR=off timeout 600 oclgrind ${TUV_OCLGRIND_CHECKS:---data-races} --inst-counts --log "$out/$i.log" \
      ./tuv_tests --warn NoTests "${name//,/\\,}") >"$out/$i.out" 2>&1 || rc=$?
    echo "$rc" >"$out/$i.rc"
  }
  local i
  for i in "${!names[@]}"; do
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
    run_one "$i" "${names[$i]}" &
  done
  wait
  local failed=0
  for i in "${!names[@]}"; do
    if [ "$(cat "$out/$i.rc")" != 0 ]; then
      echo "sanitizers: oclgrind: '${names[$i]}' exited $(cat "$out/$i.rc"):" >&2
      grep -v '^ \|^$\|^Instructions executed' "$out/$i.out" | tail -20 >&2
      failed=1
    fi
    if [ -s "$out/$i.log" ]; then
      echo "sanitizers: oclgrind reported errors in '${names[$i]}':" >&2
      head -60 "$out/$i.log" >&2
      failed=1
    fi
  done
  # Every kernel of kernels/*.cl ran at least once.
  local missing
  missing=$(comm -23 <(grep -hoE '\bkernel\s+void\s+\w+' kernels/*.cl | awk '{print $NF}' | sort -u) \
    <(cat "$out"/*.out | sed -n "s/^Instructions executed for kernel '\(.*\)':$/\1/p" | sort -u))
  if [ -n "$missing" ]; then
    echo "sanitizers: oclgrind: kernels never run (add a test to .ci/sanitizers/oclgrind_tests.txt):" $missing >&2
    failed=1
  fi
  echo "sanitizers: oclgrind ${#names[@]} test cases, $((SECONDS - start)) s"
  if [ "$failed" != 0 ]; then
    echo "sanitizers: oclgrind pass failed; logs in $out" >&2
    exit 1
  fi
  rm -rf "$out"
}

case "${1:-all}" in
  asan) asan_pass ;;
  oclgrind) oclgrind_pass ;;
  all)
    asan_pass
    oclgrind_pass
    ;;
  *) echo "usage: $0 [asan|oclgrind]" >&2; exit 2 ;;
esac
