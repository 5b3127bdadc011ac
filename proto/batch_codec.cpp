// batch-K.vns: a run of consecutive vertex splits, range-coded (proto/FORMAT.md "Batch").
//
// Both sides keep a Topology (corners per position, quantized values) and read every split in
// the context of the split's vertex s:
//   C  = the corners at s, ascending;
//   L  = candidate wedges: the split's new wedges, then the wedges of C, then the wedges of the
//        other two corners of every triangle of C (each once, in that order).
// A wedge reference is an index into L (6-bit adaptive symbol) with an escape to a raw id, so
// the usual references (the wedge at s, at vl, at vr, a new wedge) cost a few bits; moved
// corners are one adaptive bit per corner of C (in 2.0 modelled by the side of the split the
// corner's triangle falls on, read from the new triangles). Positions are quantized deltas (s's
// move, then t relative to s), attributes residuals against a reference wedge named the same way
// (from 2.0 on the largest normal component against what unit length leaves; from 3.0 on the
// reference row carried to the new place through the affine map of a triangle at s, which
// follows the texture chart).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "core/refine.h"
#include "proto/byte_io.h"
#include "proto/codec_internal.h"

namespace veneer::proto {
namespace internal {
namespace {

constexpr uint32_t kEscape = 63;
// Normal prediction (version 2 on) needs max^2 exact in a double: the browser client computes it so.
constexpr int kMaxPredictedNormalBits = 26;
constexpr size_t kMaxPerSplit = 1u << 16;  // new wedges, triangles, moves, updates, extra corners
constexpr uint32_t kNoPosition = 0xffffffffu;

// A stable sort: by insertion for the handful of entries a fan usually has (no allocation), by
// std::stable_sort past that, so that a vertex of very high valence costs n log n, not n^2.
template <class T, class Less>
void sort_small(std::vector<T>& v, Less less) {
  if (v.size() > 32) {
    std::stable_sort(v.begin(), v.end(), less);
    return;
  }
  for (size_t i = 1; i < v.size(); ++i) {
    const T x = v[i];
    size_t j = i;
    for (; j > 0 && less(x, v[j - 1]); --j) v[j] = v[j - 1];
    v[j] = x;
  }
}

// One split in the form both sides agree on (quantized, moved corners distinct).
struct SplitData {
  uint32_t s = 0;
  std::array<int32_t, 3> qs{}, qt{};
  int32_t error_code = 0;
  std::vector<uint32_t> wedge_pos;
  std::vector<int32_t> wedge_attr;  // stride per new wedge
  std::vector<uint32_t> moves;
  std::vector<uint32_t> update_wedge;
  std::vector<int32_t> update_attr;  // stride per update
  std::vector<std::array<uint32_t, 3>> tris;
  std::vector<uint32_t> tri_material, tri_part;
  std::vector<std::pair<uint32_t, uint32_t>> corners;  // corner -> wedge
  void clear() {
    wedge_pos.clear();
    wedge_attr.clear();
    moves.clear();
    update_wedge.clear();
    update_attr.clear();
    tris.clear();
    tri_material.clear();
    tri_part.clear();
    corners.clear();
  }
};

struct Models {
  UintModel error_delta;
  SintModel dpos_s[3], dpos_t[3];
  uint16_t s_stays = kProbInit;  // version 3: s keeps its place (no move coded)
  uint16_t s_up = kProbInit;     // version 4: s is at or above the previous split's vertex...
  UintModel s_step;              // ...by this much
  UintModel n_wedges, n_tris, n_moves, n_updates, n_extra;
  uint16_t wedge_at_t = kProbInit;
  BitTree<6> attr_ref;
  std::vector<SintModel> attr;
  SintModel normal_predicted;  // version 2: the residual of the predicted normal component
  BitTree<6> tri_ref[3];
  // version 3: a new triangle with one corner at s and one at t ("regular"): which slot has s,
  // whether t follows it, then its wedges at s, t and elsewhere, each from its own list
  uint16_t tri_regular = kProbInit;
  BitTree<2> tri_slot;
  uint16_t tri_orient[3];  // first triangle; later ones after a first that kept (1) or turned (2)
  BitTree<6> tri_sref, tri_tref, tri_xref;
  uint16_t material_same = kProbInit, part_same = kProbInit;
  BitTree<6> move_ref, update_ref, corner_ref;
  uint16_t moved[8];
  uint16_t moved_side[3][8];  // version 2: per predicted side (s, t, unknown) and corner index
  explicit Models(size_t stride) : attr(stride) {
    for (auto& m : moved) m = uint16_t(kProbInit);
    for (auto& side : moved_side)
      for (auto& m : side) m = uint16_t(kProbInit);
    for (auto& m : tri_orient) m = uint16_t(kProbInit);
  }
  // Every probability, in one fixed order: version 3 carries the models from a batch to the
  // next (DecodeState::models), and this is how they are kept in between.
  template <class F>
  void for_each_probability(F&& f) {
    auto tree = [&](auto& t) {
      for (auto& p : t.p) f(p);
    };
    auto uint_model = [&](UintModel& u) {
      tree(u.length);
      for (auto& p : u.second) f(p);
    };
    uint_model(error_delta);
    for (auto& m : dpos_s) uint_model(m.u);
    for (auto& m : dpos_t) uint_model(m.u);
    for (UintModel* u : {&n_wedges, &n_tris, &n_moves, &n_updates, &n_extra}) uint_model(*u);
    f(wedge_at_t);
    tree(attr_ref);
    for (auto& m : attr) uint_model(m.u);
    uint_model(normal_predicted.u);
    for (auto& t : tri_ref) tree(t);
    f(material_same);
    f(part_same);
    tree(move_ref);
    tree(update_ref);
    tree(corner_ref);
    for (auto& p : moved) f(p);
    for (auto& side : moved_side)
      for (auto& p : side) f(p);
    f(s_stays);
    f(tri_regular);
    tree(tri_slot);
    for (auto& p : tri_orient) f(p);
    tree(tri_sref);
    tree(tri_tref);
    tree(tri_xref);
    f(s_up);
    uint_model(s_step);
  }
  void save(std::vector<uint16_t>& out) {
    out.clear();
    for_each_probability([&](uint16_t& p) { out.push_back(p); });
  }
  // False when `in` was saved from models of another shape (another attribute stride).
  bool load(const std::vector<uint16_t>& in) {
    size_t n = 0;
    for_each_probability([&](uint16_t&) { ++n; });
    if (in.size() != n) return false;
    size_t i = 0;
    for_each_probability([&](uint16_t& p) { p = in[i++]; });
    return true;
  }
};

// The context of one split: C and L, with a wedge -> L index lookup.
struct Context {
  std::vector<uint32_t> corners;  // C
  std::vector<uint32_t> cands;    // L
  std::vector<uint32_t> mark, slot;
  uint32_t stamp = 0;

