// Prometheus text metrics for the service: requests by route and status, a latency histogram by
// route, bytes sent, and gauges the caller supplies at scrape time (builds, store size).
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace veneer::server {

class Metrics {
 public:
  // One finished request. `route` is the route's stable name ("model_batch"), not the path.
  void record(const std::string& route, int status, double seconds, uint64_t bytes);

  struct Gauge {
    std::string name, help, type;  // type: "gauge" or "counter"
    double value;
  };
  // Exposition format 0.0.4.
  std::string render(const std::vector<Gauge>& extra) const;

  static const std::vector<double>& buckets();

 private:
  struct Histogram {
    std::vector<uint64_t> counts;  // per bucket (not cumulative), last is +Inf
    double sum = 0;
    uint64_t count = 0;
  };
  mutable std::mutex mu_;
  std::map<std::pair<std::string, int>, uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  uint64_t bytes_out_ = 0;
};

}  // namespace veneer::server
