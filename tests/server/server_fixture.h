// A real service on 127.0.0.1 (a free port from bind_to_any_port) with its own store directory,
// and the helpers the HTTP tests share. Every wait is bounded by time.
#pragma once

#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "core/io/export.h"
#include "core/io/import.h"
#include "server/server.h"
#include "tests/core/test_paths.h"

namespace veneer::test {

// A fresh directory under the test output dir, removed at the end.
struct TempDir {
  std::string path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = output_dir() + "/server/" + (info ? std::string(info->test_suite_name()) + "." + info->name() : "tmp") + "-" +
           std::to_string(::getpid());
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

struct RunningServer {
  std::unique_ptr<server::Service> service;
  std::thread thread;
  int port = 0;

  explicit RunningServer(server::ServiceOptions o) {
    o.host = "127.0.0.1";
    o.port = 0;
    o.log = nullptr;
    auto s = server::Service::create(o);
    if (!s.is_ok()) {
      ADD_FAILURE() << s.status().to_string();
      return;
    }
    service = std::move(*s);
    auto p = service->bind();
    if (!p.is_ok()) {
      ADD_FAILURE() << p.status().to_string();
      return;
    }
    port = *p;
    thread = std::thread([this] {
      Status st = service->run();
      (void)st;
    });
  }
  ~RunningServer() {
    if (service) service->stop();
    if (thread.joinable()) thread.join();
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port);
    c.set_connection_timeout(5);
    c.set_read_timeout(60);
    c.set_write_timeout(60);
    return c;
  }
};

inline std::string to_string(const std::vector<uint8_t>& b) { return std::string(b.begin(), b.end()); }

// A repository model as a self-contained GLB (uploads carry their textures).
inline std::vector<uint8_t> model_glb(const std::string& rel) {
  auto a = core::import_file(data_dir() + "/models/" + rel);
  EXPECT_TRUE(a.is_ok()) << a.status().to_string();
  if (!a.is_ok()) return {};
  auto glb = core::export_glb(*a);
  EXPECT_TRUE(glb.is_ok());
  return glb.is_ok() ? *glb : std::vector<uint8_t>{};
}

inline nlohmann::json json_of(const httplib::Result& r) {
  if (!r) return nullptr;
  return nlohmann::json::parse(r->body, nullptr, false);
}

// A reply's status, or -1 with the transport error reported (a request that timed out or lost
// its connection fails the test with httplib's reason instead of dereferencing no reply).
inline int status_of(const httplib::Result& r) {
  if (!r) {
    ADD_FAILURE() << "no reply: " << httplib::to_string(r.error());
    return -1;
  }
  return r->status;
}

// Polls GET /v1/models/{id} until it answers something other than 202 (or `seconds` pass).
inline int wait_built(httplib::Client& c, const std::string& id, double seconds = 300) {
  auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < seconds) {
    auto r = c.Get(("/v1/models/" + id).c_str());
    status = r ? r->status : -1;
    if (status != 202) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return status;
}

}  // namespace veneer::test