  void build(const Topology& t, uint32_t s, uint32_t first_new, uint32_t new_count) {
    if (++stamp == 0) {
      std::fill(mark.begin(), mark.end(), 0);
      stamp = 1;
    }
    size_t need = size_t(first_new) + new_count;
    if (mark.size() < need) {
      mark.resize(need + need / 2 + 16, 0);
      slot.resize(mark.size(), 0);
    }
    corners.clear();
    for (uint32_t c = t.position_first[s]; c != Topology::kNoCorner; c = t.corner_next[c]) corners.push_back(c);
    sort_small(corners, [](uint32_t a, uint32_t b) { return a < b; });
    cands.clear();
    for (uint32_t j = 0; j < new_count; ++j) add(first_new + j);
    for (uint32_t c : corners) add(t.corner_wedge[c]);
    for (uint32_t c : corners) {
      uint32_t base = c - c % 3;
      add(t.corner_wedge[base + (c % 3 + 1) % 3]);
      add(t.corner_wedge[base + (c % 3 + 2) % 3]);
    }
  }
  void add(uint32_t w) {
    if (mark[w] == stamp) return;
    mark[w] = stamp;
    slot[w] = uint32_t(cands.size());
    cands.push_back(w);
  }
  // L index of w, or -1
  int64_t find(uint32_t w) const { return w < mark.size() && mark[w] == stamp ? int64_t(slot[w]) : -1; }

  // Version 2 (FORMAT.md 4.3, "Fan side"): for each corner of C, which side of the split its
  // triangle falls on, read from the new triangles: 1 when it goes with t (its corner at s will
  // likely name another wedge), 0 when it stays with s, 2 when the new triangles do not say.
  // `position_of(w)` is the position of wedge w (new wedges included); tp is t's id.
  std::vector<uint8_t> side;
  std::vector<uint32_t> next_pos, prev_pos;
  template <class PositionOf>
  void predict_sides(const Topology& t, uint32_t s, uint32_t tp, const std::vector<std::array<uint32_t, 3>>& tris,
                     PositionOf position_of) {
    const size_t n = corners.size();
    side.assign(n, 2);
    next_pos.resize(n);
    prev_pos.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const uint32_t c = corners[i], b = c - c % 3;
      next_pos[i] = t.wedge_position[t.corner_wedge[b + (c % 3 + 1) % 3]];
      prev_pos[i] = t.wedge_position[t.corner_wedge[b + (c % 3 + 2) % 3]];
    }
    uint32_t cut[2];
    size_t seeds[2], ncut = 0;
    for (const auto& tri : tris) {
      uint32_t p[3];
      for (int k = 0; k < 3; ++k) p[k] = position_of(tri[size_t(k)]);
      int is = -1, it = -1;
      for (int k = 0; k < 3; ++k) {
        if (p[k] == s) is = k;
        if (p[k] == tp) it = k;
      }
      if (is < 0 || it < 0 || ncut == 2) return;
      const uint32_t x = p[3 - is - it];
      // (s, t, x) counter-clockwise: t's neighbour across t-x had x -> s before the split;
      // (s, x, t): it had s -> x
      const bool stx = (is + 1) % 3 == it;
      size_t seed = n;
      for (size_t i = 0; i < n && seed == n; ++i)
        if (stx ? prev_pos[i] == x : next_pos[i] == x) seed = i;
      if (seed == n) return;
      cut[ncut] = x;
      seeds[ncut++] = seed;
    }
    if (ncut == 0) return;
    for (size_t i = 0; i < n; ++i) side[i] = 0;
    auto is_cut = [&](uint32_t y) { return y == cut[0] || (ncut == 2 && y == cut[1]); };
    // flood each seed's arc of the fan: across the edges s-y between triangles, up to the cuts
    for (size_t k = 0; k < ncut; ++k) {
      side[seeds[k]] = 1;
      for (int dir = 0; dir < 2; ++dir) {
        size_t i = seeds[k];
        for (size_t steps = 0; steps < n; ++steps) {
          const uint32_t y = dir ? next_pos[i] : prev_pos[i];
          if (is_cut(y)) break;
          size_t j = n;
          for (size_t q = 0; q < n && j == n; ++q)
            if (dir ? prev_pos[q] == y : next_pos[q] == y) j = q;
          if (j == n || side[j] == 1) break;
          side[j] = 1;
          i = j;
        }
      }
    }
  }
};

void encode_ref(RangeEncoder& e, BitTree<6>& model, const Context& cx, uint32_t w, uint32_t n) {
  int64_t i = cx.find(w);
  if (i >= 0 && i < int64_t(kEscape)) {
    model.encode(e, uint32_t(i));
  } else {
    model.encode(e, kEscape);
    encode_uniform(e, w, n);
  }
}

bool decode_ref(RangeDecoder& d, BitTree<6>& model, const Context& cx, uint32_t n, uint32_t& w) {
  uint32_t sym = model.decode(d);
  if (sym == kEscape) return decode_uniform(d, n, w);
  if (sym >= cx.cands.size()) return false;
  w = cx.cands[sym];
  return w < n;
}

int cost(uint32_t z) { return 2 * bit_length(z) + 1; }

// The prediction of t's coordinate from s's coordinate before (old) and after (now) the split.
int32_t predict_t(int32_t old, int32_t now) { return int32_t(2 * int64_t(old) - int64_t(now)); }

// ---- applying a split to the topology (the same code on both sides) ----

void apply(Topology& t, const SplitData& sd) {
  const size_t stride = t.attribute_stride;
  const uint32_t tpos = uint32_t(t.position.size());
  t.position[sd.s] = sd.qs;
  t.position.push_back(sd.qt);
  t.position_first.push_back(Topology::kNoCorner);
  for (size_t j = 0; j < sd.wedge_pos.size(); ++j) {
    t.wedge_position.push_back(sd.wedge_pos[j]);
    t.wedge_attributes.insert(t.wedge_attributes.end(), sd.wedge_attr.begin() + long(j * stride),
                              sd.wedge_attr.begin() + long((j + 1) * stride));
  }
  for (uint32_t w : sd.moves) {
    uint32_t from = t.wedge_position[w];
    if (from == tpos) continue;
    for (uint32_t c = t.position_first[from]; c != Topology::kNoCorner;) {
      const uint32_t next = t.corner_next[c];
      if (t.corner_wedge[c] == w) {
        t.unlink_corner(c, from);
        t.link_corner(c, tpos);
      }
      c = next;
    }
    t.wedge_position[w] = tpos;
  }
  for (size_t u = 0; u < sd.update_wedge.size(); ++u)
    std::copy(sd.update_attr.begin() + long(u * stride), sd.update_attr.begin() + long((u + 1) * stride),
              t.wedge_attributes.begin() + long(size_t(sd.update_wedge[u]) * stride));
  const size_t corners = t.corner_wedge.size() + 3 * sd.tris.size();
  t.corner_next.resize(corners);
  t.corner_prev.resize(corners);
  for (size_t i = 0; i < sd.tris.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      uint32_t c = uint32_t(t.corner_wedge.size());
      t.corner_wedge.push_back(sd.tris[i][size_t(k)]);
      t.link_corner(c, t.wedge_position[sd.tris[i][size_t(k)]]);
    }
    t.triangle_material.push_back(sd.tri_material[i]);
    t.triangle_part.push_back(sd.tri_part[i]);
  }
  for (const auto& [c, w] : sd.corners) {
    uint32_t from = t.wedge_position[t.corner_wedge[c]], to = t.wedge_position[w];
    if (from != to) {
      t.unlink_corner(c, from);
      t.link_corner(c, to);
    }
    t.corner_wedge[c] = w;
  }
  t.error_code = sd.error_code;
}

// ---- record -> SplitData ----

void from_record(const core::ProgressiveMesh& pm, const Quantization& q, const Topology& t, size_t i, SplitData& sd) {
  const core::VertexSplit& s = pm.splits[i];
  const size_t stride = t.attribute_stride;
  sd.clear();
  sd.s = s.vertex;
  for (int d = 0; d < 3; ++d) {
    sd.qs[size_t(d)] = q.position.quantize(s.vertex_position[size_t(d)], d);
    sd.qt[size_t(d)] = q.position.quantize(s.new_position[size_t(d)], d);
  }
  sd.error_code = std::max(error_code(s.error), t.error_code);
  for (uint32_t j = s.wedges_begin; j < s.wedges_end; ++j) {
    sd.wedge_pos.push_back(pm.new_wedges[j].position);
    size_t at = sd.wedge_attr.size();
    sd.wedge_attr.resize(at + stride);
    if (stride) q.quantize_row(&pm.attributes[size_t(pm.new_wedges[j].attributes) * stride], &sd.wedge_attr[at]);
  }
  for (uint32_t j = s.moves_begin; j < s.moves_end; ++j) sd.moves.push_back(pm.wedge_moves[j]);
  for (uint32_t j = s.updates_begin; j < s.updates_end; ++j) {
    uint32_t w = pm.wedge_updates[j].wedge;
    size_t at;
    auto it = std::find(sd.update_wedge.begin(), sd.update_wedge.end(), w);
    if (it != sd.update_wedge.end()) {
      at = size_t(it - sd.update_wedge.begin()) * stride;
    } else {
      sd.update_wedge.push_back(w);
      at = sd.update_attr.size();
      sd.update_attr.resize(at + stride);
    }
    if (stride) q.quantize_row(&pm.attributes[size_t(pm.wedge_updates[j].attributes) * stride], &sd.update_attr[at]);
  }
  for (uint32_t j = s.triangles_begin; j < s.triangles_end; ++j) {
    const core::NewTriangle& nt = pm.new_triangles[j];
    sd.tris.push_back({nt.wedge[0], nt.wedge[1], nt.wedge[2]});
    sd.tri_material.push_back(nt.material);
    sd.tri_part.push_back(nt.part);
  }
  // moved corners: last write wins; writes that change nothing are dropped
  for (uint32_t j = s.corners_begin; j < s.corners_end; ++j) {
    const core::MovedCorner& mc = pm.moved_corners[j];
    auto it = std::find_if(sd.corners.begin(), sd.corners.end(), [&](const auto& p) { return p.first == mc.corner; });
    if (it != sd.corners.end())
      it->second = mc.wedge;
    else
      sd.corners.push_back({mc.corner, mc.wedge});
  }
  const size_t old_corners = t.corner_wedge.size();
  sd.corners.erase(std::remove_if(sd.corners.begin(), sd.corners.end(),
                                  [&](const auto& p) {
                                    uint32_t cur = p.first < old_corners
                                                       ? t.corner_wedge[p.first]
                                                       : sd.tris[(p.first - old_corners) / 3][(p.first - old_corners) % 3];
                                    return cur == p.second;
                                  }),
                   sd.corners.end());
}

// ---- the split codec ----

// The position of wedge w during a split (W wedges before it): an existing wedge's, or a new
// wedge's as coded.
auto positions_of(const Topology& t, const SplitData& sd, uint32_t W) {
  return [&t, &sd, W](uint32_t w) { return w < W ? t.wedge_position[w] : sd.wedge_pos[w - W]; };
}

struct Coder {
  const Quantization& q;
  Models m;
  Context cx;
  std::vector<uint32_t> moved_target;  // per corner of C: wedge or none
  mutable std::vector<int32_t> scratch;  // a row's residuals
  std::vector<int64_t> row_max;          // the grid maximum of each row component
  int normal_at = -1;  // row offset of the normal when its largest component is predicted, else -1
  size_t normals_begin;  // row offset of the normal (the row's stride when it has none)
  FieldBits* fb = nullptr;  // where encode() counts the bits of each field, when measuring
  int64_t nmax = 0;
  std::vector<int32_t> chart_row, best_row;  // version 3: a chart prediction; the encoder's best
  // `major`: the batch format version being read or written (1 predicts neither a normal
  // component nor the fan side, 2 no chart)
  uint32_t major;
  uint32_t prev_s = 0;  // version 4: the previous split's vertex in this batch (0 before the first)
  Coder(const Quantization& quant, size_t stride, uint32_t major_version)
      : q(quant), m(stride), scratch(stride), chart_row(stride), best_row(stride), major(major_version) {
    normals_begin = q.normal.bits > 0 && stride >= 2 * q.uv.size() + 3 ? 2 * q.uv.size() : stride;
    for (size_t k = 0; k < stride; ++k) row_max.push_back(int64_t(max_attr(k)));
    if (major >= 2 && normals_begin < stride && q.normal.bits <= kMaxPredictedNormalBits) {
      normal_at = int(normals_begin);
      nmax = int64_t(q.normal.max_q());
    }
  }

