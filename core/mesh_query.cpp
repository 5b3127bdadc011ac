#include "core/mesh_query.h"

#include <algorithm>
#include <numeric>
#include <unordered_map>

namespace veneer::core {
namespace {

struct HalfEdge {
  uint32_t b;          // the higher position id (the lower one is the bucket)
  uint32_t triangle;
  uint32_t wa, wb;     // wedges at a and at b in this triangle
  bool forward;        // the triangle runs a -> b
};

}  // namespace

std::vector<MeshEdge> mesh_edges(const Mesh& mesh) {
  // half-edges bucketed by their lower position (a counting sort, linear), then each small
  // bucket ordered by (b, triangle): the same order a global sort gives, at a fraction of the cost
  const size_t np = mesh.positions.size();
  std::vector<uint32_t> start(np + 1, 0);
  for (const Tri& tri : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      uint32_t p0 = mesh.wedge_position[tri[k]], p1 = mesh.wedge_position[tri[(k + 1) % 3]];
      if (p0 != p1) ++start[std::min(p0, p1) + 1];
    }
  for (size_t i = 0; i < np; ++i) start[i + 1] += start[i];
  std::vector<HalfEdge> he(start[np]);
  {
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (uint32_t t = 0; t < mesh.triangles.size(); ++t) {
      const Tri& tri = mesh.triangles[t];
      for (int k = 0; k < 3; ++k) {
        uint32_t w0 = tri[k], w1 = tri[(k + 1) % 3];
        uint32_t p0 = mesh.wedge_position[w0], p1 = mesh.wedge_position[w1];
        if (p0 == p1) continue;
        if (p0 < p1) he[fill[p0]++] = {p1, t, w0, w1, true};
        else he[fill[p1]++] = {p0, t, w1, w0, false};
      }
    }
  }
  auto before = [](const HalfEdge& x, const HalfEdge& y) { return x.b != y.b ? x.b < y.b : x.triangle < y.triangle; };
  std::vector<MeshEdge> edges;
  edges.reserve(he.size() / 2 + 16);
  for (uint32_t a = 0; a < np; ++a) {
    HalfEdge* first = he.data() + start[a];
    HalfEdge* last = he.data() + start[a + 1];
    if (last - first > 16) {
      std::sort(first, last, before);
    } else {
      for (HalfEdge* i = first + 1; i < last; ++i)
        for (HalfEdge* j = i; j > first && before(*j, *(j - 1)); --j) std::swap(*j, *(j - 1));
    }
    for (HalfEdge* i = first; i < last;) {
      HalfEdge* j = i;
      while (j < last && j->b == i->b) ++j;
      MeshEdge e{a, i->b, EdgeKind::kInterior, uint32_t(j - i)};
      if (j - i == 1) {
        e.kind = EdgeKind::kBorder;
      } else if (j - i > 2 || i[0].forward == i[1].forward) {
        e.kind = EdgeKind::kNonManifold;
      } else {
        const HalfEdge &x = i[0], &y = i[1];
        bool same = (x.wa == y.wa || mesh.same_attributes(x.wa, y.wa)) &&
                    (x.wb == y.wb || mesh.same_attributes(x.wb, y.wb)) &&
                    mesh.triangle_material[x.triangle] == mesh.triangle_material[y.triangle];
        e.kind = same ? EdgeKind::kInterior : EdgeKind::kSeam;
      }
      edges.push_back(e);
      i = j;
    }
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
  // An edge is non-manifold exactly when some triangle direction along it repeats (three
  // triangles on one edge always repeat one), so one walk over each position's triangles,
  // noting the position that follows it in each, finds them without building the edge table.
  const size_t np = m.positions.size();
  std::vector<char> marked(np, 0);
  bool any = false;
  {
    std::vector<uint32_t> start(np + 1, 0);
    for (const Tri& tri : m.triangles)
      for (uint32_t w : tri) ++start[m.wedge_position[w] + 1];
    for (size_t i = 0; i < np; ++i) start[i + 1] += start[i];
    std::vector<uint32_t> next(start[np]);  // per position: the position after it in each triangle
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (const Tri& tri : m.triangles)
      for (int k = 0; k < 3; ++k) {
        uint32_t p = m.wedge_position[tri[k]];
        next[fill[p]++] = m.wedge_position[tri[(k + 1) % 3]];
      }
    std::vector<uint32_t>().swap(fill);
    std::vector<uint32_t> seen(np, 0xffffffffu);  // the last position whose fan named it
    for (uint32_t p = 0; p < np; ++p)
      for (uint32_t i = start[p]; i < start[p + 1]; ++i) {
        uint32_t q = next[i];
        if (q == p) continue;  // degenerate triangle: no edge
        if (seen[q] == p) marked[p] = marked[q] = 1, any = true;
        seen[q] = p;
      }
  }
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
  // ids first, copies after: the arrays then grow once, by exactly what is added, rather than
  // doubling their capacity for a few hundred copies
  std::vector<uint32_t> position_source, wedge_source;  // what each new position / wedge copies
  std::vector<uint32_t> wedge_target;                    // each new wedge's position
  std::vector<std::vector<std::pair<uint64_t, uint32_t>>> pos_by(np);
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    uint32_t part = m.triangle_part[t];
    for (uint32_t& w : m.triangles[t]) {
      uint32_t p = m.wedge_position[w];
      if (!marked[p] || part == keeper[p]) continue;
      auto& local = pos_by[p];
      uint32_t* copy = find(local, part);
      if (!copy) {
        local.push_back({part, uint32_t(np + position_source.size())});
        position_source.push_back(p);
        copy = &local.back().second;
      }
      uint64_t wkey = (uint64_t(w) << 32) | part;
      auto it = wedge_copy.find(wkey);
      if (it == wedge_copy.end()) {
        it = wedge_copy.emplace(wkey, uint32_t(m.wedge_position.size() + wedge_source.size())).first;
        wedge_source.push_back(w);
        wedge_target.push_back(*copy);
      }
      w = it->second;
    }
  }
  const size_t added = position_source.size(), nw = wedge_source.size();
  m.positions.reserve(np + added);
  for (uint32_t p : position_source) m.positions.push_back(m.positions[p]);
  m.wedge_position.reserve(m.wedge_position.size() + nw);
  m.wedge_position.insert(m.wedge_position.end(), wedge_target.begin(), wedge_target.end());
  for (auto& set : m.uv) {
    set.reserve(set.size() + nw);
    for (uint32_t w : wedge_source) set.push_back(set[w]);
  }
  if (!m.normal.empty()) {
    m.normal.reserve(m.normal.size() + nw);
    for (uint32_t w : wedge_source) m.normal.push_back(m.normal[w]);
  }
  if (!m.color.empty()) {
    m.color.reserve(m.color.size() + nw);
    for (uint32_t w : wedge_source) m.color.push_back(m.color[w]);
  }
  return added;
}

}  // namespace veneer::core
