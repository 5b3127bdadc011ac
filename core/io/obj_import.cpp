// Wavefront OBJ (+ MTL) import. Polygons are fan-triangulated; negative indices count back
// from the last vertex; `g`/`o` start a new part; `usemtl` switches material.
//
// note: OBJ's texture v runs bottom-up and glTF's top-down, so v is stored as 1 - v here and
// the OBJ exporter writes 1 - v back.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "core/io/image_info.h"
#include "core/io/import_internal.h"

namespace veneer::core {
namespace {

using nlohmann::json;

struct Line {
  std::string_view keyword;
  std::vector<std::string_view> args;
};

void split_line(std::string_view line, Line* out) {
  out->args.clear();
  out->keyword = {};
  size_t i = 0;
  auto skip = [&] {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
  };
  skip();
  bool first = true;
  while (i < line.size()) {
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    std::string_view tok = line.substr(i, j - i);
    if (first) out->keyword = tok;
    else out->args.push_back(tok);
    first = false;
    i = j;
    skip();
  }
}

bool parse_float(std::string_view s, float* out) {
  std::string tmp(s);
  char* end = nullptr;
  *out = std::strtof(tmp.c_str(), &end);
  return end && *end == '\0' && end != tmp.c_str();
}

bool parse_int(std::string_view s, long* out) {
  if (s.empty()) return false;
  std::string tmp(s);
  char* end = nullptr;
  *out = std::strtol(tmp.c_str(), &end, 10);
  return end && *end == '\0';
}

std::string rest_of(const Line& l) {
  // a texture map's file name is its last argument (options such as -s come first)
  return l.args.empty() ? std::string() : std::string(l.args.back());
}

Result<std::vector<uint8_t>> read_side_file(const std::string& name, const ImportOptions& options) {
  if (options.files) {
    const std::vector<uint8_t>* f = find_zip_file(*options.files, options.base_dir, name);
    if (!f) return not_found("missing file in the archive: " + name);
    return *f;
  }
  if (!options.allow_external_files) return forbidden("external file reference refused: " + name);
  std::string path = name;
  if (!path.empty() && path[0] != '/') path = (options.base_dir.empty() ? "." : options.base_dir) + "/" + name;
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) return not_found("missing file " + path);
  std::streamoff size = f.tellg();
  if (size < 0 || uint64_t(size) > options.max_bytes) return too_large("file too large: " + path);
  std::vector<uint8_t> b(static_cast<size_t>(size));
  f.seekg(0);
  f.read(reinterpret_cast<char*>(b.data()), size);
  return b;
}

struct MaterialBuilder {
  Asset* asset;
  const ImportOptions* options;
  std::map<std::string, int> image_by_file;

  Result<int> texture_for(const std::string& file) {
    auto it = image_by_file.find(file);
    if (it == image_by_file.end()) {
      auto bytes = read_side_file(file, *options);
      if (!bytes.is_ok()) return bytes.status();
      Image im;
      im.uri = file;
      im.name = file.substr(file.find_last_of("/\\") + 1);
      im.bytes = std::move(bytes).value();
      im.mime_type = sniff_image_mime(im.bytes, "image/png");
      asset->images.push_back(std::move(im));
      asset->textures.push_back(json{{"source", int(asset->images.size() - 1)}});
      it = image_by_file.emplace(file, int(asset->textures.size() - 1)).first;
    }
    return it->second;
  }
};

Status parse_mtl(const std::string& text, MaterialBuilder* mb, std::map<std::string, uint32_t>* by_name) {
  std::istringstream in(text);
  std::string raw;
  Line l;
  json* cur = nullptr;
  while (std::getline(in, raw)) {
    split_line(raw, &l);
    if (l.keyword.empty() || l.keyword[0] == '#') continue;
    if (l.keyword == "newmtl") {
      std::string name = l.args.empty() ? "" : std::string(l.args[0]);
      mb->asset->materials.push_back(json{{"name", name},
                                          {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}});
      (*by_name)[name] = uint32_t(mb->asset->materials.size() - 1);
      cur = &mb->asset->materials.back();
      continue;
    }
    if (!cur) continue;
    auto& pbr = (*cur)["pbrMetallicRoughness"];
    if (l.keyword == "Kd" && l.args.size() >= 3) {
      float r, g, b;
      if (parse_float(l.args[0], &r) && parse_float(l.args[1], &g) && parse_float(l.args[2], &b)) {
        float a = pbr.contains("baseColorFactor") ? pbr["baseColorFactor"][3].get<float>() : 1.0f;
        pbr["baseColorFactor"] = {r, g, b, a};
      }
    } else if ((l.keyword == "d" || l.keyword == "Tr") && !l.args.empty()) {
      float d;
      if (parse_float(l.args[0], &d)) {
        if (l.keyword == "Tr") d = 1 - d;
        if (!pbr.contains("baseColorFactor")) pbr["baseColorFactor"] = {1.0, 1.0, 1.0, 1.0};
        pbr["baseColorFactor"][3] = d;
        if (d < 1) (*cur)["alphaMode"] = "BLEND";
      }
    } else if (l.keyword == "map_Kd" || l.keyword == "map_Bump" || l.keyword == "bump" || l.keyword == "norm" ||
               l.keyword == "map_Ke") {
      std::string file = rest_of(l);
      if (file.empty()) continue;
      auto t = mb->texture_for(file);
      if (!t.is_ok()) return t.status();
      if (l.keyword == "map_Kd") pbr["baseColorTexture"] = {{"index", *t}};
      else if (l.keyword == "map_Ke") (*cur)["emissiveTexture"] = {{"index", *t}};
      else (*cur)["normalTexture"] = {{"index", *t}};
    }
  }
  return Status::ok();
}

struct Corner {
  long v, vt, vn;
};

}  // namespace

