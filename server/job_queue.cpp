#include "job_queue.hpp"

namespace magalign {

void JobQueue::push(std::int64_t id, int priority) {
  {
    std::lock_guard lock(mutex_);
    if (keys_.count(id)) return;
    const Key key{-priority, id};
    order_.insert(key);
    keys_.emplace(id, key);
  }
  ready_.notify_one();
}

std::optional<std::int64_t> JobQueue::pop(std::stop_token stop) {
  std::unique_lock lock(mutex_);
  if (!ready_.wait(lock, stop, [&] { return stopped_ || !order_.empty(); })) return std::nullopt;
  if (stopped_) return std::nullopt;
  const Key key = *order_.begin();
  order_.erase(order_.begin());
  keys_.erase(key.second);
  return key.second;
}

bool JobQueue::remove(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = keys_.find(id);
  if (it == keys_.end()) return false;
  order_.erase(it->second);
  keys_.erase(it);
  return true;
}

void JobQueue::stop() {
  {
    std::lock_guard lock(mutex_);
    stopped_ = true;
  }
  ready_.notify_all();
}

std::size_t JobQueue::size() const {
  std::lock_guard lock(mutex_);
  return order_.size();
}

bool JobQueue::stopped() const {
  std::lock_guard lock(mutex_);
  return stopped_;
}

}  // namespace magalign
