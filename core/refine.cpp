#include "core/refine.h"

#include <cstdint>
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

// The index rule of a split whose rows start where the previous split's ended (the caller checks
// that, and that its row ends are inside the tables): true when the split names a position,
// wedge, corner or attribute row past the counts it sees (p positions, w wedges, t triangles).
// One rule for refine's first pass and for verify_splits().
inline bool names_out_of_range(const VertexSplit& s, const NewWedge* NW, const NewTriangle* NT, const MovedCorner* MC,
                               const WedgeUpdate* WU, const uint32_t* WM, size_t rows, size_t p, size_t w, size_t t) {
  bool bad = (s.wedges_end < s.wedges_begin) | (s.triangles_end < s.triangles_begin) | (s.corners_end < s.corners_begin) |
             (s.updates_end < s.updates_begin) | (s.moves_end < s.moves_begin) | (s.vertex >= p);
  if (bad) return true;
  const size_t w_after = w + (s.wedges_end - s.wedges_begin), corners_after = 3 * (t + (s.triangles_end - s.triangles_begin));
  for (uint32_t i = s.wedges_begin; i < s.wedges_end; ++i) bad |= (NW[i].position > p) | (NW[i].attributes >= rows);
  for (uint32_t i = s.triangles_begin; i < s.triangles_end; ++i)
    bad |= (NT[i].wedge[0] >= w_after) | (NT[i].wedge[1] >= w_after) | (NT[i].wedge[2] >= w_after);
  for (uint32_t i = s.corners_begin; i < s.corners_end; ++i) bad |= (MC[i].corner >= corners_after) | (MC[i].wedge >= w_after);
  for (uint32_t i = s.updates_begin; i < s.updates_end; ++i) bad |= (WU[i].wedge >= w) | (WU[i].attributes >= rows);
  for (uint32_t i = s.moves_begin; i < s.moves_end; ++i) bad |= WM[i] >= w;
  return bad;
}

