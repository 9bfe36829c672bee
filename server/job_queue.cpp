#include "job_queue.hpp"

#include <tuple>

namespace magalign {

void JobQueue::push(std::int64_t id, int priority, const std::string& owner) {
  {
    std::lock_guard lock(mutex_);
    if (queued_.count(id) || running_.count(id)) return;
    const Key key{-priority, id};
    owners_[owner].queued.insert(key);
    queued_.emplace(id, std::pair{owner, key});
  }
  ready_.notify_one();
}

std::optional<std::int64_t> JobQueue::pop(std::stop_token stop) {
  std::unique_lock lock(mutex_);
  if (!ready_.wait(lock, stop, [&] { return stopped_ || !queued_.empty(); })) return std::nullopt;
  if (stopped_) return std::nullopt;
  // Fewest running, then served longest ago, then the older next job (owners never served).
  auto rank = [](const Owner& o) { return std::tuple(o.running, o.last_served, o.queued.begin()->second); };
  auto next = owners_.end();
  for (auto it = owners_.begin(); it != owners_.end(); ++it)
    if (!it->second.queued.empty() && (next == owners_.end() || rank(it->second) < rank(next->second))) next = it;
  Owner& o = next->second;
  const std::int64_t id = o.queued.begin()->second;
  o.queued.erase(o.queued.begin());
  ++o.running;
  o.last_served = ++served_;
  queued_.erase(id);
  running_[id] = next->first;
  return id;
}

void JobQueue::done(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = running_.find(id);
  if (it == running_.end()) return;
  const std::string owner = it->second;
  running_.erase(it);
  --owners_[owner].running;
  forget_if_idle(owner);
}

bool JobQueue::remove(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = queued_.find(id);
  if (it == queued_.end()) return false;
  const auto [owner, key] = it->second;
  queued_.erase(it);
  owners_[owner].queued.erase(key);
  forget_if_idle(owner);
  return true;
}

// An owner with nothing queued or running starts afresh when it comes back.
void JobQueue::forget_if_idle(const std::string& owner) {
  auto it = owners_.find(owner);
  if (it != owners_.end() && it->second.queued.empty() && it->second.running <= 0) owners_.erase(it);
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
  return queued_.size();
}

bool JobQueue::stopped() const {
  std::lock_guard lock(mutex_);
  return stopped_;
}

}  // namespace magalign