  // FORMAT.md 4.3, version 2: the normal component that is largest in the reference row `ref`
  // (zeros when null) is predicted from the row's other two components, as the unit normal's
  // third; returns its row index, or -1 when nothing is predicted.
  int predicted_component(const int32_t* ref) const {
    if (normal_at < 0) return -1;
    int best = 0;
    int64_t largest = -1;
    for (int k = 0; k < 3; ++k) {
      const int64_t c = std::abs(2 * int64_t(ref ? ref[normal_at + k] : 0) - nmax);
      if (c > largest) largest = c, best = k;
    }
    return normal_at + best;
  }
  // The prediction of row[j] (j from predicted_component(ref)) from row's other two normal
  // components, in the centred units c = 2q - max (unit length <=> sum of c^2 = max^2): the
  // rounded square root of what the other two leave, with the reference's sign.
  int32_t predict_normal(const int32_t* row, int j, const int32_t* ref) const {
    int64_t rest = nmax * nmax;
    for (int k = normal_at; k < normal_at + 3; ++k)
      if (k != j) {
        const int64_t c = 2 * int64_t(row[k]) - nmax;
        rest -= c * c;
      }
    const uint64_t x = rest > 0 ? uint64_t(rest) : 0;
    uint64_t r = uint64_t(std::sqrt(double(x)));
    while (r * r > x) --r;
    while ((r + 1) * (r + 1) <= x) ++r;
    if (x - r * r > r) ++r;  // to the nearest: (r + 1/2)^2 = r^2 + r + 1/4
    const int64_t c = (2 * int64_t(ref ? ref[j] : 0) - nmax) < 0 ? -int64_t(r) : int64_t(r);
    return int32_t((c + nmax + 1) / 2);  // c in [-max, max], so this is in [0, max]
  }
  // The residuals of row `a` against reference `ref` (zeros when null), in coding order in
  // `res` (every component but the predicted one ascending, then the predicted one); returns the
  // predicted component's row index or -1.
  int residuals(const int32_t* a, const int32_t* ref, size_t stride, int32_t* res) const {
    const int j = predicted_component(ref);
    size_t n = 0;
    for (size_t k = 0; k < stride; ++k)
      if (int(k) != j) res[n++] = a[k] - (ref ? ref[k] : 0);
    if (j >= 0) res[n] = a[j] - predict_normal(a, j, ref);
    return j;
  }
  // Version 3 (FORMAT.md 4.3, "Chart prediction"): the row of wedge w (a wedge at s) carried to
  // position `to` through the affine map (positions to attributes) of a triangle of C whose
  // corner at s has w: the triangle whose sector, seen from s, holds `to` (barycentric pair
  // (al, be) of to - s in its edges, least squares; the least sum of squared negative parts, the
  // first on ties). Everything is the double arithmetic FORMAT.md spells out, in that order, so
  // the browser client computes the same row. Writes chart_row and returns it, or null when no
  // triangle of C has w at s with a non-degenerate shape (or before version 3).
  const int32_t* chart_predict(const Topology& t, uint32_t s, uint32_t w, const std::array<int32_t, 3>& to) {
    const size_t stride = t.attribute_stride;
    if (major < 3 || stride == 0) return nullptr;
    const auto& ps = t.position[s];
    bool found = false;
    double best_pen = 0, al = 0, be = 0;
    uint32_t wa = 0, wb = 0;
    for (uint32_t c : cx.corners) {
      if (t.corner_wedge[c] != w) continue;
      const uint32_t b = c - c % 3;
      const uint32_t xa = t.corner_wedge[b + (c % 3 + 1) % 3], xb = t.corner_wedge[b + (c % 3 + 2) % 3];
      const auto& pa = t.position[t.wedge_position[xa]];
      const auto& pb = t.position[t.wedge_position[xb]];
      double e1[3], e2[3], d[3];
      for (size_t k = 0; k < 3; ++k) {
        e1[k] = double(pa[k]) - double(ps[k]);
        e2[k] = double(pb[k]) - double(ps[k]);
        d[k] = double(to[k]) - double(ps[k]);
      }
      const double g11 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2];
      const double g12 = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
      const double g22 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
      const double r1 = e1[0] * d[0] + e1[1] * d[1] + e1[2] * d[2];
      const double r2 = e2[0] * d[0] + e2[1] * d[1] + e2[2] * d[2];
      const double det = g11 * g22 - g12 * g12;
      if (!(det > 0)) continue;
      const double a1 = (g22 * r1 - g12 * r2) / det, b1 = (g11 * r2 - g12 * r1) / det;
      const double pen = (a1 < 0 ? a1 * a1 : 0.0) + (b1 < 0 ? b1 * b1 : 0.0);
      if (found && !(pen < best_pen)) continue;
      found = true;
      best_pen = pen, al = a1, be = b1, wa = xa, wb = xb;
      if (pen == 0) break;  // no later corner can do better (the first wins ties)
    }
    if (!found) return nullptr;
    const int32_t* us = &t.wedge_attributes[size_t(w) * stride];
    const int32_t* ua = &t.wedge_attributes[size_t(wa) * stride];
    const int32_t* ub = &t.wedge_attributes[size_t(wb) * stride];
    for (size_t k = 0; k < stride; ++k) {
      double v = double(us[k]) + al * double(ua[k] - us[k]) + be * double(ub[k] - us[k]);
      v = std::min(std::max(v, 0.0), double(row_max[k]));
      chart_row[k] = int32_t(v + 0.5);  // floor(v + 0.5): v + 0.5 > 0 here, where truncation is the floor
    }
    return chart_row.data();
  }
  // Version 3 (FORMAT.md 4.3, "New triangle"): L split by the position of each entry (a new
  // wedge's as coded): at s, at t, elsewhere.
  std::vector<uint32_t> list_s, list_t, list_x, list_x2;
  // Lx is ordered by how far each entry's position is, in angle, from the plane through the
  // middle of s'-t' at right angles to it, where the two triangles' third corners usually lie:
  // key = (d . e)^2 / (d . d) with e = T' - S', d = 2 xyz - S' - T' (0 when d = 0), ascending, L's
  // order on equal keys. Double arithmetic as FORMAT.md spells it.
  std::vector<std::pair<double, uint32_t>> keyed;
  template <class PositionOf>
  void build_tri_lists(const Topology& t, const SplitData& sd, uint32_t tp, PositionOf position_of) {
    list_s.clear(), list_t.clear(), list_x.clear();
    for (uint32_t w : cx.cands) {
      const uint32_t p = position_of(w);
      (p == sd.s ? list_s : p == tp ? list_t : list_x).push_back(w);
    }
    double e[3];
    for (size_t k = 0; k < 3; ++k) e[k] = double(sd.qt[k]) - double(sd.qs[k]);
    keyed.clear();
    for (uint32_t w : list_x) {
      const auto& x = t.position[position_of(w)];
      double d[3];
      for (size_t k = 0; k < 3; ++k) d[k] = 2.0 * double(x[k]) - double(sd.qs[k]) - double(sd.qt[k]);
      const double de = d[0] * e[0] + d[1] * e[1] + d[2] * e[2], dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      keyed.push_back({dd > 0 ? de * de / dd : 0.0, w});
    }
    sort_small(keyed, [](const auto& a, const auto& b) { return a.first < b.first; });
    for (size_t i = 0; i < keyed.size(); ++i) list_x[i] = keyed[i].second;
  }
  // list_x without the entries at position `skip` (the first triangle's third corner), in list_x2
  template <class PositionOf>
  const std::vector<uint32_t>& x_list(uint32_t skip, PositionOf position_of) {
    list_x2.clear();
    for (uint32_t w : list_x)
      if (position_of(w) != skip) list_x2.push_back(w);
    return list_x2;
  }
  static void encode_in(RangeEncoder& e, BitTree<6>& model, const std::vector<uint32_t>& list, uint32_t w, uint32_t n) {
    auto it = std::find(list.begin(), list.end(), w);
    const size_t i = size_t(it - list.begin());
    if (it != list.end() && i < kEscape) {
      model.encode(e, uint32_t(i));
    } else {
      model.encode(e, kEscape);
      encode_uniform(e, w, n);
    }
  }
  static bool decode_in(RangeDecoder& d, BitTree<6>& model, const std::vector<uint32_t>& list, uint32_t n, uint32_t& w) {
    const uint32_t sym = model.decode(d);
    if (sym == kEscape) return decode_uniform(d, n, w);
    if (sym >= list.size()) return false;
    w = list[sym];
    return w < n;
  }

