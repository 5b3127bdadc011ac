#include "core/mesh_query.h"

#include <algorithm>
#include <numeric>
#include <unordered_map>

namespace veneer::core {
namespace {

struct HalfEdge {
  uint32_t a, b;       // sorted position ids
  uint32_t triangle;
  uint32_t wa, wb;     // wedges at a and at b in this triangle
  bool forward;        // the triangle runs a -> b
};

std::vector<HalfEdge> half_edges(const Mesh& mesh) {
  std::vector<HalfEdge> out;
  out.reserve(mesh.triangles.size() * 3);
  for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    const Tri& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      uint32_t w0 = tri[k], w1 = tri[(k + 1) % 3];
      uint32_t p0 = mesh.wedge_position[w0], p1 = mesh.wedge_position[w1];
      if (p0 == p1) continue;
      if (p0 < p1) out.push_back({p0, p1, t, w0, w1, true});
      else out.push_back({p1, p0, t, w1, w0, false});
    }
  }
  std::sort(out.begin(), out.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.triangle < y.triangle;
  });
  return out;
}

}  // namespace

std::vector<MeshEdge> mesh_edges(const Mesh& mesh) {
  std::vector<HalfEdge> he = half_edges(mesh);
  std::vector<MeshEdge> edges;
  for (size_t i = 0; i < he.size();) {
    size_t j = i;
    while (j < he.size() && he[j].a == he[i].a && he[j].b == he[i].b) ++j;
    MeshEdge e{he[i].a, he[i].b, EdgeKind::kInterior, uint32_t(j - i)};
    if (j - i == 1) {
      e.kind = EdgeKind::kBorder;
    } else if (j - i > 2 || he[i].forward == he[i + 1].forward) {
      e.kind = EdgeKind::kNonManifold;
    } else {
      const HalfEdge &x = he[i], &y = he[i + 1];
      bool same = (x.wa == y.wa || mesh.same_attributes(x.wa, y.wa)) &&
                  (x.wb == y.wb || mesh.same_attributes(x.wb, y.wb)) &&
                  mesh.triangle_material[x.triangle] == mesh.triangle_material[y.triangle];
      e.kind = same ? EdgeKind::kInterior : EdgeKind::kSeam;
    }
    edges.push_back(e);
    i = j;
  }
  return edges;
}

std::vector<bool> seam_vertices(const Mesh& mesh) {
  const uint32_t none = 0xffffffffu;
  std::vector<uint32_t> first_wedge(mesh.positions.size(), none);
  std::vector<uint32_t> first_material(mesh.positions.size(), none);
  std::vector<bool> seam(mesh.positions.size(), false);
  for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    for (uint32_t w : mesh.triangles[t]) {
      uint32_t p = mesh.wedge_position[w];
      if (first_wedge[p] == none) {
        first_wedge[p] = w;
        first_material[p] = mesh.triangle_material[t];
        continue;
      }
      if (first_material[p] != mesh.triangle_material[t]) seam[p] = true;
      if (first_wedge[p] != w && !mesh.same_attributes(first_wedge[p], w)) seam[p] = true;
    }
  }
  return seam;
}

size_t connected_components(const Mesh& mesh, std::vector<uint32_t>* triangle_component) {
  // union-find over positions
  std::vector<uint32_t> parent(mesh.positions.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Tri& t : mesh.triangles) {
    uint32_t r0 = find(mesh.wedge_position[t[0]]);
    for (int k = 1; k < 3; ++k) {
      uint32_t r = find(mesh.wedge_position[t[k]]);
      if (r != r0) parent[r] = r0;
    }
  }
  std::vector<uint32_t> label(mesh.positions.size(), 0xffffffffu);
  uint32_t count = 0;
  if (triangle_component) triangle_component->assign(mesh.triangles.size(), 0);
  for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    uint32_t r = find(mesh.wedge_position[mesh.triangles[t][0]]);
    if (label[r] == 0xffffffffu) label[r] = count++;
    if (triangle_component) (*triangle_component)[t] = label[r];
  }
  return count;
}

MeshCensus census(const Mesh& mesh) {
  MeshCensus c;
  c.triangles = mesh.triangle_count();
  c.positions = mesh.position_count();
  c.wedges = mesh.wedge_count();
  c.uv_sets = mesh.uv_set_count();
  std::vector<bool> seam = seam_vertices(mesh);
  c.seam_vertices = size_t(std::count(seam.begin(), seam.end(), true));
  for (const MeshEdge& e : mesh_edges(mesh)) {
    ++c.edges;
    if (e.kind == EdgeKind::kSeam) ++c.seam_edges;
    if (e.kind == EdgeKind::kBorder) ++c.border_edges;
    if (e.kind == EdgeKind::kNonManifold) ++c.nonmanifold_edges;
  }
  c.components = connected_components(mesh);
  std::vector<char> used(mesh.positions.size(), 0);
  for (const Tri& t : mesh.triangles)
    for (uint32_t w : t) used[mesh.wedge_position[w]] = 1;
  c.unused_positions = size_t(std::count(used.begin(), used.end(), 0));
  return c;
}

}  // namespace veneer::core

namespace veneer::core {

size_t separate_parts_at_nonmanifold_edges(Mesh& m) {
  std::vector<char> marked(m.positions.size(), 0);
  bool any = false;
  for (const MeshEdge& e : mesh_edges(m))
    if (e.kind == EdgeKind::kNonManifold) marked[e.a] = marked[e.b] = 1, any = true;
  if (!any) return 0;
  // the lowest part at a position keeps it; every other part gets a copy
  const uint32_t none = 0xffffffffu;
  std::vector<uint32_t> keeper(m.positions.size(), none);
  for (size_t t = 0; t < m.triangles.size(); ++t)
    for (uint32_t w : m.triangles[t]) {
      uint32_t p = m.wedge_position[w];
      if (marked[p]) keeper[p] = std::min(keeper[p], m.triangle_part[t]);
    }
  std::unordered_map<uint64_t, uint32_t> wedge_copy;  // (wedge << 32 | part) -> new wedge
  auto find = [](std::vector<std::pair<uint64_t, uint32_t>>& v, uint64_t key) -> uint32_t* {
    for (auto& [k, val] : v)
      if (k == key) return &val;
    return nullptr;
  };
  size_t added = 0;
  std::vector<std::vector<std::pair<uint64_t, uint32_t>>> pos_by(m.positions.size());
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    uint32_t part = m.triangle_part[t];
    for (uint32_t& w : m.triangles[t]) {
      uint32_t p = m.wedge_position[w];
      if (!marked[p] || part == keeper[p]) continue;
      auto& local = pos_by[p];
      uint32_t* np = find(local, part);
      if (!np) {
        local.push_back({part, uint32_t(m.positions.size())});
        m.positions.push_back(m.positions[p]);
        ++added;
        np = &local.back().second;
      }
      uint64_t wkey = (uint64_t(w) << 32) | part;
      auto it = wedge_copy.find(wkey);
      uint32_t* nw = it == wedge_copy.end() ? nullptr : &it->second;
      if (!nw) {
        uint32_t id = uint32_t(m.wedge_position.size());
        m.wedge_position.push_back(*np);
        for (auto& set : m.uv) set.push_back(set[w]);
        if (!m.normal.empty()) m.normal.push_back(m.normal[w]);
        if (!m.color.empty()) m.color.push_back(m.color[w]);
        nw = &wedge_copy.emplace(wkey, id).first->second;
      }
      w = *nw;
    }
  }
  return added;
}

}  // namespace veneer::core
