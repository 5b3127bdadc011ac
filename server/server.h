// The HTTP LoD service: a Store, a BuildQueue and cpp-httplib routes (server/routes.cpp holds
// every URL pattern; the API is documented there and served at /v1/openapi.json).
//
// Lifecycle: create() opens the store (cleaning it and re-queuing unfinished builds), bind()
// picks the port (0: any free port), run() serves until stop() (from any thread or a signal
// handler thread). stop() stops accepting, lets in-flight requests finish, cancels running
// builds back to "queued" on disk so they resume at the next start.
//
// Tuning applied to httplib (its defaults stall keep-alive clients): TCP_NODELAY, keep-alive
// max count 100000 with a 5 s idle timeout, a thread pool of `threads` workers, 5 s read and 10 s
// write timeouts, payload limit = max_upload (413 beyond it).
#pragma once

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "core/status.h"
#include "server/build.h"
#include "server/store.h"

namespace veneer::server {

struct ServiceOptions {
  std::string store;                 // store directory (created when absent)
  std::string host = "127.0.0.1";
  int port = 8080;                   // 0: any free port
  std::string token;                 // bearer token for writes; empty: writes open
  size_t threads = 32;               // HTTP worker threads (each open keep-alive connection holds one)
  size_t max_upload = size_t(512) << 20;
  std::vector<std::string> cors;     // allowed origins; "*" for any
  std::string web_dir;               // static viewer files ("" to serve none)
  size_t build_workers = 1;
  size_t queue_capacity = 16;        // queued builds beyond this: 503 + Retry-After
  // Requests doing heavy work in an HTTP thread (checking an upload with the importer, writing a
  // GLB level not cached yet) run at most this many at once (0: the number of cores, at least
  // 2); others wait up to heavy_wait_seconds, then get 503 + Retry-After. Without it 32 such
  // requests used every thread and 5 GB, and /healthz stopped answering.
  size_t heavy_requests = 0;
  double heavy_wait_seconds = 20;
  FILE* log = stderr;                // one line per request; nullptr: silent
};

// Reads a token file: its first line without surrounding whitespace. kInvalidInput if empty.
Result<std::string> read_token_file(const std::string& path);
// "512MB", "1GiB", "100k", "4096" -> bytes (K/M/G, binary multiples). nullopt on garbage.
Result<size_t> parse_byte_size(const std::string& s);

class Service {
 public:
  static Result<std::unique_ptr<Service>> create(const ServiceOptions& options);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Binds the listening socket; returns the port. kIoError when the address is taken.
  Result<int> bind();
  // Serves until stop(). Requires bind().
  Status run();
  void stop();

  Store& store();
  BuildQueue& builds();
  size_t model_count() const;
  const ServiceOptions& options() const;

  struct Impl;

 private:
  explicit Service(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace veneer::server
