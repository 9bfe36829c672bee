#!/usr/bin/env bash
# Builds tests/fuzz/fuzz_bodies with clang (libFuzzer + ASan + UBSan) into BUILD_DIR and
# runs it for SECONDS (or for RUNS inputs) from the corpus in tests/fuzz/corpus, which it
# leaves as it is (new inputs go to a scratch folder). Exit 0: no crash, no hang, no
# sanitizer report; 77: no clang with libFuzzer here (the test is skipped); else the
# fuzzer's failure, with the input that caused it in BUILD_DIR.
#   bash tests/fuzz/run_fuzz.sh BUILD_DIR [SECONDS] [RUNS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: run_fuzz.sh BUILD_DIR [SECONDS] [RUNS]}
seconds=${2:-60}
runs=${3:-0}
cxx=$(command -v clang++-14 || command -v clang++ || true)
if [ -z "$cxx" ]; then
  echo "no clang++: the fuzz target is not built (scripts/install-deps.sh installs clang-14 and libfuzzer-14-dev)"
  exit 77
fi
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' > "$probe/p.cpp"
if ! "$cxx" -fsanitize=fuzzer "$probe/p.cpp" -o "$probe/p" 2>/dev/null; then
  echo "$cxx cannot link -fsanitize=fuzzer (libfuzzer-14-dev missing?): the fuzz target is not built"
  exit 77
fi
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$here" -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE= "${launcher[@]}" >/dev/null
cmake --build "$build" -j2 >/dev/null
scratch=$(mktemp -d)
trap 'rm -rf "$probe" "$scratch"' EXIT
cd "$build"
# -timeout: one input taking longer is a hang; -rss_limit_mb: more memory is a finding too.
# Allocation stacks and the fill of fresh blocks cost most of the time of small inputs; a
# report still shows where the bad access was.
export ASAN_OPTIONS=${ASAN_OPTIONS:-malloc_context_size=2:max_malloc_fill_size=0:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
limit=()
[ "$runs" -gt 0 ] && limit=(-runs="$runs")
"$build/fuzz_bodies" -max_total_time="$seconds" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 \
  -max_len=4096 -print_final_stats=1 "$scratch" "$here/corpus"
