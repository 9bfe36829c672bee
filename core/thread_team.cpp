#include "thread_team.hpp"

#include <algorithm>

#ifdef __linux__
#include <sched.h>
#endif

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define MAGALIGN_PAUSE() _mm_pause()
#else
#define MAGALIGN_PAUSE() ((void)0)
#endif

namespace magalign {
namespace {

// A step of a small bed takes tens of microseconds: a worker spins about that long for the
// next run before it sleeps, so that a run costs no system call while the engine is busy.
constexpr int kSpins = 4000;

template <class Done>
void spin_until(Done done) {
  for (int spin = 0; !done(); ++spin) {
    if (spin < kSpins) MAGALIGN_PAUSE();
    else std::this_thread::yield();
  }
}

}  // namespace

int machine_threads() {
#ifdef __linux__
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
#endif
  return std::max(1u, std::thread::hardware_concurrency());
}

ThreadTeam::ThreadTeam(int threads) { resize(threads); }

ThreadTeam::~ThreadTeam() { resize(1); }

void ThreadTeam::resize(int threads) {
  threads = std::max(threads, 1);
  if (threads == size()) return;
  if (!workers_.empty()) {
    stop_.store(true, std::memory_order_relaxed);
    generation_.fetch_add(2, std::memory_order_seq_cst);
    generation_.notify_all();
    for (auto& w : workers_) w.join();
    workers_.clear();
    stop_.store(false, std::memory_order_relaxed);
  }
  // A worker waits for the run after the generation it was started in, whenever it starts.
  const unsigned now = generation_.load(std::memory_order_relaxed);
  ranges_ = std::vector<Range>(threads);
  for (int k = 1; k < threads; ++k) workers_.emplace_back([this, k, now] { work(k, now); });
}

// Thread self's own range first, then the others' in turn, a task at a time.
void ThreadTeam::take_tasks(int self) {
  const int n = static_cast<int>(ranges_.size());
  for (int r = 0; r < n; ++r) {
    Range& range = ranges_[(self + r) % n];
    int done = 0;
    for (int k = range.next.fetch_add(1, std::memory_order_relaxed); k < range.end;
         k = range.next.fetch_add(1, std::memory_order_relaxed), ++done)
      call_(ctx_, k);
    if (done) done_.fetch_add(done, std::memory_order_release);
  }
}

// The generation is odd while a run is being set up and even once it is published. The
// caller waits for the run's tasks to be done, not for the workers: one that the system has
// not scheduled yet finds no task left and costs nothing. A worker announces itself (inside_)
// before it looks at a run, so that the next run is not set up under it.
void ThreadTeam::dispatch(int tasks, Call call, void* ctx) {
  generation_.fetch_add(1, std::memory_order_seq_cst);  // odd: setting up
  spin_until([&] { return inside_.load(std::memory_order_seq_cst) == 0; });
  call_ = call, ctx_ = ctx;
  const int n = size();
  for (int t = 0; t < n; ++t) {
    ranges_[t].next.store(static_cast<int>(static_cast<long>(tasks) * t / n), std::memory_order_relaxed);
    ranges_[t].end = static_cast<int>(static_cast<long>(tasks) * (t + 1) / n);
  }
  done_.store(0, std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);  // even: published
  generation_.notify_all();
  take_tasks(0);
  spin_until([&] { return done_.load(std::memory_order_acquire) == tasks; });
}

void ThreadTeam::work(int self, unsigned seen) {
  for (;;) {
    unsigned now = generation_.load(std::memory_order_acquire);
    for (int spin = 0; (now == seen || now % 2) && spin < kSpins; ++spin) {
      MAGALIGN_PAUSE();
      now = generation_.load(std::memory_order_acquire);
    }
    while (now == seen || now % 2) {
      generation_.wait(now, std::memory_order_acquire);
      now = generation_.load(std::memory_order_acquire);
    }
    if (stop_.load(std::memory_order_relaxed)) return;
    inside_.fetch_add(1, std::memory_order_seq_cst);
    if (generation_.load(std::memory_order_seq_cst) == now) {
      seen = now;
      take_tasks(self);
    }
    inside_.fetch_sub(1, std::memory_order_release);
  }
}

}  // namespace magalign
