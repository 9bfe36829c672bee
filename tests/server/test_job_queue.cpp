#include "job_queue.hpp"

#include <algorithm>
#include <chrono>
#include <mutex>
#include <future>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace magalign {
namespace {

using namespace std::chrono_literals;

std::vector<std::int64_t> drain(JobQueue& q) {
  std::vector<std::int64_t> out;
  std::stop_source never;
  while (q.size() > 0) out.push_back(*q.pop(never.get_token()));
  return out;
}

TEST(JobQueue, HigherPriorityFirstThenOldestFirst) {
  JobQueue q;
  q.push(1, 0);
  q.push(2, 5);
  q.push(3, 0);
  q.push(4, -1);
  q.push(5, 5);
  q.push(6, 0);
  EXPECT_EQ(q.size(), 6u);
  EXPECT_EQ(drain(q), (std::vector<std::int64_t>{2, 5, 1, 3, 6, 4}));
}

TEST(JobQueue, ARequeuedJobKeepsItsPlaceByAge) {
  JobQueue q;
  q.push(7, 0);
  q.push(3, 0);  // older job put back after a shutdown
  EXPECT_EQ(drain(q), (std::vector<std::int64_t>{3, 7}));
}

TEST(JobQueue, PushingTwiceKeepsOneEntry) {
  JobQueue q;
  q.push(1, 0);
  q.push(1, 9);
  EXPECT_EQ(q.size(), 1u);
}

// The Slurm executor keeps a popped job until its batch job ends; the packing listener may
// push it again meanwhile.
TEST(JobQueue, APoppedJobIsNotQueuedAgainUntilDone) {
  JobQueue q;
  std::stop_source never;
  q.push(1, 0);
  ASSERT_EQ(q.pop(never.get_token()), 1);
  q.push(1, 0);
  EXPECT_EQ(q.size(), 0u);
  q.done(1);
  q.push(1, 0);
  EXPECT_EQ(q.size(), 1u);
}

TEST(JobQueue, RemoveTakesAQueuedJobOut) {
  JobQueue q;
  q.push(1, 0);
  q.push(2, 0);
  EXPECT_TRUE(q.remove(1));
  EXPECT_FALSE(q.remove(1));
  EXPECT_FALSE(q.remove(42));
  EXPECT_EQ(drain(q), std::vector<std::int64_t>{2});
}

TEST(JobQueue, AnotherUsersSingleJobRunsNextNotAfterTheSweep) {
  JobQueue q;
  std::stop_source never;
  for (int i = 1; i <= 100; ++i) q.push(i, 0, "alice");
  EXPECT_EQ(*q.pop(never.get_token()), 1);  // the one worker takes alice's first
  q.push(101, 0, "bob");
  q.done(1);
  EXPECT_EQ(*q.pop(never.get_token()), 101) << "bob's job runs before alice's second";
  q.done(101);
  EXPECT_EQ(*q.pop(never.get_token()), 2);
}

TEST(JobQueue, FewestRunningFirstThenTurnsThenAge) {
  JobQueue q;
  for (int i = 1; i <= 5; ++i) q.push(i, 0, "alice");
  q.push(6, 0, "bob");
  q.push(7, 0, "bob");
  q.push(8, 0, "carol");
  // Nothing ends meanwhile (as many workers as jobs): each owner's first, oldest first,
  // then turns among those with queued jobs.
  EXPECT_EQ(drain(q), (std::vector<std::int64_t>{1, 6, 8, 2, 7, 3, 4, 5}));
}

TEST(JobQueue, PriorityOrdersOnlyWithinAnOwner) {
  JobQueue q;
  q.push(1, 0, "alice");
  q.push(2, 0, "alice");
  q.push(3, 1000, "bob");
  q.push(4, 0, "bob");
  q.push(5, 9, "alice");
  // One worker: each job ends before the next is taken.
  std::vector<std::int64_t> order;
  std::stop_source never;
  while (q.size() > 0) {
    order.push_back(*q.pop(never.get_token()));
    q.done(order.back());
  }
  EXPECT_EQ(order, (std::vector<std::int64_t>{3, 5, 4, 1, 2}))
      << "turns between the owners; bob's priority 1000 does not give him two in a row";
}

TEST(JobQueue, PopWaitsForAPush) {
  JobQueue q;
  std::stop_source never;
  auto popped = std::async(std::launch::async, [&] { return q.pop(never.get_token()); });
  EXPECT_EQ(popped.wait_for(50ms), std::future_status::timeout);
  q.push(11, 0);
  ASSERT_EQ(popped.wait_for(5s), std::future_status::ready);
  EXPECT_EQ(popped.get(), 11);
}

TEST(JobQueue, StopWakesEveryWaiterAndLaterPopsReturnAtOnce) {
  JobQueue q;
  std::stop_source never;
  std::vector<std::future<std::optional<std::int64_t>>> waiters;
  for (int i = 0; i < 3; ++i)
    waiters.push_back(std::async(std::launch::async, [&] { return q.pop(never.get_token()); }));
  std::this_thread::sleep_for(20ms);
  q.stop();
  for (auto& w : waiters) {
    ASSERT_EQ(w.wait_for(5s), std::future_status::ready);
    EXPECT_FALSE(w.get());
  }
  EXPECT_TRUE(q.stopped());
  q.push(1, 0);  // still kept (the store has it), but no longer handed out
  EXPECT_FALSE(q.pop(never.get_token()));
  EXPECT_EQ(q.size(), 1u);
}

TEST(JobQueue, AStopTokenEndsAWaitingPop) {
  JobQueue q;
  std::jthread worker([&](std::stop_token st) { EXPECT_FALSE(q.pop(st)); });
  std::this_thread::sleep_for(20ms);
  const auto t0 = std::chrono::steady_clock::now();
  worker.request_stop();
  worker.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_FALSE(q.stopped());
}

TEST(JobQueue, ConcurrentProducersAndConsumersLoseNothing) {
  JobQueue q;
  constexpr int kPerProducer = 500;
  std::vector<std::jthread> producers;
  for (int p = 0; p < 4; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < kPerProducer; ++i) q.push(p * kPerProducer + i + 1, i % 3);
    });
  std::mutex m;
  std::vector<std::int64_t> got;
  std::vector<std::jthread> consumers;
  for (int c = 0; c < 3; ++c)
    consumers.emplace_back([&](std::stop_token st) {
      while (auto id = q.pop(st)) {
        std::lock_guard lock(m);
        got.push_back(*id);
      }
    });
  producers.clear();
  for (int i = 0; i < 500 && q.size() > 0; ++i) std::this_thread::sleep_for(2ms);
  std::this_thread::sleep_for(20ms);
  q.stop();
  consumers.clear();
  std::sort(got.begin(), got.end());
  ASSERT_EQ(got.size(), 4u * kPerProducer);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], static_cast<std::int64_t>(i + 1));
}

}  // namespace
}  // namespace magalign
