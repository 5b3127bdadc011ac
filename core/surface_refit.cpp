#include "core/surface_refit.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/geometry_internal.h"

namespace veneer::core {
namespace {

using namespace geom;

// fit_positions(): how strongly a vertex stays put, per unit of its samples' weight (so a flat
// region's vertices move only across it), and the largest turn of a face's normal a move may make
constexpr double kStay = 0.1;
constexpr double kMaxTurnDeg = 60;

// The reference's triangles in a bounding volume hierarchy (median splits, leaves of up to four
// triangles) for closest-point queries.
class SurfaceIndex {
 public:
  explicit SurfaceIndex(const Mesh& ref) : ref_(ref) {
    const size_t nt = ref.triangles.size();
    order_.resize(nt);
    std::vector<Vec3> centroid(nt);
    for (size_t t = 0; t < nt; ++t) {
      const Tri& tr = ref.triangles[t];
      const V3 c = (pos(tr[0]) + pos(tr[1]) + pos(tr[2])) * (1.0 / 3.0);
      centroid[t] = {float(c.x), float(c.y), float(c.z)};
      order_[t] = uint32_t(t);
    }
    diag_ = bounding_box(ref).diagonal();
    nodes_.reserve(nt / 2 + 2);
    if (nt) {
      nodes_.resize(1);
      build(0, 0, uint32_t(nt), centroid);
    }
    std::vector<Vec3>().swap(centroid);
    // what a query reads of each triangle, in leaf order
    slots_.resize(nt);
    for (size_t i = 0; i < nt; ++i) {
      const Tri& tr = ref.triangles[order_[i]];
      Slot& sl = slots_[i];
      const V3 a = pos(tr[0]), b = pos(tr[1]), c = pos(tr[2]);
      V3 n = cross(b - a, c - a);
      if (!normalize(n)) n = {0, 0, 0};
      for (int k = 0; k < 3; ++k)
        for (int ax = 0; ax < 3; ++ax) sl.p[k * 3 + ax] = ref.positions[ref.wedge_position[tr[k]]][ax];
      sl.n[0] = float(n.x), sl.n[1] = float(n.y), sl.n[2] = float(n.z);
      sl.material = ref.triangle_material[order_[i]];
    }
  }

