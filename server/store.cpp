#include "server/store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <random>

#include "core/json_text.h"
#include "server/hash.h"

namespace fs = std::filesystem;

namespace veneer::server {

namespace {

const char* const kTmpPrefix = ".tmp-";

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

std::string random_suffix() {
  static std::atomic<uint64_t> counter{0};
  static const uint64_t seed = [] {
    std::random_device rd;
    return (uint64_t(rd()) << 32) ^ rd();
  }();
  uint64_t v = seed ^ (counter.fetch_add(1) * 0x9e3779b97f4a7c15ull) ^ uint64_t(::getpid());
  static const char* digits = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 0; i < 16; ++i) s[i] = digits[(v >> (4 * i)) & 15];
  return s;
}

std::string os_error(const std::string& what, const std::string& path) {
  return what + " " + path + ": " + std::strerror(errno);
}

Status fsync_dir(const std::string& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return io_error(os_error("cannot open directory", dir));
  int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return io_error(os_error("cannot sync directory", dir));
  return Status::ok();
}

std::string parent_of(const std::string& path) {
  size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
}

}  // namespace

bool valid_id(const std::string& id) {
  if (id.size() != 32) return false;
  for (char c : id)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

bool valid_file_name(const std::string& name) {
  if (name.empty() || name.size() > 200 || name == "." || name == "..") return false;
  if (starts_with(name, kTmpPrefix)) return false;
  for (char c : name)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
          c == '-'))
      return false;
  return true;
}

bool valid_relative_path(const std::string& rel) {
  size_t slash = rel.find('/');
  if (slash == std::string::npos) return valid_file_name(rel);
  return rel.substr(0, slash) == "textures" && valid_file_name(rel.substr(slash + 1));
}

std::string make_model_id(const void* bytes, size_t size, const std::string& options) {
  Hasher h;
  h.update(bytes, size);
  const char zero = 0;
  h.update(&zero, 1);
  h.update(options);
  return h.hex();
}

const char* model_state_name(ModelState s) {
  switch (s) {
    case ModelState::kMissing: return "missing";
    case ModelState::kQueued: return "queued";
    case ModelState::kRunning: return "running";
    case ModelState::kFailed: return "failed";
    case ModelState::kReady: return "ready";
  }
  return "missing";
}

Status write_file_atomic(const std::string& path, const void* data, size_t size) {
  const std::string dir = parent_of(path);
  const std::string tmp = dir + "/" + kTmpPrefix + random_suffix();
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return io_error(os_error("cannot create", tmp));
  const char* p = static_cast<const char*>(data);
  size_t left = size;
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      Status st = io_error(os_error("cannot write", tmp));
      ::close(fd);
      ::unlink(tmp.c_str());
      return st;
    }
    p += n;
    left -= size_t(n);
  }
  if (::fsync(fd) != 0) {
    Status st = io_error(os_error("cannot sync", tmp));
    ::close(fd);
    ::unlink(tmp.c_str());
    return st;
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    Status st = io_error(os_error("cannot rename onto", path));
    ::unlink(tmp.c_str());
    return st;
  }
  return fsync_dir(dir);
}

Result<std::vector<uint8_t>> read_whole_file(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT || errno == ENOTDIR) return not_found("no such file: " + path);
    return io_error(os_error("cannot open", path));
  }
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return not_found("not a regular file: " + path);
  }
  std::vector<uint8_t> out(size_t(st.st_size));
  size_t got = 0;
  while (got < out.size()) {
    ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += size_t(n);
  }
  ::close(fd);
  if (got != out.size()) return io_error("short read: " + path);
  return out;
}

