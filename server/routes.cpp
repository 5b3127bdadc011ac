// Every URL the service answers, in one place (cpp-httplib regex routes; captures in req.matches).
//
//   POST   /v1/models                         upload (token); 202 {id, status_url} / 200 if built
//   GET    /v1/models?page=&per_page=         built models, paged
//   GET    /v1/models/{id}                    manifest.json, or 202 {state, progress} while building
//   GET    /v1/models/{id}/, .../manifest.json the same (the manifest's relative urls resolve against
//                                             /v1/models/{id}/)
//   DELETE /v1/models/{id}                    (token) 204
//   GET    /v1/models/{id}/base[?h=HASH]      base.vnb (immutable with the manifest's h; serve_stored)
//   GET    /v1/models/{id}/batches/{k}[?h=]   batch-k.vns
//   GET    /v1/models/{id}/stream?from=&to=|faces=   batches [from, to) in one chunked response
//   GET    /v1/models/{id}/textures/{name}[?h=] an image file as uploaded, or its preview (N.preview.jpg)
//   GET    /v1/models/{id}/lod.glb?faces=N|level=NAME|ratio=R[&draco=1][&textures=preview][&normals=refit]
//                                  [&positions=fit]
//   GET    /v1/models/{id}/info               the server's index (levels with split counts, batches)
//   GET    /healthz, /metrics, /v1/openapi.json
//   GET    /, /web/<path>                     the static web viewer (ServiceOptions::web_dir)
//   OPTIONS *                                 CORS preflight
//
// Errors are JSON {"code", "message"}; codes are core::status_code_name() for Status errors
// (mapped to HTTP statuses by http_status() below, the one table) plus bad_request (400),
// unauthorized (401), method_not_allowed (405: PUT, PATCH), conflict (409), length_required
// (411: an upload without a Content-Length), range_not_satisfiable (416), queue_full (503) and
// method/route not_found (404).
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include <zlib.h>

#include "core/json_text.h"
#include "core/io/import.h"
#include "proto/proto.h"
#include "server/hash.h"
#include "server/lod.h"
#include "server/routes.h"

