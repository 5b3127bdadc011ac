#include "core/progressive.h"

#include <algorithm>
#include <cstdio>
#include <set>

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

namespace {

// group_splits' runs: the first split of each, then n. Cut at every level; a run starting at
// split k is at most max(16, k / 8) long, and at most `group`, so that a prefix inside a run
// lacks little of the detail it already has.
std::vector<size_t> run_starts(const ProgressiveMesh& pm, size_t group) {
  const size_t n = pm.splits.size();
  std::vector<size_t> cuts = {0, n};
  for (const Level& l : pm.levels)
    if (l.splits > 0 && l.splits < n) cuts.push_back(l.splits);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  std::vector<size_t> runs;
  for (size_t c = 0; c + 1 < cuts.size(); ++c)
    for (size_t k = cuts[c]; k < cuts[c + 1]; k += std::min(group, std::max<size_t>(16, k / 8))) runs.push_back(k);
  runs.push_back(n);
  return runs;
}

// group_splits' order: the old index of the split placed at each place. Inside each run, among
// the splits whose predecessors (see group_splits) are placed, the one whose vertex has the
// smallest new id at or above the last one's, else the smallest. `pm` must verify.
std::vector<uint32_t> vertex_order(const ProgressiveMesh& pm, const std::vector<size_t>& runs) {
  const size_t n = pm.splits.size();
  const Mesh& B = pm.base.mesh;
  const uint32_t P0 = uint32_t(B.position_count()), T0 = uint32_t(B.triangle_count()), W0 = uint32_t(B.wedge_count());
  const uint32_t NT = uint32_t(pm.new_triangles.size()), NW = uint32_t(pm.new_wedges.size());
  // which split created each new triangle and wedge (old ids)
  std::vector<uint32_t> tri_split(NT), wedge_split(NW);
  for (uint32_t i = 0; i < n; ++i) {
    const VertexSplit& s = pm.splits[i];
    for (uint32_t r = s.triangles_begin; r < s.triangles_end; ++r) tri_split[r] = i;
    for (uint32_t r = s.wedges_begin; r < s.wedges_end; ++r) wedge_split[r] = i;
  }
  // the last split (old index) that wrote each position, corner and wedge
  std::vector<uint32_t> wrote_position(P0 + n, kNone), wrote_corner(3 * size_t(T0 + NT), kNone), wrote_wedge(W0 + NW, kNone);
  std::vector<uint32_t> position_map(P0 + n);  // old id -> new id, as the splits are placed
  for (uint32_t p = 0; p < P0; ++p) position_map[p] = p;
  std::vector<uint32_t> order;
  order.reserve(n);
  std::vector<std::vector<uint32_t>> next;
  std::vector<uint32_t> waiting, before;
  for (size_t r = 0; r + 1 < runs.size(); ++r) {
    const uint32_t a = uint32_t(runs[r]), b = uint32_t(runs[r + 1]);
    next.assign(b - a, {});
    waiting.assign(b - a, 0);
    for (uint32_t i = a; i < b; ++i) {
      const VertexSplit& s = pm.splits[i];
      before.clear();
      auto created = [&](uint32_t j) {  // j created something i names
        if (j != kNone && j >= a && j < i) before.push_back(j);
      };
      auto writes = [&](std::vector<uint32_t>& last, size_t x) {
        if (last[x] != kNone && last[x] >= a) before.push_back(last[x]);
        last[x] = i;
      };
      auto position_creator = [&](uint32_t p) { return p >= P0 ? p - P0 : kNone; };
      auto wedge_creator = [&](uint32_t w) { return w >= W0 && w - W0 < NW ? wedge_split[w - W0] : kNone; };
      created(position_creator(s.vertex));
      writes(wrote_position, s.vertex);
      wrote_position[P0 + i] = i;
      for (uint32_t k = s.wedges_begin; k < s.wedges_end; ++k) {
        created(position_creator(pm.new_wedges[k].position));
        wrote_wedge[W0 + k] = i;
      }
      for (uint32_t k = s.triangles_begin; k < s.triangles_end; ++k) {
        for (uint32_t w : pm.new_triangles[k].wedge) created(wedge_creator(w));
        for (uint32_t c = 0; c < 3; ++c) wrote_corner[3 * size_t(T0 + k) + c] = i;
      }
      for (uint32_t k = s.corners_begin; k < s.corners_end; ++k) {
        const MovedCorner& m = pm.moved_corners[k];
        const uint32_t t = m.corner / 3;
        created(t >= T0 && t - T0 < NT ? tri_split[t - T0] : kNone);
        created(wedge_creator(m.wedge));
        writes(wrote_corner, m.corner);
      }
      for (uint32_t k = s.updates_begin; k < s.updates_end; ++k) {
        created(wedge_creator(pm.wedge_updates[k].wedge));
        writes(wrote_wedge, pm.wedge_updates[k].wedge);
      }
      for (uint32_t k = s.moves_begin; k < s.moves_end; ++k) {
        created(wedge_creator(pm.wedge_moves[k]));
        writes(wrote_wedge, pm.wedge_moves[k]);
      }
      std::sort(before.begin(), before.end());
      before.erase(std::unique(before.begin(), before.end()), before.end());
      for (uint32_t j : before) next[j - a].push_back(i);
      waiting[i - a] = uint32_t(before.size());
    }
    // the ready splits by their vertex's new id: the next one up from the last, else the lowest
    std::set<std::pair<uint32_t, uint32_t>> ready;
    auto make_ready = [&](uint32_t i) { ready.insert({position_map[pm.splits[i].vertex], i}); };
    for (uint32_t i = a; i < b; ++i)
      if (!waiting[i - a]) make_ready(i);
    uint32_t last = 0;
    while (!ready.empty()) {
      auto it = ready.lower_bound({last, 0});
      if (it == ready.end()) it = ready.begin();
      const uint32_t i = it->second;
      last = it->first;
      ready.erase(it);
      position_map[P0 + i] = P0 + uint32_t(order.size());
      order.push_back(i);
      for (uint32_t j : next[i - a])
        if (--waiting[j - a] == 0) make_ready(j);
    }
  }
  return order;
}

}  // namespace

