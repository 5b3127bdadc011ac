// veneer build IN... --store DIR [-j N] [--base-faces N] [--paper]
// Precomputes catalogue entries: each input (a model file, a folder searched for .glb/.gltf/.obj,
// or @list.txt with one path per line) becomes a store model exactly as an upload of the same
// bytes and options would (same id), built by the server's own build job on -j workers. Models
// already built are skipped; a failure is reported and the others go on; exit code 1 if any failed.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "core/io/export.h"
#include "core/io/import.h"
#include "server/build.h"
#include "server/store.h"

namespace fs = std::filesystem;

namespace veneer::cli {

namespace {

bool model_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".glb" || ext == ".gltf" || ext == ".obj";
}

// Expands files, folders and @lists; returns false (after a message) when an input is missing.
bool collect(const std::string& in, std::vector<std::string>& out, int depth = 0) {
  if (in.size() > 1 && in[0] == '@') {
    std::ifstream list(in.substr(1));
    if (!list || depth > 4) {
      std::fprintf(stderr, "veneer build: cannot read list %s\n", in.substr(1).c_str());
      return false;
    }
    bool ok = true;
    for (std::string line; std::getline(list, line);) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (line.empty() || line[0] == '#') continue;
      ok = collect(line, out, depth + 1) && ok;
    }
    return ok;
  }
  std::error_code ec;
  if (fs::is_directory(in, ec)) {
    std::vector<std::string> found;
    for (auto it = fs::recursive_directory_iterator(in, fs::directory_options::skip_permission_denied, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
      if (it->is_regular_file() && model_file(it->path())) found.push_back(it->path().string());
    std::sort(found.begin(), found.end());
    out.insert(out.end(), found.begin(), found.end());
    return true;
  }
  if (!fs::is_regular_file(in, ec)) {
    std::fprintf(stderr, "veneer build: %s: no such file or folder\n", in.c_str());
    return false;
  }
  out.push_back(in);
  return true;
}

// The bytes a store keeps for `path`: the file itself when it is self-contained (the id is then
// the one an HTTP upload of the file gets), else the file with its buffers and textures
// rewritten as one GLB.
Result<std::pair<std::vector<uint8_t>, core::FileFormat>> source_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), {});
  if (!f && !f.eof()) return io_error("cannot read " + path);
  core::FileFormat format = core::detect_format(bytes.data(), bytes.size(), path);
  if (format == core::FileFormat::kUnknown) return unsupported("not a GLB, glTF or OBJ file");
  auto direct = server::import_upload(bytes, format);
  if (direct.is_ok()) return std::make_pair(std::move(bytes), format);
  if (direct.status().code() != StatusCode::kForbidden && direct.status().code() != StatusCode::kNotFound)
    return direct.status();
  auto local = core::import_file(path);  // with its neighbouring files
  if (!local.is_ok()) return local.status();
  auto glb = core::export_glb(*local);
  if (!glb.is_ok()) return glb.status();
  return std::make_pair(std::move(*glb), core::FileFormat::kGlb);
}

}  // namespace

