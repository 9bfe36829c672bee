// Requests per client (a user, or an address without a valid token): a token bucket
// per client that refills at rate_per_s and holds up to two seconds of it, so short
// bursts pass and a runaway script gets 429 with Retry-After.
#pragma once

#include <chrono>
#include <mutex>
#include <string>
#include <unordered_map>

namespace magalign {

class RateLimiter {
 public:
  using Clock = std::chrono::steady_clock;
  explicit RateLimiter(double rate_per_s) : rate_(rate_per_s), capacity_(2 * rate_per_s) {}
  // 0 when the request may go ahead (it is counted); else the seconds until one may.
  double admit(const std::string& client, Clock::time_point now = Clock::now());

 private:
  struct Bucket {
    double tokens = 0;
    Clock::time_point at;
  };
  double rate_, capacity_;
  std::mutex mutex_;
  std::unordered_map<std::string, Bucket> buckets_;
};

}  // namespace magalign