  // The reference's closest point to q among faces of `material` that face the side `side`
  // faces (ties, as at a shared vertex, go to the face turned most like `side`): its slot and
  // barycentric weights. False when there is none within max_dist. *hint: where to look first
  // (any value; set to where the answer was).
  bool closest(V3 q, uint32_t material, V3 side, double tie, double max_dist, uint32_t* hint, double bw[3]) const {
    double best = max_dist * max_dist + tie;
    uint32_t best_t = kNone;
    auto consider = [&](uint32_t t) {
      const Slot& sl = slots_[t];
      if (sl.material != material) return;
      const double facing = sl.n[0] * side.x + sl.n[1] * side.y + sl.n[2] * side.z;
      if (!(facing > 0)) return;
      const V3 a{sl.p[0], sl.p[1], sl.p[2]}, b{sl.p[3], sl.p[4], sl.p[5]}, c{sl.p[6], sl.p[7], sl.p[8]};
      double w[3];
      if (!closest_weights(q, a, b, c, w)) return;
      const V3 d = a * w[0] + b * w[1] + c * w[2] - q;
      const double key = dot(d, d) + tie * (1 - facing);
      if (key < best || (key == best && t < best_t)) {  // ties by index: the same answer in any order
        best = key;
        best_t = t;
        bw[0] = w[0], bw[1] = w[1], bw[2] = w[2];
      }
    };
    // queries come in Morton order or start from a corner's answer, so the hint is usually close:
    // it bounds the search
    if (*hint < slots_.size()) consider(*hint);
    struct Entry {
      uint32_t node;
      double d2;  // its box's squared distance to q
    };
    Entry stack[128];
    int top = 0;
    if (!nodes_.empty()) stack[top++] = {0, 0.0};
    while (top > 0) {
      const Entry e = stack[--top];
      if (e.d2 > best) continue;  // (not >=: an equal key of a lower index may be inside)
      const Node& nd = nodes_[e.node];
      if (nd.count) {
        for (uint32_t i = nd.first; i < nd.first + nd.count; ++i) consider(i);
        continue;
      }
      // the nearer child last, so it is searched first
      const uint32_t l = nd.first, r = nd.first + 1;
      const double dl = box_distance2(nodes_[l], q), dr = box_distance2(nodes_[r], q);
      if (top + 2 > 128) return false;  // deeper than any median split of 2^32 triangles
      if (dl < dr) stack[top++] = {r, dr}, stack[top++] = {l, dl};
      else stack[top++] = {l, dl}, stack[top++] = {r, dr};
    }
    if (best_t == kNone) return false;
    *hint = best_t;
    return true;
  }
  // The reference's normal (its wedge normals interpolated) at closest()'s answer.
  bool normal_at(V3 q, uint32_t material, V3 side, double tie, double max_dist, uint32_t* hint, V3* out) const {
    double bw[3];
    if (!closest(q, material, side, tie, max_dist, hint, bw)) return false;
    const uint32_t best_t = *hint;
    const Tri& tr = ref_.triangles[order_[best_t]];
    V3 n = v3(ref_.normal[tr[0]]) * bw[0] + v3(ref_.normal[tr[1]]) * bw[1] + v3(ref_.normal[tr[2]]) * bw[2];
    if (!normalize(n)) n = {slots_[best_t].n[0], slots_[best_t].n[1], slots_[best_t].n[2]};
    *out = n;
    return true;
  }
  // The reference's point (position) at closest()'s answer.
  bool point_at(V3 q, uint32_t material, V3 side, double tie, double max_dist, uint32_t* hint, V3* out) const {
    double bw[3];
    if (!closest(q, material, side, tie, max_dist, hint, bw)) return false;
    const Slot& sl = slots_[*hint];
    const V3 a{sl.p[0], sl.p[1], sl.p[2]}, b{sl.p[3], sl.p[4], sl.p[5]}, c{sl.p[6], sl.p[7], sl.p[8]};
    *out = a * bw[0] + b * bw[1] + c * bw[2];
    return true;
  }
  double diagonal() const { return diag_; }

 private:
  static constexpr uint32_t kNone = 0xffffffffu;
  struct Slot {
    float p[9];  // the corners' positions
    float n[3];  // the unit face normal (0 for a degenerate face)
    uint32_t material;
  };
  struct Node {
    float lo[3], hi[3];
    uint32_t first;  // leaf: first index into order_; inner: index of the left child (right is +1)
    uint32_t count;  // triangles in a leaf, 0 for an inner node
  };
  V3 pos(uint32_t wedge) const { return v3(ref_.positions[ref_.wedge_position[wedge]]); }
  static double box_distance2(const Node& n, V3 q) {
    double d2 = 0;
    const double p[3] = {q.x, q.y, q.z};
    for (int a = 0; a < 3; ++a) {
      double d = p[a] < n.lo[a] ? n.lo[a] - p[a] : p[a] > n.hi[a] ? p[a] - n.hi[a] : 0.0;
      d2 += d * d;
    }
    return d2;
  }
  // Fills nodes_[id] with triangles order_[first, first + count); children go in pairs, so an
  // inner node's right child is its left one + 1.
  void build(uint32_t id, uint32_t first, uint32_t count, const std::vector<Vec3>& centroid) {
    Node nd;
    for (int a = 0; a < 3; ++a) nd.lo[a] = INFINITY, nd.hi[a] = -INFINITY;
    double clo[3] = {INFINITY, INFINITY, INFINITY}, chi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = first; i < first + count; ++i) {
      const uint32_t t = order_[i];
      for (int k = 0; k < 3; ++k) {
        const Vec3& p = ref_.positions[ref_.wedge_position[ref_.triangles[t][k]]];
        for (int a = 0; a < 3; ++a) nd.lo[a] = std::min(nd.lo[a], p[a]), nd.hi[a] = std::max(nd.hi[a], p[a]);
      }
      const Vec3& c = centroid[t];
      for (int a = 0; a < 3; ++a) clo[a] = std::min(clo[a], double(c[a])), chi[a] = std::max(chi[a], double(c[a]));
    }
    nd.first = first, nd.count = count;
    if (count <= 4) {
      nodes_[id] = nd;
      return;
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (chi[a] - clo[a] > chi[axis] - clo[axis]) axis = a;
    const uint32_t mid = first + count / 2;
    auto key = [&](uint32_t t) { return centroid[t][axis]; };
    std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                     [&](uint32_t x, uint32_t y) { return key(x) < key(y); });
    const uint32_t left = uint32_t(nodes_.size());
    nodes_.resize(nodes_.size() + 2);
    nd.first = left, nd.count = 0;
    nodes_[id] = nd;
    build(left, first, mid - first, centroid);
    build(left + 1, mid, first + count - mid, centroid);
  }

