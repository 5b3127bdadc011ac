#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>

#include "core/io/import_internal.h"

namespace veneer::core {
namespace {

std::string lower_extension(const std::string& name) {
  size_t dot = name.find_last_of('.');
  size_t slash = name.find_last_of("/\\");
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = name.substr(dot + 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

Vec3 face_normal(const Vec3& a, const Vec3& b, const Vec3& c) {
  double u[3], v[3];
  for (int k = 0; k < 3; ++k) {
    u[k] = double(b[k]) - a[k];
    v[k] = double(c[k]) - a[k];
  }
  double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (len == 0) return {0, 0, 1};
  return {float(n[0] / len), float(n[1] / len), float(n[2] / len)};
}

}  // namespace

FileFormat detect_format(const uint8_t* data, size_t size, const std::string& name_hint) {
  if (size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F') return FileFormat::kGlb;
  if (size >= 4 && data[0] == 'P' && data[1] == 'K' && data[2] == 3 && data[3] == 4) return FileFormat::kZip;
  size_t i = 0;
  if (size >= 3 && data[0] == 0xEF && data[1] == 0xBB && data[2] == 0xBF) i = 3;  // UTF-8 BOM
  while (i < size && std::isspace(data[i])) ++i;
  if (i < size && data[i] == '{') return FileFormat::kGltf;
  std::string ext = lower_extension(name_hint);
  if (ext == "obj") return FileFormat::kObj;
  // OBJ has no magic: look for its keywords at the start of a line in the first 4 KB
  std::string head(reinterpret_cast<const char*>(data), std::min<size_t>(size, 4096));
  for (const char* kw : {"v ", "vt ", "vn ", "f ", "o ", "g ", "mtllib ", "usemtl "}) {
    size_t p = head.find(kw);
    if (p != std::string::npos && (p == 0 || head[p - 1] == '\n')) return FileFormat::kObj;
  }
  if (ext == "glb") return FileFormat::kGlb;
  if (ext == "gltf") return FileFormat::kGltf;
  return FileFormat::kUnknown;
}

Status assemble_mesh(std::vector<SourcePrimitive>& prims, const ImportOptions& options, Asset* asset) {
  size_t uv_sets = 0;
  bool any_normals = false, any_colors = false;
  for (auto& p : prims) {
    uv_sets = std::max(uv_sets, p.uv.size());
    any_normals |= !p.normals.empty();
    any_colors |= !p.colors.empty();
  }
  Mesh m;
  m.uv.resize(uv_sets);
  size_t flat_filled = 0;
  for (size_t pi = 0; pi < prims.size(); ++pi) {
    auto& p = prims[pi];
    if (any_normals && p.normals.empty() && !p.indices.empty()) {
      // glTF: a primitive without normals is shaded flat; give every corner its face normal
      SourcePrimitive flat;
      flat.uv.resize(p.uv.size());
      for (size_t i = 0; i + 2 < p.indices.size(); i += 3) {
        Vec3 n = face_normal(p.positions[p.indices[i]], p.positions[p.indices[i + 1]], p.positions[p.indices[i + 2]]);
        for (int k = 0; k < 3; ++k) {
          uint32_t v = p.indices[i + k];
          flat.indices.push_back(uint32_t(flat.positions.size()));
          flat.positions.push_back(p.positions[v]);
          flat.normals.push_back(n);
          for (size_t s = 0; s < p.uv.size(); ++s) flat.uv[s].push_back(p.uv[s][v]);
          if (!p.colors.empty()) flat.colors.push_back(p.colors[v]);
        }
      }
      flat.material = p.material;
      flat.part = p.part;
      p = std::move(flat);
      ++flat_filled;
    }
    uint32_t base = uint32_t(m.positions.size());
    size_t n = p.positions.size();
    m.positions.insert(m.positions.end(), p.positions.begin(), p.positions.end());
    for (size_t i = 0; i < n; ++i) m.wedge_position.push_back(base + uint32_t(i));
    for (size_t s = 0; s < uv_sets; ++s) {
      if (s < p.uv.size()) m.uv[s].insert(m.uv[s].end(), p.uv[s].begin(), p.uv[s].end());
      else m.uv[s].resize(m.uv[s].size() + n, Vec2{0, 0});
    }
    if (any_normals) m.normal.insert(m.normal.end(), p.normals.begin(), p.normals.end());
    if (any_colors) {
      if (p.colors.empty()) m.color.resize(m.color.size() + n, Vec4{1, 1, 1, 1});
      else m.color.insert(m.color.end(), p.colors.begin(), p.colors.end());
    }
    uint32_t part = p.part == 0xffffffffu ? uint32_t(pi) : p.part;
    for (size_t i = 0; i + 2 < p.indices.size(); i += 3) {
      m.triangles.push_back({base + p.indices[i], base + p.indices[i + 1], base + p.indices[i + 2]});
      m.triangle_material.push_back(p.material);
      m.triangle_part.push_back(part);
    }
    p = SourcePrimitive{};  // release memory early
  }
  if (flat_filled) asset->warnings.push_back("computed flat normals for " + std::to_string(flat_filled) + " primitive(s) without NORMAL");
  if (m.triangles.empty()) return invalid_input("the file has no triangles");
  // finite coordinates can still overflow the float range through a node transform (a scale of
  // 1e39): refused here, not left for the build to fail on
  for (const Vec3& p : m.positions)
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      return invalid_input("a position is beyond the float range after its node transforms");
  size_t dropped = weld(m, options.weld_epsilon);
  if (dropped) asset->warnings.push_back("dropped " + std::to_string(dropped) + " degenerate or repeated triangle(s)");
  if (m.triangles.empty()) return invalid_input("the file has no triangles that are not degenerate");
  asset->mesh = std::move(m);
  return Status::ok();
}

Result<Asset> import_memory(const std::vector<uint8_t>& bytes, FileFormat format, const ImportOptions& options) {
  if (bytes.size() > options.max_bytes) return too_large("the file is larger than the size limit");
  if (format == FileFormat::kUnknown) format = detect_format(bytes.data(), bytes.size(), "");
  switch (format) {
    case FileFormat::kGlb: return import_gltf(bytes, true, options);
    case FileFormat::kGltf: return import_gltf(bytes, false, options);
    case FileFormat::kObj: return import_obj(bytes, options);
    case FileFormat::kZip: return import_zip(bytes, options);
    case FileFormat::kUnknown: break;
  }
  if (bytes.empty()) return unsupported("the file is empty");
  return unsupported("not a glTF, GLB, OBJ or zip file");
}

Result<Asset> import_file(const std::string& path, ImportOptions options) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) return not_found("cannot open file").with_context(path);
  std::streamoff size = f.tellg();
  if (size < 0) return io_error("cannot read file").with_context(path);
  if (uint64_t(size) > options.max_bytes) return too_large("the file is larger than the size limit").with_context(path);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  f.seekg(0);
  if (size > 0 && !f.read(reinterpret_cast<char*>(bytes.data()), size)) return io_error("cannot read file").with_context(path);
  if (options.base_dir.empty()) {
    size_t slash = path.find_last_of('/');
    options.base_dir = slash == std::string::npos ? "." : path.substr(0, slash);
  }
  FileFormat format = detect_format(bytes.data(), bytes.size(), path);
  Result<Asset> r = import_memory(bytes, format, options);
  if (!r.is_ok()) return r.status().with_context(path);
  r->source = path;
  return r;
}

}  // namespace veneer::core
