// GLB / .gltf writer. The JSON is built with nlohmann; tinygltf is not needed to write.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include "core/io/export.h"
#include "core/io/export_internal.h"
#include "core/json_text.h"

namespace veneer::core {
namespace {

using nlohmann::json;

constexpr int kFloat = 5126, kU16 = 5123, kU32 = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

struct Builder {
  json doc;
  std::vector<uint8_t> bin;

  size_t add_view(const void* data, size_t size, int target) {
    while (bin.size() % 4) bin.push_back(0);
    size_t off = bin.size();
    bin.insert(bin.end(), static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + size);
    json v = {{"buffer", 0}, {"byteOffset", off}, {"byteLength", size}};
    if (target) v["target"] = target;
    doc["bufferViews"].push_back(v);
    return doc["bufferViews"].size() - 1;
  }

  size_t add_accessor(json a) {
    doc["accessors"].push_back(std::move(a));
    return doc["accessors"].size() - 1;
  }

  template <size_t N>
  size_t add_float_accessor(const std::vector<std::array<float, N>>& values, const char* type, bool minmax) {
    size_t view = add_view(values.data(), values.size() * sizeof(float) * N, kArrayBuffer);
    json a = {{"bufferView", view}, {"componentType", kFloat}, {"count", values.size()}, {"type", type}};
    if (minmax) {
      std::array<float, N> lo = values[0], hi = values[0];
      for (const auto& v : values)
        for (size_t k = 0; k < N; ++k) {
          lo[k] = std::min(lo[k], v[k]);
          hi[k] = std::max(hi[k], v[k]);
        }
      a["min"] = lo;
      a["max"] = hi;
    }
    return add_accessor(std::move(a));
  }
};

// The triangles of one output primitive, with their wedges renumbered 0..n-1.
struct Group {
  uint32_t part, material;
  std::vector<uint32_t> wedges;    // local -> mesh wedge
  std::vector<uint32_t> indices;   // local
};

std::vector<Group> group_triangles(const Mesh& mesh) {
  std::map<std::pair<uint32_t, uint32_t>, size_t> index;
  std::vector<Group> groups;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    auto key = std::make_pair(mesh.triangle_part[t], mesh.triangle_material[t]);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, groups.size()).first;
      groups.push_back(Group{key.first, key.second, {}, {}});
    }
    groups[it->second].indices.insert(groups[it->second].indices.end(), mesh.triangles[t].begin(), mesh.triangles[t].end());
  }
  std::sort(groups.begin(), groups.end(), [](const Group& a, const Group& b) {
    return a.part != b.part ? a.part < b.part : a.material < b.material;
  });
  std::vector<uint32_t> local(mesh.wedge_count(), 0xffffffffu);
  for (Group& g : groups) {
    for (uint32_t& w : g.indices) {
      if (local[w] == 0xffffffffu) {
        local[w] = uint32_t(g.wedges.size());
        g.wedges.push_back(w);
      }
      w = local[w];
    }
    for (uint32_t w : g.wedges) local[w] = 0xffffffffu;
  }
  return groups;
}

Status validate(const Asset& asset) {
  const Mesh& m = asset.mesh;
  if (m.triangle_material.size() != m.triangles.size() || m.triangle_part.size() != m.triangles.size())
    return invalid_input("per-triangle material/part arrays do not match the triangle count");
  for (const auto& set : m.uv)
    if (set.size() != m.wedge_count()) return invalid_input("a UV set does not match the wedge count");
  if (!m.normal.empty() && m.normal.size() != m.wedge_count()) return invalid_input("normals do not match the wedge count");
  if (!m.color.empty() && m.color.size() != m.wedge_count()) return invalid_input("colours do not match the wedge count");
  for (uint32_t p : m.wedge_position)
    if (p >= m.positions.size()) return invalid_input("a wedge names a position out of range");
  for (const Tri& t : m.triangles)
    for (uint32_t w : t)
      if (w >= m.wedge_count()) return invalid_input("a triangle names a wedge out of range");
  for (uint32_t mat : m.triangle_material)
    if (mat != kNoMaterial && mat >= asset.materials.size()) return invalid_input("a triangle names a material out of range");
  return Status::ok();
}

