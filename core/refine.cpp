#include "core/refine.h"

#include <cstring>

namespace veneer::core {
namespace {

constexpr uint32_t kNone = 0xffffffffu;

void set_xyz(RenderMesh& m, uint32_t w, const Vec3& p) { std::memcpy(&m.vertices[size_t(w) * m.stride], p.data(), 12); }

void link(RenderMesh& m, uint32_t w, uint32_t p) {
  m.next_wedge[w] = m.first_wedge[p];
  m.first_wedge[p] = w;
  m.wedge_position[w] = p;
}

void unlink(RenderMesh& m, uint32_t w) {
  uint32_t p = m.wedge_position[w];
  uint32_t* at = &m.first_wedge[p];
  while (*at != w) at = &m.next_wedge[*at];  // lists are short: the wedges of one position
  *at = m.next_wedge[w];
}

void move_position(RenderMesh& m, uint32_t p, const Vec3& value) {
  m.position_values[p] = value;
  for (uint32_t w = m.first_wedge[p]; w != kNone; w = m.next_wedge[w]) set_xyz(m, w, value);
}

// Checks every index split `s` uses against the counts it will see, before anything changes.
bool split_is_valid(const RenderMesh& m, const ProgressiveMesh& pm, const VertexSplit& s) {
  const size_t positions_after = m.positions + 1;
  size_t wedges_after = m.wedge_position.size() + (s.wedges_end - s.wedges_begin);
  size_t tris_after = m.indices.size() / 3 + (s.triangles_end - s.triangles_begin);
  if (s.vertex >= m.positions) return false;
  if (s.wedges_end > pm.new_wedges.size() || s.triangles_end > pm.new_triangles.size() ||
      s.corners_end > pm.moved_corners.size() || s.updates_end > pm.wedge_updates.size() ||
      s.moves_end > pm.wedge_moves.size() || s.wedges_begin > s.wedges_end || s.triangles_begin > s.triangles_end ||
      s.corners_begin > s.corners_end || s.updates_begin > s.updates_end || s.moves_begin > s.moves_end)
    return false;
  const size_t rows = pm.attribute_stride ? pm.attributes.size() / pm.attribute_stride : 0;
  for (uint32_t i = s.wedges_begin; i < s.wedges_end; ++i)
    if (pm.new_wedges[i].position >= positions_after || (pm.attribute_stride && pm.new_wedges[i].attributes >= rows)) return false;
  for (uint32_t i = s.triangles_begin; i < s.triangles_end; ++i)
    for (uint32_t w : pm.new_triangles[i].wedge)
      if (w >= wedges_after) return false;
  for (uint32_t i = s.corners_begin; i < s.corners_end; ++i)
    if (pm.moved_corners[i].corner >= tris_after * 3 || pm.moved_corners[i].wedge >= wedges_after) return false;
  for (uint32_t i = s.updates_begin; i < s.updates_end; ++i)
    if (pm.wedge_updates[i].wedge >= m.wedge_position.size() || (pm.attribute_stride && pm.wedge_updates[i].attributes >= rows))
      return false;
  for (uint32_t i = s.moves_begin; i < s.moves_end; ++i)
    if (pm.wedge_moves[i] >= m.wedge_position.size()) return false;
  return true;
}

}  // namespace

RenderMesh render_base(const ProgressiveMesh& pm) {
  const Mesh& b = pm.base.mesh;
  RenderMesh m;
  m.stride = 3 + pm.attribute_stride;
  m.positions = b.position_count();
  m.position_values = b.positions;
  m.first_wedge.assign(b.position_count(), kNone);
  m.next_wedge.assign(b.wedge_count(), kNone);
  m.wedge_position.assign(b.wedge_count(), 0);
  m.vertices.resize(b.wedge_count() * m.stride);
  for (uint32_t w = 0; w < b.wedge_count(); ++w) {
    float* v = &m.vertices[size_t(w) * m.stride];
    std::memcpy(v, b.positions[b.wedge_position[w]].data(), 12);
    size_t k = 3;
    for (const auto& set : b.uv) {
      v[k++] = set[w][0];
      v[k++] = set[w][1];
    }
    if (b.has_normals())
      for (int q = 0; q < 3; ++q) v[k++] = b.normal[w][q];
    if (b.has_colors())
      for (int q = 0; q < 4; ++q) v[k++] = b.color[w][q];
  }
  // link in reverse so each position's list runs in wedge order
  for (uint32_t w = uint32_t(b.wedge_count()); w-- > 0;) link(m, w, b.wedge_position[w]);
  m.indices.reserve(b.triangle_count() * 3);
  for (const Tri& t : b.triangles) m.indices.insert(m.indices.end(), t.begin(), t.end());
  m.triangle_material = b.triangle_material;
  m.triangle_part = b.triangle_part;
  // room for the full mesh up front, as a client with preallocated GPU buffers has: refining
  // then never reallocates
  const size_t n = pm.splits.size(), positions = b.position_count() + n, wedges = pm.wedges_at(n), faces = pm.faces_at(n);
  m.position_values.reserve(positions);
  m.first_wedge.reserve(positions);
  m.wedge_position.reserve(wedges);
  m.next_wedge.reserve(wedges);
  m.vertices.reserve(wedges * m.stride);
  m.indices.reserve(faces * 3);
  m.triangle_material.reserve(faces);
  m.triangle_part.reserve(faces);
  m.undo.reserve(n);
  m.undo_corners.reserve(pm.moved_corners.size());
  m.undo_attributes.reserve(pm.wedge_updates.size() * pm.attribute_stride);
  return m;
}

Status refine(RenderMesh& m, const ProgressiveMesh& pm, size_t count) {
  if (m.splits_applied + count > pm.splits.size())
    return not_found("only " + std::to_string(pm.splits.size() - m.splits_applied) + " splits left");
  const size_t as = pm.attribute_stride;
  for (size_t n = 0; n < count; ++n) {
    const VertexSplit& s = pm.splits[m.splits_applied];
    if (!split_is_valid(m, pm, s))
      return invalid_input("split " + std::to_string(m.splits_applied) + " names an index out of range");
    m.undo.push_back({m.position_values[s.vertex], uint32_t(m.undo_corners.size()), uint32_t(m.undo_attributes.size())});
    move_position(m, s.vertex, s.vertex_position);
    const uint32_t t = uint32_t(m.positions++);
    m.position_values.push_back(s.new_position);
    m.first_wedge.push_back(kNone);
    for (uint32_t i = s.wedges_begin; i < s.wedges_end; ++i) {
      const NewWedge& nw = pm.new_wedges[i];
      uint32_t w = uint32_t(m.wedge_position.size());
      m.wedge_position.push_back(nw.position);
      m.next_wedge.push_back(kNone);
      link(m, w, nw.position);
      size_t at = m.vertices.size();
      m.vertices.resize(at + m.stride);
      std::memcpy(&m.vertices[at], m.position_values[nw.position].data(), 12);
      if (as) std::memcpy(&m.vertices[at + 3], &pm.attributes[size_t(nw.attributes) * as], as * sizeof(float));
    }
    for (uint32_t i = s.moves_begin; i < s.moves_end; ++i) {
      uint32_t w = pm.wedge_moves[i];
      unlink(m, w);
      link(m, w, t);
      set_xyz(m, w, s.new_position);
    }
    for (uint32_t i = s.updates_begin; i < s.updates_end; ++i) {
      float* v = &m.vertices[size_t(pm.wedge_updates[i].wedge) * m.stride + 3];
      m.undo_attributes.insert(m.undo_attributes.end(), v, v + as);
      std::memcpy(v, &pm.attributes[size_t(pm.wedge_updates[i].attributes) * as], as * sizeof(float));
    }
    for (uint32_t i = s.triangles_begin; i < s.triangles_end; ++i) {
      const NewTriangle& nt = pm.new_triangles[i];
      m.indices.insert(m.indices.end(), nt.wedge, nt.wedge + 3);
      m.triangle_material.push_back(nt.material);
      m.triangle_part.push_back(nt.part);
    }
    for (uint32_t i = s.corners_begin; i < s.corners_end; ++i) {
      const MovedCorner& mc = pm.moved_corners[i];
      m.undo_corners.push_back(m.indices[mc.corner]);
      m.indices[mc.corner] = mc.wedge;
    }
    ++m.splits_applied;
  }
  return Status::ok();
}

void coarsen(RenderMesh& m, const ProgressiveMesh& pm, size_t count) {
  count = std::min(count, m.splits_applied);
  const size_t as = pm.attribute_stride;
  for (size_t n = 0; n < count; ++n) {
    const size_t k = --m.splits_applied;
    const VertexSplit& s = pm.splits[k];
    const RenderMesh::Undo u = m.undo.back();
    m.undo.pop_back();
    for (uint32_t i = s.corners_end; i-- > s.corners_begin;) m.indices[pm.moved_corners[i].corner] = m.undo_corners[u.corners_begin + (i - s.corners_begin)];
    m.undo_corners.resize(u.corners_begin);
    size_t tris = m.indices.size() / 3 - (s.triangles_end - s.triangles_begin);
    m.indices.resize(tris * 3);
    m.triangle_material.resize(tris);
    m.triangle_part.resize(tris);
    for (uint32_t i = s.updates_end; i-- > s.updates_begin;) {
      float* v = &m.vertices[size_t(pm.wedge_updates[i].wedge) * m.stride + 3];
      std::memcpy(v, &m.undo_attributes[u.updates_begin + size_t(i - s.updates_begin) * as], as * sizeof(float));
    }
    m.undo_attributes.resize(u.updates_begin);
    for (uint32_t i = s.moves_end; i-- > s.moves_begin;) {
      uint32_t w = pm.wedge_moves[i];
      unlink(m, w);
      link(m, w, s.vertex);
      set_xyz(m, w, m.position_values[s.vertex]);
    }
    size_t wedges = m.wedge_position.size() - (s.wedges_end - s.wedges_begin);
    for (size_t w = m.wedge_position.size(); w-- > wedges;) unlink(m, uint32_t(w));
    m.wedge_position.resize(wedges);
    m.next_wedge.resize(wedges);
    m.vertices.resize(wedges * m.stride);
    --m.positions;
    m.position_values.pop_back();
    m.first_wedge.pop_back();
    move_position(m, s.vertex, u.vertex_position);
  }
}

Mesh to_mesh(const RenderMesh& m, const ProgressiveMesh& pm) {
  const Mesh& b = pm.base.mesh;
  Mesh out;
  out.positions = m.position_values;
  out.wedge_position = m.wedge_position;
  size_t nw = m.wedge_position.size();
  out.uv.assign(b.uv.size(), std::vector<Vec2>(nw));
  if (b.has_normals()) out.normal.resize(nw);
  if (b.has_colors()) out.color.resize(nw);
  for (size_t w = 0; w < nw; ++w) {
    const float* v = &m.vertices[w * m.stride + 3];
    size_t k = 0;
    for (auto& set : out.uv) {
      set[w] = {v[k], v[k + 1]};
      k += 2;
    }
    if (b.has_normals()) {
      out.normal[w] = {v[k], v[k + 1], v[k + 2]};
      k += 3;
    }
    if (b.has_colors()) out.color[w] = {v[k], v[k + 1], v[k + 2], v[k + 3]};
  }
  for (size_t t = 0; t * 3 < m.indices.size(); ++t) out.triangles.push_back({m.indices[t * 3], m.indices[t * 3 + 1], m.indices[t * 3 + 2]});
  out.triangle_material = m.triangle_material;
  out.triangle_part = m.triangle_part;
  return out;
}

}  // namespace veneer::core