// Applies splits [m.splits_applied, m.splits_applied + count) while their rows follow each other
// (as every record built by progressive_from or decoded by proto does; a single split always
// qualifies) and, when kChecked, every index a split uses is inside the counts it sees, writing
// through raw pointers into buffers sized once for the whole run. Returns how many it applied: it
// stops before the first split that breaks either rule, and nothing of that split is applied. The
// checks are or-ed together rather than branched on: a valid record is the common case, and one
// predictable branch per split costs less than one per row. kChecked is false only for splits
// this mesh has already applied (and so checked) once. AS is the attribute stride when known at
// compile time (the row copies then become a few moves instead of memcpy calls), -1 otherwise.
// (Software prefetching of the next splits' targets was tried and measured no faster: the loop is
// bound by its instructions and branches as much as by the cache.)
template <int AS, bool kChecked, bool kUndo>
size_t refine_run(RenderMesh& m, const ProgressiveMesh& pm, size_t count) {
  if (count == 0) return 0;
  const VertexSplit* S = pm.splits.data() + m.splits_applied;
  const VertexSplit& a = S[0];
  const VertexSplit& b = S[count - 1];
  if (a.wedges_begin > b.wedges_end || b.wedges_end > pm.new_wedges.size() || a.triangles_begin > b.triangles_end ||
      b.triangles_end > pm.new_triangles.size() || a.corners_begin > b.corners_end || b.corners_end > pm.moved_corners.size() ||
      a.updates_begin > b.updates_end || b.updates_end > pm.wedge_updates.size() || a.moves_begin > b.moves_end ||
      b.moves_end > pm.wedge_moves.size())
    return 0;
  const size_t as = AS >= 0 ? size_t(AS) : pm.attribute_stride, stride = m.stride;
  const size_t W0 = m.wedge_position.size(), T0 = m.indices.size() / 3, P0 = m.positions, U0 = m.splits_applied;
  if (P0 != m.position_values.size() || P0 != m.first_wedge.size() || stride != 3 + as || as != pm.attribute_stride) return 0;
  // kUndo: the log ends at this split and grows with the run; else it holds the run's entries
  if (kUndo ? m.undo.size() != U0 : m.undo.size() < U0 + count) return 0;
  const size_t C0 = kUndo ? m.undo_corners.size() : 0, A0 = kUndo ? m.undo_attributes.size() : 0;
  const size_t nw = b.wedges_end - a.wedges_begin, nt = b.triangles_end - a.triangles_begin,
               nc = b.corners_end - a.corners_begin, nu = b.updates_end - a.updates_begin;
  m.wedge_position.resize(W0 + nw);
  m.next_wedge.resize(W0 + nw);
  m.vertices.resize((W0 + nw) * stride);
  m.indices.resize((T0 + nt) * 3);
  m.triangle_material.resize(T0 + nt);
  m.triangle_part.resize(T0 + nt);
  m.position_values.resize(P0 + count);
  m.first_wedge.resize(P0 + count);
  if (kUndo) {
    m.undo.resize(U0 + count);
    m.undo_corners.resize(C0 + nc);
    m.undo_attributes.resize(A0 + nu * as);
  }

  uint32_t* wp = m.wedge_position.data();
  uint32_t* nx = m.next_wedge.data();
  uint32_t* fw = m.first_wedge.data();
  float* V = m.vertices.data();
  uint32_t* idx = m.indices.data();
  uint32_t* mat = m.triangle_material.data();
  uint32_t* part = m.triangle_part.data();
  Vec3* pv = m.position_values.data();
  RenderMesh::Undo* undo = m.undo.data() + U0;
  uint32_t* undo_c = m.undo_corners.data();
  float* undo_a = m.undo_attributes.data();
  const NewWedge* NW = pm.new_wedges.data();
  const NewTriangle* NT = pm.new_triangles.data();
  const MovedCorner* MC = pm.moved_corners.data();
  const WedgeUpdate* WU = pm.wedge_updates.data();
  const uint32_t* WM = pm.wedge_moves.data();
  const float* attr = pm.attributes.data();
  const size_t rows = as ? pm.attributes.size() / as : SIZE_MAX;  // no rows to name
  const size_t row_bytes = as * sizeof(float);

  size_t w = W0, t = T0, p = P0, c = C0, u = A0, k = 0;
  uint32_t rw = a.wedges_begin, rt = a.triangles_begin, rc = a.corners_begin, ru = a.updates_begin, rm = a.moves_begin;
  for (; k < count; ++k) {
    const VertexSplit& s = S[k];
    bool bad = (s.wedges_begin != rw) | (s.triangles_begin != rt) | (s.corners_begin != rc) | (s.updates_begin != ru) |
               (s.moves_begin != rm);
    if constexpr (kChecked) {
      bad |= (s.wedges_end > b.wedges_end) | (s.triangles_end > b.triangles_end) | (s.corners_end > b.corners_end) |
             (s.updates_end > b.updates_end) | (s.moves_end > b.moves_end);
      if (bad) break;
      bad = names_out_of_range(s, NW, NT, MC, WU, WM, rows, p, w, t);
    }
    if (bad) break;
    if (kUndo) undo[k] = {pv[s.vertex], uint32_t(c), uint32_t(u)};
    pv[s.vertex] = s.vertex_position;
    for (uint32_t x = fw[s.vertex]; x != kNone; x = nx[x]) std::memcpy(V + size_t(x) * stride, s.vertex_position.data(), 12);
    const uint32_t tp = uint32_t(p++);
    pv[tp] = s.new_position;
    fw[tp] = kNone;
    auto put_wedge = [&](uint32_t i) {
      const uint32_t pos = NW[i].position;
      wp[w] = pos;
      nx[w] = fw[pos];
      fw[pos] = uint32_t(w);
      float* v = V + w * stride;
      std::memcpy(v, pv[pos].data(), 12);
      if (as) std::memcpy(v + 3, attr + size_t(NW[i].attributes) * as, row_bytes);
      ++w;
    };
    if (s.wedges_end - rw == 1) {  // the usual split: one wedge at t
      put_wedge(rw);
    } else {
      for (uint32_t i = rw; i < s.wedges_end; ++i) put_wedge(i);
    }
    for (uint32_t i = rm; i < s.moves_end; ++i) {
      unlink(m, WM[i]);
      link(m, WM[i], tp);
      set_xyz(m, WM[i], s.new_position);
    }
    for (uint32_t i = ru; as && i < s.updates_end; ++i, u += as) {  // a mesh without attributes has nothing to update
      float* v = V + size_t(WU[i].wedge) * stride + 3;
      if (kUndo) std::memcpy(undo_a + u, v, row_bytes);
      std::memcpy(v, attr + size_t(WU[i].attributes) * as, row_bytes);
    }
    auto put_triangle = [&](uint32_t i) {
      idx[3 * t] = NT[i].wedge[0];
      idx[3 * t + 1] = NT[i].wedge[1];
      idx[3 * t + 2] = NT[i].wedge[2];
      mat[t] = NT[i].material;
      part[t] = NT[i].part;
      ++t;
    };
    if (s.triangles_end - rt == 2) {  // the usual split (an interior edge): no loop to mispredict
      put_triangle(rt);
      put_triangle(rt + 1);
    } else {
      for (uint32_t i = rt; i < s.triangles_end; ++i) put_triangle(i);
    }
    for (uint32_t i = rc; i < s.corners_end; ++i, ++c) {
      if (kUndo) undo_c[c] = idx[MC[i].corner];
      idx[MC[i].corner] = MC[i].wedge;
    }
    rw = s.wedges_end;
    rt = s.triangles_end;
    rc = s.corners_end;
    ru = s.updates_end;
    rm = s.moves_end;
  }
  m.wedge_position.resize(w);
  m.next_wedge.resize(w);
  m.vertices.resize(w * stride);
  m.indices.resize(t * 3);
  m.triangle_material.resize(t);
  m.triangle_part.resize(t);
  m.position_values.resize(p);
  m.first_wedge.resize(p);
  if (kUndo) {
    m.undo.resize(U0 + k);
    m.undo_corners.resize(c);
    m.undo_attributes.resize(u);
  }
  m.positions = p;
  m.splits_applied += k;
  return k;
}