namespace veneer::server {

namespace {

using httplib::Request;
using httplib::Response;
using Clock = std::chrono::steady_clock;

// Per-request bookkeeping: httplib runs routing, the handler, the write and the logger for one
// request on one thread, so a thread_local is the request's context.
struct RequestContext {
  Clock::time_point start;
  const char* route = "unmatched";
  uint64_t streamed = 0;  // bytes written by chunked providers
};
thread_local RequestContext t_request;

// ---- the one table: Status codes to HTTP statuses ----
int http_status(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return 200;
    case StatusCode::kInvalidInput: return 422;
    case StatusCode::kUnsupportedFormat: return 415;
    case StatusCode::kUnsupportedVersion: return 415;
    case StatusCode::kCorrupt: return 422;
    case StatusCode::kTooLarge: return 413;
    case StatusCode::kNotFound: return 404;
    case StatusCode::kForbidden: return 403;
    case StatusCode::kCancelled: return 503;
    case StatusCode::kIoError: return 500;
    case StatusCode::kInternal: return 500;
  }
  return 500;
}

int http_status_for_code_name(const std::string& name) {
  for (StatusCode c : {StatusCode::kInvalidInput, StatusCode::kUnsupportedFormat, StatusCode::kUnsupportedVersion,
                       StatusCode::kCorrupt, StatusCode::kTooLarge, StatusCode::kNotFound, StatusCode::kForbidden,
                       StatusCode::kCancelled, StatusCode::kIoError, StatusCode::kInternal})
    if (name == status_code_name(c)) return http_status(c);
  return 500;
}

void send_json(Response& res, int status, const nlohmann::json& j) {
  res.status = status;
  res.set_content(core::json_text(j), "application/json");
}

void fail(Response& res, int status, const std::string& code, const std::string& message) {
  res.set_header("Cache-Control", "no-store");
  send_json(res, status, {{"code", code}, {"message", message}});
}

void fail(Response& res, const Status& st) { fail(res, http_status(st.code()), status_code_name(st.code()), st.message()); }

bool constant_time_equal(const std::string& a, const std::string& b) {
  size_t n = std::max(a.size(), b.size());
  unsigned diff = unsigned(a.size() != b.size());
  for (size_t i = 0; i < n; ++i) {
    unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= unsigned(x ^ y);
  }
  return diff == 0;
}

// True when the request may write; otherwise answers 401 (no credentials) or 403 (wrong ones).
bool authorized(const Service::Impl& ctx, const Request& req, Response& res) {
  if (ctx.options.token.empty()) return true;
  std::string auth = req.get_header_value("Authorization");
  if (auth.rfind("Bearer ", 0) != 0) {
    res.set_header("WWW-Authenticate", "Bearer realm=\"veneer\"");
    fail(res, 401, "unauthorized", "this server needs 'Authorization: Bearer <token>' for writes");
    return false;
  }
  if (!constant_time_equal(auth.substr(7), ctx.options.token)) {
    fail(res, 403, status_code_name(StatusCode::kForbidden), "wrong token");
    return false;
  }
  return true;
}

std::string mime_type(const std::string& name) {
  size_t dot = name.find_last_of('.');
  std::string ext = dot == std::string::npos ? "" : name.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  static const std::map<std::string, std::string> types = {
      {"html", "text/html; charset=utf-8"}, {"htm", "text/html; charset=utf-8"}, {"js", "text/javascript"},
      {"mjs", "text/javascript"},           {"css", "text/css"},                 {"json", "application/json"},
      {"wasm", "application/wasm"},         {"png", "image/png"},                {"jpg", "image/jpeg"},
      {"jpeg", "image/jpeg"},               {"webp", "image/webp"},              {"ktx2", "image/ktx2"},
      {"svg", "image/svg+xml"},             {"glb", "model/gltf-binary"},        {"gltf", "model/gltf+json"},
      {"txt", "text/plain; charset=utf-8"}, {"map", "application/json"},         {"ico", "image/x-icon"},
      {"vnb", "application/octet-stream"},  {"vns", "application/octet-stream"}};
  auto it = types.find(ext);
  return it == types.end() ? "application/octet-stream" : it->second;
}

// If-None-Match holds `etag` (or "*"); weak comparison as RFC 9110 asks for this header.
bool etag_matches(const Request& req, const std::string& etag) {
  if (!req.has_header("If-None-Match")) return false;
  std::string v = req.get_header_value("If-None-Match");
  size_t p = 0;
  while (p < v.size()) {
    size_t comma = v.find(',', p);
    std::string item = v.substr(p, comma == std::string::npos ? std::string::npos : comma - p);
    p = comma == std::string::npos ? v.size() : comma + 1;
    size_t b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    if (b == std::string::npos) continue;
    item = item.substr(b, e - b + 1);
    if (item == "*") return true;  // the field is "*" (any current representation), not a value with a star in it
    if (item.rfind("W/", 0) == 0) item = item.substr(2);
    if (item == etag) return true;
  }
  return false;
}

constexpr const char* kImmutable = "public, max-age=31536000, immutable";
constexpr size_t kEarlyRefusalBytes = size_t(1) << 20;  // uploads without the token beyond this: 401 before the body

// A Range header of one byte range (RFC 9110 14.1.2: "bytes=a-b", "bytes=a-", "bytes=-n") over
// `size` bytes: kWhole for no header, several ranges or one we do not read (the whole body, as
// the RFC allows), kUnsatisfiable for a range past the end, else kPart with [first, last].
enum class RangeAnswer { kWhole, kPart, kUnsatisfiable };
RangeAnswer byte_range(const std::string& header, uint64_t size, uint64_t* first, uint64_t* last) {
  if (header.rfind("bytes=", 0) != 0 || header.find(',') != std::string::npos) return RangeAnswer::kWhole;
  const std::string spec = header.substr(6);
  const size_t dash = spec.find('-');
  if (dash == std::string::npos) return RangeAnswer::kWhole;
  const std::string a = spec.substr(0, dash), b = spec.substr(dash + 1);
  auto number = [](const std::string& t, uint64_t* v) {
    if (t.empty() || t.size() > 18 || t.find_first_not_of("0123456789") != std::string::npos) return false;
    *v = std::stoull(t);
    return true;
  };
  uint64_t x = 0, y = 0;
  if (a.empty()) {  // the last y bytes
    if (!number(b, &y)) return RangeAnswer::kWhole;
    if (y == 0 || size == 0) return RangeAnswer::kUnsatisfiable;
    *first = y >= size ? 0 : size - y;
    *last = size - 1;
    return RangeAnswer::kPart;
  }
  if (!number(a, &x) || (!b.empty() && !number(b, &y))) return RangeAnswer::kWhole;
  if (!b.empty() && y < x) return RangeAnswer::kWhole;  // invalid: ignored
  if (x >= size) return RangeAnswer::kUnsatisfiable;
  *first = x;
  *last = b.empty() ? size - 1 : std::min(y, size - 1);
  return RangeAnswer::kPart;
}

// Sends bytes with a strong ETag; 304 when the client has them; one byte range as 206 with its
// Content-Range (clamped to the end), a range past the end as 416.
void send_bytes(const Request& req, Response& res, const std::string& etag, std::vector<uint8_t>&& bytes,
                const std::string& type, const char* cache_control) {
  // httplib would apply the ranges again to what is sent here, and it got the edges wrong (a
  // Content-Range past the end, a 416 with the immutable cache header): the ranges are ours
  const_cast<Request&>(req).ranges.clear();
  uint64_t first = 0, last = 0;
  const RangeAnswer range = req.has_header("Range") ? byte_range(req.get_header_value("Range"), bytes.size(), &first, &last)
                                                    : RangeAnswer::kWhole;
  if (range == RangeAnswer::kUnsatisfiable && !etag_matches(req, etag)) {
    res.set_header("Content-Range", "bytes */" + std::to_string(bytes.size()));
    fail(res, 416, "range_not_satisfiable", "the range starts past the end of the " + std::to_string(bytes.size()) + " bytes");
    return;
  }
  res.set_header("ETag", etag);
  res.set_header("Cache-Control", cache_control);
  res.set_header("Accept-Ranges", "bytes");
  if (etag_matches(req, etag)) {
    res.status = 304;
    return;
  }
  if (range == RangeAnswer::kPart) {
    res.status = 206;
    res.set_header("Content-Range", "bytes " + std::to_string(first) + "-" + std::to_string(last) + "/" + std::to_string(bytes.size()));
    res.set_content(reinterpret_cast<const char*>(bytes.data()) + first, size_t(last - first + 1), type);
    return;
  }
  res.status = 200;
  res.set_content(reinterpret_cast<const char*>(bytes.data()), bytes.size(), type);
}

// How a stored file may be cached. The model id names the model's bytes and build options, not
// the code that built it, so a model deleted and built again by a newer Veneer keeps its URLs
// with other bytes behind them: only a URL that names the file's content hash is immutable.
enum class Caching {
  kByHash,      // `?h=<the manifest's hash>`: immutable while the file has that hash, 404 once it has not; without h, no-cache
  kRevalidate,  // no-cache (revalidate with the ETag): the manifest, info.json, cached levels
};

// Serves a file of the store with its ETag ("\"<proto::content_hash>\"", the manifest's hash).
void serve_stored(Service::Impl& ctx, const Request& req, Response& res, const std::string& id, const std::string& rel,
                  const std::string& type, Caching caching = Caching::kByHash) {
  std::string wanted;
  if (caching == Caching::kByHash && req.has_param("h")) {
    wanted = req.get_param_value("h");
    if (!proto::valid_content_hash(wanted))
      return fail(res, 400, "bad_request", "h must be a content hash of the manifest (16 lower-case hex characters)");
  }
  const char* cache_control = wanted.empty() ? "no-cache" : kImmutable;
  const std::string path = ctx.store->path(id, rel);
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    fail(res, 404, "not_found", "no such file: " + rel);
    return;
  }
  const int64_t mtime = int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  std::string etag = ctx.etags.lookup(path, uint64_t(st.st_size), mtime);
  std::vector<uint8_t> bytes;
  if (etag.empty()) {
    auto read = read_whole_file(path);
    if (!read.is_ok()) return fail(res, read.status());
    bytes = std::move(*read);
    etag = ctx.etags.get_or_hash(path, uint64_t(st.st_size), mtime, bytes);
  }
  if (!wanted.empty() && etag != "\"" + wanted + "\"") {
    res.set_header("Cache-Control", "no-store");
    return fail(res, 404, "not_found",
                "this file's content hash is " + etag.substr(1, etag.size() - 2) + ", not " + wanted +
                    ": the manifest that named it is out of date; fetch the manifest again");
  }
  if (etag_matches(req, etag)) {
    res.set_header("ETag", etag);
    res.set_header("Cache-Control", cache_control);
    res.status = 304;
    return;
  }
  if (bytes.empty() && st.st_size > 0) {
    auto read = read_whole_file(path);
    if (!read.is_ok()) return fail(res, read.status());
    bytes = std::move(*read);
  }
  send_bytes(req, res, etag, std::move(bytes), type, cache_control);
}