Result<std::unique_ptr<Store>> Store::open(const std::string& root_in) {
  std::string root = root_in;
  while (root.size() > 1 && root.back() == '/') root.pop_back();
  if (root.empty()) return invalid_input("empty store path");
  std::error_code ec;
  fs::create_directories(root + "/models", ec);
  if (ec) return io_error("cannot create store " + root + ": " + ec.message());
  const std::string version_path = root + "/VERSION";
  auto version = read_whole_file(version_path);
  if (version.is_ok()) {
    std::string v(version->begin(), version->end());
    while (!v.empty() && (v.back() == '\n' || v.back() == '\r' || v.back() == ' ')) v.pop_back();
    if (v != kStoreVersion)
      return Status(StatusCode::kUnsupportedVersion, "store " + root + " has version '" + v.substr(0, 80) +
                                                         "'; this veneer reads '" + kStoreVersion + "'");
  } else if (version.status().code() == StatusCode::kNotFound) {
    // A new store, or one whose VERSION was lost: a non-empty models/ without VERSION is refused.
    bool empty = fs::is_empty(root + "/models", ec);
    if (ec || !empty) return Status(StatusCode::kUnsupportedVersion, "store " + root + " has models but no VERSION file");
    std::string v = std::string(kStoreVersion) + "\n";
    VENEER_RETURN_IF_ERROR(write_file_atomic(version_path, v.data(), v.size()));
  } else {
    return version.status();
  }
  std::unique_ptr<Store> store(new Store(root));
  VENEER_RETURN_IF_ERROR(store->recover());
  return store;
}

Status Store::recover() {
  std::error_code ec;
  auto remove_tmps = [&](const std::string& dir) {
    std::error_code e;
    for (const auto& entry : fs::directory_iterator(dir, e)) {
      std::string name = entry.path().filename().string();
      if (starts_with(name, kTmpPrefix)) {
        std::error_code e2;
        fs::remove_all(entry.path(), e2);
        ++cleaned_;
      }
    }
  };
  remove_tmps(root_);
  remove_tmps(root_ + "/models");
  std::vector<std::string> ids;
  for (const auto& entry : fs::directory_iterator(root_ + "/models", ec)) {
    std::string name = entry.path().filename().string();
    if (valid_id(name) && entry.is_directory()) ids.push_back(name);
  }
  if (ec) return io_error("cannot list " + root_ + "/models: " + ec.message());
  std::sort(ids.begin(), ids.end());
  for (const std::string& id : ids) {
    remove_tmps(model_dir(id));
    if (fs::is_directory(model_dir(id) + "/textures", ec)) remove_tmps(model_dir(id) + "/textures");
    if (exists(id, "manifest.json")) {
      if (exists(id, "status.json")) {
        Status st = remove_file(id, "status.json");  // a crash between the manifest and this
        (void)st;
      }
      continue;
    }
    if (source_name(id).empty()) {
      // The upload never completed: nothing to resume.
      std::error_code e;
      fs::remove_all(model_dir(id), e);
      ++cleaned_;
      continue;
    }
    ModelStatus s = status(id);
    if (s.state == ModelState::kFailed) continue;
    recovered_.push_back(id);
  }
  return Status::ok();
}

std::string Store::model_dir(const std::string& id) const {
  assert(valid_id(id));
  return root_ + "/models/" + id;
}

std::string Store::path(const std::string& id, const std::string& rel) const {
  assert(valid_relative_path(rel));
  return model_dir(id) + "/" + rel;
}

Status Store::create_model(const std::string& id) {
  if (!valid_id(id)) return invalid_input("bad model id");
  std::error_code ec;
  fs::create_directory(model_dir(id), ec);
  if (ec) return io_error("cannot create " + model_dir(id) + ": " + ec.message());
  return fsync_dir(root_ + "/models");
}

Status Store::write_file(const std::string& id, const std::string& rel, const void* data, size_t size) {
  if (!valid_id(id) || !valid_relative_path(rel)) return invalid_input("bad model id or file name");
  std::error_code ec;
  if (!fs::is_directory(model_dir(id), ec)) return not_found("model " + id + " does not exist");
  if (rel.rfind("textures/", 0) == 0) {
    fs::create_directory(model_dir(id) + "/textures", ec);
    if (ec) return io_error("cannot create " + model_dir(id) + "/textures: " + ec.message());
  }
  return write_file_atomic(path(id, rel), data, size);
}