  // The reference row of a new wedge at position `pos` whose reference is wedge w.
  const int32_t* new_wedge_ref(const Topology& t, const SplitData& sd, uint32_t w, uint32_t W, uint32_t pos) {
    if (w < W && pos == uint32_t(t.position.size()))
      if (const int32_t* c = chart_predict(t, sd.s, w, sd.qt)) return c;
    return attr_of(t, sd, w, W);
  }

  void encode_row(RangeEncoder& e, const int32_t* a, const int32_t* ref, size_t stride) {
    int32_t* res = scratch.data();
    const int j = residuals(a, ref, stride, res);
    // the bench's table counts the normal components apart from the rest of the row
    auto sink = [&](size_t k) {
      if (fb) e.set_sink(k >= normals_begin && k < normals_begin + 3 ? &fb->normals : &fb->attributes);
    };
    size_t n = 0;
    for (size_t k = 0; k < stride; ++k)
      if (int(k) != j) sink(k), m.attr[k].encode(e, res[n++]);
    if (j >= 0) sink(size_t(j)), m.normal_predicted.encode(e, res[n]);
    if (fb) e.set_sink(&fb->attributes);
  }
  long row_cost(const int32_t* a, const int32_t* ref, size_t stride) const {
    int32_t* res = scratch.data();
    residuals(a, ref, stride, res);
    long c = 0;
    for (size_t k = 0; k < stride; ++k) c += cost(zigzag(res[k]));
    return c;
  }
  // Decodes a row against `ref` (zeros when null) into `out`; returns "" or what is wrong.
  const char* decode_row(RangeDecoder& d, const int32_t* ref, size_t stride, int32_t* out) {
    const int j = predicted_component(ref);
    for (size_t k = 0; k < stride; ++k) {
      if (int(k) == j) continue;
      int32_t res;
      if (!m.attr[k].decode(d, res)) return "attribute residual out of range";
      const int64_t val = int64_t(ref ? ref[k] : 0) + res;
      if (val < 0 || val > row_max[k]) return "attribute off the grid";
      out[k] = int32_t(val);
    }
    if (j >= 0) {
      int32_t res;
      if (!m.normal_predicted.decode(d, res)) return "attribute residual out of range";
      const int64_t val = int64_t(predict_normal(out, j, ref)) + res;
      if (val < 0 || val > nmax) return "attribute off the grid";
      out[j] = int32_t(val);
    }
    return "";
  }

