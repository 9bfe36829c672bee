#!/usr/bin/env bash
# The daemon's unit and end-to-end tests again under sanitizers, in a build folder of their
# own at -O1 with only the programs they run. The CTest tests sanitize_asan and
# sanitize_tsan run it when the build is configured with -DMAGALIGN_SANITIZE_TESTS=asan,
# tsan or "asan;tsan" (tests/CMakeLists.txt; scripts/test.sh, the suite of CI, runs tsan);
# by hand, after scripts/build.sh:
#   bash scripts/sanitize.sh asan build-asan build/tests/server/test_daemon
#   bash scripts/sanitize.sh tsan build-tsan
#
#   sanitize.sh asan DIR TEST_DAEMON   AddressSanitizer + UndefinedBehaviorSanitizer: the
#       service unit tests, the daemon's parts (store, queue, workers, event hub, tokens,
#       cost, crash retries) and its routes; then TEST_DAEMON (the end-to-end test program
#       of the ordinary build: an HTTP client, nothing of the daemon in it) drives an ASan
#       magalignd through the tests that attack it (transport, faults, bad bodies, cost).
#       (The engine's unit tests run under ASan + UBSan in every suite, in the clang tree of
#       tests/fuzz/clang_tree.sh.)
#   sanitize.sh tsan DIR               ThreadSanitizer: the concurrency tests of the queue,
#       workers, event hub, store and render thread.
#
# Any sanitizer report fails the test that caused it (-fno-sanitize-recover=all,
# halt_on_error), and so this script.
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:?usage: sanitize.sh asan|tsan DIR [TEST_DAEMON]}"
dir="${2:?usage: sanitize.sh asan|tsan DIR [TEST_DAEMON]}"
jobs="$(nproc)"
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi

configure() {  # FLAGS
  # -g1: line tables for the reports' stacks, at a fraction of -g's compile time.
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Sanitize \
    -DCMAKE_CXX_FLAGS_SANITIZE="-O1 -g1 -fno-omit-frame-pointer $1" -DCMAKE_EXE_LINKER_FLAGS="$1" \
    -DMAGALIGN_BENCH=OFF "${launcher[@]}" >/dev/null
}

case "$mode" in
  asan)
    daemon_tests="${3:?sanitize.sh asan needs the test_daemon of the ordinary build}"
    configure "-fsanitize=address,undefined -fno-sanitize-recover=all"
    cmake --build "$dir" -j "$jobs" --target test_server test_jobs test_http magalignd
    export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=0:halt_on_error=1
    export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
    export LSAN_OPTIONS=suppressions="$PWD/tests/sanitizer/lsan.supp":print_suppressions=0
    # The engine at -O1 with ASan is ~10x slower than the ordinary build: the long physics
    # runs (the regression beds, the LAMMPS comparison) stay in the ordinary suite.
    ctest --test-dir "$dir" --output-on-failure -j "$jobs" --timeout 600 \
      -R '^(IssuesToJson|ParseSpec|SetPath|SpecFigures|SpecToJson|Presets|FilesTest|RunResultToJson|SeriesCsv|SummaryToJson|ResultFolderTest|RunDriver|JsonPath|ParseNumber|RateLimiter|Sha256|Tokens|UserNames|JobStateNames|JobStoreTest|JobQueue|RateMeter|WorkersTest|DaemonConfig|Submission|RenderServiceTest|Sweep|JobCost|BodyChecks|CrashRetries|HttpRoutes)\.'
    # magalignd under ASan writes its reports to its stderr log and exits 1 (then the test
    # that stopped it fails); log_path keeps a copy where this script looks for it.
    reports="$dir/daemon-reports"
    rm -rf "$reports" && mkdir -p "$reports"
    MAGALIGN_DAEMON="$dir/server/magalignd" ASAN_OPTIONS="$ASAN_OPTIONS:log_path=$reports/asan" \
      UBSAN_OPTIONS="$UBSAN_OPTIONS:log_path=$reports/ubsan" \
      "$daemon_tests" --gtest_filter='DaemonTransport.*:DaemonFaults.*:FullDisk.*:DaemonErrors.*:DaemonCost.*:DaemonAuth.*:DaemonCrashRetries.*'
    if compgen -G "$reports/*" >/dev/null; then
      echo "sanitizer reports of magalignd:" >&2
      cat "$reports"/* >&2
      exit 1
    fi
    ;;
  tsan)
    configure "-fsanitize=thread"
    # ThreadSanitizer of GCC 12 cannot map its shadow memory with more than 28 bits of mmap
    # randomisation (newer kernels default to 32): run without address randomisation then,
    # the build too (it runs the test program to list its tests).
    run=()
    if [[ "$(cat /proc/sys/vm/mmap_rnd_bits 2>/dev/null || echo 28)" -gt 28 ]]; then run=(setarch "$(uname -m)" -R); fi
    "${run[@]}" cmake --build "$dir" -j "$jobs" --target test_jobs
    TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions="$PWD/tests/sanitizer/tsan.supp" \
      "${run[@]}" ctest --test-dir "$dir" --output-on-failure -j "$jobs" --timeout 600 \
      -R '^(JobStoreTest|JobQueue|WorkersTest|RenderServiceTest|CrashRetries)\.'
    ;;
  *)
    echo "usage: sanitize.sh asan|tsan DIR [TEST_DAEMON]" >&2
    exit 2
    ;;
esac