Status Store::write_json(const std::string& id, const std::string& rel, const nlohmann::json& j) {
  std::string s = core::json_text(j, 1);  // names from uploads need not be UTF-8
  s += "\n";
  return write_file(id, rel, s.data(), s.size());
}

Result<std::vector<uint8_t>> Store::read_file(const std::string& id, const std::string& rel) const {
  if (!valid_id(id) || !valid_relative_path(rel)) return invalid_input("bad model id or file name");
  return read_whole_file(path(id, rel));
}

Result<nlohmann::json> Store::read_json(const std::string& id, const std::string& rel) const {
  auto bytes = read_file(id, rel);
  if (!bytes.is_ok()) return bytes.status();
  auto j = nlohmann::json::parse(bytes->begin(), bytes->end(), nullptr, false);
  if (j.is_discarded()) return corrupt("bad JSON in " + path(id, rel));
  return j;
}

bool Store::exists(const std::string& id, const std::string& rel) const {
  if (!valid_id(id) || !valid_relative_path(rel)) return false;
  struct stat st;
  return ::stat(path(id, rel).c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

Status Store::remove_file(const std::string& id, const std::string& rel) {
  if (!valid_id(id) || !valid_relative_path(rel)) return invalid_input("bad model id or file name");
  if (::unlink(path(id, rel).c_str()) != 0 && errno != ENOENT) return io_error(os_error("cannot remove", path(id, rel)));
  return Status::ok();
}

ModelStatus Store::status(const std::string& id) const {
  ModelStatus s;
  if (!valid_id(id)) return s;
  if (exists(id, "manifest.json")) {
    s.state = ModelState::kReady;
    s.progress = 1;
    return s;
  }
  auto j = read_json(id, "status.json");
  if (!j.is_ok() || !j->is_object()) {
    if (!source_name(id).empty()) s.state = ModelState::kQueued;
    return s;
  }
  std::string state = j->value("state", "");
  s.state = state == "running" ? ModelState::kRunning : state == "failed" ? ModelState::kFailed : ModelState::kQueued;
  if ((*j)["progress"].is_number()) s.progress = std::clamp((*j)["progress"].get<double>(), 0.0, 1.0);
  s.code = j->value("code", "");
  s.reason = j->value("reason", "");
  s.options = j->value("options", "");
  s.format = j->value("format", "");
  return s;
}

Status Store::set_status(const std::string& id, const ModelStatus& s) {
  nlohmann::json j = {{"state", model_state_name(s.state)}, {"progress", s.progress}, {"options", s.options},
                      {"format", s.format}};
  if (!s.code.empty()) j["code"] = s.code;
  if (!s.reason.empty()) j["reason"] = s.reason;
  return write_json(id, "status.json", j);
}

namespace {

// Length of the well-formed UTF-8 character at s[i] (RFC 3629: no overlong forms, surrogates or
// code points above U+10FFFF), 0 when it is not one.
size_t utf8_length(const std::string& s, size_t i) {
  auto at = [&](size_t k) { return i + k < s.size() ? static_cast<unsigned char>(s[i + k]) : 0u; };
  auto cont = [&](size_t k, unsigned lo = 0x80, unsigned hi = 0xbf) { return at(k) >= lo && at(k) <= hi; };
  const unsigned c = at(0);
  if (c < 0x80) return 1;
  if (c >= 0xc2 && c <= 0xdf) return cont(1) ? 2 : 0;
  if (c == 0xe0) return cont(1, 0xa0) && cont(2) ? 3 : 0;
  if ((c >= 0xe1 && c <= 0xec) || c == 0xee || c == 0xef) return cont(1) && cont(2) ? 3 : 0;
  if (c == 0xed) return cont(1, 0x80, 0x9f) && cont(2) ? 3 : 0;
  if (c == 0xf0) return cont(1, 0x90) && cont(2) && cont(3) ? 4 : 0;
  if (c >= 0xf1 && c <= 0xf3) return cont(1) && cont(2) && cont(3) ? 4 : 0;
  if (c == 0xf4) return cont(1, 0x80, 0x8f) && cont(2) && cont(3) ? 4 : 0;
  return 0;
}

// Well-formed UTF-8 only (JSON needs it), control characters dropped, at most 100 bytes (whole
// characters), spaces trimmed.
std::string clean_name(const std::string& in) {
  std::string out;
  for (size_t i = 0; i < in.size();) {
    const size_t n = utf8_length(in, i);
    if (n == 0) {
      ++i;  // a stray byte
      continue;
    }
    const unsigned char u = static_cast<unsigned char>(in[i]);
    if (n > 1 || (u >= 0x20 && u != 0x7f)) out.append(in, i, n);
    i += n;
  }
  if (out.size() > 100) {
    size_t cut = 100;
    while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xc0) == 0x80) --cut;  // not inside a character
    out.resize(cut);
  }
  const size_t b = out.find_first_not_of(' '), e = out.find_last_not_of(' ');
  return b == std::string::npos ? "" : out.substr(b, e - b + 1);
}

}  // namespace