std::multimap<std::string, std::string> params_of(const Request& req) {
  return std::multimap<std::string, std::string>(req.params.begin(), req.params.end());
}

std::string percent_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
               std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += char(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// The query string's parameters only (httplib also folds a form-encoded body into req.params,
// and an upload's body is never parameters).
std::multimap<std::string, std::string> query_of(const Request& req) {
  std::multimap<std::string, std::string> out;
  size_t q = req.target.find('?');
  if (q == std::string::npos) return out;
  const std::string query = req.target.substr(q + 1);
  size_t p = 0;
  while (p < query.size()) {
    size_t amp = query.find('&', p);
    std::string item = query.substr(p, amp == std::string::npos ? std::string::npos : amp - p);
    p = amp == std::string::npos ? query.size() : amp + 1;
    if (item.empty()) continue;
    size_t eq = item.find('=');
    out.emplace(percent_decode(item.substr(0, eq)), eq == std::string::npos ? "" : percent_decode(item.substr(eq + 1)));
  }
  return out;
}

// Parses a decimal query value; false (and a 400) on garbage.
bool query_size(const Request& req, Response& res, const char* key, size_t fallback, size_t& out) {
  out = fallback;
  if (!req.has_param(key)) return true;
  std::string v = req.get_param_value(key);
  if (v.empty() || v.size() > 12 || v.find_first_not_of("0123456789") != std::string::npos) {
    fail(res, 400, "bad_request", std::string(key) + " must be a non-negative integer");
    return false;
  }
  out = size_t(std::strtoull(v.c_str(), nullptr, 10));
  return true;
}

// The model id of the route's first capture, validated; answers 400 otherwise.
bool model_id(const Request& req, Response& res, std::string& id) {
  id = req.matches.size() > 1 ? std::string(req.matches[1]) : "";
  if (!valid_id(id)) {
    fail(res, 400, "bad_request", "a model id is 32 lower-case hex characters");
    return false;
  }
  return true;
}

// Answers 404 (unknown) or 202/failed status when the model is not complete.
bool require_ready(Service::Impl& ctx, Response& res, const std::string& id) {
  ModelStatus s = ctx.store->status(id);
  if (s.state == ModelState::kReady) return true;
  if (s.state == ModelState::kMissing) fail(res, 404, "not_found", "no model " + id);
  else fail(res, 404, "not_found", "model " + id + " is " + model_state_name(s.state) + ", not built");
  return false;
}

nlohmann::json status_json(Service::Impl& ctx, const std::string& id, const ModelStatus& s) {
  nlohmann::json j = {{"id", id}, {"state", model_state_name(s.state)}, {"status_url", "/v1/models/" + id}};
  double p = ctx.builds->progress(id);
  j["progress"] = p >= 0 ? p : s.progress;
  return j;
}

std::string now_iso() {
  std::time_t t = std::time(nullptr);
  std::tm tm;
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string log_escape(const std::string& s) {
  std::string out;
  for (char c : s.substr(0, 512)) {
    unsigned char u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f || c == '"' || c == '\\') {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", u);
      out += b;
    } else {
      out += c;
    }
  }
  return out;
}

bool origin_allowed(const Service::Impl& ctx, const std::string& origin) {
  if (origin.empty()) return false;
  for (const std::string& o : ctx.options.cors)
    if (o == "*" || o == origin) return true;
  return false;
}

// ---- handlers ----

// Holds a place of ctx.heavy for its scope, or answers 503 when none came free in time.
struct HeavyWork {
  Service::Impl& ctx;
  bool entered;
  HeavyWork(Service::Impl& c, Response& res) : ctx(c), entered(c.heavy.enter(c.options.heavy_wait_seconds)) {
    if (!entered) {
      res.set_header("Retry-After", "5");
      fail(res, 503, "queue_full", "the server is busy with other uploads and levels; retry later");
    }
  }
  ~HeavyWork() {
    if (entered) ctx.heavy.leave();
  }
};

void post_model(Service::Impl& ctx, const Request& req, Response& res) {
  if (!authorized(ctx, req, res)) return;
  const auto query = query_of(req);
  auto options = build_options_from_query(query);
  if (!options.is_ok()) return fail(res, 400, "bad_request", options.status().message());
  if (req.body.empty()) return fail(res, 400, "bad_request", "empty body: send the model file as the request body");
  std::vector<uint8_t> bytes(req.body.begin(), req.body.end());
  std::string hint = query.count("name") ? query.find("name")->second : "";
  core::FileFormat format = core::detect_format(bytes.data(), bytes.size(), hint);
  if (format == core::FileFormat::kUnknown)
    return fail(res, 415, status_code_name(StatusCode::kUnsupportedFormat),
                "not a GLB, self-contained glTF, OBJ or zip (of a glTF or OBJ with its files)");
  const std::string canonical = options->canonical();
  const std::string id = make_model_id(bytes.data(), bytes.size(), canonical);
  const std::string status_url = "/v1/models/" + id;
  ModelStatus s = ctx.store->status(id);
  if (s.state == ModelState::kReady) {
    return send_json(res, 200, {{"id", id}, {"state", "ready"}, {"status_url", status_url}});
  }
  if (ctx.builds->active(id)) {
    res.set_header("Location", status_url);
    return send_json(res, 202, status_json(ctx, id, ctx.store->status(id)));
  }
  // Parse now so a broken file gets the importer's message at once (the build imports again
  // from the stored source, which is what lets it resume after a restart).
  HeavyWork work(ctx, res);
  if (!work.entered) return;
  auto asset = import_upload(bytes, format);
  if (!asset.is_ok()) {
    const Status& st = asset.status();
    int http = st.code() == StatusCode::kUnsupportedFormat ? 415 : st.code() == StatusCode::kTooLarge ? 413 : 422;
    return fail(res, http, status_code_name(st.code()), st.message());
  }
  asset = core::Asset{};
  if (ctx.builds->queued() >= ctx.options.queue_capacity) {
    res.set_header("Retry-After", "10");
    return fail(res, 503, "queue_full", "the build queue is full; retry later");
  }
  Status st = ctx.store->create_model(id);
  if (st.is_ok()) {
    ModelStatus q;
    q.state = ModelState::kQueued;
    q.options = canonical;
    q.format = format_extension(format);
    st = ctx.store->set_status(id, q);
  }
  if (const std::string name = display_name(hint); st.is_ok() && !name.empty()) st = ctx.store->set_name(id, name);
  if (st.is_ok()) st = ctx.store->write_file(id, std::string("source.") + format_extension(format), bytes.data(), bytes.size());
  if (!st.is_ok()) return fail(res, st);
  if (ctx.builds->submit(id) == BuildQueue::Submit::kFull) {
    Status r = ctx.store->remove(id);
    (void)r;
    res.set_header("Retry-After", "10");
    return fail(res, 503, "queue_full", "the build queue is full; retry later");
  }
  res.set_header("Location", status_url);
  send_json(res, 202, status_json(ctx, id, ctx.store->status(id)));
}

void list_models(Service::Impl& ctx, const Request& req, Response& res) {
  size_t page, per_page;
  if (!query_size(req, res, "page", 1, page) || !query_size(req, res, "per_page", 50, per_page)) return;
  if (page < 1 || per_page < 1 || per_page > 1000) return fail(res, 400, "bad_request", "page >= 1, per_page in 1..1000");
  std::vector<std::string> ids = ctx.store->list_ready();
  nlohmann::json models = nlohmann::json::array();
  for (size_t i = (page - 1) * per_page; i < ids.size() && i < page * per_page; ++i) {
    nlohmann::json m = {{"id", ids[i]}, {"url", "/v1/models/" + ids[i]}};
    auto info = ctx.store->read_json(ids[i], "info.json");
    if (info.is_ok()) {
      if ((*info)["name"].is_string()) m["name"] = (*info)["name"];
      m["faces"] = info->value("faces", size_t(0));
      m["batches"] = (*info)["batches"].is_array() ? (*info)["batches"].size() : 0;
    }
    models.push_back(m);
  }
  res.set_header("Cache-Control", "no-cache");
  send_json(res, 200, {{"models", models}, {"page", page}, {"per_page", per_page}, {"total", ids.size()}});
}

void get_model(Service::Impl& ctx, const Request& req, Response& res) {
  std::string id;
  if (!model_id(req, res, id)) return;
  ModelStatus s = ctx.store->status(id);
  switch (s.state) {
    case ModelState::kReady: return serve_stored(ctx, req, res, id, "manifest.json", "application/json", Caching::kRevalidate);
    case ModelState::kMissing: return fail(res, 404, "not_found", "no model " + id);
    case ModelState::kFailed: {
      res.set_header("Cache-Control", "no-store");
      nlohmann::json j = status_json(ctx, id, s);
      j["code"] = s.code.empty() ? "internal" : s.code;
      j["message"] = s.reason;
      return send_json(res, http_status_for_code_name(s.code), j);
    }
    case ModelState::kQueued:
    case ModelState::kRunning:
      res.set_header("Cache-Control", "no-store");
      res.set_header("Retry-After", "1");
      return send_json(res, 202, status_json(ctx, id, s));
  }
}

void delete_model(Service::Impl& ctx, const Request& req, Response& res) {
  if (!authorized(ctx, req, res)) return;
  std::string id;
  if (!model_id(req, res, id)) return;
  if (ctx.builds->active(id)) return fail(res, 409, "conflict", "model " + id + " is building; delete it when done");
  Status st = ctx.store->remove(id);
  if (!st.is_ok()) return fail(res, st);
  res.status = 204;
}

void get_base(Service::Impl& ctx, const Request& req, Response& res) {
  std::string id;
  if (!model_id(req, res, id) || !require_ready(ctx, res, id)) return;
  serve_stored(ctx, req, res, id, "base.vnb", "application/octet-stream");
}

void get_info(Service::Impl& ctx, const Request& req, Response& res) {
  std::string id;
  if (!model_id(req, res, id) || !require_ready(ctx, res, id)) return;
  serve_stored(ctx, req, res, id, "info.json", "application/json", Caching::kRevalidate);
}

std::string batch_name(size_t k) {
  char name[32];
  std::snprintf(name, sizeof name, "batch-%05zu.vns", k);
  return name;
}

// The model's batch count from info.json (answers the error itself on failure).
bool batch_count(Service::Impl& ctx, Response& res, const std::string& id, nlohmann::json& info, size_t& count) {
  auto j = ctx.store->read_json(id, "info.json");
  if (!j.is_ok()) {
    fail(res, j.status());
    return false;
  }
  info = std::move(*j);
  count = info["batches"].is_array() ? info["batches"].size() : 0;
  return true;
}

void get_batch(Service::Impl& ctx, const Request& req, Response& res) {
  std::string id;
  if (!model_id(req, res, id) || !require_ready(ctx, res, id)) return;
  std::string ks = req.matches[2];
  if (ks.size() > 9) return fail(res, 404, "not_found", "no batch " + ks);
  size_t k = size_t(std::strtoull(ks.c_str(), nullptr, 10));
  if (!ctx.store->exists(id, batch_name(k))) return fail(res, 404, "not_found", "no batch " + ks);
  serve_stored(ctx, req, res, id, batch_name(k), "application/octet-stream");
}

void get_stream(Service::Impl& ctx, const Request& req, Response& res) {
  std::string id;
  if (!model_id(req, res, id) || !require_ready(ctx, res, id)) return;
  nlohmann::json info;
  size_t count;
  if (!batch_count(ctx, res, id, info, count)) return;
  size_t from, to;
  if (!query_size(req, res, "from", 0, from) || !query_size(req, res, "to", count, to)) return;
  if (req.has_param("faces")) {
    if (req.has_param("to")) return fail(res, 400, "bad_request", "give to= or faces=, not both");
    size_t faces;
    if (!query_size(req, res, "faces", 0, faces)) return;
    // up to the first batch that reaches `faces` (all of them when none does)
    to = count;
    for (size_t b = 0; b < count; ++b)
      if (info["batches"][b].value("faces_end", size_t(0)) >= faces) {
        to = b + 1;
        break;
      }
  }
  if (from > to || to > count)
    return fail(res, 400, "bad_request",
                "need 0 <= from <= to <= " + std::to_string(count) + " (batches [from, to) are sent)");
  std::vector<std::string> files;
  uint64_t total = 0;
  for (size_t b = from; b < to; ++b) {
    files.push_back(ctx.store->path(id, batch_name(b)));
    total += info["batches"][b].value("bytes", uint64_t(0));
  }
  res.set_header("Cache-Control", "no-cache");  // the batches' own URLs with ?h= are the cacheable ones
  res.set_header("X-Veneer-Batches", std::to_string(from) + "-" + std::to_string(to));
  res.set_header("X-Veneer-Bytes", std::to_string(total));
  auto next = std::make_shared<size_t>(0);
  res.set_chunked_content_provider("application/octet-stream", [files, next](size_t, httplib::DataSink& sink) {
    if (*next >= files.size()) {
      sink.done();
      return true;
    }
    auto bytes = read_whole_file(files[(*next)++]);
    if (!bytes.is_ok()) return false;  // aborts the response: the client sees a truncated stream
    t_request.streamed += bytes->size();
    return sink.write(reinterpret_cast<const char*>(bytes->data()), bytes->size());
  });
}

void get_texture(Service::Impl& ctx, const Request& req, Response& res) {
  std::string id;
  if (!model_id(req, res, id)) return;
  std::string name = req.matches[2];
  if (!valid_file_name(name)) return fail(res, 400, "bad_request", "bad texture name");
  if (!require_ready(ctx, res, id)) return;
  serve_stored(ctx, req, res, id, "textures/" + name, mime_type(name));
}

void get_lod(Service::Impl& ctx, const Request& req, Response& res) {
  std::string id;
  if (!model_id(req, res, id) || !require_ready(ctx, res, id)) return;
  auto info = ctx.store->read_json(id, "info.json");
  if (!info.is_ok()) return fail(res, info.status());
  auto r = parse_lod_request(params_of(req), *info);
  if (!r.is_ok()) {
    if (r.status().code() == StatusCode::kNotFound) return fail(res, r.status());
    return fail(res, 400, "bad_request", r.status().message());
  }
  const std::string name = lod_cache_name(*r, *info);
  if (ctx.store->exists(id, name)) return serve_stored(ctx, req, res, id, name, "model/gltf-binary", Caching::kRevalidate);
  HeavyWork work(ctx, res);
  if (!work.entered) return;
  if (ctx.store->exists(id, name)) return serve_stored(ctx, req, res, id, name, "model/gltf-binary", Caching::kRevalidate);  // made while waiting
  auto glb = materialize_lod(*ctx.store, id, *r);
  if (!glb.is_ok()) return fail(res, glb.status());
  size_t cached = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(ctx.store->model_dir(id), ec))
    if (e.path().filename().string().rfind("lod-", 0) == 0) ++cached;
  if (cached < kMaxCachedLods) {
    Status st = ctx.store->write_file(id, name, glb->data(), glb->size());
    (void)st;  // the cache is an optimization: serve the bytes anyway
  }
  std::string etag = "\"" + proto::content_hash(glb->data(), glb->size()) + "\"";  // as serve_stored's, for the cached copy
  send_bytes(req, res, etag, std::move(*glb), "model/gltf-binary", "no-cache");
}

