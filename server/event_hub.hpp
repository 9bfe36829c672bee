// Fan-out of job events to the open server-sent-event streams. Publishers (the store's
// transition listener, the workers' progress hook) never block on a slow reader: each
// subscription has its own small queue, and a reader that falls far behind loses the
// oldest progress events, never a state event.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace magalign {

struct JobEvent {
  std::string name;  // "state" or "progress"
  std::string data;  // one line of JSON
  bool final = false;  // the job is finished: the stream ends after this event
};

class EventHub {
 public:
  class Subscription {
   public:
    // Events published since the last call, waiting up to timeout for the first one.
    // closed() tells whether the hub was shut down.
    std::vector<JobEvent> wait(std::chrono::milliseconds timeout);
    bool closed() const;

   private:
    friend class EventHub;
    void push(const JobEvent& e);
    void close();
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::deque<JobEvent> events_;
    bool closed_ = false;
  };

  std::shared_ptr<Subscription> subscribe(std::int64_t job_id);
  void unsubscribe(std::int64_t job_id, const std::shared_ptr<Subscription>& s);
  void publish(std::int64_t job_id, const JobEvent& e);
  // Ends every stream (daemon shutdown); later subscriptions start closed.
  void close_all();
  std::size_t subscribers() const;

  static constexpr std::size_t kMaxQueued = 1000;  // per subscription

 private:
  mutable std::mutex mutex_;
  std::multimap<std::int64_t, std::shared_ptr<Subscription>> subs_;
  bool closed_ = false;
};

}  // namespace magalign