std::string display_name(const std::string& file_name) {
  std::string base = file_name;
  while (!base.empty() && (base.back() == '/' || base.back() == '\\')) base.pop_back();
  const size_t slash = base.find_last_of("/\\");
  if (slash != std::string::npos) base = base.substr(slash + 1);
  const size_t dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base = base.substr(0, dot);
  return clean_name(base);
}

std::string Store::name(const std::string& id) const {
  auto bytes = read_file(id, "name.txt");
  if (!bytes.is_ok() || bytes->size() > 400) return "";
  return clean_name(std::string(bytes->begin(), bytes->end()));
}

Status Store::set_name(const std::string& id, const std::string& name) {
  const std::string clean = clean_name(name);
  return write_file(id, "name.txt", clean.data(), clean.size());
}

std::string Store::source_name(const std::string& id) const {
  for (const char* name : {"source.glb", "source.gltf", "source.obj", "source.zip"})
    if (exists(id, name)) return name;
  return "";
}

Status Store::discard_outputs(const std::string& id) {
  if (!valid_id(id)) return invalid_input("bad model id");
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(model_dir(id), ec)) {
    std::string name = entry.path().filename().string();
    // another request may be writing a file of this model under a temporary name (two uploads of
    // the same bytes at once: the second one's source): removing it made that rename fail with a
    // 500; leftovers are cleaned at the next open()
    if (name == "status.json" || name == "name.txt" || starts_with(name, "source.") || starts_with(name, kTmpPrefix)) continue;
    std::error_code e;
    fs::remove_all(entry.path(), e);
    if (e) return io_error("cannot remove " + entry.path().string() + ": " + e.message());
  }
  if (ec) return io_error("cannot list " + model_dir(id) + ": " + ec.message());
  return Status::ok();
}

Status Store::remove(const std::string& id) {
  if (!valid_id(id)) return invalid_input("bad model id");
  const std::string trash = root_ + "/" + kTmpPrefix + "deleted-" + random_suffix();
  if (::rename(model_dir(id).c_str(), trash.c_str()) != 0) {
    if (errno == ENOENT) return not_found("no model " + id);
    return io_error(os_error("cannot remove", model_dir(id)));
  }
  Status st = fsync_dir(root_ + "/models");
  std::error_code ec;
  fs::remove_all(trash, ec);  // leftovers are removed at the next open()
  return st;
}

std::vector<std::string> Store::list_ready() const {
  std::vector<std::string> ids;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(root_ + "/models", ec)) {
    std::string name = entry.path().filename().string();
    if (valid_id(name) && exists(name, "manifest.json")) ids.push_back(name);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

uint64_t Store::size_bytes() const {
  uint64_t total = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root_, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    std::error_code e;
    if (it->is_regular_file(e)) total += it->file_size(e);
  }
  return total;
}

}  // namespace veneer::server