  const Mesh& ref_;
  std::vector<uint32_t> order_;
  std::vector<Node> nodes_;
  std::vector<Slot> slots_;
  double diag_ = 0;
};

// 21 bits per axis, interleaved
uint64_t spread(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}
uint64_t morton(V3 p, const Bounds& b, double span) {
  const double f = double(0x1fffff) / span;
  auto q = [&](double v, float lo) { return uint64_t(std::clamp((v - lo) * f, 0.0, double(0x1fffff))); };
  return spread(q(p.x, b.min[0])) | spread(q(p.y, b.min[1])) << 1 | spread(q(p.z, b.min[2])) << 2;
}

// The triangles in Morton order of their centroids (ties by index), so that each closest-point
// query starts next to the last one's answer.
std::vector<uint32_t> morton_order(const Mesh& mesh) {
  const size_t nt = mesh.triangles.size();
  std::vector<uint32_t> order(nt);
  const Bounds box = bounding_box(mesh);
  const double span = std::max(box.diagonal(), 1e-30);
  std::vector<uint64_t> code(nt);
  for (size_t t = 0; t < nt; ++t) {
    V3 c{0, 0, 0};
    for (uint32_t w : mesh.triangles[t]) c = c + v3(mesh.positions[mesh.wedge_position[w]]);
    code[t] = morton(c * (1.0 / 3.0), box, span);
    order[t] = uint32_t(t);
  }
  std::sort(order.begin(), order.end(), [&](uint32_t x, uint32_t y) { return code[x] < code[y] || (code[x] == code[y] && x < y); });
  return order;
}

// Runs fn(slice, begin, end) over [0, n) in at most `threads` contiguous slices (fewer for a
// small n), slice 0 on this thread.
template <class Fn>
void parallel_slices(size_t n, unsigned threads, Fn fn) {
  threads = unsigned(std::max<size_t>(1, std::min<size_t>(threads, n / 256 + 1)));
  std::vector<std::thread> pool;
  for (unsigned i = 1; i < threads; ++i) pool.emplace_back(fn, i, n * i / threads, n * (i + 1) / threads);
  fn(0u, size_t(0), n / threads);
  for (auto& t : pool) t.join();
}

}  // namespace

struct SurfaceReference::Impl {
  explicit Impl(const Mesh& m) : reference(m), check(check_mesh(m)) {
    if (check.is_ok() && !m.triangles.empty()) index.emplace(m);
  }
  bool usable() const { return reference.has_normals() && index.has_value(); }
  const Mesh& reference;
  Status check;
  std::optional<SurfaceIndex> index;
};

SurfaceReference::SurfaceReference(const Mesh& reference) : impl_(std::make_unique<const Impl>(reference)) {}
SurfaceReference::~SurfaceReference() = default;

Status refit_normals(Mesh& mesh, const Mesh& reference, const NormalRefitOptions& options, NormalRefitStats* stats) {
  if (!mesh.has_normals() || mesh.triangles.empty()) {  // nothing to refit: no index to build
    if (stats) *stats = NormalRefitStats{mesh.wedge_count()};
    return Status::ok();
  }
  return refit_normals(mesh, SurfaceReference(reference), options, stats);
}

