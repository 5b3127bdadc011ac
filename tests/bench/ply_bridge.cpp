// ply_bridge: hands a Veneer asset to MeshLab and takes MeshLab's result back, for the peer
// comparison bench (tests/bench/peer_bench.sh). Not a test and not part of Veneer.
//
//   ply_bridge to-ply   IN OUT.ply [--texture IMAGE]
//   ply_bridge from-ply ORIGINAL IN.ply OUT.glb [--texture IMAGE] [--crease DEG]
//
// Why: Debian's meshlabserver (MeshLab 2020.09) aborts on OBJ input, cannot read glTF, and its
// "Quadric Edge Collapse Decimation (with texture)" wants per-wedge texture coordinates, which a
// PLY carries as the face property `texcoord` (shared/docs/DEPS.md, "Peers").
//
// to-ply writes a binary little-endian PLY that MeshLab reads as a textured mesh:
//   - one vertex per welded position (only the used ones), so UV seams are wedge differences
//     and not mesh borders, exactly as Veneer sees them;
//   - per face: vertex_indices, texcoord (6 floats: the first UV set, v flipped to MeshLab's
//     bottom-left origin), texnumber, and an RGBA face colour;
//   - one `comment TextureFile` per (part, material) group, in order of first use. Each names an
//     image file written beside the PLY: the material's base colour texture, else its first
//     other texture on TEXCOORD_0 (GlamVelvetSofa has only AO + normal maps), else a 2x2 white
//     PNG. texnumber is the group index, so MeshLab shows each group with its own texture and
//     sees material borders as texture-coordinate discontinuities.
//   - The face colour carries the group index too (r + 256 g + 65536 b). MeshLab's decimation
//     never changes a surviving face's colour, so this is what from-ply trusts (texnumber is the
//     fallback when the output has no colour).
// from-ply re-imports ORIGINAL (same importer, so the same group table), reads MeshLab's PLY
// (ascii or binary little-endian; any property order) and rebuilds the asset with ORIGINAL's
// materials, textures, images and parts: positions from the PLY (MeshLab moves vertices to the
// quadric optimum), one wedge per distinct (position, UV, normal). What MeshLab cannot carry:
//   - only one UV set: further sets (SheenChair's TEXCOORD_1 for AO) are filled with a copy of
//     set 0, so those maps are mis-mapped in the result;
//   - no per-wedge normals: normals are recomputed per corner, area-weighted over the faces of
//     the same group around the position whose normal is within --crease degrees (default 60) of
//     the corner's face, so hard furniture edges stay hard (smooth per-vertex normals would wreck
//     the lit score, DEPS.md). Written only when ORIGINAL had normals;
//   - vertex colours are dropped (none of the shared models has any).
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <stb_image_write.h>

#include "core/io/export.h"
#include "core/io/import.h"

namespace {

using namespace veneer;
using nlohmann::json;

struct Groups {
  std::vector<std::pair<uint32_t, uint32_t>> list;  // (part, material)
  std::vector<uint32_t> of_triangle;
};

Groups make_groups(const core::Mesh& m) {
  Groups g;
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> index;
  g.of_triangle.resize(m.triangle_count());
  for (size_t t = 0; t < m.triangle_count(); ++t) {
    auto key = std::make_pair(m.triangle_part[t], m.triangle_material[t]);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, uint32_t(g.list.size())).first;
      g.list.push_back(key);
    }
    g.of_triangle[t] = it->second;
  }
  return g;
}

// The image a group's texture should show in MeshLab, or -1.
int group_image(const core::Asset& a, uint32_t material) {
  if (material == core::kNoMaterial || material >= a.materials.size()) return -1;
  const json& mat = a.materials[material];
  auto image_of = [&](const json& info) -> int {
    if (!info.is_object() || !info.contains("index")) return -1;
    if (info.value("texCoord", 0) != 0) return -1;
    size_t t = info["index"].get<size_t>();
    if (t >= a.textures.size() || !a.textures[t].contains("source")) return -1;
    size_t s = a.textures[t]["source"].get<size_t>();
    return s < a.images.size() ? int(s) : -1;
  };
  std::vector<json> infos;
  if (mat.contains("pbrMetallicRoughness")) {
    const json& pbr = mat["pbrMetallicRoughness"];
    if (pbr.contains("baseColorTexture")) infos.push_back(pbr["baseColorTexture"]);
    if (pbr.contains("metallicRoughnessTexture")) infos.push_back(pbr["metallicRoughnessTexture"]);
  }
  for (const char* k : {"occlusionTexture", "normalTexture", "emissiveTexture"})
    if (mat.contains(k)) infos.push_back(mat[k]);
  for (const json& info : infos) {
    int i = image_of(info);
    if (i >= 0) return i;
  }
  return -1;
}