Result<Asset> import_obj(const std::vector<uint8_t>& bytes, const ImportOptions& options) {
  Asset asset;
  MaterialBuilder mb{&asset, &options, {}};
  std::map<std::string, uint32_t> material_by_name;
  std::vector<Vec3> v;
  std::vector<Vec4> vcolor;
  std::vector<Vec2> vt;
  std::vector<Vec3> vn;

  // (part, material) -> primitive
  std::map<std::pair<uint32_t, uint32_t>, size_t> prim_of;
  std::vector<SourcePrimitive> prims;
  std::vector<std::vector<Corner>> prim_corners;  // resolved later, when all v/vt/vn are known
  // parts are made when their first face arrives, so empty groups leave no trace
  uint32_t part = 0, material = kNoMaterial;
  std::string part_name = "default";
  bool part_dirty = true;
  std::map<std::string, uint32_t> part_by_name;
  bool any_vt = false, any_vn = false;

  std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  size_t line_no = 0, pos = 0;
  Line l;
  std::vector<Corner> face;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    split_line(raw, &l);
    if (l.keyword.empty() || l.keyword[0] == '#') continue;
    auto where = [&] { return "line " + std::to_string(line_no); };
    if (l.keyword == "v") {
      if (l.args.size() < 3) return corrupt(where() + ": a vertex needs three coordinates");
      Vec3 p;
      for (int k = 0; k < 3; ++k)
        if (!parse_float(l.args[k], &p[k])) return corrupt(where() + ": bad number '" + std::string(l.args[k]) + "'");
      for (float f : p)
        if (!std::isfinite(f)) return invalid_input(where() + ": a vertex is NaN or infinite");
      v.push_back(p);
      if (l.args.size() >= 6) {
        Vec4 c{1, 1, 1, 1};
        for (int k = 0; k < 3; ++k) parse_float(l.args[3 + k], &c[k]);
        vcolor.resize(v.size() - 1, Vec4{1, 1, 1, 1});
        vcolor.push_back(c);
      }
    } else if (l.keyword == "vt") {
      if (l.args.empty()) return corrupt(where() + ": a texture coordinate needs a value");
      Vec2 t{0, 0};
      for (size_t k = 0; k < std::min<size_t>(2, l.args.size()); ++k)
        if (!parse_float(l.args[k], &t[k])) return corrupt(where() + ": bad number '" + std::string(l.args[k]) + "'");
      if (!std::isfinite(t[0]) || !std::isfinite(t[1])) return invalid_input(where() + ": a texture coordinate is NaN or infinite");
      t[1] = 1.0f - t[1];
      vt.push_back(t);
    } else if (l.keyword == "vn") {
      if (l.args.size() < 3) return corrupt(where() + ": a normal needs three coordinates");
      Vec3 n;
      for (int k = 0; k < 3; ++k)
        if (!parse_float(l.args[k], &n[k])) return corrupt(where() + ": bad number '" + std::string(l.args[k]) + "'");
      for (float f : n)
        if (!std::isfinite(f)) return invalid_input(where() + ": a normal is NaN or infinite");
      vn.push_back(n);
    } else if (l.keyword == "f") {
      if (l.args.size() < 3) return corrupt(where() + ": a face needs three corners");
      face.clear();
      for (auto a : l.args) {
        Corner c{0, 0, 0};
        size_t s1 = a.find('/');
        std::string_view sv = a.substr(0, s1);
        if (!parse_int(sv, &c.v) || c.v == 0) return corrupt(where() + ": bad face index '" + std::string(a) + "'");
        if (s1 != std::string_view::npos) {
          size_t s2 = a.find('/', s1 + 1);
          std::string_view st = a.substr(s1 + 1, s2 == std::string_view::npos ? std::string_view::npos : s2 - s1 - 1);
          if (!st.empty() && (!parse_int(st, &c.vt) || c.vt == 0)) return corrupt(where() + ": bad texture index '" + std::string(a) + "'");
          if (s2 != std::string_view::npos) {
            std::string_view sn = a.substr(s2 + 1);
            if (!sn.empty() && (!parse_int(sn, &c.vn) || c.vn == 0)) return corrupt(where() + ": bad normal index '" + std::string(a) + "'");
          }
        }
        // resolve negative (relative) indices now; positive ones are checked at the end
        auto resolve = [](long i, size_t n) { return i < 0 ? long(n) + i + 1 : i; };
        c.v = resolve(c.v, v.size());
        c.vt = c.vt ? resolve(c.vt, vt.size()) : 0;
        c.vn = c.vn ? resolve(c.vn, vn.size()) : 0;
        if (c.v <= 0 || c.vt < 0 || c.vn < 0) return corrupt(where() + ": face index out of range");
        any_vt |= c.vt != 0;
        any_vn |= c.vn != 0;
        face.push_back(c);
      }
      if (part_dirty) {
        auto pit = part_by_name.find(part_name);
        if (pit == part_by_name.end()) {
          asset.parts.push_back(Part{part_name, -1, -1, -1, nullptr});
          pit = part_by_name.emplace(part_name, uint32_t(asset.parts.size() - 1)).first;
        }
        part = pit->second;
        part_dirty = false;
      }
      auto key = std::make_pair(part, material);
      auto it = prim_of.find(key);
      if (it == prim_of.end()) {
        it = prim_of.emplace(key, prims.size()).first;
        prims.emplace_back();
        prims.back().material = material;
        prims.back().part = part;
        prim_corners.emplace_back();
      }
      auto& corners = prim_corners[it->second];
      for (size_t i = 2; i < face.size(); ++i) corners.insert(corners.end(), {face[0], face[i - 1], face[i]});
      if (double(corners.size()) * 64 > double(options.max_bytes)) return too_large("the OBJ has more faces than the size limit allows");
    } else if (l.keyword == "g" || l.keyword == "o") {
      std::string name;
      for (auto a : l.args) name += (name.empty() ? "" : " ") + std::string(a);
      part_name = name.empty() ? "default" : name;
      part_dirty = true;
    } else if (l.keyword == "usemtl") {
      std::string name = l.args.empty() ? "" : std::string(l.args[0]);
      auto it = material_by_name.find(name);
      if (it == material_by_name.end()) {
        // a material the MTL does not define (or no MTL): keep its name and identity
        asset.materials.push_back(json{{"name", name}});
        it = material_by_name.emplace(name, uint32_t(asset.materials.size() - 1)).first;
        asset.warnings.push_back("material '" + name + "' is not defined in an MTL file");
      }
      material = it->second;
    } else if (l.keyword == "mtllib") {
      std::string file;
      for (auto a : l.args) file += (file.empty() ? "" : " ") + std::string(a);
      auto mtl = read_side_file(file, options);
      if (!mtl.is_ok()) {
        if (mtl.status().code() == StatusCode::kNotFound) {
          asset.warnings.push_back("MTL file " + file + " not found; materials are untextured");
          continue;
        }
        return mtl.status();
      }
      std::string t(mtl->begin(), mtl->end());
      VENEER_RETURN_IF_ERROR(parse_mtl(t, &mb, &material_by_name));
    }
    // s, l, p and other statements do not affect triangles
  }

  if (!options.obj_texture.empty()) {
    auto t = mb.texture_for(options.obj_texture);
    if (!t.is_ok()) return t.status();
    if (asset.materials.empty()) {
      asset.materials.push_back(json{{"name", "default"}, {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}});
    }
    for (auto& m : asset.materials) m["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", *t}};
    for (auto& p : prims)
      if (p.material == kNoMaterial) p.material = 0;
  }

  for (size_t pi = 0; pi < prims.size(); ++pi) {
    auto& p = prims[pi];
    const auto& corners = prim_corners[pi];
    if (any_vt) p.uv.resize(1);
    for (const Corner& c : corners) {
      if (size_t(c.v) > v.size()) return corrupt("face index " + std::to_string(c.v) + " out of range (" + std::to_string(v.size()) + " vertices)");
      if (size_t(c.vt) > vt.size()) return corrupt("texture index " + std::to_string(c.vt) + " out of range");
      if (size_t(c.vn) > vn.size()) return corrupt("normal index " + std::to_string(c.vn) + " out of range");
      p.indices.push_back(uint32_t(p.positions.size()));
      p.positions.push_back(v[c.v - 1]);
      if (any_vt) p.uv[0].push_back(c.vt ? vt[c.vt - 1] : Vec2{0, 0});
      if (any_vn) p.normals.push_back(c.vn ? vn[c.vn - 1] : Vec3{0, 0, 1});
      if (!vcolor.empty()) p.colors.push_back(size_t(c.v - 1) < vcolor.size() ? vcolor[c.v - 1] : Vec4{1, 1, 1, 1});
    }
  }
  if (!asset.textures.empty()) asset.samplers = json::array();
  VENEER_RETURN_IF_ERROR(assemble_mesh(prims, options, &asset));
  return asset;
}

}  // namespace veneer::core
