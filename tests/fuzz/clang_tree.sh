#!/usr/bin/env bash
# The clang tree (tests/fuzz/CMakeLists.txt): the engine and the body parsers under clang's
# ASan + UBSan, for the libFuzzer target of the body parsers and the engine's unit tests.
#   clang_tree.sh build DIR                 configures and builds the tree in DIR
#   clang_tree.sh units DIR                 the engine's unit tests (test_core) under ASan + UBSan
#   clang_tree.sh fuzz DIR [SECONDS] [RUNS] fuzz_bodies for SECONDS (or RUNS inputs) from the
#                                           corpus in tests/fuzz/corpus, which it leaves as it is
#                                           (new inputs go to a scratch folder)
# Exit 0: no failure, no crash, no hang, no sanitizer report; 77: no clang with libFuzzer
# here (the CTest tests are skipped); else the failure, for the fuzzer with the input that
# caused it in DIR. The suite runs build, then units and 60 s of fuzz (tests/CMakeLists.txt).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
mode=${1:?usage: clang_tree.sh build|units|fuzz DIR [SECONDS] [RUNS]}
build=${2:?usage: clang_tree.sh build|units|fuzz DIR [SECONDS] [RUNS]}
cxx=$(command -v clang++-14 || command -v clang++ || true)
no_clang() {
  echo "$1: the clang tree is not built (scripts/install-deps.sh installs clang-14 and libfuzzer-14-dev)"
  exit 77
}
[ -n "$cxx" ] || no_clang "no clang++"
# A sanitizer report ends the program that made it with a failure.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

case "$mode" in
  build)
    probe=$(mktemp -d)
    trap 'rm -rf "$probe"' EXIT
    echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' > "$probe/p.cpp"
    "$cxx" -fsanitize=fuzzer "$probe/p.cpp" -o "$probe/p" 2>/dev/null || no_clang "$cxx cannot link -fsanitize=fuzzer (libfuzzer-14-dev missing?)"
    launcher=()
    command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
    cmake -S "$here" -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE= "${launcher[@]}" >/dev/null
    cmake --build "$build" -j "$(nproc)" >/dev/null
    ;;
  units)
    [ -x "$build/test_core_asan" ] || no_clang "no $build/test_core_asan"
    # All but the runs of whole beds that take over 5 s each under the sanitizers (20 times
    # the ordinary build; they stay in the ordinary suite): the thread-count comparisons,
    # the squeezed and real-powder beds, and the longer resumes. About 60 s of one core.
    long=(
      'SimulationThreads.*' 'Shapes/SimulationThreads.*' 'SimulationIntegration.*' 'MeanFieldLattice.*'
      SizeDistribution.RunIsTheSameOnAnyThreadCountAndAfterAResume
      SimulationDeterminism.AnotherSeedGivesAnotherRun
      SimulationPacking.FastProtocolSettlesLoadedThenUnloadsToOneG
      'SimulationCheckpoint.ResumeMidAlignmentWith*' SimulationCheckpoint.ResumeMidUnloadingEqualsAStraightRun
      SimulationCheckpoint.ResumeMidPackingWithThePhysicsOptions
      'ClumpSimulation.RodsPack*' 'ClumpSimulation.ResumeMid*'
    )
    "$build/test_core_asan" --gtest_filter="-$(IFS=:; echo "${long[*]}")"
    ;;
  fuzz)
    [ -x "$build/fuzz_bodies" ] || no_clang "no $build/fuzz_bodies"
    seconds=${3:-60}
    runs=${4:-0}
    scratch=$(mktemp -d)
    trap 'rm -rf "$scratch"' EXIT
    cd "$build"
    # -timeout: one input taking longer is a hang; -rss_limit_mb: more memory is a finding
    # too. Allocation stacks and the fill of fresh blocks cost most of the time of small
    # inputs; a report still shows where the bad access was.
    export ASAN_OPTIONS=malloc_context_size=2:max_malloc_fill_size=0:$ASAN_OPTIONS
    limit=()
    [ "$runs" -gt 0 ] && limit=(-runs="$runs")
    "$build/fuzz_bodies" -max_total_time="$seconds" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 \
      -max_len=4096 -print_final_stats=1 "$scratch" "$here/corpus"
    ;;
  *)
    echo "usage: clang_tree.sh build|units|fuzz DIR [SECONDS] [RUNS]" >&2
    exit 2
    ;;
esac
