#include "server/metrics.h"

#include <cstdio>
#include <sstream>

namespace veneer::server {

const std::vector<double>& Metrics::buckets() {
  static const std::vector<double> b = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
  return b;
}

void Metrics::record(const std::string& route, int status, double seconds, uint64_t bytes) {
  std::lock_guard<std::mutex> lock(mu_);
  ++requests_[{route, status}];
  Histogram& h = latency_[route];
  if (h.counts.empty()) h.counts.assign(buckets().size() + 1, 0);
  size_t i = 0;
  while (i < buckets().size() && seconds > buckets()[i]) ++i;
  ++h.counts[i];
  h.sum += seconds;
  ++h.count;
  bytes_out_ += bytes;
}

std::string Metrics::render(const std::vector<Gauge>& extra) const {
  std::ostringstream s;
  s.precision(10);
  std::lock_guard<std::mutex> lock(mu_);
  s << "# HELP veneer_http_requests_total HTTP requests by route and status.\n"
       "# TYPE veneer_http_requests_total counter\n";
  for (const auto& [k, n] : requests_)
    s << "veneer_http_requests_total{route=\"" << k.first << "\",status=\"" << k.second << "\"} " << n << "\n";
  s << "# HELP veneer_http_request_duration_seconds Time from request read to response written.\n"
       "# TYPE veneer_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    uint64_t cum = 0;
    for (size_t i = 0; i < buckets().size(); ++i) {
      cum += h.counts[i];
      s << "veneer_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"" << buckets()[i] << "\"} " << cum
        << "\n";
    }
    cum += h.counts.back();
    s << "veneer_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} " << cum << "\n";
    s << "veneer_http_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum << "\n";
    s << "veneer_http_request_duration_seconds_count{route=\"" << route << "\"} " << h.count << "\n";
  }
  s << "# HELP veneer_http_response_bytes_total Response body bytes sent.\n"
       "# TYPE veneer_http_response_bytes_total counter\n"
    << "veneer_http_response_bytes_total " << bytes_out_ << "\n";
  for (const Gauge& g : extra) {
    s << "# HELP " << g.name << " " << g.help << "\n# TYPE " << g.name << " " << g.type << "\n";
    s << g.name << " " << g.value << "\n";
  }
  return s.str();
}

}  // namespace veneer::server
