#include "event_hub.hpp"

#include <algorithm>

namespace magalign {

std::vector<JobEvent> EventHub::Subscription::wait(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || !events_.empty(); });
  std::vector<JobEvent> out(events_.begin(), events_.end());
  events_.clear();
  return out;
}

bool EventHub::Subscription::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

void EventHub::Subscription::push(const JobEvent& e) {
  {
    std::lock_guard lock(mutex_);
    if (events_.size() >= kMaxQueued) {
      auto it = std::find_if(events_.begin(), events_.end(), [](const JobEvent& q) { return q.name == "progress"; });
      if (it != events_.end()) events_.erase(it);
    }
    events_.push_back(e);
  }
  cv_.notify_all();
}

void EventHub::Subscription::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

std::shared_ptr<EventHub::Subscription> EventHub::subscribe(std::int64_t job_id) {
  auto s = std::make_shared<Subscription>();
  std::lock_guard lock(mutex_);
  if (closed_) s->close();
  else subs_.emplace(job_id, s);
  return s;
}

void EventHub::unsubscribe(std::int64_t job_id, const std::shared_ptr<Subscription>& s) {
  std::lock_guard lock(mutex_);
  auto [lo, hi] = subs_.equal_range(job_id);
  for (auto it = lo; it != hi; ++it)
    if (it->second == s) {
      subs_.erase(it);
      return;
    }
}

void EventHub::publish(std::int64_t job_id, const JobEvent& e) {
  std::vector<std::shared_ptr<Subscription>> targets;
  {
    std::lock_guard lock(mutex_);
    auto [lo, hi] = subs_.equal_range(job_id);
    for (auto it = lo; it != hi; ++it) targets.push_back(it->second);
  }
  for (auto& s : targets) s->push(e);
}

void EventHub::close_all() {
  std::multimap<std::int64_t, std::shared_ptr<Subscription>> all;
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
    all.swap(subs_);
  }
  for (auto& [id, s] : all) s->close();
}

std::size_t EventHub::subscribers() const {
  std::lock_guard lock(mutex_);
  return subs_.size();
}

}  // namespace magalign