Status add_draco_primitive(Builder& b, const Mesh& mesh, const Group& g, const ExportOptions& o, json* prim) {
  draco::Mesh dm;
  size_t n = g.wedges.size();
  dm.set_num_points(uint32_t(n));
  json attrs = json::object();
  auto add = [&](draco::GeometryAttribute::Type type, int comps, auto get) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, int8_t(comps), draco::DT_FLOAT32, false, sizeof(float) * comps, 0);
    int id = dm.AddAttribute(ga, true, uint32_t(n));
    draco::PointAttribute* pa = dm.attribute(id);
    float tmp[4];
    for (size_t i = 0; i < n; ++i) {
      get(g.wedges[i], tmp);
      pa->SetAttributeValue(draco::AttributeValueIndex(uint32_t(i)), tmp);
    }
    return id;
  };
  int pos_id = add(draco::GeometryAttribute::POSITION, 3, [&](uint32_t w, float* out) {
    std::memcpy(out, &mesh.positions[mesh.wedge_position[w]], 12);
  });
  std::vector<std::pair<std::string, int>> names = {{"POSITION", pos_id}};
  if (mesh.has_normals())
    names.push_back({"NORMAL", add(draco::GeometryAttribute::NORMAL, 3, [&](uint32_t w, float* out) {
                       std::memcpy(out, &mesh.normal[w], 12);
                     })});
  for (size_t s = 0; s < mesh.uv.size(); ++s)
    names.push_back({"TEXCOORD_" + std::to_string(s), add(draco::GeometryAttribute::TEX_COORD, 2, [&](uint32_t w, float* out) {
                       std::memcpy(out, &mesh.uv[s][w], 8);
                     })});
  if (mesh.has_colors())
    names.push_back({"COLOR_0", add(draco::GeometryAttribute::COLOR, 4, [&](uint32_t w, float* out) {
                       std::memcpy(out, &mesh.color[w], 16);
                     })});
  for (size_t f = 0; f * 3 < g.indices.size(); ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(g.indices[f * 3 + k]);
    dm.AddFace(face);
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, o.draco_position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, o.draco_uv_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, o.draco_normal_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::COLOR, 8);
  enc.SetSpeedOptions(o.draco_speed, o.draco_speed);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer out;
  draco::Status st = enc.EncodeMeshToBuffer(dm, &out);
  if (!st.ok()) return internal_error("Draco encoding failed: " + st.error_msg_string());
  // the accessor counts must be what a decoder produces (edgebreaker may split points)
  draco::DecoderBuffer in;
  in.Init(out.data(), out.size());
  draco::Decoder dec;
  auto decoded = dec.DecodeMeshFromBuffer(&in);
  if (!decoded.ok()) return internal_error("Draco output does not decode: " + decoded.status().error_msg_string());
  size_t points = decoded.value()->num_points();
  size_t view = b.add_view(out.data(), out.size(), 0);
  for (auto& [name, id] : names) {
    const draco::PointAttribute* pa = dm.attribute(id);
    json a = {{"componentType", kFloat}, {"count", points}};
    int comps = pa->num_components();
    a["type"] = comps == 2 ? "VEC2" : comps == 3 ? "VEC3" : "VEC4";
    if (name == "POSITION") {
      std::array<float, 3> lo{}, hi{};
      for (int k = 0; k < 3; ++k) {
        lo[k] = hi[k] = mesh.positions[mesh.wedge_position[g.wedges[0]]][k];
      }
      for (uint32_t w : g.wedges)
        for (int k = 0; k < 3; ++k) {
          lo[k] = std::min(lo[k], mesh.positions[mesh.wedge_position[w]][k]);
          hi[k] = std::max(hi[k], mesh.positions[mesh.wedge_position[w]][k]);
        }
      a["min"] = lo;
      a["max"] = hi;
    }
    (*prim)["attributes"][name] = b.add_accessor(a);
    attrs[name] = pa->unique_id();
  }
  (*prim)["indices"] = b.add_accessor({{"componentType", points < 65536 ? kU16 : kU32}, {"count", g.indices.size()}, {"type", "SCALAR"}});
  (*prim)["extensions"]["KHR_draco_mesh_compression"] = {{"bufferView", view}, {"attributes", attrs}};
  return Status::ok();
}