  // The model of corner i of C's moved bit: by index (1.x), by predicted side and index (2.x).
  uint16_t& moved_model(size_t i) {
    return major >= 2 ? m.moved_side[cx.side[i]][std::min<size_t>(i, 7)] : m.moved[std::min<size_t>(i, 7)];
  }

  uint32_t max_attr(size_t k) const {
    int d;
    return q.row_grid(k, &d).max_q();
  }

  void encode(RangeEncoder& e, const Topology& t, const SplitData& sd, FieldBits* bits) {
    fb = bits;
    const size_t stride = t.attribute_stride;
    const uint32_t P = uint32_t(t.position.size()), W = uint32_t(t.wedge_position.size());
    const uint32_t F = uint32_t(t.corner_wedge.size() / 3);
    const uint32_t nw = uint32_t(sd.wedge_pos.size());
    auto sink = [&](double FieldBits::*f) { e.set_sink(fb ? &(fb->*f) : nullptr); };

    sink(&FieldBits::vertex);
    if (major >= 4) {  // a step up from the previous split's vertex, else an id below it
      const bool up = sd.s >= prev_s;
      e.bit(m.s_up, up);
      if (up) m.s_step.encode(e, sd.s - prev_s);
      else encode_uniform(e, sd.s, prev_s);
      prev_s = sd.s;
    } else {
      encode_uniform(e, sd.s, P);
    }
    sink(&FieldBits::error);
    m.error_delta.encode(e, uint32_t(sd.error_code - t.error_code));
    sink(&FieldBits::geometry);
    const bool stays = sd.qs == t.position[sd.s];  // a collapse onto s (seams, borders)
    if (major >= 3) e.bit(m.s_stays, stays);
    if (major < 3 || !stays)
      for (int d = 0; d < 3; ++d) m.dpos_s[d].encode(e, sd.qs[size_t(d)] - t.position[sd.s][size_t(d)]);
    // t predicted by reflecting s's new place through its old one: the collapse placed the
    // merged vertex near the edge's midpoint, so t ~ 2 * old - s
    for (int d = 0; d < 3; ++d) m.dpos_t[d].encode(e, sd.qt[size_t(d)] - predict_t(t.position[sd.s][size_t(d)], sd.qs[size_t(d)]));

    sink(&FieldBits::connectivity);
    m.n_wedges.encode(e, nw);
    cx.build(t, sd.s, W, nw);
    for (uint32_t j = 0; j < nw; ++j) {
      sink(&FieldBits::connectivity);
      bool at_t = sd.wedge_pos[j] == P;
      e.bit(m.wedge_at_t, at_t);
      if (!at_t) encode_uniform(e, sd.wedge_pos[j], P + 1);
      if (!stride) continue;
      sink(&FieldBits::attributes);
      const int32_t* a = &sd.wedge_attr[size_t(j) * stride];
      // the reference with the cheapest residual: none (0), an L entry (1 + index)
      uint32_t best_sym = 0;
      long best = row_cost(a, nullptr, stride);
      for (size_t i = 0; i < cx.cands.size() && i + 1 < kEscape; ++i) {
        uint32_t w = cx.cands[i];
        if (w >= W && w - W >= j) continue;
        const int32_t* ref = new_wedge_ref(t, sd, w, W, sd.wedge_pos[j]);
        long c = row_cost(a, ref, stride);
        if (c < best) best = c, best_sym = uint32_t(i + 1), std::copy(ref, ref + stride, best_row.begin());
      }
      m.attr_ref.encode(e, best_sym);
      encode_row(e, a, best_sym ? best_row.data() : nullptr, stride);
    }
    sink(&FieldBits::connectivity);
    m.n_tris.encode(e, uint32_t(sd.tris.size()));
    const auto position_of = positions_of(t, sd, W);
    if (major >= 3) build_tri_lists(t, sd, P, position_of);
    int orient0 = -1;  // the first triangle's orientation bit, when it was regular
    uint32_t x0 = kNoPosition;  // and the position of its third corner
    for (size_t i = 0; i < sd.tris.size(); ++i) {
      const auto& tri = sd.tris[i];
      int ks = -1, kt = -1, ns = 0, ntt = 0;
      for (int k = 0; k < 3; ++k) {
        const uint32_t p = position_of(tri[size_t(k)]);
        if (p == sd.s) ks = k, ++ns;
        if (p == P) kt = k, ++ntt;
      }
      const bool regular = ns == 1 && ntt == 1;
      if (major >= 3) e.bit(m.tri_regular, regular);
      if (major >= 3 && regular) {
        const int kx = 3 - ks - kt, orient = kt == (ks + 1) % 3;
        m.tri_slot.encode(e, uint32_t(ks));
        e.bit(m.tri_orient[i == 0 || orient0 < 0 ? 0 : 1 + orient0], orient);
        encode_in(e, m.tri_sref, list_s, tri[size_t(ks)], W + nw);
        encode_in(e, m.tri_tref, list_t, tri[size_t(kt)], W + nw);
        encode_in(e, m.tri_xref, i == 0 ? list_x : x_list(x0, position_of), tri[size_t(kx)], W + nw);
        if (i == 0) orient0 = orient, x0 = position_of(tri[size_t(kx)]);
      } else {
        for (int k = 0; k < 3; ++k) encode_ref(e, m.tri_ref[k], cx, tri[size_t(k)], W + nw);
      }
      uint32_t pmat = cx.corners.empty() ? 0 : t.triangle_material[cx.corners[0] / 3];
      uint32_t ppart = cx.corners.empty() ? 0 : t.triangle_part[cx.corners[0] / 3];
      e.bit(m.material_same, sd.tri_material[i] == pmat);
      if (sd.tri_material[i] != pmat) {
        uint32_t v = sd.tri_material[i] == core::kNoMaterial ? uint32_t(t.material_count) : sd.tri_material[i];
        encode_uniform(e, v, uint32_t(t.material_count + 1));
      }
      e.bit(m.part_same, sd.tri_part[i] == ppart);
      if (sd.tri_part[i] != ppart) encode_uniform(e, sd.tri_part[i], uint32_t(t.part_count));
    }
    m.n_moves.encode(e, uint32_t(sd.moves.size()));
    for (uint32_t w : sd.moves) encode_ref(e, m.move_ref, cx, w, W);
    m.n_updates.encode(e, uint32_t(sd.update_wedge.size()));
    for (size_t u = 0; u < sd.update_wedge.size(); ++u) {
      sink(&FieldBits::connectivity);
      uint32_t w = sd.update_wedge[u];
      encode_ref(e, m.update_ref, cx, w, W);
      sink(&FieldBits::attributes);
      const int32_t* ref = chart_predict(t, sd.s, w, sd.qs);  // version 3: carried to s's new place
      if (stride) encode_row(e, &sd.update_attr[u * stride], ref ? ref : &t.wedge_attributes[size_t(w) * stride], stride);
    }
    sink(&FieldBits::connectivity);
    // moved corners: one bit per corner of C, then the others by id
    moved_target.assign(cx.corners.size(), core::kNoMaterial);
    std::vector<std::pair<uint32_t, uint32_t>> extra;
    for (const auto& [c, w] : sd.corners) {
      auto it = std::lower_bound(cx.corners.begin(), cx.corners.end(), c);
      if (it != cx.corners.end() && *it == c)
        moved_target[size_t(it - cx.corners.begin())] = w;
      else
        extra.push_back({c, w});
    }
    predict_sides(t, sd, P, W);
    for (size_t i = 0; i < cx.corners.size(); ++i) {
      bool moved = moved_target[i] != core::kNoMaterial;
      e.bit(moved_model(i), moved);
      if (moved) encode_ref(e, m.corner_ref, cx, moved_target[i], W + nw);
    }
    m.n_extra.encode(e, uint32_t(extra.size()));
    const uint32_t corners_after = 3 * (F + uint32_t(sd.tris.size()));
    for (const auto& [c, w] : extra) {
      encode_uniform(e, c, corners_after);
      encode_ref(e, m.corner_ref, cx, w, W + nw);
    }
    e.set_sink(nullptr);
  }