void get_health(Service::Impl& ctx, const Request&, Response& res) {
  res.set_header("Cache-Control", "no-store");
  send_json(res, 200, {{"status", "ok"}, {"builds_queued", ctx.builds->queued()}, {"builds_running", ctx.builds->running()}});
}

uint64_t store_size(Service::Impl& ctx) {
  std::lock_guard<std::mutex> lock(ctx.size_mu);
  double now = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
  if (now - ctx.size_time > 10) {  // walking the store is not free: at most every 10 s
    ctx.size_cached = ctx.store->size_bytes();
    ctx.size_time = now;
  }
  return ctx.size_cached;
}

void get_metrics(Service::Impl& ctx, const Request&, Response& res) {
  std::vector<Metrics::Gauge> g = {
      {"veneer_builds_queued", "Builds waiting for a worker.", "gauge", double(ctx.builds->queued())},
      {"veneer_builds_running", "Builds running now.", "gauge", double(ctx.builds->running())},
      {"veneer_builds_failed_total", "Builds that failed since start.", "counter", double(ctx.builds->failed_total())},
      {"veneer_builds_completed_total", "Builds that completed since start.", "counter",
       double(ctx.builds->completed_total())},
      {"veneer_store_bytes", "Bytes of every file in the store (refreshed every 10 s).", "gauge", double(store_size(ctx))},
  };
  res.set_header("Cache-Control", "no-store");
  res.set_content(ctx.metrics.render(g), "text/plain; version=0.0.4");
}

