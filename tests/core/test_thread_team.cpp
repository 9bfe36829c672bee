// The engine's thread team: every task of a run exactly once, whatever the number of tasks
// against the number of threads, run after run (each thread has a range of its own and
// takes the others' leftovers).
#include "thread_team.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

namespace magalign {
namespace {

TEST(ThreadTeam, EveryTaskRunsOnceForAnyCountOfTasksAndThreads) {
  for (int threads : {1, 2, 3, 5}) {
    ThreadTeam team(threads);
    for (int tasks = 0; tasks <= 70; ++tasks) {
      std::vector<std::atomic<int>> runs(tasks);
      for (int repeat = 0; repeat < 3; ++repeat) team.run(tasks, [&](int k) { runs[k].fetch_add(1); });
      for (int k = 0; k < tasks; ++k)
        ASSERT_EQ(runs[k].load(), 3) << "task " << k << " of " << tasks << " on " << threads << " threads";
    }
  }
}

TEST(ThreadTeam, ASlowThreadsRangeIsFinishedByTheOthers) {
  // The calling thread's first task stalls for 50 ms: the other threads take the rest of its
  // range (tasks 1 to 9 of 30 on 3 threads) meanwhile.
  ThreadTeam team(3);
  const auto caller = std::this_thread::get_id();
  std::vector<std::atomic<int>> runs(30);
  std::vector<std::thread::id> ran_on(30);
  team.run(30, [&](int k) {
    if (k == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ran_on[k] = std::this_thread::get_id();
    runs[k].fetch_add(1);
  });
  int taken = 0;
  for (int k = 0; k < 30; ++k) EXPECT_EQ(runs[k].load(), 1) << "task " << k;
  for (int k = 1; k < 10; ++k) taken += ran_on[k] != caller;
  EXPECT_GT(taken, 0) << "no task of the stalled thread's range was taken by another";
  EXPECT_EQ(ran_on[0], caller);
}

TEST(ThreadTeam, ResizeBetweenRunsKeepsEveryTaskOnce) {
  ThreadTeam team(2);
  for (int threads : {3, 1, 4, 2}) {
    team.resize(threads);
    ASSERT_EQ(team.size(), threads);
    std::vector<std::atomic<int>> runs(17);
    team.run(17, [&](int k) { runs[k].fetch_add(1); });
    for (int k = 0; k < 17; ++k) ASSERT_EQ(runs[k].load(), 1) << "task " << k << " on " << threads << " threads";
  }
}

}  // namespace
}  // namespace magalign