// Builds the document. With `glb` the images go to the binary chunk, otherwise they are named
// by `image_uris`.
Result<Builder> build(const Asset& asset, const ExportOptions& o, bool glb, const std::vector<std::string>& image_uris) {
  VENEER_RETURN_IF_ERROR(validate(asset));
  const Mesh& mesh = asset.mesh;
  Builder b;
  b.doc = {{"asset", {{"version", "2.0"}, {"generator", "Veneer"}}},
           {"scene", 0},
           {"scenes", json::array({{{"nodes", {0}}}})},
           {"nodes", json::array({{{"mesh", 0}, {"name", "veneer"}}})},
           {"bufferViews", json::array()},
           {"accessors", json::array()}};
  json primitives = json::array();
  for (const Group& g : group_triangles(mesh)) {
    json prim = {{"mode", 4}, {"attributes", json::object()}};
    if (g.material != kNoMaterial) prim["material"] = g.material;
    if (g.part < asset.parts.size() && asset.parts[g.part].extensions.is_object())
      prim["extensions"] = asset.parts[g.part].extensions;
    if (o.draco) {
      VENEER_RETURN_IF_ERROR(add_draco_primitive(b, mesh, g, o, &prim));
    } else {
      std::vector<Vec3> pos(g.wedges.size());
      for (size_t i = 0; i < g.wedges.size(); ++i) pos[i] = mesh.positions[mesh.wedge_position[g.wedges[i]]];
      prim["attributes"]["POSITION"] = b.add_float_accessor(pos, "VEC3", true);
      if (mesh.has_normals()) {
        std::vector<Vec3> n(g.wedges.size());
        for (size_t i = 0; i < g.wedges.size(); ++i) n[i] = mesh.normal[g.wedges[i]];
        prim["attributes"]["NORMAL"] = b.add_float_accessor(n, "VEC3", false);
      }
      for (size_t s = 0; s < mesh.uv.size(); ++s) {
        std::vector<Vec2> t(g.wedges.size());
        for (size_t i = 0; i < g.wedges.size(); ++i) t[i] = mesh.uv[s][g.wedges[i]];
        prim["attributes"]["TEXCOORD_" + std::to_string(s)] = b.add_float_accessor(t, "VEC2", false);
      }
      if (mesh.has_colors()) {
        std::vector<Vec4> c(g.wedges.size());
        for (size_t i = 0; i < g.wedges.size(); ++i) c[i] = mesh.color[g.wedges[i]];
        prim["attributes"]["COLOR_0"] = b.add_float_accessor(c, "VEC4", false);
      }
      size_t view;
      int ct;
      if (g.wedges.size() < 65536) {
        std::vector<uint16_t> idx(g.indices.begin(), g.indices.end());
        view = b.add_view(idx.data(), idx.size() * 2, kElementArrayBuffer);
        ct = kU16;
      } else {
        view = b.add_view(g.indices.data(), g.indices.size() * 4, kElementArrayBuffer);
        ct = kU32;
      }
      prim["indices"] = b.add_accessor({{"bufferView", view}, {"componentType", ct}, {"count", g.indices.size()}, {"type", "SCALAR"}});
    }
    primitives.push_back(std::move(prim));
  }
  b.doc["meshes"] = json::array({{{"primitives", primitives}}});
  if (!asset.materials.empty()) b.doc["materials"] = asset.materials;
  if (!asset.textures.empty()) b.doc["textures"] = asset.textures;
  if (!asset.samplers.empty()) b.doc["samplers"] = asset.samplers;
  if (!asset.images.empty()) {
    json images = json::array();
    for (size_t i = 0; i < asset.images.size(); ++i) {
      const Image& im = asset.images[i];
      json j = json::object();
      if (!im.name.empty()) j["name"] = im.name;
      if (glb) {
        j["bufferView"] = b.add_view(im.bytes.data(), im.bytes.size(), 0);
        j["mimeType"] = im.mime_type.empty() ? "image/png" : im.mime_type;
      } else {
        j["uri"] = image_uris[i];
      }
      images.push_back(j);
    }
    b.doc["images"] = images;
  }
  std::vector<std::string> used = asset.extensions_used, required = asset.extensions_required;
  if (o.draco) {
    used.push_back("KHR_draco_mesh_compression");
    required.push_back("KHR_draco_mesh_compression");
  }
  if (!used.empty()) b.doc["extensionsUsed"] = used;
  if (!required.empty()) b.doc["extensionsRequired"] = required;
  if (asset.root_extensions.is_object() && !asset.root_extensions.empty()) b.doc["extensions"] = asset.root_extensions;
  while (b.bin.size() % 4) b.bin.push_back(0);
  if (!b.bin.empty()) b.doc["buffers"] = json::array({{{"byteLength", b.bin.size()}}});
  if (b.doc["bufferViews"].empty()) b.doc.erase("bufferViews");
  if (b.doc["accessors"].empty()) b.doc.erase("accessors");
  return b;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

}  // namespace