  static const int32_t* attr_of(const Topology& t, const SplitData& sd, uint32_t w, uint32_t W) {
    return w < W ? &t.wedge_attributes[size_t(w) * t.attribute_stride] : &sd.wedge_attr[size_t(w - W) * t.attribute_stride];
  }
  // Version 2: the fan sides of C from the split's new triangles (their wedges' positions, new
  // wedges' as coded).
  void predict_sides(const Topology& t, const SplitData& sd, uint32_t P, uint32_t W) {
    if (major < 2) return;
    cx.predict_sides(t, sd.s, P, sd.tris, positions_of(t, sd, W));
  }

  // Returns an empty string on success, else what is wrong.
  const char* decode(RangeDecoder& d, const Topology& t, SplitData& sd) {
    const size_t stride = t.attribute_stride;
    const uint32_t P = uint32_t(t.position.size()), W = uint32_t(t.wedge_position.size());
    const uint32_t F = uint32_t(t.corner_wedge.size() / 3);
    sd.clear();
    uint32_t v;
    if (major >= 4) {
      if (d.bit(m.s_up)) {
        uint32_t step;
        if (!m.s_step.decode(d, step) || step >= P - prev_s) return "split vertex out of range";
        sd.s = prev_s + step;
      } else if (!decode_uniform(d, prev_s, sd.s)) {
        return "split vertex out of range";
      }
      prev_s = sd.s;
    } else if (!decode_uniform(d, P, sd.s)) {
      return "split vertex out of range";
    }
    if (!m.error_delta.decode(d, v) || v > uint32_t(kErrorCodeZero) || t.error_code + int32_t(v) > kErrorCodeZero)
      return "error code out of range";
    sd.error_code = t.error_code + int32_t(v);
    const int64_t maxp = q.position.max_q();
    const bool stays = major >= 3 && d.bit(m.s_stays);
    if (stays) sd.qs = t.position[sd.s];
    for (int k = stays ? 1 : 0; k < 2; ++k)
      for (int dd = 0; dd < 3; ++dd) {
        int32_t delta;
        if (!(k ? m.dpos_t[dd] : m.dpos_s[dd]).decode(d, delta)) return "position delta out of range";
        const int32_t old = t.position[sd.s][size_t(dd)];
        int64_t val = int64_t(k ? predict_t(old, sd.qs[size_t(dd)]) : old) + delta;
        if (val < 0 || val > maxp) return "position off the grid";
        (k ? sd.qt : sd.qs)[size_t(dd)] = int32_t(val);
      }
    uint32_t nw;
    if (!m.n_wedges.decode(d, nw) || nw > kMaxPerSplit) return "new wedge count out of range";
    cx.build(t, sd.s, W, nw);
    for (uint32_t j = 0; j < nw; ++j) {
      uint32_t pos = P;
      if (!d.bit(m.wedge_at_t) && !decode_uniform(d, P + 1, pos)) return "new wedge position out of range";
      sd.wedge_pos.push_back(pos);
      if (!stride) continue;
      uint32_t sym = m.attr_ref.decode(d);
      const size_t at = sd.wedge_attr.size();
      sd.wedge_attr.resize(at + stride);  // before taking r: r may point into wedge_attr
      const int32_t* r = nullptr;
      if (sym == kEscape) return "attribute reference escape is not used in version 1.0";
      if (sym) {
        if (sym - 1 >= cx.cands.size()) return "attribute reference out of range";
        uint32_t w = cx.cands[sym - 1];
        if (w >= W && w - W >= j) return "attribute reference names a wedge not decoded yet";
        r = new_wedge_ref(t, sd, w, W, pos);
      }
      if (const char* err = decode_row(d, r, stride, &sd.wedge_attr[at]); *err) return err;
    }
    uint32_t nt;
    if (!m.n_tris.decode(d, nt) || nt > kMaxPerSplit) return "new triangle count out of range";
    const auto position_of = positions_of(t, sd, W);
    if (major >= 3) build_tri_lists(t, sd, P, position_of);
    int orient0 = -1;
    uint32_t x0 = kNoPosition;
    for (uint32_t i = 0; i < nt; ++i) {
      std::array<uint32_t, 3> tri;
      if (major >= 3 && d.bit(m.tri_regular)) {
        const uint32_t ks = m.tri_slot.decode(d);
        if (ks > 2) return "triangle slot out of range";
        const int orient = d.bit(m.tri_orient[i == 0 || orient0 < 0 ? 0 : 1 + orient0]);
        const uint32_t kt = (ks + (orient ? 1 : 2)) % 3, kx = 3 - ks - kt;
        if (!decode_in(d, m.tri_sref, list_s, W + nw, tri[ks]) || !decode_in(d, m.tri_tref, list_t, W + nw, tri[kt]) ||
            !decode_in(d, m.tri_xref, i == 0 ? list_x : x_list(x0, position_of), W + nw, tri[kx]))
          return "triangle wedge out of range";
        const uint32_t ps = position_of(tri[ks]), pt = position_of(tri[kt]), px = position_of(tri[kx]);
        if (ps != sd.s || pt != P || px == sd.s || px == P) return "a regular triangle's wedges are not at s, t and a third place";
        if (i == 0) orient0 = orient, x0 = px;
      } else {
        for (int k = 0; k < 3; ++k)
          if (!decode_ref(d, m.tri_ref[k], cx, W + nw, tri[size_t(k)])) return "triangle wedge out of range";
      }
      uint32_t pmat = cx.corners.empty() ? 0 : t.triangle_material[cx.corners[0] / 3];
      uint32_t ppart = cx.corners.empty() ? 0 : t.triangle_part[cx.corners[0] / 3];
      uint32_t mat = pmat, part = ppart;
      if (!d.bit(m.material_same)) {
        if (!decode_uniform(d, uint32_t(t.material_count + 1), mat)) return "material out of range";
        if (mat == t.material_count) mat = core::kNoMaterial;
      }
      if (!d.bit(m.part_same) && !decode_uniform(d, uint32_t(t.part_count), part)) return "part out of range";
      sd.tris.push_back(tri);
      sd.tri_material.push_back(mat);
      sd.tri_part.push_back(part);
    }
    uint32_t n;
    if (!m.n_moves.decode(d, n) || n > kMaxPerSplit) return "wedge move count out of range";
    for (uint32_t i = 0; i < n; ++i) {
      if (!decode_ref(d, m.move_ref, cx, W, v)) return "moved wedge out of range";
      sd.moves.push_back(v);
    }
    if (!m.n_updates.decode(d, n) || n > kMaxPerSplit) return "wedge update count out of range";
    for (uint32_t u = 0; u < n; ++u) {
      uint32_t w;
      if (!decode_ref(d, m.update_ref, cx, W, w)) return "updated wedge out of range";
      sd.update_wedge.push_back(w);
      const size_t at = sd.update_attr.size();
      sd.update_attr.resize(at + stride);
      const int32_t* ref = chart_predict(t, sd.s, w, sd.qs);  // version 3: carried to s's new place
      if (!stride) continue;  // a mesh without attributes: an update carries no row
      if (const char* err = decode_row(d, ref ? ref : &t.wedge_attributes[size_t(w) * stride], stride, &sd.update_attr[at]); *err)
        return err;
    }
    predict_sides(t, sd, P, W);
    for (size_t i = 0; i < cx.corners.size(); ++i) {
      if (!d.bit(moved_model(i))) continue;
      if (!decode_ref(d, m.corner_ref, cx, W + nw, v)) return "moved corner wedge out of range";
      sd.corners.push_back({cx.corners[i], v});
    }
    if (!m.n_extra.decode(d, n) || n > kMaxPerSplit) return "extra corner count out of range";
    const uint32_t corners_after = 3 * (F + nt);
    for (uint32_t i = 0; i < n; ++i) {
      uint32_t c, w;
      if (!decode_uniform(d, corners_after, c)) return "moved corner out of range";
      if (!decode_ref(d, m.corner_ref, cx, W + nw, w)) return "moved corner wedge out of range";
      sd.corners.push_back({c, w});
    }
    return "";
  }
};

