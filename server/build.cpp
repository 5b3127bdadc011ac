#include "server/build.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "core/progressive.h"
#include "proto/proto.h"

namespace veneer::server {

namespace {

bool parse_size(const std::string& s, size_t& out) {
  if (s.empty() || s.size() > 18) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  out = size_t(std::strtoull(s.c_str(), nullptr, 10));
  return true;
}

bool parse_placement(const std::string& s, bool& endpoint) {
  if (s == "endpoint") return endpoint = true, true;
  if (s == "optimal") return endpoint = false, true;
  return false;
}

bool parse_bool(const std::string& s, bool& out) {
  if (s == "1" || s == "true") return out = true, true;
  if (s == "0" || s == "false") return out = false, true;
  return false;
}

Status check(const BuildOptions& o) {
  if (o.batch_bytes < 1024 || o.batch_bytes > (size_t(16) << 20)) return invalid_input("batch_bytes must be in 1024..16777216");
  if (o.base_faces > (size_t(1) << 30)) return invalid_input("base_faces too large");
  if (o.paper && o.endpoint) return invalid_input("placement=endpoint is a default-mode option: not with paper");
  return Status::ok();
}

}  // namespace

std::string BuildOptions::canonical() const {
  // the default placement adds nothing, so the ids of models built before the option stay
  return "v1;base=" + std::to_string(base_faces) + ";paper=" + (paper ? "1" : "0") + ";batch=" + std::to_string(batch_bytes) +
         (endpoint ? ";placement=endpoint" : "");
}

Result<BuildOptions> parse_build_options(const std::string& canonical) {
  BuildOptions o;
  if (canonical.empty()) return o;
  size_t p = 0;
  bool first = true;
  while (p <= canonical.size()) {
    size_t semi = canonical.find(';', p);
    std::string item = canonical.substr(p, semi == std::string::npos ? std::string::npos : semi - p);
    p = semi == std::string::npos ? canonical.size() + 1 : semi + 1;
    if (first) {
      if (item != "v1") return invalid_input("unknown build options version '" + item + "'");
      first = false;
      continue;
    }
    size_t eq = item.find('=');
    if (eq == std::string::npos) return invalid_input("bad build option '" + item + "'");
    std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    bool ok = k == "base" ? parse_size(v, o.base_faces)
              : k == "paper" ? parse_bool(v, o.paper)
              : k == "batch" ? parse_size(v, o.batch_bytes)
              : k == "placement" ? parse_placement(v, o.endpoint)
                             : false;
    if (!ok) return invalid_input("bad build option '" + item + "'");
  }
  VENEER_RETURN_IF_ERROR(check(o));
  return o;
}

Result<BuildOptions> build_options_from_query(const std::multimap<std::string, std::string>& params) {
  BuildOptions o;
  for (const auto& [k, v] : params) {
    bool ok = true;
    if (k == "base_faces") ok = parse_size(v, o.base_faces);
    else if (k == "paper") ok = parse_bool(v, o.paper);
    else if (k == "batch_bytes") ok = parse_size(v, o.batch_bytes);
    else if (k == "placement") ok = parse_placement(v, o.endpoint);
    else if (k == "name") continue;  // a file name hint for format detection
    else return invalid_input("unknown build option '" + k + "' (base_faces, paper, batch_bytes, placement)");
    if (!ok) return invalid_input("bad value for " + k + ": '" + v.substr(0, 40) + "'");
  }
  VENEER_RETURN_IF_ERROR(check(o));
  return o;
}

const char* format_extension(core::FileFormat f) {
  switch (f) {
    case core::FileFormat::kGlb: return "glb";
    case core::FileFormat::kGltf: return "gltf";
    case core::FileFormat::kObj: return "obj";
    case core::FileFormat::kZip: return "zip";
    case core::FileFormat::kUnknown: return "";
  }
  return "";
}

core::FileFormat format_from_extension(const std::string& ext) {
  if (ext == "glb") return core::FileFormat::kGlb;
  if (ext == "gltf") return core::FileFormat::kGltf;
  if (ext == "obj") return core::FileFormat::kObj;
  if (ext == "zip") return core::FileFormat::kZip;
  return core::FileFormat::kUnknown;
}

Result<core::Asset> import_upload(const std::vector<uint8_t>& bytes, core::FileFormat format) {
  core::ImportOptions o;
  o.allow_external_files = false;
  auto a = core::import_memory(bytes, format, o);
  if (!a.is_ok()) return a.status();
  if (a->mesh.triangle_count() == 0) return invalid_input("the model has no triangles");
  return a;
}

namespace {

Status build_unguarded(Store& store, const std::string& id, const std::function<bool(double)>& progress) {
  ModelStatus s = store.status(id);
  if (s.state == ModelState::kReady) return Status::ok();
  auto report = [&](double f) { return progress ? progress(f) : true; };
  auto fail = [&](const Status& st) {
    Status d = store.discard_outputs(id);
    (void)d;
    ModelStatus f = s;
    if (st.code() == StatusCode::kCancelled) {
      f.state = ModelState::kQueued;  // resumes at the next start
      f.progress = 0;
    } else {
      f.state = ModelState::kFailed;
      f.code = status_code_name(st.code());
      f.reason = st.message();
    }
    Status w = store.set_status(id, f);
    (void)w;
    return st;
  };
  auto options = parse_build_options(s.options);
  if (!options.is_ok()) return fail(options.status());
  const std::string source = store.source_name(id);
  if (source.empty()) return fail(not_found("model " + id + " has no source"));
  auto bytes = store.read_file(id, source);
  if (!bytes.is_ok()) return fail(bytes.status());
  s.state = ModelState::kRunning;
  s.progress = 0;
  s.format = source.substr(source.find('.') + 1);
  VENEER_RETURN_IF_ERROR(store.discard_outputs(id));  // what a crash mid-build left
  VENEER_RETURN_IF_ERROR(store.set_status(id, s));

  auto asset = import_upload(*bytes, format_from_extension(s.format));
  bytes->clear();
  bytes->shrink_to_fit();
  if (!asset.is_ok()) return fail(asset.status());
  if (!report(0.05)) return fail(Status(StatusCode::kCancelled, "stopped"));
  const size_t n = asset->mesh.triangle_count();

  core::ProgressiveOptions po;
  po.base_faces = options->base_faces ? options->base_faces : std::min(n, std::max<size_t>(256, n / 100));
  po.decimate.paper = options->paper;
  if (options->endpoint) po.decimate.placement = core::DecimateOptions::Placement::kEndpoint;
  po.decimate.progress = [&](double f) { return report(0.05 + 0.8 * f); };
  auto pm = core::build_progressive(*asset, po);
  if (!pm.is_ok()) return fail(pm.status());
  asset = core::Asset{};  // free the input

  proto::EncodeOptions eo;
  eo.batch_bytes = options->batch_bytes;
  eo.model_id = id;
  auto enc = proto::encode(*pm, eo);
  if (!enc.is_ok()) return fail(enc.status());
  if (!report(0.9)) return fail(Status(StatusCode::kCancelled, "stopped"));

  // Decode everything once: the index needs each batch's split count, and a record that does not
  // decode must not be served.
  nlohmann::json batches = nlohmann::json::array();
  {
    auto state = proto::decode_base(enc->base.data(), enc->base.size());
    if (!state.is_ok()) return fail(internal_error("encoded base does not decode: " + state.status().message()));
    for (size_t b = 0; b < enc->batches.size(); ++b) {
      Status st = proto::decode_batch(enc->batches[b].data(), enc->batches[b].size(), *state);
      if (!st.is_ok()) return fail(internal_error("encoded batch " + std::to_string(b) + " does not decode: " + st.message()));
      char name[32];
      std::snprintf(name, sizeof name, "batch-%05zu.vns", b);
      size_t k = state->pm.splits.size();
      batches.push_back({{"file", name}, {"bytes", enc->batches[b].size()}, {"splits_end", k},
                         {"faces_end", state->pm.faces_at(k)}});
    }
    if (state->pm.splits.size() != enc->quantized.splits.size())
      return fail(internal_error("decoded " + std::to_string(state->pm.splits.size()) + " splits of " +
                                 std::to_string(enc->quantized.splits.size())));
  }

  Status wb = store.write_file(id, "base.vnb", enc->base.data(), enc->base.size());
  if (!wb.is_ok()) return fail(wb);
  for (size_t b = 0; b < enc->batches.size(); ++b) {
    Status st = store.write_file(id, batches[b]["file"].get<std::string>(), enc->batches[b].data(), enc->batches[b].size());
    if (!st.is_ok()) return fail(st);
  }
  nlohmann::json images = nlohmann::json::array();
  for (size_t i = 0; i < pm->base.images.size(); ++i) {
    const core::Image& im = pm->base.images[i];
    std::string rel = proto::texture_file_name(im, i);
    if (!valid_relative_path(rel)) return fail(internal_error("bad texture file name '" + rel + "'"));
    Status st = store.write_file(id, rel, im.bytes.data(), im.bytes.size());
    if (!st.is_ok()) return fail(st);
    images.push_back(rel);
  }
  nlohmann::json previews = nlohmann::json::array();
  for (const proto::Encoded::TexturePreview& p : enc->previews) {
    if (!valid_relative_path(p.file)) return fail(internal_error("bad preview file name '" + p.file + "'"));
    Status st = store.write_file(id, p.file, p.bytes.data(), p.bytes.size());
    if (!st.is_ok()) return fail(st);
    previews.push_back(p.file);
  }
  nlohmann::json levels = nlohmann::json::array();
  for (const core::Level& l : enc->quantized.levels.empty() ? pm->levels : enc->quantized.levels)
    levels.push_back({{"name", l.name}, {"splits", l.splits}, {"faces", l.faces}, {"error", l.error}});
  nlohmann::json info = {{"id", id},
                         {"options", options->canonical()},
                         {"format", s.format},
                         {"faces", pm->faces_at(pm->splits.size())},
                         {"base_faces", pm->faces_at(0)},
                         {"splits", pm->splits.size()},
                         {"levels", levels},
                         {"batches", batches},
                         {"images", images},
                         {"previews", previews}};
  if (const std::string name = store.name(id); !name.empty()) info["name"] = name;
  Status st = store.write_json(id, "info.json", info);
  if (!st.is_ok()) return fail(st);
  st = store.write_json(id, "manifest.json", enc->manifest);  // last: the model is now visible
  if (!st.is_ok()) return fail(st);
  Status r = store.remove_file(id, "status.json");
  (void)r;
  report(1.0);
  return Status::ok();
}

}  // namespace

Status run_build(Store& store, const std::string& id, const std::function<bool(double)>& progress) {
  try {
    return build_unguarded(store, id, progress);
  } catch (const std::exception& e) {
    // a bug or an exhausted machine fails this model's build, never the server
    Status st(StatusCode::kInternal, std::string("build failed: ") + e.what());
    try {
      Status d = store.discard_outputs(id);
      (void)d;
      ModelStatus f = store.status(id);
      f.state = ModelState::kFailed;
      f.code = status_code_name(st.code());
      f.reason = st.message();
      Status w = store.set_status(id, f);
      (void)w;
    } catch (const std::exception&) {
      // the status stays as it was: the build is retried at the next start
    }
    return st;
  }
}

BuildQueue::BuildQueue(Store& store, size_t workers, size_t capacity) : store_(store), capacity_(capacity) {
  workers = std::max<size_t>(1, workers);
  for (size_t i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
}

BuildQueue::~BuildQueue() { stop(); }

void BuildQueue::on_finished(std::function<void(const std::string&, const Status&, double)> fn) {
  std::lock_guard<std::mutex> lock(mu_);
  finished_ = std::move(fn);
}

BuildQueue::Submit BuildQueue::submit(const std::string& id, bool force) {
  std::lock_guard<std::mutex> lock(mu_);
  if (progress_.count(id)) return Submit::kAlreadyQueued;
  if (stopping_ || (!force && queue_.size() >= capacity_)) return Submit::kFull;
  queue_.push_back(id);
  progress_[id] = 0;
  cv_.notify_one();
  return Submit::kQueued;
}

double BuildQueue::progress(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = progress_.find(id);
  return it == progress_.end() ? -1 : it->second;
}

bool BuildQueue::active(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  return progress_.count(id) != 0;
}

size_t BuildQueue::queued() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size();
}

size_t BuildQueue::running() const {
  std::lock_guard<std::mutex> lock(mu_);
  return running_;
}

void BuildQueue::stop() {
  // serialized: two threads joining the same worker is undefined (it hung a SIGTERM'd server)
  std::lock_guard<std::mutex> once(stop_mu_);
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
}

bool BuildQueue::wait_idle(double seconds) {
  std::unique_lock<std::mutex> lock(mu_);
  return idle_cv_.wait_for(lock, std::chrono::duration<double>(seconds),
                           [&] { return queue_.empty() && running_ == 0; });
}

void BuildQueue::work() {
  for (;;) {
    std::string id;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      id = queue_.front();
      queue_.pop_front();
      ++running_;
    }
    auto t0 = std::chrono::steady_clock::now();
    Status st = run_build(store_, id, [&](double f) {
      std::lock_guard<std::mutex> lock(mu_);
      progress_[id] = f;
      return !stopping_;
    });
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::function<void(const std::string&, const Status&, double)> finished;
    {
      std::lock_guard<std::mutex> lock(mu_);
      --running_;
      progress_.erase(id);
      if (st.is_ok()) ++completed_;
      else if (st.code() != StatusCode::kCancelled) ++failed_;
      finished = finished_;
    }
    idle_cv_.notify_all();
    if (finished) finished(id, st, secs);
  }
}

}  // namespace veneer::server
