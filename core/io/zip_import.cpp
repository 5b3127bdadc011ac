// Zip uploads: a glTF or OBJ with its buffers and textures in one archive (stored or deflated
// entries; zlib inflates). The archive is read from memory into a file set that the glTF and OBJ
// importers resolve relative references against; nothing touches the filesystem.
// Refused: entry names that are absolute or contain "..", more than 4096 entries, a total
// decompressed size over ImportOptions::max_bytes or a ratio over 200:1 against the bytes each
// deflate stream really uses (zip bombs, also with padding after the stream), encrypted
// entries, and archives with no model or more than one at the top level of the model search.
#include <zlib.h>

#include <algorithm>
#include <cstring>

#include "core/io/import.h"
#include "core/io/import_internal.h"

namespace veneer::core {
namespace {

// The largest expansion an entry may have over the bytes its deflate stream uses. Models and
// textures compress far less; deflate's own limit is about 1032:1.
constexpr uint64_t kMaxRatio = 200;

uint32_t le16(const uint8_t* p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8; }
uint32_t le32(const uint8_t* p) { return le16(p) | le16(p + 2) << 16; }

bool safe_name(const std::string& n) {
  if (n.empty() || n[0] == '/' || n[0] == '\\' || n.find('\\') != std::string::npos || n.find(':') != std::string::npos)
    return false;
  size_t start = 0;
  while (start <= n.size()) {
    size_t end = n.find('/', start);
    if (end == std::string::npos) end = n.size();
    if (n.compare(start, end - start, "..") == 0) return false;
    start = end + 1;
  }
  return true;
}

std::string lower_ext(const std::string& n) {
  size_t dot = n.find_last_of('.');
  std::string e = dot == std::string::npos ? "" : n.substr(dot + 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

}  // namespace

Result<ZipFiles> read_zip(const std::vector<uint8_t>& zip, uint64_t max_bytes) {
  const size_t n = zip.size();
  if (n < 22) return corrupt("zip archive is truncated");
  // end of central directory: the last 22..65557 bytes
  size_t eocd = std::string::npos;
  for (size_t i = n - 22 + 1; i-- > (n > 65557 ? n - 65557 : 0);)
    if (le32(&zip[i]) == 0x06054b50u) {
      eocd = i;
      break;
    }
  if (eocd == std::string::npos) return corrupt("zip archive has no central directory");
  const uint32_t entries = le16(&zip[eocd + 10]), cd_size = le32(&zip[eocd + 12]), cd_off = le32(&zip[eocd + 16]);
  if (entries > 4096) return too_large("zip archive has more than 4096 entries");
  if (uint64_t(cd_off) + cd_size > eocd) return corrupt("zip central directory is out of range");
  ZipFiles files;
  uint64_t total = 0;
  size_t p = cd_off;
  for (uint32_t e = 0; e < entries; ++e) {
    if (p + 46 > eocd || le32(&zip[p]) != 0x02014b50u) return corrupt("zip central directory entry is invalid");
    const uint32_t flags = le16(&zip[p + 8]), method = le16(&zip[p + 10]), csize = le32(&zip[p + 20]),
                   usize = le32(&zip[p + 24]), name_len = le16(&zip[p + 28]), extra_len = le16(&zip[p + 30]),
                   comment_len = le16(&zip[p + 32]), local = le32(&zip[p + 42]);
    if (p + 46 + name_len > eocd) return corrupt("zip entry name is out of range");
    std::string name(reinterpret_cast<const char*>(&zip[p + 46]), name_len);
    p += 46 + size_t(name_len) + extra_len + comment_len;
    if (!name.empty() && name.back() == '/') continue;  // a directory
    if (!safe_name(name)) return forbidden("zip entry name escapes the archive: " + name);
    if (flags & 1) return unsupported("zip entry is encrypted: " + name);
    if (csize == 0xffffffffu || usize == 0xffffffffu) return unsupported("zip64 archives are not supported");
    total += usize;
    if (total > max_bytes) return too_large("zip archive decompresses to more than the size limit");
    if (usize > kMaxRatio * (uint64_t(csize) + 1) + 4096) return too_large("zip entry has a suspicious compression ratio: " + name);
    if (uint64_t(local) + 30 > n || le32(&zip[local]) != 0x04034b50u) return corrupt("zip local header is invalid: " + name);
    const size_t data = size_t(local) + 30 + le16(&zip[local + 26]) + le16(&zip[local + 28]);
    if (uint64_t(data) + csize > n) return corrupt("zip entry data is truncated: " + name);
    std::vector<uint8_t> out;
    if (method == 0) {
      if (csize != usize) return corrupt("stored zip entry sizes disagree: " + name);
      out.assign(&zip[data], &zip[data] + usize);
    } else if (method == 8) {
      // in steps, against the bytes the stream really used: the declared compressed size may
      // count padding after the stream (a 2.1 MB zip inflated to 2.1 GB past the ratio check)
      z_stream zs{};
      if (inflateInit2(&zs, -15) != Z_OK) return internal_error("zlib inflateInit2 failed");
      zs.next_in = const_cast<Bytef*>(&zip[data]);
      zs.avail_in = csize;
      int r = Z_OK;
      while (r == Z_OK && out.size() < usize) {
        const size_t at = out.size(), step = std::min<size_t>(usize - at, size_t(4) << 20);
        out.resize(at + step);
        zs.next_out = out.data() + at;
        zs.avail_out = uInt(step);
        r = inflate(&zs, Z_NO_FLUSH);
        out.resize(at + step - zs.avail_out);
        const uint64_t used = uint64_t(csize) - zs.avail_in;
        if (out.size() > kMaxRatio * (used + 1) + 4096) {
          inflateEnd(&zs);
          return too_large("zip entry has a suspicious compression ratio: " + name);
        }
      }
      if (r == Z_OK && out.size() == usize) {  // all there: the stream must end here
        uint8_t extra;
        zs.next_out = &extra;
        zs.avail_out = 1;
        r = inflate(&zs, Z_FINISH);
        if (zs.avail_out == 0) r = Z_DATA_ERROR;  // more than the declared size
      }
      inflateEnd(&zs);
      if (r != Z_STREAM_END || out.size() != usize) return corrupt("zip entry does not inflate to its size: " + name);
    } else {
      return unsupported("zip entry uses compression method " + std::to_string(method) + ": " + name);
    }
    files[name] = std::move(out);
  }
  return files;
}

Result<Asset> import_zip(const std::vector<uint8_t>& bytes, const ImportOptions& options) {
  auto files = read_zip(bytes, options.max_bytes);
  if (!files.is_ok()) return files.status();
  // the model: the GLB, glTF or OBJ nearest the archive's root (ties: the one listed first by name)
  std::string main;
  size_t best_depth = ~size_t(0);
  int candidates = 0;
  for (const auto& [name, data] : *files) {
    std::string e = lower_ext(name);
    if (e != "glb" && e != "gltf" && e != "obj") continue;
    if (name.rfind("__MACOSX/", 0) == 0) continue;
    size_t depth = size_t(std::count(name.begin(), name.end(), '/'));
    if (depth < best_depth) best_depth = depth, main = name, candidates = 1;
    else if (depth == best_depth) ++candidates;
  }
  if (main.empty()) return unsupported("zip archive holds no .glb, .gltf or .obj file");
  if (candidates > 1) return invalid_input("zip archive holds several models at the same level; upload one per request");
  ImportOptions o = options;
  o.files = &*files;
  size_t slash = main.find_last_of('/');
  o.base_dir = slash == std::string::npos ? "" : main.substr(0, slash);
  o.allow_external_files = true;  // references resolve inside the archive only
  const std::vector<uint8_t>& model = files->at(main);
  FileFormat f = detect_format(model.data(), model.size(), main);
  if (f == FileFormat::kZip || f == FileFormat::kUnknown) return unsupported("zip entry " + main + " is not a model");
  auto r = import_memory(model, f, o);
  if (!r.is_ok()) return r.status().with_context(main);
  return r;
}

// Resolves a reference against the archive's file set: "dir/../x" is refused, "./" dropped.
const std::vector<uint8_t>* find_zip_file(const ZipFiles& files, const std::string& base_dir, const std::string& ref) {
  std::string path = ref;
  if (!base_dir.empty() && base_dir != "." && path.rfind(base_dir + "/", 0) != 0) path = base_dir + "/" + ref;
  while (path.rfind("./", 0) == 0) path = path.substr(2);
  for (size_t at; (at = path.find("/./")) != std::string::npos;) path.erase(at, 2);
  if (!safe_name(path)) return nullptr;
  auto it = files.find(path);
  return it == files.end() ? nullptr : &it->second;
}

}  // namespace veneer::core