nlohmann::json openapi() {
  using nlohmann::json;
  json id_param = {{"name", "id"}, {"in", "path"}, {"required", true},
                   {"schema", {{"type", "string"}, {"pattern", "^[0-9a-f]{32}$"}}}};
  json error = {{"description", "error"},
                {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/Error"}}}}}}}};
  json bin = {{"description", "bytes (ETag, Range; immutable caching when h= names their hash, else no-cache)"},
              {"content", {{"application/octet-stream", json::object()}}}};
  auto q = [](const char* name, const char* type, const char* desc) {
    return json{{"name", name}, {"in", "query"}, {"required", false}, {"description", desc}, {"schema", {{"type", type}}}};
  };
  json h_param = {{"name", "h"}, {"in", "query"}, {"required", false},
                  {"description", "the file's hash from the manifest: the answer is immutable; 404 when the file has another hash"},
                  {"schema", {{"type", "string"}, {"pattern", "^[0-9a-f]{16}$"}}}};
  json paths = json::object();
  paths["/v1/models"] = {
      {"post",
       {{"summary", "Upload a model (GLB, self-contained glTF or OBJ) and queue its build"},
        {"security", json::array({{{"bearer", json::array()}}})},
        {"parameters", json::array({q("base_faces", "integer", "base mesh size (0: max(256, faces/100))"),
                                    q("paper", "boolean", "decimate with the paper's method"),
                                    q("batch_bytes", "integer", "target batch size"),
                                    q("placement", "string", "optimal (default) or endpoint: the merged vertex at an end of the edge down to a quarter of the faces (about 14% fewer bytes to the full level, coarser levels on the way; not with paper)"),
                                    q("name", "string", "the file name: a hint for format detection, and the model's display name (without directories and extension; in the list and info.json)")})},
        {"requestBody", {{"required", true}, {"content", {{"application/octet-stream", json::object()}}}}},
        {"responses",
         {{"200", {{"description", "already built"}}},
          {"202", {{"description", "queued: {id, state, progress, status_url}"}}},
          {"400", error}, {"401", error}, {"403", error}, {"413", error}, {"415", error}, {"422", error}, {"503", error}}}}},
      {"get",
       {{"summary", "List built models"},
        {"parameters", json::array({q("page", "integer", "1-based"), q("per_page", "integer", "1..1000, default 50")})},
        {"responses", {{"200", {{"description", "{models: [{id, url, name (when it has one), faces, batches}], page, per_page, total}"}}}}}}}};
  paths["/v1/models/{id}"] = {
      {"parameters", json::array({id_param})},
      {"get",
       {{"summary", "The manifest (proto/FORMAT.md), or the build status"},
        {"responses",
         {{"200", {{"description", "manifest.json"}}},
          {"202", {{"description", "building: {id, state, progress}"}}},
          {"304", {{"description", "not modified"}}}, {"404", error}, {"422", error}}}}},
      {"delete",
       {{"summary", "Delete a model"},
        {"security", json::array({{{"bearer", json::array()}}})},
        {"responses", {{"204", {{"description", "deleted"}}}, {"401", error}, {"403", error}, {"404", error}, {"409", error}}}}}};
  paths["/v1/models/{id}/base"] = {{"parameters", json::array({id_param, h_param})},
                                   {"get", {{"summary", "base.vnb"}, {"responses", {{"200", bin}, {"400", error}, {"404", error}}}}}};
  paths["/v1/models/{id}/batches/{k}"] = {
      {"parameters", json::array({id_param, h_param, {{"name", "k"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "integer"}}}}})},
      {"get", {{"summary", "batch-k.vns"}, {"responses", {{"200", bin}, {"404", error}}}}}};
  paths["/v1/models/{id}/stream"] = {
      {"parameters", json::array({id_param, q("from", "integer", "first batch (default 0)"),
                                  q("to", "integer", "one past the last batch (default: all)"),
                                  q("faces", "integer", "instead of to: up to the first batch reaching N faces")})},
      {"get", {{"summary", "Batches [from, to) concatenated, chunked"}, {"responses", {{"200", bin}, {"400", error}}}}}};
  paths["/v1/models/{id}/textures/{name}"] = {
      {"parameters", json::array({id_param, h_param, {{"name", "name"}, {"in", "path"}, {"required", true},
                                             {"schema", {{"type", "string"}, {"pattern", "^[A-Za-z0-9._-]+$"}}}}})},
      {"get", {{"summary", "A texture image as uploaded, or a preview the manifest lists"}, {"responses", {{"200", bin}, {"404", error}}}}}};
  paths["/v1/models/{id}/lod.glb"] = {
      {"parameters", json::array({id_param, q("faces", "integer", "largest level with at most N faces"),
                                  q("level", "string", "a level name of the manifest (full, 50%, 50pct, base)"),
                                  q("ratio", "number", "faces = ratio * full faces"),
                                  q("draco", "boolean", "KHR_draco_mesh_compression"),
                                  q("textures", "string", "full (default) or preview: the manifest's small previews in place of the images"),
                                  q("normals", "string", "record (default: the streamed record's, what a client renders) or refit: taken again from the full mesh, hard edges where decimation made a rounded edge sharp"),
                                  q("positions", "string", "record (default: the streamed record's, what a client renders) or fit: fitted to the full mesh's surface first, as veneer simplify does")})},
      {"get",
       {{"summary", "A standard GLB of one level"},
        {"responses", {{"200", {{"description", "GLB"}, {"content", {{"model/gltf-binary", json::object()}}}}}, {"400", error}, {"404", error}}}}}};
  paths["/v1/models/{id}/info"] = {{"parameters", json::array({id_param})},
                                   {"get", {{"summary", "The server's index: levels with split counts, batches"},
                                            {"responses", {{"200", {{"description", "info.json"}}}}}}}};
  paths["/healthz"] = {{"get", {{"summary", "Liveness"}, {"responses", {{"200", {{"description", "ok"}}}}}}}};
  paths["/metrics"] = {{"get", {{"summary", "Prometheus metrics"}, {"responses", {{"200", {{"description", "text"}}}}}}}};
  return {{"openapi", "3.0.3"},
          {"info", {{"title", "Veneer LoD service"}, {"version", "1"}}},
          {"paths", paths},
          {"components",
           {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}},
            {"schemas",
             {{"Error",
               {{"type", "object"},
                {"required", json::array({"code", "message"})},
                {"properties", {{"code", {{"type", "string"}}}, {"message", {{"type", "string"}}}}}}}}}}}};
}

