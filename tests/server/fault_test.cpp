// Faults, bounded: kill -9 of a real `veneer serve` process at random moments during uploads and
// builds, restart, check the store; and slow or idle clients that must not starve the others.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <random>
#include <thread>

#include "core/io/export.h"
#include "tests/server/server_fixture.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A `veneer serve` child process on a fixed loopback port.
struct ServeProcess {
  pid_t pid = -1;
  int port;
  ServeProcess(const std::string& store, int p) : port(p) {
    pid = fork();
    if (pid == 0) {
      int devnull = ::open("/dev/null", O_WRONLY);
      dup2(devnull, 1);
      dup2(devnull, 2);
      std::string ps = std::to_string(port);
      execl(VENEER_CLI, VENEER_CLI, "serve", "--store", store.c_str(), "--port", ps.c_str(), "--workers", "1", "--quiet",
            (char*)nullptr);
      _exit(127);
    }
    httplib::Client c("127.0.0.1", port);
    for (int i = 0; i < 200; ++i) {  // up to 10 s
      auto r = c.Get("/healthz");
      if (r && r->status == 200) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ADD_FAILURE() << "veneer serve did not come up on port " << port;
  }
  void kill9() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
      pid = -1;
    }
  }
  ~ServeProcess() {
    if (pid > 0) {
      ::kill(pid, SIGTERM);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

int free_port() {
  int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(s);
  return ntohs(a.sin_port);
}

// Every file a complete model serves, by URL.
std::map<std::string, std::string> snapshot(httplib::Client& c, const std::string& id) {
  std::map<std::string, std::string> files;
  auto m = c.Get(("/v1/models/" + id).c_str());
  if (!m || m->status != 200) return files;
  files["manifest"] = m->body;
  json j = json::parse(m->body);
  std::vector<std::string> urls = {j["base"]["url"]};
  for (const auto& b : j["batches"]) urls.push_back(b["url"]);
  for (const auto& im : j["gltf"]["images"]) urls.push_back(im["uri"]);
  for (const auto& u : urls) {
    auto r = c.Get(("/v1/models/" + id + "/" + u).c_str());
    files[u] = r && r->status == 200 ? r->body : "<missing " + std::to_string(r ? r->status : -1) + ">";
  }
  return files;
}

// The store as clients see it: every listed model complete, its files matching the manifest's sizes.
void expect_consistent(httplib::Client& c) {
  auto list = c.Get("/v1/models?per_page=1000");
  ASSERT_TRUE(list && list->status == 200);
  const json models = json::parse(list->body)["models"];  // not a temporary: the loop outlives the statement
  for (const auto& m : models) {
    std::string id = m["id"];
    auto files = snapshot(c, id);
    ASSERT_FALSE(files.empty()) << "listed but no manifest: " << id;
    json j = json::parse(files["manifest"]);
    EXPECT_EQ(files[j["base"]["url"]].size(), j["base"]["bytes"].get<size_t>()) << id;
    for (const auto& b : j["batches"]) EXPECT_EQ(files[b["url"]].size(), b["bytes"].get<size_t>()) << id;
  }
}

TEST(Faults, KillDashNineDuringUploadsAndBuildsLosesNothingAndShowsNoHalfModel) {
  test::TempDir dir;
  const std::string store = dir.path + "/store";
  const int port = free_port();
  std::string stable_id;
  std::map<std::string, std::string> stable;
  {
    ServeProcess p(store, port);
    httplib::Client c("127.0.0.1", port);
    auto glb = test::model_glb("painted_wooden_stool/painted_wooden_stool_1k.gltf");
    auto r = c.Post("/v1/models", reinterpret_cast<const char*>(glb.data()), glb.size(), "application/octet-stream");
    ASSERT_TRUE(r && (r->status == 202 || r->status == 200));
    stable_id = json::parse(r->body)["id"];
    ASSERT_EQ(test::wait_built(c, stable_id, 60), 200);
    stable = snapshot(c, stable_id);
    ASSERT_GE(stable.size(), 3u);
  }
  std::mt19937 rng(2026);
  const int rounds = 6;
  int killed_mid_build = 0;
  for (int round = 0; round < rounds; ++round) {
    {
      ServeProcess p(store, port);
      httplib::Client c("127.0.0.1", port);
      // an upload whose build takes a while, killed at a random moment of upload or build
      auto glb = core::export_glb(test::make_grid(90 + 10 * round));
      ASSERT_TRUE(glb.is_ok());
      std::thread up([&] {
        httplib::Client u("127.0.0.1", port);
        u.set_connection_timeout(2);
        u.Post("/v1/models", reinterpret_cast<const char*>(glb->data()), glb->size(), "application/octet-stream");
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 400));
      auto st = c.Get("/metrics");
      if (st && st->body.find("veneer_builds_running 1") != std::string::npos) ++killed_mid_build;
      p.kill9();
      up.join();
    }
    ServeProcess p(store, port);
    httplib::Client c("127.0.0.1", port);
    EXPECT_EQ(snapshot(c, stable_id), stable) << "round " << round << ": a complete model changed";
    expect_consistent(c);
    for (const auto& e : fs::recursive_directory_iterator(store))
      if (e.path().filename().string().rfind(".tmp-", 0) == 0 && !e.path().string().empty()) {
        // a resumed build may be writing; its temporaries are fresh, never the crash's
        auto age = fs::file_time_type::clock::now() - fs::last_write_time(e.path());
        EXPECT_LT(std::chrono::duration_cast<std::chrono::seconds>(age).count(), 5) << e.path();
      }
  }
  // at the end every upload that reached the store is either built or failed cleanly
  ServeProcess p(store, port);
  httplib::Client c("127.0.0.1", port);
  for (const auto& e : fs::directory_iterator(store + "/models")) {
    int status = test::wait_built(c, e.path().filename().string(), 120);
    EXPECT_TRUE(status == 200 || (status >= 400 && status < 500) || status == 404) << e.path() << " " << status;
  }
  expect_consistent(c);
  std::printf("%d kill -9 rounds, %d during a running build\n", rounds, killed_mid_build);
}

int connect_raw(int port) {
  int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(s);
    return -1;
  }
  return s;
}

double timed_get(int port, const char* path) {
  auto t0 = std::chrono::steady_clock::now();
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(30, 0);
  auto r = c.Get(path);
  EXPECT_TRUE(r && r->status == 200) << path;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(Faults, IdleAndSlowClientsDoNotStarveOthers) {
  test::TempDir dir;
  server::ServiceOptions o;
  o.store = dir.path + "/store";
  o.threads = 16;
  test::RunningServer srv(o);
  // fewer stalled connections than workers: others are served at once
  std::vector<int> socks;
  for (int i = 0; i < 10; ++i) socks.push_back(connect_raw(srv.port));        // idle: never send
  for (int i = 0; i < 2; ++i) {                                                // slow: half a request
    int s = connect_raw(srv.port);
    const char* part = "GET /healthz HTTP/1.1\r\nHost: x\r\n";
    (void)::send(s, part, std::strlen(part), 0);
    socks.push_back(s);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_LT(timed_get(srv.port, "/healthz"), 1.0);
  // more stalled connections than workers: the 5 s read timeout frees them, so a request waits
  // about two rounds of it, and the server answers normally afterwards
  for (int i = 0; i < 12; ++i) socks.push_back(connect_raw(srv.port));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  double starved = timed_get(srv.port, "/healthz");
  EXPECT_LT(starved, 14.0) << "stalled connections held the workers past their timeouts";
  EXPECT_LT(timed_get(srv.port, "/v1/models"), 1.0);
  for (int s : socks)
    if (s >= 0) ::close(s);
  std::printf("with %zu stalled connections on 16 workers a request waited %.2f s\n", socks.size(), starved);
}

}  // namespace
}  // namespace veneer
