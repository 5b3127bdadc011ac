// Internal to server/: what the routes share, and the one function that installs them.
#pragma once

#include <httplib.h>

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
  // The strong ETag ("\"<32 hex>\"") of `bytes`, which are the content of `path` at (size, mtime).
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

struct Service::Impl {
  ServiceOptions options;
  std::unique_ptr<Store> store;
  std::unique_ptr<BuildQueue> builds;
  Metrics metrics;
  EtagCache etags;
  httplib::Server http;
  int port = 0;
  std::mutex size_mu;
  double size_time = -1e9;
  uint64_t size_cached = 0;
};

void install_routes(Service::Impl& ctx);

}  // namespace veneer::server