std::string dir_of(const std::string& p) {
  size_t s = p.find_last_of('/');
  return s == std::string::npos ? std::string(".") : p.substr(0, s);
}
std::string stem_of(const std::string& p) {
  size_t s = p.find_last_of('/');
  std::string f = s == std::string::npos ? p : p.substr(s + 1);
  size_t d = f.find_last_of('.');
  return d == std::string::npos ? f : f.substr(0, d);
}

Result<core::Asset> load(const std::string& path, const std::string& texture) {
  core::ImportOptions io;
  io.obj_texture = texture;
  return core::import_file(path, io);
}

template <typename T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

int to_ply(const std::string& in, const std::string& out, const std::string& texture) {
  auto r = load(in, texture);
  if (!r.is_ok()) {
    std::fprintf(stderr, "ply_bridge: %s\n", r.status().message().c_str());
    return 1;
  }
  const core::Asset& a = *r;
  const core::Mesh& m = a.mesh;
  Groups g = make_groups(m);
  const std::string dir = dir_of(out), stem = stem_of(out);

  // Texture files, one per group (deduplicated by image).
  std::map<int, std::string> written;
  std::vector<std::string> tex_names;
  for (auto [part, mat] : g.list) {
    (void)part;
    int img = group_image(a, mat);
    auto it = written.find(img);
    if (it == written.end()) {
      std::string name;
      if (img < 0) {
        name = stem + "_blank.png";
        const uint8_t white[2 * 2 * 3] = {255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255};
        if (!stbi_write_png((dir + "/" + name).c_str(), 2, 2, 3, white, 6)) {
          std::fprintf(stderr, "ply_bridge: cannot write %s\n", name.c_str());
          return 1;
        }
      } else {
        const core::Image& im = a.images[size_t(img)];
        std::string ext = im.mime_type == "image/jpeg" ? ".jpg" : im.mime_type == "image/png" ? ".png" : ".img";
        name = stem + "_img" + std::to_string(img) + ext;
        std::ofstream f(dir + "/" + name, std::ios::binary);
        f.write(reinterpret_cast<const char*>(im.bytes.data()), std::streamsize(im.bytes.size()));
        if (!f) {
          std::fprintf(stderr, "ply_bridge: cannot write %s\n", name.c_str());
          return 1;
        }
      }
      it = written.emplace(img, name).first;
    }
    tex_names.push_back(it->second);
  }

  // Used positions only.
  std::vector<int32_t> remap(m.position_count(), -1);
  std::vector<uint32_t> used;
  for (const core::Tri& t : m.triangles)
    for (uint32_t w : t) {
      uint32_t p = m.wedge_position[w];
      if (remap[p] < 0) {
        remap[p] = int32_t(used.size());
        used.push_back(p);
      }
    }

  std::string body;
  body.reserve(used.size() * 12 + m.triangle_count() * 45);
  for (uint32_t p : used)
    for (float c : m.positions[p]) put(body, c);
  const bool has_uv = m.uv_set_count() > 0;
  for (size_t t = 0; t < m.triangle_count(); ++t) {
    put<uint8_t>(body, 3);
    for (uint32_t w : m.triangles[t]) put<int32_t>(body, remap[m.wedge_position[w]]);
    put<uint8_t>(body, 6);
    for (uint32_t w : m.triangles[t]) {
      core::Vec2 uv = has_uv ? m.uv[0][w] : core::Vec2{0, 0};
      put<float>(body, uv[0]);
      put<float>(body, 1.0f - uv[1]);
    }
    uint32_t grp = g.of_triangle[t];
    put<int32_t>(body, int32_t(grp));
    put<uint8_t>(body, uint8_t(grp & 255));
    put<uint8_t>(body, uint8_t((grp >> 8) & 255));
    put<uint8_t>(body, uint8_t((grp >> 16) & 255));
    put<uint8_t>(body, 255);
  }

  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\ncomment written by veneer tests/bench/ply_bridge from " << a.source
    << "\n";
  for (const std::string& n : tex_names) h << "comment TextureFile " << n << "\n";
  h << "element vertex " << used.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "element face " << m.triangle_count() << "\nproperty list uchar int vertex_indices\n"
    << "property list uchar float texcoord\nproperty int texnumber\n"
    << "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\nend_header\n";
  std::ofstream f(out, std::ios::binary);
  std::string head = h.str();
  f.write(head.data(), std::streamsize(head.size()));
  f.write(body.data(), std::streamsize(body.size()));
  if (!f) {
    std::fprintf(stderr, "ply_bridge: cannot write %s\n", out.c_str());
    return 1;
  }
  std::printf("{\"tool\":\"ply_bridge\",\"dir\":\"to-ply\",\"faces\":%zu,\"vertices\":%zu,\"groups\":%zu,\"uv_sets\":%zu}\n",
              m.triangle_count(), used.size(), g.list.size(), m.uv_set_count());
  return 0;
}