Status refit_normals(Mesh& mesh, const SurfaceReference& prepared, const NormalRefitOptions& options, NormalRefitStats* stats) {
  NormalRefitStats st;
  st.wedges_in = mesh.wedge_count();
  if (stats) *stats = st;
  const SurfaceReference::Impl& ref = *prepared.impl_;
  if (!ref.check.is_ok()) return ref.check.with_context("reference");
  if (!mesh.has_normals() || mesh.triangles.empty() || !ref.usable()) return Status::ok();
  if (Status s = check_mesh(mesh); !s.is_ok()) return s.with_context("mesh");
  const unsigned threads = options.threads ? options.threads : std::max(1u, std::min(8u, std::thread::hardware_concurrency()));

  const SurfaceIndex& index = *ref.index;

  const double max_dist = 0.1 * index.diagonal();
  const double cos_crease = std::cos(std::clamp(options.crease_deg, 0.0, 180.0) * M_PI / 180.0);
  const size_t nt = mesh.triangles.size();
  auto pos = [&](uint32_t w) { return v3(mesh.positions[mesh.wedge_position[w]]); };

  std::vector<V3> face_n(nt, V3{0, 0, 0});
  std::vector<double> face_area(nt, 0.0);
  for (size_t t = 0; t < nt; ++t) {
    const Tri& tr = mesh.triangles[t];
    const V3 a = pos(tr[0]);
    V3 n = cross(pos(tr[1]) - a, pos(tr[2]) - a);
    face_area[t] = 0.5 * length(n);
    if (normalize(n)) face_n[t] = n;
    else face_area[t] = 0;
  }

  // every corner's sample of the original normal, a quarter of the way to its face's centroid;
  // the triangles in Morton order of their centroids, so each query starts next to the last
  // answer
  const std::vector<uint32_t> order = morton_order(mesh);
  std::vector<V3> sample(nt * 3);
  std::vector<uint8_t> sampled(nt * 3, 0);
  std::vector<uint32_t> answer(nt * 3, 0);  // where each corner's sample was found: the vertex's query starts there
  parallel_slices(nt, threads, [&](unsigned, size_t begin, size_t end) {
    uint32_t hint = 0;
    for (size_t i = begin; i < end; ++i) {
      const uint32_t t = order[i];
      if (!(face_area[t] > 0)) continue;
      const Tri& tr = mesh.triangles[t];
      const V3 corner[3] = {pos(tr[0]), pos(tr[1]), pos(tr[2])};
      const V3 centroid = (corner[0] + corner[1] + corner[2]) * (1.0 / 3.0);
      const double tie = 0.0025 * face_area[t];  // (0.05 x the face's size)^2
      for (int k = 0; k < 3; ++k) {
        const V3 q = corner[k] + (centroid - corner[k]) * 0.25;
        sampled[t * 3 + k] = index.normal_at(q, mesh.triangle_material[t], face_n[t], tie, max_dist, &hint, &sample[t * 3 + k]);
        answer[t * 3 + k] = hint;
      }
    }
  });
  for (size_t t = 0; t < nt; ++t)
    if (face_area[t] > 0) {
      st.corners_sampled += 3;
      st.samples_missed += 3 - (sampled[t * 3] + sampled[t * 3 + 1] + sampled[t * 3 + 2]);
    }

  // the corners of each wedge
  const size_t nw = mesh.wedge_count();
  std::vector<uint32_t> start(nw + 1, 0), corners(nt * 3);
  for (const Tri& tr : mesh.triangles)
    for (uint32_t w : tr) ++start[w + 1];
  for (size_t w = 0; w < nw; ++w) start[w + 1] += start[w];
  {
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) corners[fill[mesh.triangles[t][k]]++] = uint32_t(t * 3 + k);
  }

  // each wedge's corners grouped by their samples; the first group's normal per wedge, and the
  // further groups' normals in wedge order (each slice of wedges writes its own list)
  constexpr uint32_t kKeep = 0xffffffffu;  // a corner without a sample stays with its wedge
  std::vector<uint32_t> corner_group(nt * 3, kKeep);
  std::vector<V3> first_normal(nw);
  std::vector<uint8_t> refit(nw, 0);
  struct Extra {
    uint32_t wedge;
    V3 normal;
  };
  std::vector<std::vector<Extra>> extras(threads);
  parallel_slices(nw, threads, [&](unsigned slice, size_t begin, size_t end) {
    std::vector<Extra>& extra = extras[slice];
    std::vector<uint32_t> list;
    std::vector<V3> seed, sum;
    std::vector<double> group_area;
    for (size_t w = begin; w < end; ++w) {
      list.clear();
      for (uint32_t i = start[w]; i < start[w + 1]; ++i)
        if (sampled[corners[i]]) list.push_back(i);
      if (list.empty()) continue;
      // largest faces first: they seed the groups
      std::stable_sort(list.begin(), list.end(),
                       [&](uint32_t a, uint32_t b) { return face_area[corners[a] / 3] > face_area[corners[b] / 3]; });
      // the original's normal at the vertex itself; when every corner agrees with it the
      // surface is smooth there, decimated or not, and the wedge takes it
      V3 all_side{0, 0, 0}, at{0, 0, 0};
      double all_area = 0;
      for (uint32_t i : list) {
        all_side = all_side + face_n[corners[i] / 3] * face_area[corners[i] / 3];
        all_area += face_area[corners[i] / 3];
      }
      const uint32_t material = mesh.triangle_material[corners[list[0]] / 3];
      uint32_t hint = answer[corners[list[0]]];
      const bool have_at = normalize(all_side) &&
                           index.normal_at(pos(uint32_t(w)), material, all_side, 0.0025 * all_area / 3, max_dist, &hint, &at);
      if (have_at) {
        bool smooth = true;
        for (uint32_t i : list) smooth = smooth && dot(at, sample[corners[i]]) >= cos_crease;
        if (smooth) {
          for (uint32_t i : list) corner_group[i] = 0;
          first_normal[w] = at;
          refit[w] = 1;
          continue;
        }
      }
      // a fold: the corners in groups of like normals, each seeded by its largest face
      seed.clear(), sum.clear(), group_area.clear();
      for (uint32_t i : list) {
        const uint32_t c = corners[i];
        const V3 s = sample[c];
        const double area = face_area[c / 3];
        size_t g = 0;
        while (g < seed.size() && dot(seed[g], s) < cos_crease) ++g;
        if (g == seed.size()) {
          seed.push_back(s);
          sum.push_back({0, 0, 0});
          group_area.push_back(0);
        }
        corner_group[i] = uint32_t(g);
        sum[g] = sum[g] + s * area;
        group_area[g] += area;
      }
      for (size_t g = 0; g < seed.size(); ++g) {
        V3 n = sum[g];
        if (!normalize(n)) n = seed[g];
        if (g == 0) {
          // the wedge itself keeps the first group, with the vertex's normal if that agrees
          if (have_at && dot(at, n) >= cos_crease) n = at;
          first_normal[w] = n;
          refit[w] = 1;
        } else {
          extra.push_back({uint32_t(w), n});
        }
      }
    }
  });

  // apply, in wedge order: the new wedges are appended after the old ones
  size_t next = 0;
  unsigned slice = 0;
  for (uint32_t w = 0; w < nw; ++w) {
    if (!refit[w]) continue;
    const V3& n0 = first_normal[w];
    mesh.normal[w] = {float(n0.x), float(n0.y), float(n0.z)};
    uint32_t g = 1;
    for (;;) {
      while (slice < threads && next == extras[slice].size()) ++slice, next = 0;
      if (slice == threads || extras[slice][next].wedge != w) break;
      const V3& n = extras[slice][next++].normal;
      const uint32_t nwedge = uint32_t(mesh.wedge_position.size());
      const uint32_t position = mesh.wedge_position[w];
      mesh.wedge_position.push_back(position);
      for (auto& set : mesh.uv) {
        const Vec2 uv = set[w];
        set.push_back(uv);
      }
      if (mesh.has_colors()) {
        const Vec4 color = mesh.color[w];
        mesh.color.push_back(color);
      }
      mesh.normal.push_back({float(n.x), float(n.y), float(n.z)});
      for (uint32_t i = start[w]; i < start[w + 1]; ++i)
        if (corner_group[i] == g) mesh.triangles[corners[i] / 3][corners[i] % 3] = nwedge;
      ++st.wedges_added;
      ++g;
    }
  }
  if (stats) *stats = st;
  return Status::ok();
}

