// The queue between the HTTP handlers and the workers (DESIGN §10): job ids ordered by
// priority (higher first), then by id (older first, so equal priorities are FIFO and a
// job put back after a shutdown keeps its place). A mutex, a condition variable, and a
// stop: pop() returns nothing once the queue is stopped or the caller's stop_token fires.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <stop_token>
#include <utility>

namespace magalign {

class JobQueue {
 public:
  // Adds a job; a job already queued keeps its place (its priority is not changed).
  void push(std::int64_t id, int priority);
  // Blocks until a job is available, the queue is stopped, or stop is requested.
  std::optional<std::int64_t> pop(std::stop_token stop);
  // Takes a job out (a cancel while queued); false if it was not queued.
  bool remove(std::int64_t id);
  // Wakes every pop() and makes further ones return nothing at once.
  void stop();
  std::size_t size() const;
  bool stopped() const;

 private:
  using Key = std::pair<int, std::int64_t>;  // (-priority, id): std::set order is pop order
  mutable std::mutex mutex_;
  std::condition_variable_any ready_;
  std::set<Key> order_;
  std::map<std::int64_t, Key> keys_;
  bool stopped_ = false;
};

}  // namespace magalign