// ---- PLY reading (enough for MeshLab's output) ----

struct Prop {
  std::string name, type, count_type;  // count_type empty for scalars
};
struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Prop> props;
};

size_t type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

struct Reader {
  const std::string& data;
  size_t pos;
  bool ascii;
  bool ok = true;

  double scalar(const std::string& t) {
    if (ascii) {
      while (pos < data.size() && std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
      size_t end = pos;
      while (end < data.size() && !std::isspace(static_cast<unsigned char>(data[end]))) ++end;
      if (end == pos) {
        ok = false;
        return 0;
      }
      double v = std::strtod(data.substr(pos, end - pos).c_str(), nullptr);
      pos = end;
      return v;
    }
    size_t n = type_size(t);
    if (n == 0 || pos + n > data.size()) {
      ok = false;
      return 0;
    }
    const char* p = data.data() + pos;
    pos += n;
    auto get = [&](auto v) {
      std::memcpy(&v, p, sizeof(v));
      return double(v);
    };
    if (t == "char" || t == "int8") return get(int8_t{});
    if (t == "uchar" || t == "uint8") return get(uint8_t{});
    if (t == "short" || t == "int16") return get(int16_t{});
    if (t == "ushort" || t == "uint16") return get(uint16_t{});
    if (t == "int" || t == "int32") return get(int32_t{});
    if (t == "uint" || t == "uint32") return get(uint32_t{});
    if (t == "float" || t == "float32") return get(float{});
    return get(double{});
  }
};

struct PlyMesh {
  std::vector<core::Vec3> positions;
  std::vector<std::array<int64_t, 3>> faces;
  std::vector<std::array<core::Vec2, 3>> uvs;
  std::vector<int64_t> group;  // -1 when unknown
  bool has_uv = false;
  size_t non_triangles = 0;
};

bool read_ply(const std::string& path, PlyMesh* out, std::string* err) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return *err = "cannot open " + path, false;
  std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  size_t he = data.find("end_header");
  if (data.compare(0, 3, "ply") != 0 || he == std::string::npos) return *err = "not a PLY file", false;
  size_t body = data.find('\n', he);
  if (body == std::string::npos) return *err = "truncated header", false;
  ++body;
  std::istringstream hs(data.substr(0, he));
  std::string line, format;
  std::vector<Element> elems;
  while (std::getline(hs, line)) {
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "format") {
      ls >> format;
    } else if (kw == "element") {
      Element e;
      ls >> e.name >> e.count;
      elems.push_back(e);
    } else if (kw == "property" && !elems.empty()) {
      Prop p;
      std::string t;
      ls >> t;
      if (t == "list") {
        ls >> p.count_type >> p.type >> p.name;
      } else {
        p.type = t;
        ls >> p.name;
      }
      elems.back().props.push_back(p);
    }
  }
  if (format != "ascii" && format != "binary_little_endian")
    return *err = "unsupported PLY format " + format, false;
  Reader rd{data, body, format == "ascii"};
  for (const Element& e : elems) {
    for (size_t i = 0; i < e.count && rd.ok; ++i) {
      core::Vec3 xyz{0, 0, 0};
      std::vector<double> vi, tc;
      double tn = -1;
      int rgb[3] = {-1, -1, -1};
      for (const Prop& p : e.props) {
        if (!p.count_type.empty()) {
          size_t n = size_t(rd.scalar(p.count_type));
          std::vector<double>* dst = p.name == "vertex_indices" || p.name == "vertex_index" ? &vi
                                     : p.name == "texcoord"                                 ? &tc
                                                                                            : nullptr;
          for (size_t k = 0; k < n && rd.ok; ++k) {
            double v = rd.scalar(p.type);
            if (dst) dst->push_back(v);
          }
          continue;
        }
        double v = rd.scalar(p.type);
        if (e.name == "vertex") {
          if (p.name == "x") xyz[0] = float(v);
          if (p.name == "y") xyz[1] = float(v);
          if (p.name == "z") xyz[2] = float(v);
        } else if (e.name == "face") {
          if (p.name == "texnumber") tn = v;
          if (p.name == "red") rgb[0] = int(v);
          if (p.name == "green") rgb[1] = int(v);
          if (p.name == "blue") rgb[2] = int(v);
        }
      }
      if (e.name == "vertex") {
        out->positions.push_back(xyz);
      } else if (e.name == "face") {
        if (vi.size() != 3) {
          ++out->non_triangles;
          continue;
        }
        out->faces.push_back({int64_t(vi[0]), int64_t(vi[1]), int64_t(vi[2])});
        std::array<core::Vec2, 3> uv{};
        if (tc.size() == 6) {
          out->has_uv = true;
          for (int k = 0; k < 3; ++k) uv[k] = {float(tc[2 * k]), 1.0f - float(tc[2 * k + 1])};
        }
        out->uvs.push_back(uv);
        int64_t grp = -1;
        if (rgb[0] >= 0 && rgb[1] >= 0 && rgb[2] >= 0)
          grp = rgb[0] + 256 * rgb[1] + 65536 * rgb[2];
        else if (tn >= 0)
          grp = int64_t(tn);
        out->group.push_back(grp);
      }
    }
  }
  if (!rd.ok) return *err = "truncated PLY body", false;
  return true;
}

