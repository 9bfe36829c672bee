// Places for long-lived answers (event streams), all holders together and per holder (a
// user, or an address): each holds an HTTP thread for its life, so the total stays below
// the thread count and the other threads always answer ordinary requests.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace magalign {

class StreamSlots {
 public:
  StreamSlots(int total, int per_holder) : total_(total), per_holder_(per_holder) {}

  // A slot for holder, given back when the last copy of the pointer goes; nullptr when full,
  // with *limit the name of the limit reached ("max_event_streams" or
  // "max_event_streams_per_user").
  std::shared_ptr<void> acquire(const std::string& holder, std::string* limit) {
    std::lock_guard lock(mutex_);
    int& mine = held_[holder];
    if (in_use_ >= total_ || mine >= per_holder_) {
      if (limit) *limit = in_use_ >= total_ ? "max_event_streams" : "max_event_streams_per_user";
      if (mine == 0) held_.erase(holder);
      return nullptr;
    }
    ++mine;
    ++in_use_;
    return std::shared_ptr<void>(static_cast<void*>(this), [this, holder](void*) { release(holder); });
  }

  int in_use() const {
    std::lock_guard lock(mutex_);
    return in_use_;
  }
  int total() const { return total_; }
  int per_holder() const { return per_holder_; }

 private:
  void release(const std::string& holder) {
    std::lock_guard lock(mutex_);
    --in_use_;
    if (--held_[holder] == 0) held_.erase(holder);
  }
  const int total_, per_holder_;
  mutable std::mutex mutex_;
  int in_use_ = 0;
  std::map<std::string, int> held_;
};

}  // namespace magalign
