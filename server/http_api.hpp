// The REST routes of docs/api.md. Handlers only validate, write a row, enqueue and answer
// (DESIGN §9); every path catches exceptions and answers JSON. httplib stays out of this
// header (its <resolv.h> must not meet Eigen).
#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "event_hub.hpp"
#include "http_metrics.hpp"
#include "job_queue.hpp"
#include "job_store.hpp"
#include "job_submission.hpp"
#include "rate_limiter.hpp"
#include "stream_slots.hpp"
#include "render_service.hpp"
#include "executor.hpp"

namespace httplib {
class Server;
}

namespace magalign {

struct ApiOptions {
  ApiLimits limits;
  bool auth = false;      // every route but health and openapi.json needs a user's bearer token
  long rate_limit = 0;  // requests per second per client (a user, or an address); 0: none
  std::filesystem::path web_root = "web";
  std::string version = "unknown";
  std::chrono::milliseconds keep_alive_every{15000};  // comment line on a silent event stream
  int max_event_streams = 16;          // open at once, all callers; each holds an HTTP thread
  int max_event_streams_per_user = 8;  // per user, or per address without a user
  std::vector<std::string> trusted_proxies;  // their X-Forwarded-For names the client
  std::vector<std::string> allowed_hosts;    // Host names accepted besides IP literals and localhost
};

// The OpenAPI 3.0 document, embedded from server/openapi.json at build time.
extern const char* const kOpenApiJson;

// Who sent a request: a user (auth on), or with auth off an anonymous admin. limits are
// the daemon's with the user's quota applied.
struct Caller {
  std::optional<std::string> name;
  bool admin = true;
  ApiLimits limits;
};

class HttpApi {
 public:
  HttpApi(JobStore& store, JobQueue& queue, Executor& executor, EventHub& hub, RenderService& render,
          ApiOptions options);
  // Registers every route, the 404/405 answers, the error and exception handlers, the
  // body limit, and request metrics on server.
  void install(httplib::Server& server);
  // From now on POST /jobs answers 503.
  void set_shutting_down() { shutting_down_ = true; }

  // The route table as docs/api.md and openapi.json must name it: each route's pattern
  // ("/api/v1/jobs/{id}") and methods.
  struct RouteInfo {
    std::string pattern;
    std::vector<std::string> methods;
  };
  static std::vector<RouteInfo> route_table();

  struct Impl;

 private:
  JobStore& store_;
  JobQueue& queue_;
  Executor& executor_;
  EventHub& hub_;
  RenderService& render_;
  ApiOptions options_;
  HttpMetrics metrics_;
  std::unique_ptr<RateLimiter> limiter_;
  StreamSlots streams_;
  std::atomic<bool> shutting_down_{false};
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
};

}  // namespace magalign