void get_openapi(Service::Impl&, const Request&, Response& res) {
  static const std::string doc = core::json_text(openapi(), 1);
  res.set_header("Cache-Control", "no-cache");
  res.set_content(doc, "application/json");
}

// A path under the web directory: components of [A-Za-z0-9._-], none "." or ".." or hidden.
bool safe_web_path(const std::string& rel) {
  if (rel.empty() || rel.size() > 1024) return false;
  size_t p = 0;
  while (p <= rel.size()) {
    size_t slash = rel.find('/', p);
    std::string part = rel.substr(p, slash == std::string::npos ? std::string::npos : slash - p);
    if (part.empty() || part[0] == '.') return false;
    for (char c : part)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-' || c == '@')) return false;
    if (slash == std::string::npos) break;
    p = slash + 1;
  }
  return true;
}

// Viewer files gzip-compressed once per content (httplib would brotli them at its highest
// quality on every request: seconds for three.js).
struct WebGzipCache {
  std::mutex mu;
  std::map<std::string, std::shared_ptr<const std::string>> by_etag;
};
WebGzipCache& web_gzip_cache() {
  static WebGzipCache c;
  return c;
}

std::shared_ptr<const std::string> gzip_once(const std::string& etag, const std::vector<uint8_t>& bytes) {
  WebGzipCache& c = web_gzip_cache();
  {
    std::lock_guard<std::mutex> lock(c.mu);
    auto it = c.by_etag.find(etag);
    if (it != c.by_etag.end()) return it->second;
  }
  std::string out(compressBound(uLong(bytes.size())) + 64, '\0');
  z_stream zs{};
  if (deflateInit2(&zs, 6, Z_DEFLATED, 31, 8, Z_DEFAULT_STRATEGY) != Z_OK) return nullptr;  // 31: gzip wrapper
  zs.next_in = const_cast<Bytef*>(bytes.data());
  zs.avail_in = uInt(bytes.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = uInt(out.size());
  int r = deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  if (r != Z_STREAM_END) return nullptr;
  auto shared = std::make_shared<const std::string>(std::move(out));
  std::lock_guard<std::mutex> lock(c.mu);
  if (c.by_etag.size() > 256) c.by_etag.clear();
  c.by_etag[etag] = shared;
  return shared;
}

void serve_web(Service::Impl& ctx, const Request& req, Response& res, const std::string& rel) {
  if (ctx.options.web_dir.empty()) return fail(res, 404, "not_found", "no web viewer configured (--web DIR)");
  if (!safe_web_path(rel)) return fail(res, 400, "bad_request", "bad path");
  const std::string path = ctx.options.web_dir + "/" + rel;
  auto bytes = read_whole_file(path);
  if (!bytes.is_ok()) return fail(res, 404, "not_found", "no such file: " + rel);
  std::string etag = "\"" + hash_hex(bytes->data(), bytes->size()) + "\"";
  const std::string type = mime_type(rel);
  const bool text = type.rfind("text/", 0) == 0 || type == "application/json" || type == "image/svg+xml";
  if (text && bytes->size() > 1024 && req.get_header_value("Accept-Encoding").find("gzip") != std::string::npos &&
      !req.has_header("Range")) {
    res.set_header("ETag", etag);
    res.set_header("Cache-Control", "no-cache");
    res.set_header("Vary", "Accept-Encoding");
    if (etag_matches(req, etag)) {
      res.status = 304;
      return;
    }
    if (auto gz = gzip_once(etag, *bytes)) {
      res.set_header("Content-Encoding", "gzip");
      // a parameterized type, so httplib does not compress the gzip again
      const std::string typed = type.find(';') == std::string::npos ? type + "; charset=utf-8" : type;
      res.set_content(gz->data(), gz->size(), typed.c_str());
      return;
    }
  }
  send_bytes(req, res, etag, std::move(*bytes), type, "no-cache");
}

}  // namespace

