#include "http_metrics.hpp"

#include <sstream>

namespace magalign {

std::string prometheus_label(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\') out += "\\\\";
    else if (c == '"') out += "\\\"";
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}

void HttpMetrics::observe(const std::string& method, const std::string& route, int status, double seconds) {
  std::lock_guard lock(mutex_);
  ++requests_[{method, route, status}];
  Histogram& h = latency_[route];
  for (std::size_t i = 0; i < kBuckets.size(); ++i)
    if (seconds <= kBuckets[i]) {
      ++h.counts[i];
      break;
    }
  ++h.count;
  h.sum += seconds;
}

std::string HttpMetrics::prometheus_text() const {
  std::lock_guard lock(mutex_);
  std::ostringstream os;
  os.precision(9);
  os << "# HELP magalign_http_requests_total HTTP requests answered.\n"
     << "# TYPE magalign_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [method, route, status] = key;
    os << "magalign_http_requests_total{method=\"" << prometheus_label(method) << "\",route=\""
       << prometheus_label(route) << "\",status=\"" << status << "\"} " << n << "\n";
  }
  os << "# HELP magalign_http_request_duration_seconds Time to answer an HTTP request.\n"
     << "# TYPE magalign_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    const std::string r = prometheus_label(route);
    long cumulative = 0;
    for (std::size_t i = 0; i < kBuckets.size(); ++i) {
      cumulative += h.counts[i];
      os << "magalign_http_request_duration_seconds_bucket{route=\"" << r << "\",le=\"" << kBuckets[i] << "\"} "
         << cumulative << "\n";
    }
    os << "magalign_http_request_duration_seconds_bucket{route=\"" << r << "\",le=\"+Inf\"} " << h.count << "\n"
       << "magalign_http_request_duration_seconds_sum{route=\"" << r << "\"} " << h.sum << "\n"
       << "magalign_http_request_duration_seconds_count{route=\"" << r << "\"} " << h.count << "\n";
  }
  return os.str();
}

}  // namespace magalign