void write_batch_header(ByteWriter& w, size_t first, size_t count, const Topology& t, int major) {
  w.raw(kBatchMagic, 4);
  w.u8(uint8_t(major));
  w.u8(major == kFormatMajor ? kFormatMinor : 0);
  w.u16(0);
  w.u32(uint32_t(first));
  w.u32(uint32_t(count));
  w.u32(uint32_t(t.position.size()));
  w.u32(uint32_t(t.wedge_position.size()));
  w.u32(uint32_t(t.corner_wedge.size() / 3));
  w.u32(0);  // payload bytes, patched
}
constexpr size_t kBatchHeader = 32;

}  // namespace

std::vector<uint8_t> encode_batch(const core::ProgressiveMesh& pm, const Quantization& q, Topology& t, size_t first,
                                  size_t last, size_t max_bytes, size_t& end, FieldBits* bits, int major,
                                  std::vector<uint16_t>* models) {
  std::vector<uint8_t> payload;
  RangeEncoder e(payload);
  Coder coder(q, t.attribute_stride, uint32_t(major));
  if (major >= 3 && models && !models->empty()) coder.m.load(*models);  // where the last batch left them
  SplitData sd;
  ByteWriter header;
  write_batch_header(header, first, 0, t, major);
  size_t i = first;
  for (; i < last; ++i) {
    from_record(pm, q, t, i, sd);
    coder.encode(e, t, sd, bits);
    apply(t, sd);
    if (max_bytes && e.size_estimate() + kBatchHeader >= max_bytes) {
      ++i;
      break;
    }
  }
  e.finish();
  end = i;
  if (major >= 3 && models) coder.m.save(*models);
  header.put_u32_at(12, uint32_t(end - first));
  header.put_u32_at(28, uint32_t(payload.size()));
  header.raw(payload.data(), payload.size());
  return std::move(header.bytes);
}

}  // namespace internal

using namespace internal;

