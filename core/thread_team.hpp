// A team of threads for the engine's loops. run(tasks, fn) calls fn(task) once for every
// task in [0, tasks), spread over the team (the calling thread takes part). A task writes
// only outputs of its own, so which thread runs it never changes the answer (DESIGN §14):
// the engine's partition into tasks depends on the bed, not on the team. Each thread first
// works through a range of its own, the same at every run, so that a block's data stays in
// that core's cache from loop to loop and step to step; a thread done early (or one the
// system did not schedule) takes what is left of the others' ranges.
#pragma once

#include <atomic>
#include <thread>
#include <vector>

namespace magalign {

// The cores this process may run on (at least 1).
int machine_threads();

class ThreadTeam {
 public:
  explicit ThreadTeam(int threads = 1);
  ~ThreadTeam();
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Between runs of tasks only.
  void resize(int threads);

  template <class F>
  void run(int tasks, F&& fn) {
    if (tasks <= 0) return;
    if (workers_.empty() || tasks == 1) {
      for (int k = 0; k < tasks; ++k) fn(k);
      return;
    }
    dispatch(tasks, [](void* f, int k) { (*static_cast<F*>(f))(k); }, &fn);
  }

 private:
  using Call = void (*)(void*, int);
  void dispatch(int tasks, Call call, void* ctx);
  void work(int self, unsigned seen);
  void take_tasks(int self);

  std::vector<std::thread> workers_;
  Call call_ = nullptr;
  void* ctx_ = nullptr;
  // Thread t's range of tasks, next ... end-1. Each on a cache line of its own (as the
  // counters below): the threads write them, and would otherwise pass one line back and
  // forth at every task.
  struct alignas(64) Range {
    std::atomic<int> next{0};
    int end = 0;
  };
  std::vector<Range> ranges_;
  alignas(64) std::atomic<int> done_{0};            // tasks of the current run done
  alignas(64) std::atomic<int> inside_{0};          // workers looking at a run
  alignas(64) std::atomic<unsigned> generation_{0}; // odd while a run is set up, even once published
  std::atomic<bool> stop_{false};
};

}  // namespace magalign
