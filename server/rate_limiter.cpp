#include "rate_limiter.hpp"

#include <algorithm>

namespace magalign {

double RateLimiter::admit(const std::string& client, Clock::time_point now) {
  std::lock_guard lock(mutex_);
  auto refilled = [&](const Bucket& b) {
    return std::min(capacity_, b.tokens + rate_ * std::chrono::duration<double>(now - b.at).count());
  };
  // Full buckets say nothing a new one would not: dropped when many clients came by.
  if (buckets_.size() > 10000) std::erase_if(buckets_, [&](const auto& kv) { return refilled(kv.second) >= capacity_; });
  Bucket& b = buckets_.try_emplace(client, Bucket{capacity_, now}).first->second;
  b.tokens = refilled(b);
  b.at = now;
  if (b.tokens >= 1) {
    b.tokens -= 1;
    return 0;
  }
  return (1 - b.tokens) / rate_;
}

}  // namespace magalign
