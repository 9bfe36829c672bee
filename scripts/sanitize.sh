#!/usr/bin/env bash
# The unit and end-to-end tests of the service again under sanitizers, each in its own
# build folder at -O1 with only the test programs it runs (part of scripts/test.sh):
#   build-asan: AddressSanitizer + UndefinedBehaviorSanitizer: the core and service unit
#     tests, the daemon's parts (store, queue, workers, tokens), its routes, and the end-to-end
#     tests that attack it (transport, faults, bad requests, users) against an ASan magalignd.
#   build-tsan: ThreadSanitizer: the daemon's concurrency tests (queue, workers, event hub,
#     store, render thread).
# Any sanitizer report fails the test that caused it. MAGALIGN_SANITIZE=asan or tsan runs one.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="$(nproc)"
which="${MAGALIGN_SANITIZE:-asan tsan}"
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi

configure() {  # DIR FLAGS
  cmake -S . -B "$1" -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_FLAGS_SANITIZE="-O1 -g -fno-omit-frame-pointer $2" \
    -DCMAKE_EXE_LINKER_FLAGS="$2" -DMAGALIGN_BENCH=OFF "${launcher[@]}" >/dev/null
}

if [[ " $which " == *" asan "* ]]; then
  configure build-asan "-fsanitize=address,undefined -fno-sanitize-recover=undefined"
  cmake --build build-asan -j "$jobs" --target test_core test_server test_jobs test_http test_daemon
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=0 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  LSAN_OPTIONS=suppressions="$PWD/tests/sanitizer/lsan.supp":print_suppressions=0 \
    ctest --test-dir build-asan --output-on-failure -j "$jobs" --timeout 600 \
      -R '^(Engine|Serialize|NeighbourGrid|PairLoop|Hertz|Dipole|Clump|Observables|SpecJson|JobSubmission|JobStore|JobQueue|Workers|EventHub|Auth|RateLimiter|Routes|HttpRoutes|DaemonTransport|DaemonFaults|FullDisk|DaemonErrors|DaemonAuth)'
fi

if [[ " $which " == *" tsan "* ]]; then
  configure build-tsan "-fsanitize=thread"
  cmake --build build-tsan -j "$jobs" --target test_jobs
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
    ctest --test-dir build-tsan --output-on-failure -j "$jobs" --timeout 600 \
      -R '^(JobStore|JobQueue|Workers|EventHub|RenderService)'
fi
