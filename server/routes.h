// Internal to server/: what the routes share, and the one function that installs them.
#pragma once

#include <httplib.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "server/build.h"
#include "server/metrics.h"
#include "server/server.h"
#include "server/store.h"

namespace veneer::server {

// ETags of stored files, hashed once per (path, size, mtime).
class EtagCache {
 public:
  // The strong ETag ("\"<proto::content_hash>\"", the hash the manifest gives the file) of
  // `bytes`, which are the content of `path` at (size, mtime).
  std::string get_or_hash(const std::string& path, uint64_t size, int64_t mtime_ns, const std::vector<uint8_t>& bytes);
  std::string lookup(const std::string& path, uint64_t size, int64_t mtime_ns);

 private:
  struct Entry {
    uint64_t size;
    int64_t mtime_ns;
    std::string etag;
  };
  std::mutex mu_;
  std::map<std::string, Entry> entries_;
};

// At most `limit` holders at once; enter() waits up to `seconds` for a place.
class Gate {
 public:
  void set_limit(size_t limit) { limit_ = limit; }
  bool enter(double seconds) {
    std::unique_lock<std::mutex> lock(mu_);
    if (!cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return used_ < limit_; })) return false;
    ++used_;
    return true;
  }
  void leave() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      --used_;
    }
    cv_.notify_one();
  }
  size_t used() {
    std::lock_guard<std::mutex> lock(mu_);
    return used_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  size_t limit_ = 2, used_ = 0;
};

struct Service::Impl {
  ServiceOptions options;
  std::unique_ptr<Store> store;
  std::unique_ptr<BuildQueue> builds;
  Metrics metrics;
  EtagCache etags;
  Gate heavy;  // ServiceOptions::heavy_requests
  httplib::Server http;
  int port = 0;
  std::mutex size_mu;
  double size_time = -1e9;
  uint64_t size_cached = 0;
};

void install_routes(Service::Impl& ctx);

}  // namespace veneer::server