Status invalid_fit_options() {
  return Status(StatusCode::kInvalidInput, "position fit: step must be in (0, 1] and iterations at least 0");
}

Status fit_positions(Mesh& mesh, const Mesh& reference, const PositionFitOptions& options, PositionFitStats* stats) {
  if (mesh.triangles.empty() || options.iterations == 0) {  // nothing to move: no index to build
    if (stats) *stats = PositionFitStats{};
    if (!(options.step > 0 && options.step <= 1) || options.iterations < 0) return invalid_fit_options();
    return Status::ok();
  }
  return fit_positions(mesh, SurfaceReference(reference), options, stats);
}

Status fit_positions(Mesh& mesh, const SurfaceReference& prepared, const PositionFitOptions& options, PositionFitStats* stats) {
  PositionFitStats st;
  if (stats) *stats = st;
  const SurfaceReference::Impl& ref = *prepared.impl_;
  if (!ref.check.is_ok()) return ref.check.with_context("reference");
  if (!(options.step > 0 && options.step <= 1) || options.iterations < 0) return invalid_fit_options();
  if (mesh.triangles.empty() || !ref.index || options.iterations == 0) return Status::ok();
  if (Status s = check_mesh(mesh); !s.is_ok()) return s.with_context("mesh");
  const unsigned threads = options.threads ? options.threads : std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
  const SurfaceIndex& index = *ref.index;
  const double max_dist = 0.1 * index.diagonal();
  const size_t nt = mesh.triangles.size(), np = mesh.positions.size();
  auto pos = [&](uint32_t w) { return v3(mesh.positions[mesh.wedge_position[w]]); };

  // the sample points of a face, as barycentric weights: a quarter of the way from each corner to
  // the centroid, and the centroid (the middles of the edges as well gave the same quality table
  // for 7/4 of the queries)
  constexpr int kSamples = 4;
  constexpr double q = 0.25 / 3;
  static constexpr double kAt[kSamples][3] = {{1 - 2 * q, q, q}, {q, 1 - 2 * q, q}, {q, q, 1 - 2 * q},
                                              {1 / 3.0, 1 / 3.0, 1 / 3.0}};
  std::vector<uint32_t> order;
  std::vector<double> offset(nt * kSamples);  // the original's distance from each sample along its face's normal
  std::vector<uint8_t> found(nt * kSamples);
  std::vector<V3> face_n(nt);
  std::vector<double> face_area(nt);
  std::vector<Vec3> before;
  for (int it = 0; it < options.iterations; ++it) {
    for (size_t t = 0; t < nt; ++t) {
      const Tri& tr = mesh.triangles[t];
      V3 n = cross(pos(tr[1]) - pos(tr[0]), pos(tr[2]) - pos(tr[0]));
      face_area[t] = 0.5 * length(n);
      if (!normalize(n)) face_area[t] = 0;
      face_n[t] = n;
    }
    order = morton_order(mesh);  // the positions moved: so did the centroids
    parallel_slices(nt, threads, [&](unsigned, size_t begin, size_t end) {
      uint32_t hint = 0;
      for (size_t i = begin; i < end; ++i) {
        const uint32_t t = order[i];
        std::fill_n(&found[t * kSamples], kSamples, uint8_t(0));
        if (!(face_area[t] > 0)) continue;
        const Tri& tr = mesh.triangles[t];
        const V3 x[3] = {pos(tr[0]), pos(tr[1]), pos(tr[2])};
        const double tie = 0.0025 * face_area[t];
        for (int k = 0; k < kSamples; ++k) {
          const V3 s = x[0] * kAt[k][0] + x[1] * kAt[k][1] + x[2] * kAt[k][2];
          V3 p;
          if (!index.point_at(s, mesh.triangle_material[t], face_n[t], tie, max_dist, &hint, &p)) continue;
          offset[t * kSamples + k] = dot(p - s, face_n[t]);
          found[t * kSamples + k] = 1;
        }
      }
    });
    // per position, the move that best puts its faces' samples onto the original (each sample
    // moves with its corners' weights, along its face's normal): a 3x3 least-squares system,
    // with a small pull towards staying put so that a flat region's vertices only move across it
    std::vector<double> sys(np * 10, 0.0);  // a00 a01 a02 a11 a12 a22 b0 b1 b2 weight
    double residual = 0;
    size_t samples = 0;
    for (size_t t = 0; t < nt; ++t) {
      if (!(face_area[t] > 0)) continue;
      const V3 n = face_n[t];
      for (int k = 0; k < kSamples; ++k) {
        if (!found[t * kSamples + k]) continue;
        const double r = offset[t * kSamples + k];
        residual += face_area[t] * r * r;
        ++samples;
        for (int c = 0; c < 3; ++c) {
          double* a = &sys[10 * mesh.wedge_position[mesh.triangles[t][c]]];
          const double b = kAt[k][c], w = face_area[t] * b * b, rb = face_area[t] * b * r;
          a[0] += w * n.x * n.x, a[1] += w * n.x * n.y, a[2] += w * n.x * n.z;
          a[3] += w * n.y * n.y, a[4] += w * n.y * n.z, a[5] += w * n.z * n.z;
          a[6] += rb * n.x, a[7] += rb * n.y, a[8] += rb * n.z;
          a[9] += w;
        }
      }
    }
    if (it == 0) st.residual_before = residual;
    st.samples += samples;
    before.assign(mesh.positions.begin(), mesh.positions.end());
    std::vector<uint8_t> moved(np, 0);
    for (size_t p = 0; p < np; ++p) {
      const double* a = &sys[10 * p];
      if (!(a[9] > 0)) continue;
      const double e = kStay * a[9];
      const double m00 = a[0] + e, m01 = a[1], m02 = a[2], m11 = a[3] + e, m12 = a[4], m22 = a[5] + e;
      const double c00 = m11 * m22 - m12 * m12, c01 = m02 * m12 - m01 * m22, c02 = m01 * m12 - m02 * m11;
      const double det = m00 * c00 + m01 * c01 + m02 * c02;
      if (!(std::fabs(det) > 0)) continue;
      const double c11 = m00 * m22 - m02 * m02, c12 = m01 * m02 - m00 * m12, c22 = m00 * m11 - m01 * m01;
      const double f = options.step / det;
      const V3 d{f * (c00 * a[6] + c01 * a[7] + c02 * a[8]), f * (c01 * a[6] + c11 * a[7] + c12 * a[8]),
                 f * (c02 * a[6] + c12 * a[7] + c22 * a[8])};
      const Vec3 np3 = {float(before[p][0] + d.x), float(before[p][1] + d.y), float(before[p][2] + d.z)};
      if (!std::isfinite(np3[0]) || !std::isfinite(np3[1]) || !std::isfinite(np3[2])) continue;
      mesh.positions[p] = np3;
      moved[p] = 1;
    }
    // a move that would turn a face by more than kMaxTurnDeg or flatten it goes back, with the
    // moves of that face's other corners, until no face is turned that far
    const double cos_turn = std::cos(kMaxTurnDeg * M_PI / 180.0);
    for (bool again = true; again;) {
      again = false;
      for (size_t t = 0; t < nt; ++t) {
        const Tri& tr = mesh.triangles[t];
        const uint32_t p0 = mesh.wedge_position[tr[0]], p1 = mesh.wedge_position[tr[1]], p2 = mesh.wedge_position[tr[2]];
        if (!moved[p0] && !moved[p1] && !moved[p2]) continue;
        const V3 no = cross(v3(before[p1]) - v3(before[p0]), v3(before[p2]) - v3(before[p0]));
        const V3 nn = cross(pos(tr[1]) - pos(tr[0]), pos(tr[2]) - pos(tr[0]));
        const double lo = length(no), ln = length(nn);
        if (!(lo > 0) || (ln > 1e-6 * lo && dot(no, nn) >= cos_turn * lo * ln)) continue;
        for (uint32_t p : {p0, p1, p2})
          if (moved[p]) mesh.positions[p] = before[p], moved[p] = 0, ++st.moves_undone;
        again = true;
      }
    }
    for (size_t p = 0; p < np; ++p) st.moves += moved[p];
  }
  if (stats) *stats = st;
  return Status::ok();
}

}  // namespace veneer::core
