// veneer serve --store DIR [--host 127.0.0.1] [--port 8080] [--token-file F] [--threads N]
//              [--max-upload 512MB] [--cors ORIGINS] [--web DIR] [--workers N] [--queue N] [--quiet]
// The HTTP LoD service (server/server.h). Loopback only unless --host says otherwise; SIGINT and
// SIGTERM stop it cleanly (in-flight requests finish, running builds resume at the next start).
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <thread>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "server/server.h"

namespace veneer::cli {

namespace {

bool is_dir(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

}  // namespace

int run_serve(int argc, char** argv) {
  Args args(argc, argv, {"help", "quiet"});
  if (args.has("help") || !args.has("store") || !args.positional().empty()) {
    std::fprintf(args.has("help") ? stdout : stderr,
                 "usage: veneer serve --store DIR [options]\n"
                 "  serves the models of the store over HTTP (API: GET /v1/openapi.json)\n"
                 "  --host H          address to bind (default 127.0.0.1: this machine only)\n"
                 "  --port P          port (default 8080; 0 picks a free one and prints it)\n"
                 "  --token-file F    bearer token (first line of F) required for uploads and deletes\n"
                 "                    (or the environment variable VENEER_TOKEN; never logged)\n"
                 "  --threads N       HTTP worker threads (default 32; each open keep-alive connection holds one)\n"
                 "  --workers N       parallel builds (default 1)\n"
                 "  --queue N         queued builds before uploads get 503 (default 16)\n"
                 "  --max-upload S    largest upload, e.g. 512MB (default), 2GB\n"
                 "  --cors ORIGINS    comma-separated origins allowed by CORS, or *\n"
                 "  --web DIR         static viewer files served at / and /web/ (default: the repository's web/)\n"
                 "  --quiet           no per-request log lines\n");
    return args.has("help") ? 0 : 2;
  }
  for (const auto& u : args.unknown({"help", "quiet", "store", "host", "port", "token-file", "threads", "workers", "queue",
                                     "max-upload", "cors", "web"})) {
    std::fprintf(stderr, "veneer serve: unknown option --%s\n", u.c_str());
    return 2;
  }
  server::ServiceOptions o;
  o.store = args.get_or("store", "");
  o.host = args.get_or("host", "127.0.0.1");
  auto port = args.whole("port", 8080, 0, 65535), threads = args.whole("threads", 32, 1, 1024),
       workers = args.whole("workers", 1, 1, 64), queue = args.whole("queue", 16, 0, 1e6);
  if (!port || !threads || !workers || !queue) return 2;
  o.port = int(*port);
  o.threads = size_t(*threads);
  o.build_workers = size_t(*workers);
  o.queue_capacity = size_t(*queue);
  auto max_upload = server::parse_byte_size(args.get_or("max-upload", "512MB"));
  if (!max_upload.is_ok()) {
    std::fprintf(stderr, "veneer serve: --max-upload: %s\n", max_upload.status().message().c_str());
    return 2;
  }
  o.max_upload = *max_upload;
  if (const char* env = std::getenv("VENEER_TOKEN"); env && *env && !args.get("token-file")) o.token = env;
  if (auto tf = args.get("token-file")) {
    auto token = server::read_token_file(*tf);
    if (!token.is_ok()) {
      std::fprintf(stderr, "veneer serve: %s\n", token.status().message().c_str());
      return 2;
    }
    o.token = *token;
  }
  std::stringstream cors(args.get_or("cors", ""));
  for (std::string item; std::getline(cors, item, ',');)
    if (!item.empty()) o.cors.push_back(item);
  o.web_dir = args.get_or("web", is_dir(VENEER_SOURCE_DIR "/web") ? VENEER_SOURCE_DIR "/web" : "");
  if (!o.web_dir.empty() && !is_dir(o.web_dir)) {
    std::fprintf(stderr, "veneer serve: --web %s is not a directory\n", o.web_dir.c_str());
    return 2;
  }
  o.log = args.has("quiet") ? nullptr : stderr;

  // Signals go to one thread that stops the service; every other thread blocks them.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  signal(SIGPIPE, SIG_IGN);

  auto service = server::Service::create(o);
  if (!service.is_ok()) {
    std::fprintf(stderr, "veneer serve: %s\n", service.status().message().c_str());
    return 1;
  }
  auto bound = (*service)->bind();
  if (!bound.is_ok()) {
    std::fprintf(stderr, "veneer serve: %s\n", bound.status().message().c_str());
    return 1;
  }
  const size_t resumed = (*service)->store().recovered().size();
  std::printf("Serving %zu models at http://%s:%d/\n", (*service)->model_count(), o.host.c_str(), *bound);
  if (resumed) std::printf("Resuming %zu unfinished builds\n", resumed);
  if (!o.token.empty()) std::printf("Uploads and deletes need the bearer token\n");
  std::fflush(stdout);

  server::Service* svc = service->get();
  std::thread signals([svc, set] {
    int sig = 0;
    sigwait(&set, &sig);
    if (sig != 0) svc->stop();
  });
  Status st = svc->run();
  svc->stop();
  pthread_kill(signals.native_handle(), SIGTERM);  // wakes the signal thread if run() ended by itself
  signals.join();
  std::fprintf(stderr, "veneer serve: stopped\n");
  if (!st.is_ok()) {
    std::fprintf(stderr, "veneer serve: %s\n", st.message().c_str());
    return 1;
  }
  return 0;
}

}  // namespace veneer::cli