int from_ply(const std::string& original, const std::string& in, const std::string& out, const std::string& texture,
             double crease_deg) {
  auto r = load(original, texture);
  if (!r.is_ok()) {
    std::fprintf(stderr, "ply_bridge: %s\n", r.status().message().c_str());
    return 1;
  }
  core::Asset asset = std::move(r).value();
  const Groups g = make_groups(asset.mesh);
  const size_t uv_sets = asset.mesh.uv_set_count();
  const bool normals = asset.mesh.has_normals();

  PlyMesh ply;
  std::string err;
  if (!read_ply(in, &ply, &err)) {
    std::fprintf(stderr, "ply_bridge: %s: %s\n", in.c_str(), err.c_str());
    return 1;
  }
  const size_t np = ply.positions.size();
  std::vector<size_t> keep;
  for (size_t f = 0; f < ply.faces.size(); ++f) {
    const auto& t = ply.faces[f];
    bool in_range = true;
    for (int64_t v : t) in_range = in_range && v >= 0 && size_t(v) < np;
    if (!in_range) {
      std::fprintf(stderr, "ply_bridge: %s: face %zu has a vertex index out of range\n", in.c_str(), f);
      return 1;
    }
    if (ply.group[f] < 0 || size_t(ply.group[f]) >= g.list.size()) {
      std::fprintf(stderr, "ply_bridge: %s: face %zu has no valid group (colour/texnumber %lld)\n", in.c_str(), f,
                   static_cast<long long>(ply.group[f]));
      return 1;
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;  // degenerate
    keep.push_back(f);
  }

  // Area-weighted face normals and the faces around each position.
  std::vector<std::array<double, 3>> fn(ply.faces.size(), {0, 0, 0});
  std::vector<std::vector<size_t>> around(np);
  for (size_t f : keep) {
    const auto& t = ply.faces[f];
    const core::Vec3 &a = ply.positions[size_t(t[0])], &b = ply.positions[size_t(t[1])],
                     &c = ply.positions[size_t(t[2])];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    fn[f] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    for (int64_t p : t) around[size_t(p)].push_back(f);
  }
  auto unit = [](std::array<double, 3> n) {
    double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (l > 0)
      for (double& c : n) c /= l;
    return n;
  };
  const double cos_crease = std::cos(crease_deg * 3.14159265358979323846 / 180.0);

  core::Mesh m;
  m.positions = ply.positions;
  m.uv.assign(uv_sets, {});
  std::map<std::tuple<uint32_t, uint32_t, uint32_t, uint32_t, uint32_t, uint32_t>, uint32_t> wedge_of;
  auto bits = [](float x) {
    uint32_t b;
    std::memcpy(&b, &x, 4);
    return b;
  };
  for (size_t f : keep) {
    core::Tri tri{};
    const uint32_t grp = uint32_t(ply.group[f]);
    const auto nf = unit(fn[f]);
    for (int k = 0; k < 3; ++k) {
      uint32_t p = uint32_t(ply.faces[f][k]);
      core::Vec2 uv = ply.uvs[f][k];
      core::Vec3 n{0, 0, 0};
      if (normals) {
        std::array<double, 3> s{0, 0, 0};
        for (size_t o : around[p]) {
          if (uint32_t(ply.group[o]) != grp) continue;
          auto no = unit(fn[o]);
          if (o != f && no[0] * nf[0] + no[1] * nf[1] + no[2] * nf[2] < cos_crease) continue;
          for (int c = 0; c < 3; ++c) s[c] += fn[o][c];
        }
        s = unit(s);
        if (s[0] == 0 && s[1] == 0 && s[2] == 0) s = {0, 0, 1};
        n = {float(s[0]), float(s[1]), float(s[2])};
      }
      auto key = std::make_tuple(p, bits(uv[0]), bits(uv[1]), bits(n[0]), bits(n[1]), bits(n[2]));
      auto it = wedge_of.find(key);
      if (it == wedge_of.end()) {
        it = wedge_of.emplace(key, uint32_t(m.wedge_position.size())).first;
        m.wedge_position.push_back(p);
        for (auto& set : m.uv) set.push_back(uv);
        if (normals) m.normal.push_back(n);
      }
      tri[k] = it->second;
    }
    m.triangles.push_back(tri);
    m.triangle_part.push_back(g.list[grp].first);
    m.triangle_material.push_back(g.list[grp].second);
  }
  asset.mesh = std::move(m);
  Status st = core::export_file(asset, out);
  if (!st.is_ok()) {
    std::fprintf(stderr, "ply_bridge: %s: %s\n", out.c_str(), st.message().c_str());
    return 1;
  }
  std::printf("{\"tool\":\"ply_bridge\",\"dir\":\"from-ply\",\"faces\":%zu,\"dropped_degenerate\":%zu,"
              "\"non_triangles\":%zu,\"positions\":%zu,\"wedges\":%zu,\"uv_sets\":%zu,\"uv_sets_copied\":%zu,"
              "\"normals\":%s,\"crease_deg\":%g}\n",
              asset.mesh.triangle_count(), ply.faces.size() - keep.size(), ply.non_triangles, np,
              asset.mesh.wedge_count(), uv_sets, uv_sets > 1 ? uv_sets - 1 : 0, normals ? "true" : "false",
              crease_deg);
  return 0;
}

int usage(FILE* f) {
  std::fprintf(f,
               "usage: ply_bridge to-ply IN OUT.ply [--texture IMAGE]\n"
               "       ply_bridge from-ply ORIGINAL IN.ply OUT.glb [--texture IMAGE] [--crease DEG]\n");
  return f == stdout ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> pos;
  std::string texture;
  double crease = 60;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") return usage(stdout);
    if (a == "--texture" && i + 1 < argc) {
      texture = argv[++i];
    } else if (a == "--crease" && i + 1 < argc) {
      crease = std::atof(argv[++i]);
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "ply_bridge: unknown option %s\n", a.c_str());
      return 2;
    } else {
      pos.push_back(a);
    }
  }
  if (pos.size() == 3 && pos[0] == "to-ply") return to_ply(pos[1], pos[2], texture);
  if (pos.size() == 4 && pos[0] == "from-ply") return from_ply(pos[1], pos[2], pos[3], texture, crease);
  return usage(stderr);
}