int run_build(int argc, char** argv) {
  Args args(argc, argv, {"help", "paper"});
  if (args.has("help") || !args.has("store") || args.positional().empty()) {
    std::fprintf(args.has("help") ? stdout : stderr,
                 "usage: veneer build IN... --store DIR [-j N] [--base-faces N] [--paper] [--placement optimal|endpoint]\n"
                 "  builds each input into the store as `veneer serve` serves it; IN is a model file,\n"
                 "  a folder (every .glb/.gltf/.obj inside) or @LIST (one path per line)\n"
                 "  -j N            parallel builds (default: number of cores)\n"
                 "  --base-faces N  base mesh size (default max(256, faces/100))\n"
                 "  --paper         decimate with the paper's method\n"
                 "  --placement P   where a collapse puts the merged vertex: optimal (default, the quadric\n"
                 "                  optimum) or endpoint (an end of the edge, down to a quarter of the\n"
                 "                  faces: about 14%% fewer bytes to the full level, coarser levels on the way)\n");
    return args.has("help") ? 0 : 2;
  }
  for (const auto& u : args.unknown({"help", "store", "j", "base-faces", "paper", "placement"})) {
    std::fprintf(stderr, "veneer build: unknown option --%s\n", u.c_str());
    return 2;
  }
  auto jobs = args.whole("j", std::min(64u, std::max(1u, std::thread::hardware_concurrency())), 1, 64);
  auto base = args.whole("base-faces", 0, 0, 1e12);
  if (!jobs || !base) return 2;
  server::BuildOptions bo;
  bo.base_faces = size_t(*base);
  bo.paper = args.has("paper");
  const std::string placement = args.get_or("placement", "optimal");
  if (placement != "optimal" && placement != "endpoint") {
    std::fprintf(stderr, "veneer build: --placement takes optimal or endpoint, not '%s'\n", placement.c_str());
    return 2;
  }
  bo.endpoint = placement == "endpoint";
  if (bo.paper && bo.endpoint) {
    std::fprintf(stderr, "veneer build: --placement endpoint is a default-mode option, not with --paper\n");
    return 2;
  }
  const std::string canonical = bo.canonical();

  std::vector<std::string> inputs;
  bool inputs_ok = true;
  for (const std::string& in : args.positional()) inputs_ok = collect(in, inputs, 0) && inputs_ok;
  auto store = server::Store::open(args.get_or("store", ""));
  if (!store.is_ok()) {
    std::fprintf(stderr, "veneer build: %s\n", store.status().message().c_str());
    return 1;
  }
  server::Store& s = **store;

  int failed = inputs_ok ? 0 : 1, skipped = 0;
  std::map<std::string, std::string> names;  // id -> input, for the summary lines
  std::vector<std::string> queued;
  for (const std::string& in : inputs) {
    auto src = source_bytes(in);
    if (!src.is_ok()) {
      std::printf("FAILED  %s: %s\n", in.c_str(), src.status().message().c_str());
      ++failed;
      continue;
    }
    const std::string id = server::make_model_id(src->first.data(), src->first.size(), canonical);
    if (names.count(id)) continue;  // the same bytes twice
    names[id] = in;
    if (s.status(id).state == server::ModelState::kReady) {
      std::printf("skipped %s  %s (already built)\n", id.c_str(), in.c_str());
      ++skipped;
      continue;
    }
    server::ModelStatus q;
    q.state = server::ModelState::kQueued;
    q.options = canonical;
    q.format = server::format_extension(src->second);
    Status st = s.create_model(id);
    if (st.is_ok()) st = s.set_status(id, q);
    if (const std::string name = server::display_name(in); st.is_ok() && !name.empty()) st = s.set_name(id, name);
    if (st.is_ok()) st = s.write_file(id, std::string("source.") + q.format, src->first.data(), src->first.size());
    if (!st.is_ok()) {
      std::printf("FAILED  %s: %s\n", in.c_str(), st.message().c_str());
      ++failed;
      continue;
    }
    queued.push_back(id);
  }
  std::fflush(stdout);

  std::mutex out_mu;
  std::atomic<int> done{0}, build_failed{0};
  server::BuildQueue pool(s, size_t(*jobs), queued.size() + 1);
  ProgressBar bar("build");
  pool.on_finished([&](const std::string& id, const Status& st, double secs) {
    std::lock_guard<std::mutex> lock(out_mu);
    ++done;
    if (!st.is_ok()) {
      ++build_failed;
      std::printf("FAILED  %s  %s: %s\n", id.c_str(), names[id].c_str(), st.message().c_str());
    } else {
      auto info = s.read_json(id, "info.json");
      size_t faces = 0, base_faces = 0, batches = 0, bytes = 0;
      if (info.is_ok()) {
        faces = info->value("faces", size_t(0));
        base_faces = info->value("base_faces", size_t(0));
        batches = (*info)["batches"].size();
        for (const auto& b : (*info)["batches"]) bytes += b.value("bytes", size_t(0));
      }
      auto base_bytes = s.read_file(id, "base.vnb");
      if (base_bytes.is_ok()) bytes += base_bytes->size();
      std::printf("built   %s  %s: %zu faces, base %zu, %zu batches, %zu bytes, %.2f s\n", id.c_str(), names[id].c_str(),
                  faces, base_faces, batches, bytes, secs);
    }
    std::fflush(stdout);
  });
  for (const std::string& id : queued) pool.submit(id, true);
  while (done.load() < int(queued.size())) {
    double sum = done.load();
    for (const std::string& id : queued) {
      double p = pool.progress(id);
      if (p > 0) sum += p;
    }
    bar.update(queued.empty() ? 1.0 : sum / double(queued.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  bar.done();
  pool.stop();
  failed += build_failed.load();
  std::printf("%zu built, %d skipped, %d failed\n", queued.size() - size_t(build_failed.load()), skipped, failed);
  return failed ? 1 : 0;
}

}  // namespace veneer::cli
