// The queue between the HTTP handlers and the workers (DESIGN §10), fair across users:
// pop() takes the next job of the owner with the fewest jobs running now, ties going to
// the owner served longest ago (so owners take turns, and one user's long sweep cannot
// starve another's single job), then to the older next job; within an owner, by priority (higher first), then by id
// (older first, so equal priorities are FIFO and a job put back after a shutdown keeps
// its place). Jobs without an owner (auth off) share the owner "". A mutex, a condition
// variable, and a stop: pop() returns nothing once the queue is stopped or the caller's
// stop_token fires.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <stop_token>
#include <string>
#include <utility>

namespace magalign {

class JobQueue {
 public:
  // Adds a job; a job already queued keeps its place (its priority is not changed), and a
  // popped one that is not done is left alone.
  void push(std::int64_t id, int priority, const std::string& owner = "");
  // Blocks until a job is available, the queue is stopped, or stop is requested. The job
  // counts as running for its owner until done(id).
  std::optional<std::int64_t> pop(std::stop_token stop);
  // The run of a popped job has ended.
  void done(std::int64_t id);
  // Takes a job out (a cancel while queued); false if it was not queued.
  bool remove(std::int64_t id);
  // Wakes every pop() and makes further ones return nothing at once.
  void stop();
  std::size_t size() const;
  bool stopped() const;

 private:
  using Key = std::pair<int, std::int64_t>;  // (-priority, id): std::set order is pop order
  struct Owner {
    std::set<Key> queued;
    int running = 0;
    std::uint64_t last_served = 0;  // 0: never
  };
  void forget_if_idle(const std::string& owner);

  mutable std::mutex mutex_;
  std::condition_variable_any ready_;
  std::map<std::string, Owner> owners_;
  std::map<std::int64_t, std::pair<std::string, Key>> queued_;  // id -> owner, key
  std::map<std::int64_t, std::string> running_;                 // popped id -> owner
  std::uint64_t served_ = 0;
  bool stopped_ = false;
};

}  // namespace magalign