std::vector<std::string> image_file_names(const Asset& asset) {
  std::vector<std::string> names;
  std::set<std::string> taken;
  for (size_t i = 0; i < asset.images.size(); ++i) {
    const Image& im = asset.images[i];
    std::string ext = im.mime_type == "image/jpeg" ? ".jpg" : im.mime_type == "image/webp" ? ".webp" : ".png";
    std::string base = im.uri.substr(im.uri.find_last_of("/\\") + 1);
    // keep only safe characters: the name ends up in a path and a URI
    std::string safe;
    for (char c : base)
      safe += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.') ? c : '_';
    if (safe.empty() || safe[0] == '.') safe = "image" + std::to_string(i) + ext;
    while (taken.count(lower(safe))) safe = std::to_string(i) + "_" + safe;
    taken.insert(lower(safe));
    names.push_back(safe);
  }
  return names;
}

Status write_bytes(const std::string& path, const void* data, size_t size) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return io_error("cannot write " + path);
  bool ok = size == 0 || std::fwrite(data, 1, size, f) == size;
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) return io_error("cannot write " + path);
  return Status::ok();
}

void split_path(const std::string& path, std::string* dir, std::string* stem) {
  size_t slash = path.find_last_of('/');
  *dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  std::string file = slash == std::string::npos ? path : path.substr(slash + 1);
  size_t dot = file.find_last_of('.');
  *stem = dot == std::string::npos ? file : file.substr(0, dot);
}

Result<std::vector<uint8_t>> export_glb(const Asset& asset, const ExportOptions& options) {
  auto built = build(asset, options, true, {});
  if (!built.is_ok()) return built.status();
  Builder& b = *built;
  std::string j = json_text(b.doc);  // OBJ names need not be UTF-8
  while (j.size() % 4) j.push_back(' ');
  size_t total = 12 + 8 + j.size() + (b.bin.empty() ? 0 : 8 + b.bin.size());
  if (total > 0xffffffffu) return too_large("the GLB would be larger than 4 GiB");
  std::vector<uint8_t> out(total);
  uint32_t hdr[5] = {0x46546C67u, 2, uint32_t(total), uint32_t(j.size()), 0x4E4F534Au};
  std::memcpy(out.data(), hdr, 20);
  std::memcpy(out.data() + 20, j.data(), j.size());
  if (!b.bin.empty()) {
    size_t off = 20 + j.size();
    uint32_t bh[2] = {uint32_t(b.bin.size()), 0x004E4942u};
    std::memcpy(out.data() + off, bh, 8);
    std::memcpy(out.data() + off + 8, b.bin.data(), b.bin.size());
  }
  return out;
}

Status export_file(const Asset& asset, const std::string& path, const ExportOptions& options) {
  std::string ext = lower(path.substr(path.find_last_of('.') == std::string::npos ? path.size() : path.find_last_of('.')));
  if (ext == ".glb") {
    auto glb = export_glb(asset, options);
    if (!glb.is_ok()) return glb.status();
    return write_bytes(path, glb->data(), glb->size());
  }
  if (ext == ".obj") return export_obj(asset, path);
  if (ext != ".gltf") return unsupported("unknown output format '" + ext + "' (use .glb, .gltf or .obj)");
  std::string dir, stem;
  split_path(path, &dir, &stem);
  std::vector<std::string> names = image_file_names(asset);
  auto built = build(asset, options, false, names);
  if (!built.is_ok()) return built.status();
  Builder& b = *built;
  if (!b.bin.empty()) b.doc["buffers"][0]["uri"] = stem + ".bin";
  VENEER_RETURN_IF_ERROR(write_bytes(dir + stem + ".bin", b.bin.data(), b.bin.size()));
  for (size_t i = 0; i < asset.images.size(); ++i)
    VENEER_RETURN_IF_ERROR(write_bytes(dir + names[i], asset.images[i].bytes.data(), asset.images[i].bytes.size()));
  std::string j = json_text(b.doc, 2);
  return write_bytes(path, j.data(), j.size());
}

}  // namespace veneer::core
