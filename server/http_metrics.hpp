// Request counts and latencies for GET /metrics, in Prometheus text format.
#pragma once

#include <array>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

namespace magalign {

class HttpMetrics {
 public:
  // route: the route pattern ("/api/v1/jobs/{id}"), not the path, so the label set stays small.
  void observe(const std::string& method, const std::string& route, int status, double seconds);
  // magalign_http_requests_total and magalign_http_request_duration_seconds, with HELP and TYPE.
  std::string prometheus_text() const;

  static constexpr std::array<double, 12> kBuckets = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                      0.1,   0.25,   0.5,   1,    2.5,   10};

 private:
  struct Histogram {
    std::array<long, kBuckets.size()> counts{};  // cumulative at render time
    long count = 0;
    double sum = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, long> requests_;
  std::map<std::string, Histogram> latency_;
};

// A Prometheus label value with \, " and newlines escaped.
std::string prometheus_label(const std::string& value);

}  // namespace magalign
