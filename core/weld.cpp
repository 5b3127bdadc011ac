// Welding: coincident positions become one position, identical wedges one wedge.
#include <cmath>
#include <cstring>
#include <unordered_map>
#include <unordered_set>

#include "core/io/import.h"

namespace veneer::core {
namespace {

uint64_t mix(uint64_t h, uint64_t v) {
  // splitmix-style combine; only needs to spread bits for the hash table
  h ^= v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  return h;
}

uint32_t float_bits(float f) {
  if (f == 0.0f) f = 0.0f;  // -0 and +0 are the same point
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

uint64_t wedge_hash(const Mesh& m, uint32_t w, uint32_t position) {
  uint64_t h = position;
  for (const auto& set : m.uv) {
    h = mix(h, float_bits(set[w][0]));
    h = mix(h, float_bits(set[w][1]));
  }
  if (!m.normal.empty())
    for (float f : m.normal[w]) h = mix(h, float_bits(f));
  if (!m.color.empty())
    for (float f : m.color[w]) h = mix(h, float_bits(f));
  return h;
}

}  // namespace

size_t weld(Mesh& mesh, double epsilon) {
  // 1. positions
  std::vector<uint32_t> position_remap(mesh.positions.size());
  std::vector<Vec3> positions;
  {
    struct Key {
      int64_t k[3];
      bool operator==(const Key& o) const { return k[0] == o.k[0] && k[1] == o.k[1] && k[2] == o.k[2]; }
    };
    struct KeyHash {
      size_t operator()(const Key& key) const {
        return size_t(mix(mix(uint64_t(key.k[0]), uint64_t(key.k[1])), uint64_t(key.k[2])));
      }
    };
    std::unordered_map<Key, uint32_t, KeyHash> index;
    index.reserve(mesh.positions.size() * 2);
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
      const Vec3& p = mesh.positions[i];
      Key key;
      for (int c = 0; c < 3; ++c)
        key.k[c] = epsilon > 0 ? int64_t(std::floor(double(p[c]) / epsilon)) : int64_t(float_bits(p[c]));
      auto [it, inserted] = index.emplace(key, uint32_t(positions.size()));
      if (inserted) positions.push_back(p);
      position_remap[i] = it->second;
    }
  }

  // 2. wedges (only those that triangles use), in first-use order
  const uint32_t none = 0xffffffffu;
  std::vector<uint32_t> wedge_remap(mesh.wedge_count(), none);
  Mesh out;
  out.uv.resize(mesh.uv.size());
  std::unordered_multimap<uint64_t, uint32_t> index;
  index.reserve(mesh.wedge_count() * 2);
  auto add_wedge = [&](uint32_t w) -> uint32_t {
    if (wedge_remap[w] != none) return wedge_remap[w];
    uint32_t p = position_remap[mesh.wedge_position[w]];
    uint64_t h = wedge_hash(mesh, w, p);
    auto range = index.equal_range(h);
    for (auto it = range.first; it != range.second; ++it) {
      uint32_t o = it->second;  // index in out
      if (out.wedge_position[o] != p) continue;
      bool same = true;
      for (size_t s = 0; s < mesh.uv.size() && same; ++s)
        same = std::memcmp(&out.uv[s][o], &mesh.uv[s][w], sizeof(Vec2)) == 0;
      if (same && !mesh.normal.empty()) same = std::memcmp(&out.normal[o], &mesh.normal[w], sizeof(Vec3)) == 0;
      if (same && !mesh.color.empty()) same = std::memcmp(&out.color[o], &mesh.color[w], sizeof(Vec4)) == 0;
      if (same) return wedge_remap[w] = o;
    }
    uint32_t o = uint32_t(out.wedge_position.size());
    out.wedge_position.push_back(p);
    for (size_t s = 0; s < mesh.uv.size(); ++s) out.uv[s].push_back(mesh.uv[s][w]);
    if (!mesh.normal.empty()) out.normal.push_back(mesh.normal[w]);
    if (!mesh.color.empty()) out.color.push_back(mesh.color[w]);
    index.emplace(h, o);
    return wedge_remap[w] = o;
  };

  size_t dropped = 0;
  // a triangle on the same three positions, wound the same way, as an earlier one adds nothing
  // visible and made the decimator quadratic (100,000 copies of one triangle took 23 s); the
  // opposite winding (the back of a two-sided card) stays
  struct TriKey {
    uint32_t p[3];
    bool operator==(const TriKey& o) const { return p[0] == o.p[0] && p[1] == o.p[1] && p[2] == o.p[2]; }
  };
  struct TriHash {
    size_t operator()(const TriKey& k) const { return size_t(mix(mix(k.p[0], k.p[1]), k.p[2])); }
  };
  std::unordered_set<TriKey, TriHash> seen;
  seen.reserve(mesh.triangles.size());
  out.triangles.reserve(mesh.triangles.size());
  out.triangle_material.reserve(mesh.triangles.size());
  out.triangle_part.reserve(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Tri& tri = mesh.triangles[t];
    uint32_t p0 = position_remap[mesh.wedge_position[tri[0]]];
    uint32_t p1 = position_remap[mesh.wedge_position[tri[1]]];
    uint32_t p2 = position_remap[mesh.wedge_position[tri[2]]];
    if (p0 == p1 || p1 == p2 || p0 == p2) {
      ++dropped;
      continue;
    }
    // the same rotation for every start corner: the smallest position first
    TriKey key = p0 < p1 && p0 < p2 ? TriKey{{p0, p1, p2}} : p1 < p2 ? TriKey{{p1, p2, p0}} : TriKey{{p2, p0, p1}};
    if (!seen.insert(key).second) {
      ++dropped;
      continue;
    }
    out.triangles.push_back({add_wedge(tri[0]), add_wedge(tri[1]), add_wedge(tri[2])});
    out.triangle_material.push_back(mesh.triangle_material[t]);
    out.triangle_part.push_back(mesh.triangle_part[t]);
  }

  // 3. drop positions no wedge uses, keeping first-use order
  std::vector<uint32_t> pos_remap2(positions.size(), none);
  for (uint32_t& p : out.wedge_position) {
    if (pos_remap2[p] == none) {
      pos_remap2[p] = uint32_t(out.positions.size());
      out.positions.push_back(positions[p]);
    }
    p = pos_remap2[p];
  }
  mesh = std::move(out);
  return dropped;
}

}  // namespace veneer::core