std::string EtagCache::lookup(const std::string& path, uint64_t size, int64_t mtime_ns) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = entries_.find(path);
  if (it == entries_.end() || it->second.size != size || it->second.mtime_ns != mtime_ns) return "";
  return it->second.etag;
}

std::string EtagCache::get_or_hash(const std::string& path, uint64_t size, int64_t mtime_ns,
                                   const std::vector<uint8_t>& bytes) {
  std::string etag = "\"" + proto::content_hash(bytes.data(), bytes.size()) + "\"";
  std::lock_guard<std::mutex> lock(mu_);
  if (entries_.size() > 200000) entries_.clear();
  entries_[path] = {size, mtime_ns, etag};
  return etag;
}

void install_routes(Service::Impl& ctx) {
  httplib::Server& svr = ctx.http;
  using Handler = void (*)(Service::Impl&, const Request&, Response&);
  auto wrap = [&ctx](const char* route, Handler h) {
    return [&ctx, route, h](const Request& req, Response& res) {
      t_request.route = route;
      try {
        h(ctx, req, res);
      } catch (const std::exception& e) {
        fail(res, 500, "internal", e.what());
      }
    };
  };
  const std::string id = "([^/]+)";
  svr.Post("/v1/models", wrap("models_post", post_model));
  svr.Get("/v1/models", wrap("models_list", list_models));
  svr.Get("/v1/models/" + id, wrap("model_get", get_model));
  svr.Delete("/v1/models/" + id, wrap("model_delete", delete_model));
  svr.Get("/v1/models/" + id + "/(?:manifest\\.json)?", wrap("model_get", get_model));  // the base URL of relative urls
  svr.Get("/v1/models/" + id + "/base", wrap("model_base", get_base));
  svr.Get("/v1/models/" + id + "/info", wrap("model_info", get_info));
  svr.Get("/v1/models/" + id + "/batches/([0-9]+)", wrap("model_batch", get_batch));
  svr.Get("/v1/models/" + id + "/stream", wrap("model_stream", get_stream));
  svr.Get("/v1/models/" + id + "/textures/([^/]+)", wrap("model_texture", get_texture));
  svr.Get("/v1/models/" + id + "/lod\\.glb", wrap("model_lod", get_lod));
  svr.Get("/healthz", wrap("healthz", get_health));
  svr.Get("/metrics", wrap("metrics", get_metrics));
  svr.Get("/v1/openapi\\.json", wrap("openapi", get_openapi));
  svr.Get("/", [&ctx](const Request& req, Response& res) {
    t_request.route = "web";
    serve_web(ctx, req, res, "index.html");
  });
  svr.Get("/web/(.+)", [&ctx](const Request& req, Response& res) {
    t_request.route = "web";
    serve_web(ctx, req, res, req.matches[1]);
  });
  svr.Options("(.*)", [](const Request&, Response& res) {
    t_request.route = "preflight";
    res.status = 204;
  });

  // Runs after the headers, before httplib reads a body: what must not cost a body's memory is
  // answered here.
  svr.set_pre_routing_handler([&ctx](const Request& req, Response& res) {
    t_request = RequestContext{};
    t_request.start = Clock::now();
    const bool with_body = req.method == "POST" || req.method == "PUT" || req.method == "PATCH";
    if (!with_body) return httplib::Server::HandlerResponse::Unhandled;
    // httplib reads a chunked body whole and without the upload limit (an 11 MB model passed
    // --max-upload 1MB, and 300 MB were held before a 401): bodies must say their length
    const std::string te = req.get_header_value("Transfer-Encoding");
    if (!te.empty() && te != "identity") {
      t_request.route = "refused_before_body";
      fail(res, 411, "length_required", "send the upload with a Content-Length (chunked request bodies are not accepted)");
      return httplib::Server::HandlerResponse::Handled;
    }
    // no route takes PUT or PATCH, and a body without a length would hold the thread until the
    // read timeout (5 s) before httplib answered
    if (req.method != "POST") {
      t_request.route = "refused_before_body";
      fail(res, 405, "method_not_allowed", req.method + " is not used by this API (POST uploads, GET reads, DELETE removes)");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!req.has_header("Content-Length")) {
      t_request.route = "refused_before_body";
      fail(res, 411, "length_required", "send the upload with a Content-Length");
      return httplib::Server::HandlerResponse::Handled;
    }
    // a large upload without the token is refused before its body is read (the client may then
    // see the connection close before the answer; a small one is read and answered as usual)
    const size_t length = size_t(std::strtoull(req.get_header_value("Content-Length").c_str(), nullptr, 10));
    if (req.method == "POST" && req.path == "/v1/models" && length > kEarlyRefusalBytes && !authorized(ctx, req, res)) {
      t_request.route = "refused_before_body";
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // Runs for every response (routed or not) before it is written: CORS headers.
  svr.set_post_routing_handler([&ctx](const Request& req, Response& res) {
    std::string origin = req.get_header_value("Origin");
    if (!origin_allowed(ctx, origin)) return;
    bool any = std::find(ctx.options.cors.begin(), ctx.options.cors.end(), "*") != ctx.options.cors.end();
    res.set_header("Access-Control-Allow-Origin", any ? "*" : origin);
    if (!any) res.set_header("Vary", "Origin");
    res.set_header("Access-Control-Expose-Headers", "ETag, Content-Length, Content-Range, Location, Retry-After, X-Veneer-Batches");
    if (req.method == "OPTIONS") {
      res.set_header("Access-Control-Allow-Methods", "GET, POST, DELETE, OPTIONS");
      res.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type, Range, If-None-Match");
      res.set_header("Access-Control-Max-Age", "600");
    }
  });
  // Unrouted and httplib-generated errors (404, 413, 400...) get the JSON error shape too.
  svr.set_error_handler(httplib::Server::HandlerWithResponse([](const Request& req, Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    const char* code = res.status == 404 ? "not_found"
                       : res.status == 413 ? "too_large"
                       : res.status == 416 ? "bad_request"
                       : res.status >= 500 ? "internal" : "bad_request";
    std::string message = res.status == 404 ? "no such route"
                          : res.status == 413 ? "upload larger than the server's --max-upload"
                                              : "request refused (" + std::to_string(res.status) + ")";
    if (res.status == 413 && req.get_header_value("Content-Type") == "application/x-www-form-urlencoded")
      message = "form-encoded bodies are limited to 8 KB: send the file as Content-Type: application/octet-stream";
    res.set_content(core::json_text(nlohmann::json{{"code", code}, {"message", message}}), "application/json");
    return httplib::Server::HandlerResponse::Handled;
  }));
  svr.set_exception_handler([](const Request&, Response& res, std::exception_ptr) {
    fail(res, 500, "internal", "unexpected error");
  });
  svr.set_logger([&ctx](const Request& req, const Response& res) {
    double secs = std::chrono::duration<double>(Clock::now() - t_request.start).count();
    if (t_request.start == Clock::time_point{}) secs = 0;
    uint64_t bytes = res.body.size() + t_request.streamed;
    ctx.metrics.record(t_request.route, res.status, secs, bytes);
    if (ctx.options.log) {
      std::fprintf(ctx.options.log, "%s method=%s path=\"%s\" status=%d bytes=%llu ms=%.2f route=%s\n", now_iso().c_str(),
                   req.method.c_str(), log_escape(req.path).c_str(), res.status, static_cast<unsigned long long>(bytes),
                   secs * 1000, t_request.route);
      std::fflush(ctx.options.log);
    }
    t_request = RequestContext{};
  });
}

}  // namespace veneer::server