template <bool kChecked, bool kUndo>
size_t refine_run(RenderMesh& m, const ProgressiveMesh& pm, size_t count) {
  switch (pm.attribute_stride) {  // the usual rows: UVs, + normal, + a second UV set, + colour
    case 0: return refine_run<0, kChecked, kUndo>(m, pm, count);
    case 2: return refine_run<2, kChecked, kUndo>(m, pm, count);
    case 4: return refine_run<4, kChecked, kUndo>(m, pm, count);
    case 5: return refine_run<5, kChecked, kUndo>(m, pm, count);
    case 7: return refine_run<7, kChecked, kUndo>(m, pm, count);
    case 9: return refine_run<9, kChecked, kUndo>(m, pm, count);
    default: return refine_run<-1, kChecked, kUndo>(m, pm, count);
  }
}

// One run: unchecked over the splits this mesh has applied before or the record vouches for,
// checked beyond them; without writing the undo log over the splits whose entries it still
// holds (splits undone by coarsen() and now applied again to the same state).
size_t refine_step(RenderMesh& m, const ProgressiveMesh& pm, size_t count) {
  const size_t k = m.splits_applied;
  if (k < m.undo.size()) return refine_run<false, false>(m, pm, std::min(count, m.undo.size() - k));
  const size_t trusted = std::max(m.checked_splits, std::min(pm.verified_splits, pm.splits.size()));
  if (k < trusted) return refine_run<false, true>(m, pm, std::min(count, trusted - k));
  size_t n = refine_run<true, true>(m, pm, count);
  m.checked_splits = std::max(m.checked_splits, m.splits_applied);
  return n;
}

}  // namespace