Status decode_batch(const uint8_t* data, size_t size, DecodeState& st, const DecodeLimits& limits) {
  ByteReader r(data, size);
  if (size < 8 || std::memcmp(data, kBatchMagic, 4) != 0) return corrupt("not a Veneer refinement batch (bad magic)");
  r.skip(4);
  uint32_t major = r.u8(), minor = r.u8();
  r.u16();
  if (major < uint32_t(kOldestReadMajor) || major > uint32_t(kFormatMajor))
    return Status(StatusCode::kUnsupportedVersion, "batch format " + std::to_string(major) + "." + std::to_string(minor) +
                                                        " (this build reads " + kReadsVersions + ")");
  uint32_t first = r.u32(), count = r.u32(), positions = r.u32(), wedges = r.u32(), triangles = r.u32(), payload = r.u32();
  if (!r.ok()) return corrupt("batch header is truncated");
  Topology& t = st.topology;
  if (first != st.pm.splits.size())
    return invalid_input("batch starts at split " + std::to_string(first) + " but the mesh has " +
                         std::to_string(st.pm.splits.size()) + " splits applied");
  if (positions != t.position.size() || wedges != t.wedge_position.size() || triangles != t.corner_wedge.size() / 3)
    return corrupt("batch header counts do not match the mesh it applies to");
  if (payload != r.remaining()) return corrupt("batch is truncated or has trailing bytes (payload " + std::to_string(payload) +
                                               ", have " + std::to_string(r.remaining()) + ")");
  if (size_t(count) + t.position.size() > limits.max_positions) return too_large("batch split count exceeds the decoder's limits");
  // every split costs at least its vertex id and a few adaptive symbols; a count far beyond the
  // payload is a lie (no allocation is sized by it)
  if (count > 64 + size_t(payload) * 64) return corrupt("batch split count is implausible for its size");

  if (!st.failed.empty()) return corrupt("an earlier batch failed (" + st.failed + "); decode again from the base");
  // version 3 continues the models of the batch before, so the batches of a model share a version
  if (st.batches_decoded > 0 && int(major) != st.batch_major)
    return corrupt("batch format " + std::to_string(major) + " after batches of format " + std::to_string(st.batch_major));
  RangeDecoder d(r.here(), payload);
  Coder coder(st.quantization, t.attribute_stride, major);
  if (major >= 3 && st.batches_decoded > 0 && !coder.m.load(st.models))
    return corrupt("the decode state holds no models for this batch to continue");
  SplitData sd;
  // Splits are checked one by one before they touch the topology; a batch that fails half way
  // leaves pm as it was (its tables are cut back to their sizes before the batch) and the state
  // marked failed.
  Topology& trial = t;
  core::ProgressiveMesh& pm = st.pm;
  const size_t n_splits = pm.splits.size(), n_wedges = pm.new_wedges.size(), n_tris = pm.new_triangles.size(),
               n_corners = pm.moved_corners.size(), n_updates = pm.wedge_updates.size(), n_moves = pm.wedge_moves.size(),
               n_attributes = pm.attributes.size();
  auto fail = [&](Status s) {
    pm.splits.resize(n_splits);
    pm.new_wedges.resize(n_wedges);
    pm.new_triangles.resize(n_tris);
    pm.moved_corners.resize(n_corners);
    pm.wedge_updates.resize(n_updates);
    pm.wedge_moves.resize(n_moves);
    pm.attributes.resize(n_attributes);
    pm.verified_splits = std::min(pm.verified_splits, n_splits);
    st.failed = s.message();
    return s;
  };
  const size_t stride = pm.attribute_stride;
  // room for this batch, growing geometrically: an exact reserve per batch would copy every
  // split decoded so far at every batch
  if (const size_t need = n_splits + std::min<size_t>(count, 1u << 16); need > pm.splits.capacity())
    pm.splits.reserve(std::max(need, 2 * pm.splits.capacity()));
  const Quantization& q = st.quantization;
  // each row component's step and origin, looked up once: Grid::dequantize's arithmetic
  // (float(q) * step + origin, in float) without finding the grid per component
  std::vector<float> row_step(stride), row_origin(stride);
  for (size_t k = 0; k < stride; ++k) {
    int dim;
    const Grid& g = q.row_grid(k, &dim);
    row_step[k] = g.delta();
    row_origin[k] = g.origin[size_t(dim)];
  }
  auto dequant_row = [&](const int32_t* a) {
    const size_t at = pm.attributes.size();
    pm.attributes.resize(at + stride);
    float* out = &pm.attributes[at];
    for (size_t k = 0; k < stride; ++k) out[k] = static_cast<float>(a[k]) * row_step[k] + row_origin[k];
  };
  auto rows = [&] { return uint32_t(stride ? pm.attributes.size() / stride : 0); };
  for (uint32_t i = 0; i < count; ++i) {
    const char* err = coder.decode(d, trial, sd);
    if (*err) return fail(corrupt("batch split " + std::to_string(first + i) + ": " + err));
    if (d.overrun() > 4) return fail(corrupt("batch payload ends inside split " + std::to_string(first + i)));
    if (trial.corner_wedge.size() / 3 + sd.tris.size() > limits.max_triangles)
      return fail(too_large("batch exceeds the triangle limit"));
    core::VertexSplit s{};
    s.vertex = sd.s;
    for (int dd = 0; dd < 3; ++dd) {
      s.vertex_position[size_t(dd)] = q.position.dequantize(sd.qs[size_t(dd)], dd);
      s.new_position[size_t(dd)] = q.position.dequantize(sd.qt[size_t(dd)], dd);
    }
    s.error = error_value(sd.error_code);
    s.wedges_begin = uint32_t(pm.new_wedges.size());
    for (size_t j = 0; j < sd.wedge_pos.size(); ++j) {
      pm.new_wedges.push_back({sd.wedge_pos[j], rows()});
      if (stride) dequant_row(&sd.wedge_attr[j * stride]);
    }
    s.wedges_end = uint32_t(pm.new_wedges.size());
    s.triangles_begin = uint32_t(pm.new_triangles.size());
    for (size_t j = 0; j < sd.tris.size(); ++j)
      pm.new_triangles.push_back({{sd.tris[j][0], sd.tris[j][1], sd.tris[j][2]}, sd.tri_material[j], sd.tri_part[j]});
    s.triangles_end = uint32_t(pm.new_triangles.size());
    s.corners_begin = uint32_t(pm.moved_corners.size());
    for (const auto& [c, w] : sd.corners) pm.moved_corners.push_back({c, w});
    s.corners_end = uint32_t(pm.moved_corners.size());
    s.updates_begin = uint32_t(pm.wedge_updates.size());
    for (size_t u = 0; u < sd.update_wedge.size(); ++u) {
      pm.wedge_updates.push_back({sd.update_wedge[u], rows()});
      if (stride) dequant_row(&sd.update_attr[u * stride]);
    }
    s.updates_end = uint32_t(pm.wedge_updates.size());
    s.moves_begin = uint32_t(pm.wedge_moves.size());
    pm.wedge_moves.insert(pm.wedge_moves.end(), sd.moves.begin(), sd.moves.end());
    s.moves_end = uint32_t(pm.wedge_moves.size());
    pm.splits.push_back(s);
    apply(trial, sd);
  }
  if (d.overrun() > 4) return fail(corrupt("batch payload is truncated"));
  if (n_splits == 0 && !pm.splits.empty()) pm.base_error = pm.splits.front().error;
  // every index above was checked against the counts it saw; this records it in the form refine()
  // trusts (and would catch a decoder that let one through)
  if (Status v = core::verify_splits(pm); !v.is_ok()) return fail(corrupt("batch decodes to an invalid split: " + v.message()));
  ++st.batches_decoded;
  st.batch_major = int(major);
  if (major >= 3) coder.m.save(st.models);
  return Status::ok();
}

}  // namespace veneer::proto
