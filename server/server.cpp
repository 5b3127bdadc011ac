#include "server/server.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <thread>

#include "server/routes.h"

namespace veneer::server {

Result<std::string> read_token_file(const std::string& path) {
  auto bytes = read_whole_file(path);
  if (!bytes.is_ok()) return bytes.status().with_context("token file");
  std::string s(bytes->begin(), bytes->end());
  s = s.substr(0, s.find('\n'));
  size_t b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
  if (b == std::string::npos) return invalid_input("token file " + path + " is empty");
  return s.substr(b, e - b + 1);
}

Result<size_t> parse_byte_size(const std::string& in) {
  std::string s;
  for (char c : in) s += char(std::toupper(static_cast<unsigned char>(c)));
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end == s.c_str() || !(v >= 0)) return invalid_input("bad size '" + in + "' (e.g. 512MB)");
  std::string unit = end;
  double mult = unit.empty() || unit == "B" ? 1
                : (unit == "K" || unit == "KB" || unit == "KIB") ? 1024.0
                : (unit == "M" || unit == "MB" || unit == "MIB") ? 1024.0 * 1024
                : (unit == "G" || unit == "GB" || unit == "GIB") ? 1024.0 * 1024 * 1024
                                                                 : -1;
  if (mult < 0 || v * mult > 1e15) return invalid_input("bad size '" + in + "' (e.g. 512MB)");
  return size_t(v * mult);
}

Service::Service(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Service::~Service() { stop(); }

Result<std::unique_ptr<Service>> Service::create(const ServiceOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->heavy.set_limit(options.heavy_requests ? options.heavy_requests : std::max<size_t>(2, std::thread::hardware_concurrency()));
  auto store = Store::open(options.store);
  if (!store.is_ok()) return store.status();
  impl->store = std::move(*store);
  impl->builds = std::make_unique<BuildQueue>(*impl->store, options.build_workers, options.queue_capacity);
  for (const std::string& id : impl->store->recovered()) impl->builds->submit(id, /*force=*/true);

  httplib::Server& svr = impl->http;
  svr.set_tcp_nodelay(true);
  svr.set_keep_alive_max_count(100000);
  svr.set_keep_alive_timeout(5);
  // per-read and per-write inactivity limits: a client that sends or takes nothing for this long
  // gives its worker back (httplib holds one thread per connection; put a buffering proxy in
  // front when many slow clients are expected)
  svr.set_read_timeout(5, 0);
  svr.set_write_timeout(10, 0);
  svr.set_payload_max_length(options.max_upload);
  const size_t threads = std::max<size_t>(1, options.threads);
  svr.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  install_routes(*impl);
  return std::unique_ptr<Service>(new Service(std::move(impl)));
}

Result<int> Service::bind() {
  int port;
  if (impl_->options.port == 0) {
    port = impl_->http.bind_to_any_port(impl_->options.host);
    if (port <= 0) return io_error("cannot bind " + impl_->options.host);
  } else {
    if (!impl_->http.bind_to_port(impl_->options.host, impl_->options.port))
      return io_error("cannot bind " + impl_->options.host + ":" + std::to_string(impl_->options.port) +
                      " (in use, or not an address of this machine)");
    port = impl_->options.port;
  }
  impl_->port = port;
  return port;
}

Status Service::run() {
  if (!impl_->http.listen_after_bind() && impl_->http.is_running())
    return io_error("the server stopped with an error");
  return Status::ok();
}

void Service::stop() {
  if (!impl_) return;
  impl_->http.stop();
  impl_->builds->stop();
}

Store& Service::store() { return *impl_->store; }
BuildQueue& Service::builds() { return *impl_->builds; }
size_t Service::model_count() const { return impl_->store->list_ready().size(); }
const ServiceOptions& Service::options() const { return impl_->options; }

}  // namespace veneer::server