RenderMesh render_base(const ProgressiveMesh& pm) {
  const Mesh& b = pm.base.mesh;
  RenderMesh m;
  m.stride = 3 + pm.attribute_stride;
  m.positions = b.position_count();
  m.position_values.assign(b.positions.begin(), b.positions.end());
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
  m.triangle_material.assign(b.triangle_material.begin(), b.triangle_material.end());
  m.triangle_part.assign(b.triangle_part.begin(), b.triangle_part.end());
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

namespace {
// Forgets the undo entries of splits past the ones applied (they describe another record's).
void drop_undone(RenderMesh& m) {
  const size_t k = m.splits_applied;
  if (k >= m.undo.size()) return;
  m.undo_corners.resize(m.undo[k].corners_begin);
  m.undo_attributes.resize(m.undo[k].updates_begin);
  m.undo.resize(k);
}
}  // namespace

Status verify_splits(ProgressiveMesh& pm) {
  const Mesh& b = pm.base.mesh;
  const size_t as = pm.attribute_stride, rows = as ? pm.attributes.size() / as : SIZE_MAX;
  size_t k = std::min(pm.verified_splits, pm.splits.size());
  const VertexSplit* prev = k ? &pm.splits[k - 1] : nullptr;
  for (; k < pm.splits.size(); ++k) {
    const VertexSplit& s = pm.splits[k];
    const bool follows = prev ? (s.wedges_begin == prev->wedges_end) & (s.triangles_begin == prev->triangles_end) &
                                    (s.corners_begin == prev->corners_end) & (s.updates_begin == prev->updates_end) &
                                    (s.moves_begin == prev->moves_end)
                              : (s.wedges_begin | s.triangles_begin | s.corners_begin | s.updates_begin | s.moves_begin) == 0;
    const bool inside = (s.wedges_end <= pm.new_wedges.size()) & (s.triangles_end <= pm.new_triangles.size()) &
                        (s.corners_end <= pm.moved_corners.size()) & (s.updates_end <= pm.wedge_updates.size()) &
                        (s.moves_end <= pm.wedge_moves.size());
    if (!follows || !inside ||
        names_out_of_range(s, pm.new_wedges.data(), pm.new_triangles.data(), pm.moved_corners.data(), pm.wedge_updates.data(),
                           pm.wedge_moves.data(), rows, b.position_count() + k, b.wedge_count() + s.wedges_begin,
                           b.triangle_count() + s.triangles_begin)) {
      pm.verified_splits = k;
      const char* what = !follows ? "'s rows do not follow the previous split's"
                         : !inside ? "'s rows run past the record's tables"
                                   : " names an index out of range";
      return invalid_input("split " + std::to_string(k) + what);
    }
    prev = &s;
  }
  pm.verified_splits = k;
  return Status::ok();
}

Status refine(RenderMesh& m, const ProgressiveMesh& pm, size_t count) {
  if (m.splits_applied + count > pm.splits.size())
    return not_found("only " + std::to_string(pm.splits.size() - m.splits_applied) + " splits left");
  if (m.checked_record != &pm) {  // another record: nothing of it is checked yet
    m.checked_record = &pm;
    m.checked_splits = 0;
    drop_undone(m);  // and the log of splits undone belongs to the old one
  }
  // a split whose rows lie elsewhere in the tables starts a run of its own; one refused even
  // alone names an index out of range
  while (count > 0) {
    size_t n = refine_step(m, pm, count);
    if (n == 0) n = refine_step(m, pm, 1);
    if (n == 0) return invalid_input("split " + std::to_string(m.splits_applied) + " names an index out of range");
    count -= n;
  }
  return Status::ok();
}

void coarsen(RenderMesh& m, const ProgressiveMesh& pm, size_t count) {
  count = std::min(count, m.splits_applied);
  const size_t as = pm.attribute_stride;
  for (size_t n = 0; n < count; ++n) {
    const size_t k = --m.splits_applied;
    const VertexSplit& s = pm.splits[k];
    const RenderMesh::Undo u = m.undo[k];  // kept: refining again replays this split without rewriting it
    for (uint32_t i = s.corners_end; i-- > s.corners_begin;) m.indices[pm.moved_corners[i].corner] = m.undo_corners[u.corners_begin + (i - s.corners_begin)];
    size_t tris = m.indices.size() / 3 - (s.triangles_end - s.triangles_begin);
    m.indices.resize(tris * 3);
    m.triangle_material.resize(tris);
    m.triangle_part.resize(tris);
    for (uint32_t i = s.updates_end; as && i-- > s.updates_begin;) {
      float* v = &m.vertices[size_t(pm.wedge_updates[i].wedge) * m.stride + 3];
      std::memcpy(v, &m.undo_attributes[u.updates_begin + size_t(i - s.updates_begin) * as], as * sizeof(float));
    }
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
  out.positions.assign(m.position_values.begin(), m.position_values.end());
  out.wedge_position.assign(m.wedge_position.begin(), m.wedge_position.end());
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
  out.triangle_material.assign(m.triangle_material.begin(), m.triangle_material.end());
  out.triangle_part.assign(m.triangle_part.begin(), m.triangle_part.end());
  return out;
}

}  // namespace veneer::core
