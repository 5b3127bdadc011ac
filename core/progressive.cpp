#include "core/progressive.h"

#include <algorithm>
#include <cstdio>

#include "core/refine.h"

namespace veneer::core {
namespace {

constexpr uint32_t kNone = 0xffffffffu;

size_t stride_of(const Mesh& m) { return 2 * m.uv.size() + (m.has_normals() ? 3 : 0) + (m.has_colors() ? 4 : 0); }

void append_attributes(const Mesh& m, uint32_t w, std::vector<float>& out) {
  for (const auto& set : m.uv) {
    out.push_back(set[w][0]);
    out.push_back(set[w][1]);
  }
  if (m.has_normals()) out.insert(out.end(), m.normal[w].begin(), m.normal[w].end());
  if (m.has_colors()) out.insert(out.end(), m.color[w].begin(), m.color[w].end());
}

}  // namespace

size_t ProgressiveMesh::faces_at(size_t k) const {
  k = std::min(k, splits.size());
  return base.mesh.triangle_count() + (k ? splits[k - 1].triangles_end : 0);
}

size_t ProgressiveMesh::wedges_at(size_t k) const {
  k = std::min(k, splits.size());
  return base.mesh.wedge_count() + (k ? splits[k - 1].wedges_end : 0);
}

size_t ProgressiveMesh::splits_for_faces(size_t faces) const {
  size_t lo = 0, hi = splits.size();
  while (lo < hi) {
    size_t mid = (lo + hi) / 2;
    if (faces_at(mid) >= faces) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}

size_t ProgressiveMesh::splits_for_target(size_t faces) const {
  size_t k = splits_for_faces(faces);
  if (k <= splits.size() && faces_at(k) <= faces) return k;
  return k == 0 ? 0 : k - 1;
}

size_t ProgressiveMesh::record_bytes() const {
  return splits.size() * sizeof(VertexSplit) + new_triangles.size() * sizeof(NewTriangle) +
         new_wedges.size() * sizeof(NewWedge) + moved_corners.size() * sizeof(MovedCorner) +
         wedge_updates.size() * sizeof(WedgeUpdate) + wedge_moves.size() * sizeof(uint32_t) +
         attributes.size() * sizeof(float);
}

ProgressiveMesh progressive_from(const Asset& input, const DecimateResult& r) {
  ProgressiveMesh pm;
  if (r.final_mesh.triangles.empty() && !r.asset.mesh.triangles.empty()) {  // decimated without the log
    pm.base = r.asset;
    pm.attribute_stride = stride_of(r.asset.mesh);
    pm.diagonal = bounding_box(input.mesh).diagonal();
    make_levels(pm, {});
    return pm;
  }
  const Mesh& F = r.final_mesh;
  const size_t stride = stride_of(F);
  pm.attribute_stride = stride;
  pm.diagonal = bounding_box(input.mesh).diagonal();

  // base: the alive triangles, positions and wedges in first-use order
  CompactMaps maps;
  Asset& base = pm.base;
  base = without_mesh(input);
  base.mesh = compact(F, &maps);
  const Mesh& B = base.mesh;
  std::vector<uint32_t>& pmap = maps.positions;
  std::vector<uint32_t>& wmap = maps.wedges;
  std::vector<uint32_t>& tmap = maps.triangles;

  // the splits: undo the collapses one by one on a working copy and record the differences
  const size_t n = r.collapses.size();
  std::vector<float> prefix_max(n);
  float running = 0;
  for (size_t j = 0; j < n; ++j) prefix_max[j] = running = std::max(running, r.collapses[j].error);
  pm.base_error = n ? prefix_max[n - 1] : 0;

  Mesh M = F;
  uint32_t next_position = uint32_t(B.positions.size()), next_triangle = uint32_t(B.triangles.size()),
           next_wedge = uint32_t(B.wedge_count());
  uint32_t tri_rows = 0, wedge_rows = 0;
  pm.splits.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const Collapse& c = r.collapses[n - 1 - i];
    undo_collapse(M, r, c);
    VertexSplit s{};
    s.vertex = pmap[c.kept];
    s.vertex_position = c.kept_before;
    s.new_position = M.positions[c.removed];
    s.error = prefix_max[n - 1 - i];
    pmap[c.removed] = next_position++;
    s.wedges_begin = wedge_rows;
    auto ensure = [&](uint32_t w) {
      if (wmap[w] != kNone) return wmap[w];
      wmap[w] = next_wedge++;
      pm.new_wedges.push_back({pmap[M.wedge_position[w]], uint32_t(pm.attributes.size() / std::max<size_t>(stride, 1))});
      if (stride) append_attributes(M, w, pm.attributes);
      else pm.new_wedges.back().attributes = 0;
      ++wedge_rows;
      return wmap[w];
    };
    s.triangles_begin = tri_rows;
    for (uint32_t t : c.removed_triangles) {
      if (t == kNone) continue;
      tmap[t] = next_triangle++;
      NewTriangle nt{{ensure(M.triangles[t][0]), ensure(M.triangles[t][1]), ensure(M.triangles[t][2])},
                     M.triangle_material[t], M.triangle_part[t]};
      pm.new_triangles.push_back(nt);
      ++tri_rows;
    }
    s.triangles_end = tri_rows;
    s.corners_begin = uint32_t(pm.moved_corners.size());
    for (uint32_t j = c.corners_begin; j < c.corners_end; ++j) {
      uint32_t t = r.corner_changes[j].corner / 3, k = r.corner_changes[j].corner % 3;
      if (t == c.removed_triangles[0] || t == c.removed_triangles[1]) continue;
      pm.moved_corners.push_back({tmap[t] * 3 + k, ensure(M.triangles[t][k])});
    }
    s.corners_end = uint32_t(pm.moved_corners.size());
    s.updates_begin = uint32_t(pm.wedge_updates.size());
    for (uint32_t j = c.wedges_begin; j < c.wedges_end; ++j) {
      uint32_t w = r.wedge_changes[j].wedge;
      pm.wedge_updates.push_back({wmap[w], uint32_t(pm.attributes.size() / std::max<size_t>(stride, 1))});
      append_attributes(M, w, pm.attributes);
    }
    s.updates_end = uint32_t(pm.wedge_updates.size());
    s.moves_begin = uint32_t(pm.wedge_moves.size());
    for (uint32_t j = c.moves_begin; j < c.moves_end; ++j) pm.wedge_moves.push_back(wmap[r.wedge_moves[j].wedge]);
    s.moves_end = uint32_t(pm.wedge_moves.size());
    s.wedges_end = wedge_rows;
    pm.splits.push_back(s);
  }
  make_levels(pm, {});
  // our own rows, checked once here so that no render mesh checks them again; a failure would be a
  // bug of ours, and leaves those splits for refine() to refuse
  (void)verify_splits(pm);
  return pm;
}

void make_levels(ProgressiveMesh& pm, const std::vector<size_t>& extra) {
  pm.levels.clear();
  const size_t n = pm.splits.size();
  // one level per split count, the first name given wins: "full" and "base" come first, so a
  // percentage or a requested face count that lands on either does not take its name (a record
  // with no splits has both)
  auto add = [&](const std::string& name, size_t k, bool always = false) {
    for (const Level& l : pm.levels)
      if (l.splits == k && !always) return;
    Level l;
    l.name = name;
    l.splits = k;
    l.faces = pm.faces_at(k);
    l.positions = pm.base.mesh.position_count() + k;
    l.wedges = pm.wedges_at(k);
    l.error = k < n ? pm.splits[k].error : 0.0;  // the next split's error is what is still missing
    pm.levels.push_back(l);
  };
  add("full", n);
  add("base", 0, true);
  const size_t full = pm.faces_at(n), base = pm.faces_at(0);
  for (size_t pct = 50; pct >= 1; pct /= 2) {
    size_t faces = full * pct / 100;
    if (faces <= base) break;
    add(std::to_string(pct) + "%", pm.splits_for_target(faces));
  }
  for (size_t f : extra) add(std::to_string(f), pm.splits_for_target(f));
  std::stable_sort(pm.levels.begin(), pm.levels.end(), [](const Level& a, const Level& b) { return a.splits > b.splits; });
}

Result<ProgressiveMesh> build_progressive(const Asset& input, const ProgressiveOptions& options) {
  DecimateOptions d = options.decimate;
  d.target_faces = options.base_faces;
  d.keep_log = true;
  auto r = decimate(input, d);
  if (!r.is_ok()) return r.status();
  ProgressiveMesh pm = progressive_from(input, *r);
  make_levels(pm, options.extra_levels);
  return pm;
}

Asset level(const ProgressiveMesh& pm, size_t k) {
  RenderMesh rm = render_base(pm);
  Status st = refine(rm, pm, std::min(k, pm.splits.size()));
  (void)st;  // a record built by progressive_from is consistent
  Asset a = pm.base;
  a.mesh = to_mesh(rm, pm);
  return a;
}

}  // namespace veneer::core