std::vector<size_t> group_splits(ProgressiveMesh& pm, size_t group) {
  const size_t n = pm.splits.size();
  if (group < 2 || n < 2 || !verify_splits(pm).is_ok()) return {};
  const Mesh& B = pm.base.mesh;
  const uint32_t P0 = uint32_t(B.position_count()), T0 = uint32_t(B.triangle_count()), W0 = uint32_t(B.wedge_count());
  const uint32_t NT = uint32_t(pm.new_triangles.size()), NW = uint32_t(pm.new_wedges.size());
  const size_t stride = pm.attribute_stride;

  std::vector<size_t> runs = run_starts(pm, group);
  const std::vector<uint32_t> order = vertex_order(pm, runs);
  if (order.size() != n) return {};  // cannot happen: the dependencies point backwards only
  std::vector<uint32_t> position_map(P0 + n);  // old id -> new id
  for (uint32_t p = 0; p < P0; ++p) position_map[p] = p;
  for (uint32_t k = 0; k < n; ++k) position_map[P0 + order[k]] = P0 + k;

  // the rows in the new order, every id renumbered
  ProgressiveMesh out;
  out.splits.reserve(n);
  out.new_triangles.reserve(NT);
  out.new_wedges.reserve(NW);
  out.moved_corners.reserve(pm.moved_corners.size());
  out.wedge_updates.reserve(pm.wedge_updates.size());
  out.wedge_moves.reserve(pm.wedge_moves.size());
  out.attributes.reserve(pm.attributes.size());
  std::vector<uint32_t> tri_map(T0 + NT), wedge_map(W0 + NW);
  for (uint32_t t = 0; t < T0; ++t) tri_map[t] = t;
  for (uint32_t w = 0; w < W0; ++w) wedge_map[w] = w;
  uint32_t next_tri = T0, next_wedge = W0;
  auto row = [&](uint32_t old) -> uint32_t {
    if (!stride) return 0;
    const uint32_t r = uint32_t(out.attributes.size() / stride);
    out.attributes.insert(out.attributes.end(), pm.attributes.begin() + ptrdiff_t(old * stride),
                          pm.attributes.begin() + ptrdiff_t((old + 1) * stride));
    return r;
  };
  // where each wedge is (new ids), replayed to find every new triangle's corner at s, and how far
  // each new triangle turned
  std::vector<uint32_t> wedge_at(W0 + NW);
  for (uint32_t w = 0; w < W0; ++w) wedge_at[w] = B.wedge_position[w];
  std::vector<uint8_t> turn(T0 + NT, 0);
  struct Turned {
    NewTriangle t;
    uint8_t turn;
    bool regular, t_follows;
  };
  std::vector<Turned> tris;
  size_t run = 0;
  for (size_t k = 0; k < n; ++k) {
    while (runs[run + 1] <= k) ++run;
    const VertexSplit& s = pm.splits[order[k]];
    VertexSplit o = s;
    o.vertex = position_map[s.vertex];
    o.error = pm.splits[runs[run]].error;
    const uint32_t t_id = P0 + uint32_t(k);
    for (uint32_t i = s.wedges_begin; i < s.wedges_end; ++i) wedge_map[W0 + i] = next_wedge++;
    o.wedges_begin = uint32_t(out.new_wedges.size());
    for (uint32_t i = s.wedges_begin; i < s.wedges_end; ++i) {
      out.new_wedges.push_back({position_map[pm.new_wedges[i].position], row(pm.new_wedges[i].attributes)});
      wedge_at[W0 + out.new_wedges.size() - 1] = out.new_wedges.back().position;
    }
    o.wedges_end = uint32_t(out.new_wedges.size());
    // every triangle s-t-x starts at s (the same triangle turned), and of two such triangles the
    // one where t follows s comes first (a split's usual pair: s-t-x, then t-s-y)
    o.triangles_begin = uint32_t(out.new_triangles.size());
    const uint32_t nt = s.triangles_end - s.triangles_begin;
    tris.clear();
    for (uint32_t i = s.triangles_begin; i < s.triangles_end; ++i) {
      Turned x{pm.new_triangles[i], 0, false, false};
      for (uint32_t& w : x.t.wedge) w = wedge_map[w];
      int at_s = -1, n_s = 0, n_t = 0;
      for (int c = 0; c < 3; ++c) {
        const uint32_t p = wedge_at[x.t.wedge[c]];
        if (p == o.vertex) at_s = c, ++n_s;
        n_t += p == t_id;
      }
      if (n_s == 1 && n_t == 1) {
        const NewTriangle was = x.t;
        for (int c = 0; c < 3; ++c) x.t.wedge[c] = was.wedge[(c + at_s) % 3];
        x.turn = uint8_t(at_s);
        x.regular = true;
        x.t_follows = wedge_at[x.t.wedge[1]] == t_id;
      }
      tris.push_back(x);
    }
    const bool swap = nt == 2 && tris[0].regular && tris[1].regular && !tris[0].t_follows && tris[1].t_follows;
    for (uint32_t j = 0; j < nt; ++j) {
      const Turned& x = tris[swap ? 1 - j : j];
      tri_map[T0 + s.triangles_begin + (swap ? 1 - j : j)] = next_tri++;
      turn[T0 + out.new_triangles.size()] = x.turn;
      out.new_triangles.push_back(x.t);
    }
    o.triangles_end = uint32_t(out.new_triangles.size());
    o.corners_begin = uint32_t(out.moved_corners.size());
    for (uint32_t i = s.corners_begin; i < s.corners_end; ++i) {
      const MovedCorner& m = pm.moved_corners[i];
      const uint32_t tri = tri_map[m.corner / 3];
      out.moved_corners.push_back({tri * 3 + (m.corner % 3 + 3 - turn[tri]) % 3, wedge_map[m.wedge]});
    }
    o.corners_end = uint32_t(out.moved_corners.size());
    o.updates_begin = uint32_t(out.wedge_updates.size());
    for (uint32_t i = s.updates_begin; i < s.updates_end; ++i)
      out.wedge_updates.push_back({wedge_map[pm.wedge_updates[i].wedge], row(pm.wedge_updates[i].attributes)});
    o.updates_end = uint32_t(out.wedge_updates.size());
    o.moves_begin = uint32_t(out.wedge_moves.size());
    for (uint32_t i = s.moves_begin; i < s.moves_end; ++i) {
      out.wedge_moves.push_back(wedge_map[pm.wedge_moves[i]]);
      wedge_at[out.wedge_moves.back()] = t_id;
    }
    o.moves_end = uint32_t(out.wedge_moves.size());
    out.splits.push_back(o);
  }
  pm.splits = std::move(out.splits);
  pm.new_triangles = std::move(out.new_triangles);
  pm.new_wedges = std::move(out.new_wedges);
  pm.moved_corners = std::move(out.moved_corners);
  pm.wedge_updates = std::move(out.wedge_updates);
  pm.wedge_moves = std::move(out.wedge_moves);
  pm.attributes = std::move(out.attributes);
  pm.verified_splits = 0;
  (void)verify_splits(pm);  // our own rows: a failure would be a bug, and leaves them to refine()
  for (Level& l : pm.levels) {  // the same meshes; their counts follow the new rows
    l.faces = pm.faces_at(l.splits);
    l.wedges = pm.wedges_at(l.splits);
  }
  runs.erase(runs.begin());
  return runs;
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
