// Texture-preserving edge-collapse decimation on a compact indexed structure.
//
// References:
//   Z.-G. Pan, C.-H. Xian et al., Texture-preserving decimation of furniture models, JCST 2019.
//   M. Garland, P. Heckbert, Surface simplification using quadric error metrics, SIGGRAPH 1997.
//   H. Hoppe, Progressive meshes, SIGGRAPH 1996.
//   H. Hoppe, New quadric metric for simplifying meshes with appearance attributes, VIS 1999.
//
// note: OpenMesh's halfedge kernel is not used in the hot loop. A collapse here touches a few
// arrays (triangle corners and their cached positions, a per-position triangle list, a quadric)
// and the priority queue is lazy: a collapse re-scores and pushes the edges around the kept
// vertex, whose older entries are then recognised as superseded by a serial and dropped unseen;
// other entries are re-scored when popped and re-queued when their cost went up.
#include "core/decimate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "core/geometry_internal.h"
#include "core/json_read.h"
#include "core/mesh_query.h"
#include "core/texture_contrast.h"

namespace veneer::core {
namespace {

constexpr uint32_t kNone = 0xffffffffu;
constexpr double kInf = std::numeric_limits<double>::infinity();

using namespace geom;

// Area-weighted plane quadric: sum w (n.x + d)^2, and the weight sum.
struct Quadric {
  double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0, b0 = 0, b1 = 0, b2 = 0, c = 0, w = 0;

  void add_plane(V3 n, double d, double weight) {
    a00 += weight * n.x * n.x;
    a01 += weight * n.x * n.y;
    a02 += weight * n.x * n.z;
    a11 += weight * n.y * n.y;
    a12 += weight * n.y * n.z;
    a22 += weight * n.z * n.z;
    b0 += weight * n.x * d;
    b1 += weight * n.y * d;
    b2 += weight * n.z * d;
    c += weight * d * d;
    w += weight;
  }
  Quadric& operator+=(const Quadric& q) {
    a00 += q.a00, a01 += q.a01, a02 += q.a02, a11 += q.a11, a12 += q.a12, a22 += q.a22;
    b0 += q.b0, b1 += q.b1, b2 += q.b2, c += q.c, w += q.w;
    return *this;
  }
  Quadric& operator-=(const Quadric& q) {
    a00 -= q.a00, a01 -= q.a01, a02 -= q.a02, a11 -= q.a11, a12 -= q.a12, a22 -= q.a22;
    b0 -= q.b0, b1 -= q.b1, b2 -= q.b2, c -= q.c, w -= q.w;
    return *this;
  }
  double eval(V3 p) const {
    double v = a00 * p.x * p.x + a11 * p.y * p.y + a22 * p.z * p.z +
               2 * (a01 * p.x * p.y + a02 * p.x * p.z + a12 * p.y * p.z) +
               2 * (b0 * p.x + b1 * p.y + b2 * p.z) + c;
    return std::max(v, 0.0);
  }
  // Minimiser of eval; false when the system is ill-conditioned.
  bool optimum(V3* p) const {
    double m00 = a11 * a22 - a12 * a12, m01 = a02 * a12 - a01 * a22, m02 = a01 * a12 - a02 * a11;
    double det = a00 * m00 + a01 * m01 + a02 * m02;
    double scale = a00 + a11 + a22;
    if (!(std::fabs(det) > 1e-9 * scale * scale * scale) || scale <= 0) return false;
    double m11 = a00 * a22 - a02 * a02, m12 = a01 * a02 - a00 * a12, m22 = a00 * a11 - a01 * a01;
    double inv = -1.0 / det;
    p->x = inv * (m00 * b0 + m01 * b1 + m02 * b2);
    p->y = inv * (m01 * b0 + m11 * b1 + m12 * b2);
    p->z = inv * (m02 * b0 + m12 * b1 + m22 * b2);
    return std::isfinite(p->x) && std::isfinite(p->y) && std::isfinite(p->z);
  }
};

// ---- the collapse rules, as a table -----------------------------------------------------------

enum Kind : uint8_t { kInterior = 0, kSeam = 1, kLocked = 2 };

enum Rule : uint8_t {
  kForbidden,
  kGeneral,    // both interior: optimal placement, attributes interpolated
  kAlongSeam,  // both on the seam, edge on the seam: removed vertex slides onto the kept one
  kOntoSeam,   // interior onto seam vertex: kept stays, removed corners take its wedges
  kFree,       // last resort: kept stays; wedges of the removed vertex that no edge face carries
               // over move with their corners to the kept position (the seam changes shape)
};

// kRules[kind of removed][kind of kept][edge lies on a seam]
// (locked vertices never move and are never removed; collapsing onto one keeps it in place)
constexpr Rule kRules[3][3][2] = {
    /*                      kept interior        kept seam             kept locked          */
    /* removed interior */ {{kGeneral, kFree},   {kOntoSeam, kFree},   {kOntoSeam, kForbidden}},
    /* removed seam     */ {{kFree, kFree},      {kFree, kAlongSeam},  {kForbidden, kAlongSeam}},
    /* removed locked   */ {{kForbidden, kForbidden}, {kForbidden, kForbidden}, {kForbidden, kForbidden}},
};

struct Stage {
  double alpha;      // multiple of max E_shape; infinity = off
  double epsilon;    // largest E_seam
  bool onto_seam;    // kOntoSeam allowed
  bool free;         // kFree allowed
  double normal_angle_deg;  // largest face-normal turn
  bool last_resort = false;  // kFree priced above every shape-keeping distance
};

// The shared queue's price of a stage 4 collapse, per average vertex's share of the surface
// (decimate.h): cheap enough to come before costlier collapses of the other rules, dear enough
// to come after their cheap ones.
constexpr double kReshapeCost = 1e-3;

// A part with fewer seam vertices than this fraction of its vertices keeps stage 4 for the last
// queue (decimate.h).
constexpr double kSparseSeams = 0.1;

// The weight of an open border's constraint planes, per squared edge length (decimate.h).
constexpr double kBorderWeight = 10;

struct Candidate {
  double cost = kInf;
  double shape = 0;  // E_shape, normalised
  double dist2 = 0;  // mean squared plane distance of the placement, of the diagonal squared
  double seam = 0;   // E_seam
  uint32_t removed = kNone, kept = kNone;
  uint32_t seam_next = kNone;  // kAlongSeam: the removed vertex's other seam neighbour
  Rule rule = kForbidden;
  V3 pos{0, 0, 0};
};

// A queued collapse candidate. The edge is named by a half-edge (triangle * 3 + corner, from that
// corner's position to the next one's), which stays valid while the triangle lives; `serial`
// says when it was queued, so an entry queued before one of its endpoints was re-scored is
// recognised as superseded without evaluating it again. The top bit of `serial` marks an entry
// scored from the half-edge's second position.
struct HeapEntry {
  double cost;
  uint32_t edge;
  uint32_t serial;
};
constexpr uint32_t kReversed = 0x80000000u;
constexpr uint32_t kPriced = 0x40000000u;  // the cost includes the attribute terms (default mode)
constexpr uint32_t kMaxSerial = 0x3ffffff0u;

// A 4-ary min-heap on cost: half the levels of a binary heap and the four children of a node
// side by side in memory, which matters since most of a pop is waiting for cache misses.
class CostHeap {
 public:
  bool empty() const { return h_.empty(); }
  size_t size() const { return h_.size(); }
  size_t capacity() const { return h_.capacity(); }
  std::vector<HeapEntry>& entries() { return h_; }  // for bulk filling or filtering, then heapify()
  void push(const HeapEntry& e) {
    size_t i = h_.size();
    h_.push_back(e);
    while (i > 0) {
      size_t parent = (i - 1) / 4;
      if (!(e.cost < h_[parent].cost)) break;
      h_[i] = h_[parent];
      i = parent;
    }
    h_[i] = e;
  }
  double min_cost() const { return h_.empty() ? kInf : h_.front().cost; }
  HeapEntry pop() {
    HeapEntry top = h_.front();
    HeapEntry last = h_.back();
    h_.pop_back();
    if (!h_.empty()) sift_down(0, last);
    return top;
  }
  void heapify() {
    const size_t n = h_.size();
    if (n < 2) return;
    for (size_t i = (n - 2) / 4 + 1; i-- > 0;) sift_down(i, h_[i]);
  }

 private:
  void sift_down(size_t i, const HeapEntry e) {
    const size_t n = h_.size();
    for (;;) {
      size_t first = 4 * i + 1;
      if (first >= n) break;
      size_t best = first, end = std::min(first + 4, n);
      for (size_t c = first + 1; c < end; ++c)
        if (h_[c].cost < h_[best].cost) best = c;
      if (!(h_[best].cost < e.cost)) break;
      h_[i] = h_[best];
      i = best;
    }
    h_[i] = e;
  }
  std::vector<HeapEntry> h_;
};

// Grows a log array by a quarter rather than doubling: the log is part of the result and its
// slack would count against peak memory.
template <class T>
void make_room(std::vector<T>& v, size_t n) {
  if (v.size() + n > v.capacity()) v.reserve(std::max(v.size() + n, v.capacity() + v.capacity() / 4 + 16));
}

class Decimator {
 public:
  // see_through: per material, whether it blends or masks (its alphaMode), which the shape
  // weight of its texture contrast applies to (decimate.h)
  Decimator(Mesh mesh, const DecimateOptions& o, std::vector<uint8_t> see_through)
      : opt_(o), mesh_(std::move(mesh)), see_through_(std::move(see_through)) {
    separate_parts_at_nonmanifold_edges(mesh_);
    for (double w : o.material_texture_weight) material_tw_.push_back(o.texture_weight * (std::isfinite(w) && w > 0 ? w : 0.0));
  }

  Status run(DecimateResult* out);

 private:
  using Corners = std::array<uint32_t, 3>;
  struct Tris {  // one position's triangle list, a view into pool_
    const uint32_t* first;
    const uint32_t* last;
    const uint32_t* begin() const { return first; }
    const uint32_t* end() const { return last; }
    size_t size() const { return size_t(last - first); }
  };

  // topology helpers; tpos_ caches each triangle's three positions (kNone once it is removed)
  Tris tris(uint32_t v) const {
    const uint32_t* b = pool_.data() + vt_begin_[v];
    return {b, b + vt_size_[v]};
  }
  bool alive(uint32_t t) const { return tpos_[t][0] != kNone; }
  int corner_of(uint32_t t, uint32_t p) const {
    const Corners& c = tpos_[t];
    return c[0] == p ? 0 : c[1] == p ? 1 : c[2] == p ? 2 : -1;
  }
  uint32_t wedge_at(uint32_t t, uint32_t p) const { return mesh_.triangles[t][corner_of(t, p)]; }
  void edge_faces(uint32_t a, uint32_t b, uint32_t* f, int* n) const {
    *n = 0;
    // read from b's side when a has more triangles and many (a hub of high valence; below that
    // the order of the faces found stays a's, which paper mode's sums depend on)
    const Tris ta = tris(a), tb = tris(b);
    if (ta.size() > opt_.high_valence && tb.size() < ta.size()) std::swap(a, b);
    for (uint32_t t : tris(a)) {
      const Corners& c = tpos_[t];
      if (c[0] == b || c[1] == b || c[2] == b) {
        if (*n < 3) f[*n] = t;
        ++*n;
      }
    }
  }
  uint32_t next_stamp() {
    if (++stamp_ == 0) {
      std::fill(mark_.begin(), mark_.end(), 0);
      stamp_ = 1;
    }
    return stamp_;
  }
  bool edge_on_seam(uint32_t a, uint32_t b) const;
  // edge_on_seam's test on the n faces f of edge (a, b) (at most 3 stored)
  bool faces_make_seam(uint32_t a, uint32_t b, const uint32_t* f, int n) const;
  int seam_neighbours(uint32_t v, uint32_t* out, int max) const;
  // seam_neighbours()'s scratch for vertices of high valence: per position, the serial of the
  // last call that met it and its group there
  mutable std::vector<uint32_t> near_stamp_, near_slot_;
  mutable uint32_t near_serial_ = 0;
  // ...and its last answer for such a vertex, while no collapse or dropped part has changed the
  // mesh (re-scoring the k edges of a vertex of valence k asks k times)
  mutable uint32_t near_cached_ = kNone;
  mutable uint64_t near_cached_serial_ = 0;
  mutable int near_cached_n_ = 0;
  mutable uint32_t near_cached_out_[16];
  uint64_t topology_serial_ = 1;  // advanced by every change of the triangles or vertex kinds
  void face_plane(uint32_t t, V3* n, double* d, double* area) const;
  Quadric current_quadric(uint32_t v) const;
  // what a kFree collapse adds to its distance: in the shared queue kReshapeCost times the
  // removed vertex's share of the surface (in units of an average vertex's); in the last-resort
  // queue 1.0, above any distance that keeps the shape
  double free_cost(Rule rule, uint32_t u, const Stage& st) const {
    if (rule != kFree) return 0;
    return st.last_resort ? 1.0 : kReshapeCost * std::max(quadric_[u].w / mean_weight_, 1e-30);
  }

  void classify_vertices(DecimateResult* out);
  Candidate evaluate(uint32_t a, uint32_t b, const Stage& st) const;
  // With `bound`, a stage 4 collapse that cannot cost less than bound (or, with ties_win, no more
  // than it) is not finished: its cost is left infinite.
  Candidate evaluate_direction(uint32_t removed, uint32_t kept, Rule rule, const Stage& st, double bound = kInf,
                               bool ties_win = true) const;
  double free_chord(uint32_t u, uint32_t v) const;
  // Whether collapse c keeps the mesh valid. With `priced` (default mode, attribute terms on),
  // first sets *priced to c.cost plus the attribute terms and, when that exceeds `bound`, returns
  // true without the remaining tests: the caller queues c again at that cost.
  bool legal(const Candidate& c, double bound = kInf, double* priced = nullptr);
  // Face t after the collapse (u and v at pnew) is not degenerate and its normal turns by less
  // than acos(cos_max). Either way the face as it would be goes to after_ (the first 64), where
  // attribute_cost() reads it.
  bool geometry_ok(uint32_t t, uint32_t u, uint32_t v, V3 pnew, double cos_max);
  bool uv_ok(uint32_t t, const Candidate& c);
  uint32_t mapped(uint32_t w, Rule rule);
  void interpolate_attributes(const Candidate& c);
  // Default mode: the attribute terms of the ranking (decimate.h) for a candidate legal()
  // accepted (they read the wedge map and attributes legal() left).
  double attribute_cost(const Candidate& c);
  void perform(const Candidate& c, int stage);
  // The relaxation stage (decimate.h) a collapse taken in queue `pass` needed.
  int relaxation_of(const Candidate& c, size_t pass) const;
  void set_tris(uint32_t v, const std::vector<uint32_t>& list);
  void remove_tri(uint32_t p, uint32_t t);
  void compact_pool(size_t extra);

  // the queue
  bool entry_edge(const HeapEntry& e, uint32_t* a, uint32_t* b) const;
  void push(const HeapEntry& e);
  void compact_heap();
  void push_edges_of(uint32_t v, const Stage& st);
  void push_all(const Stage& st);

  const DecimateOptions& opt_;
  Mesh mesh_;
  std::vector<double> material_tw_;  // texture_weight times each material's factor
  std::vector<uint8_t> see_through_;  // per material: alphaMode BLEND or MASK
  double texture_weight_of(uint32_t material) const {
    return material < material_tw_.size() ? material_tw_[material] : opt_.texture_weight;
  }
  std::vector<Corners> tpos_;
  // per-position triangle lists in one pool, each in a block [owner, room, triangles...]: a list
  // that outgrows its room moves to the end (its old block is marked kNone), and the pool is
  // repacked in place when full
  std::vector<uint32_t> pool_;
  std::vector<uint32_t> vt_begin_, vt_size_;  // where each list's triangles start, how many
  size_t pool_used_ = 0;
  std::vector<uint8_t> kind_;
  std::vector<uint8_t> late_;  // per position: in a part with few seams (stage 4 waits for the last queue)
  std::vector<Quadric> quadric_;
  CostHeap heap_;
  std::vector<uint32_t> last_push_;  // per position: serial of its last re-scoring
  uint32_t serial_ = 0;
  double inv_diag2_ = 1;
  double max_shape_ = 0;
  double mean_weight_ = 1;
  double pushed_max_shape_ = 0;  // largest E_shape push_all queued
  double cos_max_angle_ = 0;
  double cos_free_angle_ = -1;     // kFree collapses may turn face normals this far in any stage
  size_t faces_ = 0;
  size_t endpoint_floor_ = 0;  // kEndpoint while more faces than this are left
  size_t collapse_count_ = 0;
  double error_sum_ = 0, error_max_ = 0;  // over the collapses taken
  size_t attr_stride_ = 0;

  // scratch, reused between collapses
  std::vector<uint32_t> mark_;
  uint32_t stamp_ = 0;
  std::vector<std::pair<uint32_t, uint32_t>> wedge_map_;
  std::vector<uint32_t> rehome_;  // wedges of u that move to v (kFree)
  // drop_parts_below: the parts that may be deleted whole, cheapest first; drop_tris_ holds
  // their triangles, each part's a run [first, first + count)
  struct DropPart {
    double cost;
    double size;  // bounding-box diagonal, of the model's
    uint32_t first, count;
  };
  std::vector<DropPart> drops_;
  std::vector<uint32_t> drop_tris_;
  size_t next_drop_ = 0;
  void find_droppable_parts();
  double next_drop_cost() const { return next_drop_ < drops_.size() ? drops_[next_drop_].cost : kInf; }
  // Deletes the next part if its live faces leave the count at the target or above; either way
  // it is no longer a candidate.
  void drop_next_part();
  // legal()'s surviving faces as they would be after the collapse, in tris(u), tris(v) order
  struct AfterFace {
    V3 q[3];
    double a3;  // twice the area
    uint32_t t;
    uint32_t w[3];  // attribute_cost(): the wedges after the collapse
    double tw;      // attribute_cost(): the material's texture weight
  };
  std::array<AfterFace, 64> after_;
  size_t n_after_ = 0;
  std::vector<float> new_attr_;  // attributes for the kept wedge (general collapses)
  uint32_t new_attr_wedge_ = kNone;
  std::vector<uint32_t> list_;   // a triangle list being rebuilt

  DecimateResult* out_ = nullptr;
};

bool Decimator::edge_on_seam(uint32_t a, uint32_t b) const {
  // an interior vertex has one wedge, one material and no border edge, so an edge that starts at
  // one lies on a seam only where a seam ends inside a chart (a slit); legal() refuses those
  // through the wedge map, so the table may treat them as off the seam
  if (kind_[a] == kInterior || kind_[b] == kInterior) return false;
  uint32_t f[3];
  int n;
  edge_faces(a, b, f, &n);
  return faces_make_seam(a, b, f, n);
}

bool Decimator::faces_make_seam(uint32_t a, uint32_t b, const uint32_t* f, int n) const {
  if (n != 2) return true;  // a border (or non-manifold) edge counts as a seam
  if (mesh_.triangle_material[f[0]] != mesh_.triangle_material[f[1]]) return true;
  uint32_t wa0 = wedge_at(f[0], a), wa1 = wedge_at(f[1], a);
  uint32_t wb0 = wedge_at(f[0], b), wb1 = wedge_at(f[1], b);
  return !((wa0 == wa1 || mesh_.same_attributes(wa0, wa1)) && (wb0 == wb1 || mesh_.same_attributes(wb0, wb1)));
}

int Decimator::seam_neighbours(uint32_t v, uint32_t* out, int max) const {
  if (kind_[v] == kInterior) return 0;  // edge_on_seam is false on every edge of v
  // one pass over v's triangles gathers, for each neighbour that could share a seam edge with v
  // (not interior), the faces on that edge; each edge is then tested once (edge_on_seam's test,
  // without its own pass to find the faces). At most two neighbours per triangle.
  struct Near {
    uint32_t w;
    int n;         // faces on edge (v, w)
    uint32_t f[3];  // the first three
  };
  const Tris ts = tris(v);
  const bool high = ts.size() > opt_.high_valence;
  if (high && v == near_cached_ && near_cached_serial_ == topology_serial_ && max <= 16) {
    for (int i = 0; i < std::min(near_cached_n_, max); ++i) out[i] = near_cached_out_[i];
    return near_cached_n_;
  }
  Near local[64];
  std::vector<Near> heap;  // more than 32 triangles
  int nc = 0;
  Near* near = local;
  if (!high) {
    if (2 * ts.size() > 64) heap.resize(2 * ts.size()), near = heap.data();
    for (uint32_t t : ts) {
      int k = corner_of(t, v);
      for (int j = 1; j <= 2; ++j) {
        uint32_t w = tpos_[t][(k + j) % 3];
        if (kind_[w] == kInterior) continue;
        int i = 0;
        while (i < nc && near[i].w != w) ++i;
        if (i == nc) near[nc++] = {w, 0, {}};
        if (near[i].n < 3) near[i].f[near[i].n] = t;
        ++near[i].n;
      }
    }
  } else {
    // the same groups, in the same order, found through a slot per position instead of a search
    // per corner, which made a vertex of valence k cost k^2 per call (a 5,000-triangle fan took a
    // minute once its hub had collapsed onto the rim); the slots are made the first time a vertex
    // of such valence is met, so most meshes never pay their memory
    if (near_stamp_.size() != kind_.size()) near_stamp_.assign(kind_.size(), 0), near_slot_.assign(kind_.size(), 0);
    if (++near_serial_ == 0) std::fill(near_stamp_.begin(), near_stamp_.end(), 0), near_serial_ = 1;
    heap.reserve(2 * ts.size());
    for (uint32_t t : ts) {
      int k = corner_of(t, v);
      for (int j = 1; j <= 2; ++j) {
        uint32_t w = tpos_[t][(k + j) % 3];
        if (kind_[w] == kInterior) continue;
        if (near_stamp_[w] != near_serial_) {
          near_stamp_[w] = near_serial_;
          near_slot_[w] = uint32_t(heap.size());
          heap.push_back({w, 0, {}});
        }
        Near& g = heap[near_slot_[w]];
        if (g.n < 3) g.f[g.n] = t;
        ++g.n;
      }
    }
    near = heap.data();
    nc = int(heap.size());
  }
  int n = 0;
  for (int i = 0; i < nc; ++i) {
    if (!faces_make_seam(v, near[i].w, near[i].f, near[i].n)) continue;
    if (n < max) out[n] = near[i].w;
    if (high && n < 16) near_cached_out_[n] = near[i].w;
    ++n;
  }
  if (high) near_cached_ = v, near_cached_serial_ = topology_serial_, near_cached_n_ = n;
  return n;
}

void Decimator::face_plane(uint32_t t, V3* n, double* d, double* area) const {
  const Corners& c = tpos_[t];
  V3 p0 = v3(mesh_.positions[c[0]]), p1 = v3(mesh_.positions[c[1]]), p2 = v3(mesh_.positions[c[2]]);
  V3 cr = cross(p1 - p0, p2 - p0);
  double len = length(cr);
  *area = 0.5 * len;
  *n = len > 0 ? cr * (1.0 / len) : V3{0, 0, 0};
  *d = -dot(*n, p0);
}

Quadric Decimator::current_quadric(uint32_t v) const {
  Quadric q;
  for (uint32_t t : tris(v)) {
    V3 n;
    double d, area;
    face_plane(t, &n, &d, &area);
    q.add_plane(n, d, opt_.weight == DecimateOptions::Weight::kArea ? area : 1.0);
  }
  return q;
}

// A stage 4 collapse of seam vertex u onto v: the seam or border lines through u now end at v
// instead; how far u lies from the nearest of them, squared, of the diagonal squared, weighted
// by u's share of the surface like a stage 2 chord (on a flat sheet the planes alone would let
// its border erode for nothing).
double Decimator::free_chord(uint32_t u, uint32_t v) const {
  uint32_t nb[16];
  const int n = std::min(seam_neighbours(u, nb, 16), 16);
  const V3 pu = v3(mesh_.positions[u]), pv = v3(mesh_.positions[v]);
  double best = kInf;
  for (int i = 0; i < n; ++i) {
    if (nb[i] == v) continue;
    const V3 vx = v3(mesh_.positions[nb[i]]) - pv, vu = pu - pv;
    const double lx = dot(vx, vx), s = lx > 0 ? std::clamp(dot(vu, vx) / lx, 0.0, 1.0) : 0.0;
    const V3 off = vu - vx * s;
    best = std::min(best, dot(off, off));
  }
  if (best == kInf) best = dot(pu - pv, pu - pv);  // u's only seam edge goes to v: it vanishes
  return best * inv_diag2_ * std::max(quadric_[u].w / mean_weight_, 1e-30);
}

Candidate Decimator::evaluate_direction(uint32_t u, uint32_t v, Rule rule, const Stage& st, double bound,
                                        bool ties_win) const {
  Candidate c;
  c.removed = u;
  c.kept = v;
  c.rule = rule;
  double seam = rule == kFree ? 2.0 : 0.0;  // ranks last-resort collapses by shape among themselves
  double chord = 0;  // default mode: how far the seam line moves, squared, of the diagonal squared
  if (rule == kAlongSeam) {
    // the removed vertex must sit inside a seam run: exactly two seam edges, one towards v
    uint32_t nb[3];
    int n = seam_neighbours(u, nb, 3);
    if (n != 2) return Candidate{};
    uint32_t x = nb[0] == v ? nb[1] : nb[0];
    c.seam_next = x;
    V3 pu = v3(mesh_.positions[u]);
    V3 e0 = v3(mesh_.positions[v]) - pu, e1 = v3(mesh_.positions[x]) - pu;
    double l = length(e0) * length(e1);
    seam = l > 0 ? std::clamp(1.0 + dot(e0, e1) / l, 0.0, 2.0) : 2.0;
    if (seam > st.epsilon) return Candidate{};
    // distance from u to the chord v-x that replaces its two seam edges
    V3 vx = v3(mesh_.positions[x]) - v3(mesh_.positions[v]);
    double lx = dot(vx, vx);
    V3 vu = pu - v3(mesh_.positions[v]);
    chord = lx > 0 ? dot(cross(vu, vx), cross(vu, vx)) / lx * inv_diag2_ : dot(vu, vu) * inv_diag2_;
    // weighted like E_shape's total: moving the border of large faces costs more pixels
    if (!opt_.paper) chord *= std::max(quadric_[u].w / mean_weight_, 1e-30);
  }
  Quadric q = quadric_[u];
  q += quadric_[v];
  if (opt_.paper) {
    // NF(u) U NF(v): the faces on the edge were counted twice
    uint32_t f[3];
    int nf;
    edge_faces(u, v, f, &nf);
    for (int i = 0; i < std::min(nf, 3); ++i) {
      V3 n;
      double d, area;
      face_plane(f[i], &n, &d, &area);
      Quadric e;
      e.add_plane(n, d, opt_.weight == DecimateOptions::Weight::kArea ? area : 1.0);
      q -= e;
    }
  }
  V3 pu = v3(mesh_.positions[u]), pv = v3(mesh_.positions[v]);
  V3 p = pv;
  if (rule == kGeneral) {
    if (!q.optimum(&p)) {
      // ill-conditioned (flat or cylindrical region): the best of v1, v2 and the midpoint
      V3 mid = (pu + pv) * 0.5;
      p = pu;
      if (q.eval(pv) < q.eval(p)) p = pv;
      if (q.eval(mid) < q.eval(p)) p = mid;
    } else {
      // keep the placement near the edge; far optima come from near-singular systems
      double el = length(pv - pu);
      V3 mid = (pu + pv) * 0.5;
      if (length(p - mid) > 2 * el) {
        p = q.eval(pu) < q.eval(pv) ? pu : pv;
        if (q.eval(mid) < q.eval(p)) p = mid;
      }
    }
  }
  if (rule == kGeneral && !opt_.paper && opt_.placement == DecimateOptions::Placement::kEndpoint && faces_ > endpoint_floor_) {
    // a half-edge collapse: the end with the smaller error stays (v on ties)
    if (q.eval(pu) < q.eval(pv)) {
      p = pu;
      std::swap(c.removed, c.kept);
    } else {
      p = pv;
    }
  }
  // paper: the weighted mean over the faces around u and v; default: the weighted total (in units
  // of an average vertex's weight), so collapses among small faces cost less than among large
  // ones, as they change fewer pixels
  double w = opt_.paper ? (q.w > 0 ? q.w : 1.0) : mean_weight_;
  double qp = q.eval(p);
  c.shape = qp / w * inv_diag2_;
  c.dist2 = qp / (q.w > 0 ? q.w : 1.0) * inv_diag2_;
  if (c.shape > st.alpha * max_shape_) return Candidate{};
  c.pos = p;
  c.seam = seam;
  // the paper ranks by its mixed energy; the default mode ranks by distance (shape error plus how
  // far a seam or border line moves), keeping E_seam as a legality threshold per stage
  c.cost = opt_.paper ? opt_.lambda * c.shape + (1 - opt_.lambda) * seam : c.shape + chord + free_cost(rule, u, st);
  if (rule == kFree && kind_[u] == kSeam && !opt_.paper) {
    // the chord only adds: a collapse already no better than `bound` without it is not needed
    if (ties_win ? c.cost > bound : c.cost >= bound) return Candidate{};
    c.cost += free_chord(u, v);
  }
  return c;
}

Candidate Decimator::evaluate(uint32_t a, uint32_t b, const Stage& st) const {
  // neither end may move (kRules' last row): no need to find the edge's faces, which for two
  // non-manifold vertices (the spine of a book of pages) means walking every page
  if (kind_[a] == kLocked && kind_[b] == kLocked) return Candidate{};
  bool on_seam = edge_on_seam(a, b);
  Rule ab = kRules[kind_[a]][kind_[b]][on_seam], ba = kRules[kind_[b]][kind_[a]][on_seam];
  // the stage's gates; a part with few seams re-shapes them (kFree) in the last queue only
  auto gate = [&](Rule r, uint32_t removed) {
    if ((r == kOntoSeam && !st.onto_seam) || (r == kFree && !st.free)) return kForbidden;
    if (r == kFree && !st.last_resort && !late_.empty() && late_[removed]) return kForbidden;
    return r;
  };
  ab = gate(ab, a);
  ba = gate(ba, b);
  Candidate best;
  if (ab == kGeneral) return evaluate_direction(a, b, ab, st);  // symmetric
  if (ab == kFree && ba != kForbidden && ba != kFree) {
    // the other direction first, so the stage 4 one can stop early (a wins ties, as below)
    Candidate c = evaluate_direction(b, a, ba, st);
    best = evaluate_direction(a, b, ab, st, c.cost, true);
    return c.cost < best.cost ? c : best;
  }
  if (ab != kForbidden) best = evaluate_direction(a, b, ab, st);
  if (ba != kForbidden) {
    Candidate c = evaluate_direction(b, a, ba, st, best.cost, false);
    if (c.cost < best.cost) best = c;
  }
  if (!(best.cost < kInf) && ab == kAlongSeam && ba == kAlongSeam) {
    // a seam edge that can slide neither way (both ends are seam junctions, or the seam bends
    // too much) may re-shape the seam instead, as stage 4 does off the seam edges
    if (gate(kFree, a) == kFree) best = evaluate_direction(a, b, kFree, st);
    if (gate(kFree, b) == kFree) {
      Candidate c = evaluate_direction(b, a, kFree, st, best.cost, false);
      if (c.cost < best.cost) best = c;
    }
  }
  return best;
}

// signed area of a triangle in UV set s
double uv_area(const Vec2& a, const Vec2& b, const Vec2& c) {
  return 0.5 * ((double(b[0]) - a[0]) * (double(c[1]) - a[1]) - (double(b[1]) - a[1]) * (double(c[0]) - a[0]));
}

bool Decimator::legal(const Candidate& c, double bound, double* priced) {
  const uint32_t u = c.removed, v = c.kept;
  uint32_t ef[3];
  int nef;
  edge_faces(u, v, ef, &nef);
  if (nef < 1 || nef > 2) return false;

  // link condition: the vertices adjacent to both u and v are exactly the edge faces' apexes
  const uint32_t stamp = next_stamp();
  for (uint32_t t : tris(u))
    for (uint32_t p : tpos_[t]) mark_[p] = stamp;
  int common = 0;
  for (uint32_t t : tris(v))
    for (uint32_t p : tpos_[t])
      if (p != u && p != v && mark_[p] == stamp) {
        mark_[p] = 0;  // count each vertex once
        ++common;
      }
  if (common != nef) return false;
  // a part never shrinks below a fan of its own, and no apex of a removed face is left bare
  size_t surviving = tris(u).size() + tris(v).size() - 2 * size_t(nef);
  if (surviving < (nef == 1 ? 2u : 3u)) return false;
  for (int i = 0; i < nef; ++i)
    for (uint32_t p : tpos_[ef[i]])
      if (p != u && p != v && vt_size_[p] < 2) return false;

  // wedge map: u's wedges become v's wedges, read off the edge faces
  wedge_map_.clear();
  for (int i = 0; i < nef; ++i) {
    uint32_t wu = wedge_at(ef[i], u), wv = wedge_at(ef[i], v);
    bool found = false;
    for (auto& [from, to] : wedge_map_)
      if (from == wu) {
        if (to != wv && !mesh_.same_attributes(to, wv)) {
          if (c.rule != kFree) return false;  // one wedge cannot go two ways
          to = kNone;                          // kFree: it moves with its corners instead
        }
        found = true;
      }
    if (!found) wedge_map_.push_back({wu, wv});
  }

  // per surviving face, the cheap position-only tests first, then the attribute interpolation
  // the UV tests need, and those; both passes keep the order of faces, so rehome_ lists u's
  // moving wedges in the same order as a single pass would
  auto on_edge = [&](uint32_t t) { return t == ef[0] || (nef > 1 && t == ef[1]); };
  // seam re-shaping may turn face normals as far in the shared queue as in the last stage
  const double cos_max = c.rule == kFree ? std::min(cos_max_angle_, cos_free_angle_) : cos_max_angle_;
  n_after_ = 0;
  for (uint32_t t : tris(u))
    if (!on_edge(t) && !geometry_ok(t, u, v, c.pos, cos_max)) return false;
  if (c.rule == kGeneral)  // v moves and its wedge changes; seam rules leave v's faces alone
    for (uint32_t t : tris(v))
      if (!on_edge(t) && !geometry_ok(t, u, v, c.pos, cos_max)) return false;

  rehome_.clear();
  if (c.rule == kGeneral) interpolate_attributes(c);
  else new_attr_wedge_ = kNone;
  if (priced) {
    // the attribute terms of the ranking: when they make this collapse dearer than `bound`
    // (the next entry's cost at most), the caller queues it again at *priced instead
    *priced = c.cost + attribute_cost(c);
    if (*priced > bound) return true;
  }
  for (uint32_t t : tris(u))
    if (!on_edge(t) && !uv_ok(t, c)) return false;
  if (c.rule == kGeneral)
    for (uint32_t t : tris(v))
      if (!on_edge(t) && !uv_ok(t, c)) return false;
  return true;
}

bool Decimator::geometry_ok(uint32_t t, uint32_t u, uint32_t v, V3 pnew, double cos_max) {
  V3 q_old[3], scratch[3];
  AfterFace* f = n_after_ < after_.size() ? &after_[n_after_++] : nullptr;
  V3* q_new = f ? f->q : scratch;
  for (int k = 0; k < 3; ++k) {
    uint32_t p = tpos_[t][k];
    q_old[k] = v3(mesh_.positions[p]);
    q_new[k] = (p == u || p == v) ? pnew : q_old[k];
  }
  V3 n_old = cross(q_old[1] - q_old[0], q_old[2] - q_old[0]);
  V3 n_new = cross(q_new[1] - q_new[0], q_new[2] - q_new[0]);
  double l_old = length(n_old), l_new = length(n_new);
  if (f) f->a3 = l_new, f->t = t;
  if (l_new <= 1e-14 * l_old || l_new == 0) return false;  // degenerate
  return !(l_old > 0 && dot(n_old, n_new) < cos_max * l_old * l_new);
}

// The wedge a corner of u names after the collapse: its image in the wedge map, or under kFree
// itself (it moves to v, noted in rehome_); kNone when no edge face carries it over.
uint32_t Decimator::mapped(uint32_t w, Rule rule) {
  for (auto& [from, to] : wedge_map_)
    if (from == w && to != kNone) return to;
  if (rule != kFree) return kNone;
  if (std::find(rehome_.begin(), rehome_.end(), w) == rehome_.end()) rehome_.push_back(w);
  return w;
}

// UV orientation, identical UVs and (onto a seam) stretch of the face after the collapse.
bool Decimator::uv_ok(uint32_t t, const Candidate& c) {
  const uint32_t u = c.removed, v = c.kept;
  uint32_t w_new[3];
  bool changed_uv = false;
  for (int k = 0; k < 3; ++k) {
    uint32_t w = mesh_.triangles[t][k];
    w_new[k] = w;
    if (tpos_[t][k] == u) {
      w_new[k] = mapped(w, c.rule);
      if (w_new[k] == kNone) return false;  // a side of u that no edge face carries over
      changed_uv = true;
    }
    if (w_new[k] == new_attr_wedge_ && new_attr_wedge_ != kNone) changed_uv = true;
  }
  if (!changed_uv) return true;
  double l_old = 0, l_new = 0;  // twice the face's area before and after, for the stretch test
  if (c.rule == kOntoSeam) {
    V3 q_old[3], q_new[3];
    for (int k = 0; k < 3; ++k) {
      uint32_t p = tpos_[t][k];
      q_old[k] = v3(mesh_.positions[p]);
      q_new[k] = (p == u || p == v) ? c.pos : q_old[k];
    }
    l_old = length(cross(q_old[1] - q_old[0], q_old[2] - q_old[0]));
    l_new = length(cross(q_new[1] - q_new[0], q_new[2] - q_new[0]));
  }
  for (size_t s = 0; s < mesh_.uv.size(); ++s) {
    Vec2 a_old[3], a_new[3];
    for (int k = 0; k < 3; ++k) {
      a_old[k] = mesh_.uv[s][mesh_.triangles[t][k]];
      a_new[k] = (w_new[k] == new_attr_wedge_ && new_attr_wedge_ != kNone) ? Vec2{new_attr_[2 * s], new_attr_[2 * s + 1]}
                                                                           : mesh_.uv[s][w_new[k]];
    }
    double ao = uv_area(a_old[0], a_old[1], a_old[2]), an = uv_area(a_new[0], a_new[1], a_new[2]);
    if (ao != 0 && (an == 0 || (ao > 0) != (an > 0))) return false;  // flipped or degenerate UVs
    if (s == 0) {
      // delta: a collapse may not create a triangle whose corners share a texture coordinate
      bool same_old = a_old[0] == a_old[1] || a_old[1] == a_old[2] || a_old[0] == a_old[2];
      bool same_new = a_new[0] == a_new[1] || a_new[1] == a_new[2] || a_new[0] == a_new[2];
      if (same_new && !same_old) return false;
      if (c.rule == kOntoSeam && ao != 0 && l_old > 0) {
        double r = (std::fabs(an) / l_new) / (std::fabs(ao) / l_old);
        if (r > 4.0 || r < 0.25) return false;  // texture stretched
      }
    }
  }
  return true;
}

// Default mode: the kept wedge takes the attributes interpolated at the placement's closest
// point on the old faces around u and v. Paper mode: those of the closer endpoint.
void Decimator::interpolate_attributes(const Candidate& c) {
  const uint32_t u = c.removed, v = c.kept;
  uint32_t wv = kNone, wu = kNone;
  for (auto& [from, to] : wedge_map_) {
    wu = from;
    wv = to;
  }
  new_attr_wedge_ = wv;
  new_attr_.assign(attr_stride_, 0.f);
  auto write_from = [&](uint32_t w, float weight) {
    size_t i = 0;
    for (const auto& set : mesh_.uv) {
      new_attr_[i++] += weight * set[w][0];
      new_attr_[i++] += weight * set[w][1];
    }
    if (mesh_.has_normals())
      for (int k = 0; k < 3; ++k) new_attr_[i++] += weight * mesh_.normal[w][k];
    if (mesh_.has_colors())
      for (int k = 0; k < 4; ++k) new_attr_[i++] += weight * mesh_.color[w][k];
  };
  if (opt_.paper) {
    double du = length(c.pos - v3(mesh_.positions[u])), dv = length(c.pos - v3(mesh_.positions[v]));
    write_from(du < dv ? wu : wv, 1.0f);
    return;
  }
  // closest point on the union of the two one-rings
  double best = kInf;
  uint32_t best_t = kNone;
  double bw[3] = {1, 0, 0};
  // true when the point lies on face t: no face is closer, and the search keeps the first face
  // at the least distance, so stopping changes nothing (a placement at u or v, as on a plane,
  // lies on every face of its fan)
  auto consider = [&](uint32_t t) {
    const Corners& tp = tpos_[t];
    V3 a = v3(mesh_.positions[tp[0]]), b = v3(mesh_.positions[tp[1]]), cc = v3(mesh_.positions[tp[2]]);
    double w[3];
    if (!closest_weights(c.pos, a, b, cc, w)) return false;
    V3 q = a * w[0] + b * w[1] + cc * w[2];
    double dist = length(q - c.pos);
    if (dist < best) {
      best = dist;
      best_t = t;
      bw[0] = w[0], bw[1] = w[1], bw[2] = w[2];
    }
    return dist == 0;
  };
  [&] {
    for (uint32_t t : tris(u))
      if (consider(t)) return;
    for (uint32_t t : tris(v))
      if (consider(t)) return;
  }();
  if (best_t == kNone) {
    write_from(wv, 1.0f);
    return;
  }
  for (int k = 0; k < 3; ++k) write_from(mesh_.triangles[best_t][k], float(bw[k]));
  if (mesh_.has_normals()) {
    size_t i = 2 * mesh_.uv.size();
    double l = std::sqrt(double(new_attr_[i]) * new_attr_[i] + double(new_attr_[i + 1]) * new_attr_[i + 1] +
                         double(new_attr_[i + 2]) * new_attr_[i + 2]);
    if (l > 0)
      for (int k = 0; k < 3; ++k) new_attr_[i + k] = float(new_attr_[i + k] / l);
  }
}


double Decimator::attribute_cost(const Candidate& c) {
  const uint32_t u = c.removed, v = c.kept;
  const bool use_uv = opt_.texture_weight > 0 && !mesh_.uv.empty();
  const bool use_normal = opt_.normal_weight > 0 && mesh_.has_normals();
  if (!use_uv && !use_normal && !(opt_.distance_weight > 0)) return 0;
  const size_t ni = 2 * mesh_.uv.size();  // the normal's place in new_attr_
  const bool new_attr = c.rule == kGeneral && new_attr_wedge_ != kNone;
  // attribute i of wedge w after the collapse
  auto attr = [&](uint32_t w, size_t i) -> double {
    if (new_attr && w == new_attr_wedge_) return new_attr_[i];
    if (i < ni) return mesh_.uv[i / 2][w][i % 2];
    return mesh_.normal[w][i - ni];
  };
  // the faces around the collapse as they will be (the two on the edge go): legal() tested
  // them and left their corners and areas, all positive, in after_
  using Face = AfterFace;
  const Face* faces = after_.data();
  const size_t nf = n_after_;
  for (size_t i = 0; i < nf; ++i) {
    AfterFace& f = after_[i];
    const Corners& tp = tpos_[f.t];
    for (int k = 0; k < 3; ++k) {
      uint32_t w = mesh_.triangles[f.t][k];
      if (tp[k] == u)
        for (const auto& [from, to] : wedge_map_)
          if (from == w && to != kNone) w = to;
      f.w[k] = w;
    }
    f.tw = texture_weight_of(mesh_.triangle_material[f.t]);
  }
  double total = 0;
  // vertex x's old place seen through the closest new face of the chart of wedge w_new: how far
  // it lies from the new faces, how far the texture slid (UV distance times the face's length
  // per UV unit) and how much the normal turned (times the face's size), squared
  auto deviation = [&](uint32_t x, uint32_t w_old, uint32_t w_new, double weight) {
    const V3 px = v3(mesh_.positions[x]);
    double best = kInf, bw_best[3] = {0, 0, 0};
    const Face* found = nullptr;
    for (size_t i = 0; i < nf; ++i) {
      const Face& f = faces[i];
      if (f.w[0] != w_new && f.w[1] != w_new && f.w[2] != w_new) continue;
      double bw[3];
      if (!closest_weights(px, f.q[0], f.q[1], f.q[2], bw)) continue;
      const double dist = length(f.q[0] * bw[0] + f.q[1] * bw[1] + f.q[2] * bw[2] - px);
      if (!(dist < best)) continue;
      best = dist;
      found = &f;
      bw_best[0] = bw[0], bw_best[1] = bw[1], bw_best[2] = bw[2];
      if (dist == 0) break;  // on this face: no later one can be closer (the first is kept)
    }
    if (!found) return;
    const Face& f = *found;
    const double* bw = bw_best;
    double cost = opt_.distance_weight * best * best;
    if (use_uv) {
      double tu[3], tv[3];
      for (int k = 0; k < 3; ++k) tu[k] = attr(f.w[k], 0), tv[k] = attr(f.w[k], 1);
      const double auv = std::fabs((tu[1] - tu[0]) * (tv[2] - tv[0]) - (tu[2] - tu[0]) * (tv[1] - tv[0]));
      if (auv > 0) {
        const double su = bw[0] * tu[0] + bw[1] * tu[1] + bw[2] * tu[2] - mesh_.uv[0][w_old][0];
        const double sv = bw[0] * tv[0] + bw[1] * tv[1] + bw[2] * tv[2] - mesh_.uv[0][w_old][1];
        cost += f.tw * (su * su + sv * sv) * (f.a3 / auv);
      }
    }
    if (use_normal) {
      double dn = 0;
      for (size_t k = 0; k < 3; ++k) {
        const double n = bw[0] * attr(f.w[0], ni + k) + bw[1] * attr(f.w[1], ni + k) + bw[2] * attr(f.w[2], ni + k);
        dn += (n - mesh_.normal[w_old][k]) * (n - mesh_.normal[w_old][k]);
      }
      cost += opt_.normal_weight * dn * f.a3;
    }
    if (std::isfinite(cost)) total += weight * cost;
  };
  for (const auto& [from, to] : wedge_map_)
    if (to != kNone) deviation(u, from, to, quadric_[u].w);
  if (new_attr) deviation(v, new_attr_wedge_, new_attr_wedge_, quadric_[v].w);
  // below the equivalent of moving an average vertex by 1e-5 of the diagonal the terms are
  // noise (interpolated normals renormalised, float UVs); counting them would only re-queue
  // entries in flat regions without changing which collapse is taken
  const double a = total / mean_weight_ * inv_diag2_;
  return a < 1e-10 ? 0 : a;
}

int Decimator::relaxation_of(const Candidate& c, size_t pass) const {
  if (opt_.paper) return 0;
  if (pass > 0 || c.rule == kFree) return 4;
  if (c.rule == kOntoSeam) return 3;
  if (c.seam > opt_.epsilon) return 2;
  if (c.shape > opt_.alpha * max_shape_) return 1;
  return 0;
}

void Decimator::perform(const Candidate& c, int stage) {
  ++topology_serial_;
  const uint32_t u = c.removed, v = c.kept;
  DecimateResult& r = *out_;
  Collapse rec{};
  rec.removed = u;
  rec.kept = v;
  rec.kept_before = mesh_.positions[v];
  rec.kept_after = {float(c.pos.x), float(c.pos.y), float(c.pos.z)};
  rec.removed_triangles[0] = rec.removed_triangles[1] = kNone;
  rec.corners_begin = uint32_t(r.corner_changes.size());
  rec.wedges_begin = uint32_t(r.wedge_changes.size());
  rec.error = float(std::sqrt(c.dist2));
  rec.stage = uint8_t(stage);

  uint32_t ef[3], apex[2];
  int nef;
  edge_faces(u, v, ef, &nef);
  const bool log = opt_.keep_log;
  if (log) make_room(r.corner_changes, 3 * size_t(nef) + tris(u).size());
  for (int i = 0; i < nef; ++i) {
    uint32_t t = ef[i];
    rec.removed_triangles[i] = t;
    for (uint32_t p : tpos_[t])
      if (p != u && p != v) apex[i] = p;
    tpos_[t] = {kNone, kNone, kNone};
    if (log)
      for (int k = 0; k < 3; ++k) r.corner_changes.push_back({t * 3 + k, mesh_.triangles[t][k]});
    --faces_;
  }
  for (uint32_t t : tris(u)) {
    if (!alive(t)) continue;
    int k = corner_of(t, u);
    tpos_[t][k] = v;  // a remapped corner names a wedge of v, a rehomed one a wedge that moves to v
    uint32_t w = mesh_.triangles[t][k];
    uint32_t to = kNone;
    for (auto& [from, dst] : wedge_map_)
      if (from == w) to = dst;
    if (to == kNone) continue;  // rehomed: the corner keeps its wedge, the wedge moves to v
    if (log) r.corner_changes.push_back({t * 3 + uint32_t(k), w});
    mesh_.triangles[t][k] = to;
  }
  rec.moves_begin = uint32_t(r.wedge_moves.size());
  if (log) make_room(r.wedge_moves, rehome_.size());
  for (uint32_t w : rehome_) {
    if (log) r.wedge_moves.push_back({w, mesh_.wedge_position[w]});
    mesh_.wedge_position[w] = v;
  }
  rec.moves_end = uint32_t(r.wedge_moves.size());
  if (new_attr_wedge_ != kNone) {
    uint32_t w = new_attr_wedge_;
    if (log) {
      make_room(r.wedge_changes, 1);
      make_room(r.old_attributes, attr_stride_);
      r.wedge_changes.push_back({w, uint32_t(r.old_attributes.size() / std::max<size_t>(attr_stride_, 1))});
      for (auto& set : mesh_.uv) {
        r.old_attributes.push_back(set[w][0]);
        r.old_attributes.push_back(set[w][1]);
      }
      if (mesh_.has_normals()) r.old_attributes.insert(r.old_attributes.end(), mesh_.normal[w].begin(), mesh_.normal[w].end());
      if (mesh_.has_colors()) r.old_attributes.insert(r.old_attributes.end(), mesh_.color[w].begin(), mesh_.color[w].end());
    }
    size_t i = 0;
    for (auto& set : mesh_.uv) {
      set[w][0] = new_attr_[i++];
      set[w][1] = new_attr_[i++];
    }
    if (mesh_.has_normals())
      for (int k = 0; k < 3; ++k) mesh_.normal[w][k] = new_attr_[i++];
    if (mesh_.has_colors())
      for (int k = 0; k < 4; ++k) mesh_.color[w][k] = new_attr_[i++];
  }
  mesh_.positions[v] = rec.kept_after;
  rec.corners_end = uint32_t(r.corner_changes.size());
  rec.wedges_end = uint32_t(r.wedge_changes.size());
  ++collapse_count_;
  error_sum_ += double(rec.error);
  error_max_ = std::max(error_max_, double(rec.error));
  if (log) {
    make_room(r.collapses, 1);
    r.collapses.push_back(rec);
  }

  // v's triangle list becomes the alive triangles of both (v's first, then u's, in order)
  list_.clear();
  for (uint32_t t : tris(v))
    if (alive(t)) list_.push_back(t);
  for (uint32_t t : tris(u))
    if (alive(t)) list_.push_back(t);
  set_tris(v, list_);
  pool_[vt_begin_[u] - 2] = kNone;  // u's block is free
  vt_size_[u] = 0;
  for (int i = 0; i < nef; ++i) remove_tri(apex[i], ef[i]);
  kind_[u] = kLocked;
  if (c.rule == kFree && kind_[v] == kInterior) kind_[v] = kSeam;  // v now carries u's seam
  ++topology_serial_;

  if (opt_.paper) {
    // memoryless: the quadrics of v and its ring come from the current faces
    quadric_[v] = current_quadric(v);
    for (uint32_t t : tris(v))
      for (uint32_t p : tpos_[t])
        if (p != v) quadric_[p] = current_quadric(p);
  } else {
    quadric_[v] += quadric_[u];
  }
}

void Decimator::set_tris(uint32_t v, const std::vector<uint32_t>& list) {
  const uint32_t n = uint32_t(list.size());
  if (n > pool_[vt_begin_[v] - 1]) {
    const uint32_t room = n + n / 2;  // it will likely take in another list soon
    if (pool_used_ + 2 + room > pool_.size()) compact_pool(2 + room);
    pool_[vt_begin_[v] - 2] = kNone;
    pool_[pool_used_] = v;
    pool_[pool_used_ + 1] = room;
    vt_begin_[v] = uint32_t(pool_used_ + 2);
    pool_used_ += 2 + room;
  }
  std::copy(list.begin(), list.end(), pool_.begin() + vt_begin_[v]);
  vt_size_[v] = n;
}

void Decimator::remove_tri(uint32_t p, uint32_t t) {
  uint32_t* first = pool_.data() + vt_begin_[p];
  vt_size_[p] = uint32_t(std::remove(first, first + vt_size_[p], t) - first);
}

// Slides the live blocks down over the free ones, each keeping just the room it uses, so that
// `extra` more fits; a second pool is never needed (the pool only grows if the lists themselves
// outgrow it, and gives room back once the mesh has shrunk well below it).
void Decimator::compact_pool(size_t extra) {
  size_t r = 0, w = 0;
  while (r < pool_used_) {
    const uint32_t owner = pool_[r], room = pool_[r + 1];
    const size_t next = r + 2 + room;
    if (owner != kNone) {
      const uint32_t n = vt_size_[owner];
      if (w != r) std::copy_n(pool_.begin() + r + 2, n, pool_.begin() + w + 2);  // w < r: moves down
      pool_[w] = owner;
      pool_[w + 1] = n;
      vt_begin_[owner] = uint32_t(w + 2);
      w += 2 + n;
    }
    r = next;
  }
  pool_used_ = w;
  if (pool_used_ + extra > pool_.size()) {
    pool_.resize(pool_used_ + pool_used_ / 4 + extra + 64);
  } else if (4 * (pool_used_ + extra) < pool_.size()) {
    pool_.resize(2 * (pool_used_ + extra) + 64);
    pool_.shrink_to_fit();
  }
}

bool Decimator::entry_edge(const HeapEntry& e, uint32_t* a, uint32_t* b) const {
  const Corners& c = tpos_[e.edge / 3];
  if (c[0] == kNone) return false;  // the triangle went: a collapse at one of its corners
  const uint32_t k = e.edge % 3;
  uint32_t x = c[k], y = c[k == 2 ? 0 : k + 1];
  const uint32_t serial = e.serial & ~(kReversed | kPriced);
  if (serial < last_push_[x] || serial < last_push_[y]) return false;  // re-scored since
  if (e.serial & kReversed) std::swap(x, y);
  *a = x;
  *b = y;
  return true;
}

void Decimator::find_droppable_parts() {
  const uint32_t nt = uint32_t(tpos_.size());
  std::vector<uint32_t> part_of;  // per triangle (the mesh is still the input's, after separation)
  const size_t n_parts = connected_components(mesh_, &part_of);
  const double diag = bounding_box(mesh_).diagonal();
  if (n_parts < 2 || !(diag > 0)) return;  // never the whole model
  struct Part {
    V3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
    double area = 0;
    uint32_t count = 0;
  };
  std::vector<Part> parts(n_parts);
  for (uint32_t t = 0; t < nt; ++t) {
    Part& part = parts[part_of[t]];
    for (uint32_t p : tpos_[t]) {
      const V3 q = v3(mesh_.positions[p]);
      part.lo = {std::min(part.lo.x, q.x), std::min(part.lo.y, q.y), std::min(part.lo.z, q.z)};
      part.hi = {std::max(part.hi.x, q.x), std::max(part.hi.y, q.y), std::max(part.hi.z, q.z)};
    }
    V3 n;
    double d, area;
    face_plane(t, &n, &d, &area);
    part.area += area;
    ++part.count;
  }
  // each droppable part's triangles, in one array in part order
  std::vector<uint32_t> slot(n_parts, kNone);
  uint32_t used = 0;
  for (size_t i = 0; i < n_parts; ++i) {
    const double size = length(parts[i].hi - parts[i].lo) / diag;
    if (!(size < opt_.drop_parts_below)) continue;
    // as if every point of the part moved by its diagonal: area * d^2, in E_shape's units
    drops_.push_back({parts[i].area * size * size / mean_weight_, size, used, 0});
    slot[i] = uint32_t(drops_.size() - 1);
    used += parts[i].count;
  }
  if (drops_.empty()) return;
  drop_tris_.assign(used, 0);
  for (uint32_t t = 0; t < nt; ++t)
    if (const uint32_t i = slot[part_of[t]]; i != kNone) drop_tris_[drops_[i].first + drops_[i].count++] = t;
  std::stable_sort(drops_.begin(), drops_.end(), [](const DropPart& a, const DropPart& b) { return a.cost < b.cost; });
}

void Decimator::drop_next_part() {
  const DropPart& d = drops_[next_drop_++];
  size_t live = 0;
  for (uint32_t i = d.first; i < d.first + d.count; ++i) live += alive(drop_tris_[i]);
  if (live == 0 || faces_ < live + std::max<size_t>(opt_.target_faces, 1)) return;
  ++topology_serial_;
  for (uint32_t i = d.first; i < d.first + d.count; ++i) {
    const uint32_t t = drop_tris_[i];
    if (!alive(t)) continue;
    for (uint32_t p : tpos_[t]) remove_tri(p, t);
    tpos_[t] = {kNone, kNone, kNone};
  }
  faces_ -= live;
  ++out_->parts_dropped;
  out_->faces_dropped += live;
  error_max_ = std::max(error_max_, d.size);
}

void Decimator::push(const HeapEntry& e) {
  if (heap_.size() == heap_.capacity()) compact_heap();
  heap_.push(e);
}

// Drops superseded entries, in place. Pushes and pops balance roughly, so without this the
// queue would fill up with entries that no longer count while the mesh shrinks; dropping one
// here is also cheaper than popping it. Only a queue still mostly live after that grows.
void Decimator::compact_heap() {
  std::vector<HeapEntry>& h = heap_.entries();
  size_t n = 0;
  uint32_t a, b;
  for (const HeapEntry& e : h)
    if (entry_edge(e, &a, &b)) h[n++] = e;
  h.resize(n);
  if (n > h.capacity() - h.capacity() / 8) h.reserve(h.capacity() + h.capacity() / 2);
  heap_.heapify();
}

void Decimator::push_edges_of(uint32_t v, const Stage& st) {
  if (serial_ >= kMaxSerial) {
    push_all(st);  // serials ran out (billions of re-scorings): start the queue afresh
    return;
  }
  const uint32_t serial = ++serial_;
  last_push_[v] = serial;
  // the neighbours' quadrics are scattered in memory: ask for all of them before scoring the
  // first, so the cache misses overlap instead of queueing up one evaluation at a time
  for (uint32_t t : tris(v))
    for (uint32_t p : tpos_[t]) {
      const char* q = reinterpret_cast<const char*>(&quadric_[p]);
      __builtin_prefetch(q);
      __builtin_prefetch(q + sizeof(Quadric) - 1);
      __builtin_prefetch(&kind_[p]);
    }
  for (uint32_t t : tris(v)) {
    int k = corner_of(t, v);
    // each neighbour appears in two faces (interior) — push from the face where it follows v
    uint32_t w = tpos_[t][(k + 1) % 3];
    Candidate c = evaluate(v, w, st);
    if (c.cost < kInf) push({c.cost, t * 3 + uint32_t(k), serial});
    if (kind_[v] == kInterior) continue;  // no border edges at an interior vertex
    uint32_t k2 = uint32_t(k + 2) % 3;
    uint32_t w2 = tpos_[t][k2];
    uint32_t f[3];
    int n;
    edge_faces(v, w2, f, &n);
    if (n == 1) {  // border edge: it follows v in no face
      Candidate c2 = evaluate(v, w2, st);
      if (c2.cost < kInf) push({c2.cost, t * 3 + k2, serial | kReversed});  // half-edge w2 -> v
    }
  }
}

void Decimator::push_all(const Stage& st) {
  // every edge once, from its lower position, read off the triangle lists; counted first, so
  // the queue is allocated once, with an eighth more for the entries re-scoring adds before
  // compact_heap() makes room
  size_t edges = 0;
  for (uint32_t a = 0; a < vt_size_.size(); ++a) {
    const uint32_t stamp = next_stamp();
    for (uint32_t t : tris(a))
      for (uint32_t b : tpos_[t])
        if (b > a && mark_[b] != stamp) {
          mark_[b] = stamp;
          ++edges;
        }
  }
  std::vector<HeapEntry>& h = heap_.entries();
  std::vector<HeapEntry>().swap(h);
  h.reserve(edges + edges / 8 + 1024);
  std::fill(last_push_.begin(), last_push_.end(), 0);
  serial_ = 1;
  pushed_max_shape_ = 0;
  for (uint32_t a = 0; a < vt_size_.size(); ++a) {
    const uint32_t stamp = next_stamp();
    for (uint32_t t : tris(a)) {
      const int k = corner_of(t, a);
      for (int j = 1; j <= 2; ++j) {
        const uint32_t b = tpos_[t][(k + j) % 3];
        if (b < a || mark_[b] == stamp) continue;
        mark_[b] = stamp;
        Candidate c = evaluate(a, b, st);
        if (!(c.cost < kInf)) continue;
        // j == 1: the half-edge at corner k runs a -> b; j == 2: the one at k + 2 runs b -> a
        uint32_t edge = t * 3 + uint32_t(j == 1 ? k : (k + 2) % 3);
        h.push_back({c.cost, edge, j == 1 ? serial_ : serial_ | kReversed});
        pushed_max_shape_ = std::max(pushed_max_shape_, c.shape);
      }
    }
  }
  heap_.heapify();
}


// Vertex kinds: seams (wedge or material discontinuity), borders, non-manifold; and the input's
// seam edge count. One walk over each position's triangles classifies the edges to its higher
// neighbours (as mesh_edges does, without building and sorting the edge table).
void Decimator::classify_vertices(DecimateResult* out) {
  const uint32_t np = uint32_t(vt_size_.size());
  kind_.assign(np, kInterior);
  ++topology_serial_;
  struct Side {
    uint32_t q, count, t0, t1;
    bool forward0, forward1;  // the triangle runs from the lower position to the higher one
  };
  std::vector<Side> sides;
  std::vector<uint32_t> slot(np), border_count(np, 0);
  for (uint32_t p = 0; p < np; ++p) {
    const Tris pt = tris(p);
    if (pt.size() == 0) continue;
    const uint32_t stamp = next_stamp();
    sides.clear();
    size_t neighbours = 0;
    bool seam = false;
    const uint32_t first_wedge = wedge_at(*pt.begin(), p), first_material = mesh_.triangle_material[*pt.begin()];
    for (uint32_t t : pt) {
      const int k = corner_of(t, p);
      const uint32_t w = mesh_.triangles[t][k];
      if (mesh_.triangle_material[t] != first_material) seam = true;
      if (w != first_wedge && !mesh_.same_attributes(first_wedge, w)) seam = true;
      for (int j = 1; j <= 2; ++j) {
        const uint32_t q = tpos_[t][(k + j) % 3];
        if (mark_[q] != stamp) {
          mark_[q] = stamp;
          ++neighbours;
          if (q > p) {
            slot[q] = uint32_t(sides.size());
            sides.push_back({q, 0, kNone, kNone, false, false});
          }
        }
        if (q < p) continue;  // classified from q's side
        Side& s = sides[slot[q]];
        const bool forward = j == 1;  // j == 1: q follows p, the triangle runs p -> q
        if (s.count == 0) s.t0 = t, s.forward0 = forward;
        else if (s.count == 1) s.t1 = t, s.forward1 = forward;
        ++s.count;
      }
    }
    for (const Side& s : sides) {
      if (s.count == 1) {
        ++border_count[p];
        ++border_count[s.q];
      } else if (s.count > 2 || s.forward0 == s.forward1) {
        kind_[p] = kind_[s.q] = kLocked;
      } else {
        uint32_t wa0 = wedge_at(s.t0, p), wa1 = wedge_at(s.t1, p), wb0 = wedge_at(s.t0, s.q), wb1 = wedge_at(s.t1, s.q);
        bool same = (wa0 == wa1 || mesh_.same_attributes(wa0, wa1)) && (wb0 == wb1 || mesh_.same_attributes(wb0, wb1)) &&
                    mesh_.triangle_material[s.t0] == mesh_.triangle_material[s.t1];
        if (!same) ++out->seam_edges_in;
      }
    }
    // every edge at p is classified now (those to lower neighbours in their own walks)
    if (kind_[p] == kLocked) continue;
    if (seam) kind_[p] = kSeam;
    if (border_count[p] > 2) kind_[p] = kLocked;  // several border loops meet: non-manifold vertex
    else if (border_count[p] && kind_[p] == kInterior) kind_[p] = kSeam;
    // a fan that is not one disk (bowtie) is locked too: faces = edges for a closed fan,
    // faces = edges - 1 for an open one
    if (kind_[p] == kLocked) continue;
    size_t expect = border_count[p] ? pt.size() + 1 : pt.size();
    if (neighbours != expect) kind_[p] = kLocked;
  }
}

Status Decimator::run(DecimateResult* out) {
  out_ = out;
  const size_t np = mesh_.positions.size(), nt = mesh_.triangles.size();
  out->faces_in = nt;
  out->target = opt_.target_faces;
  tpos_.resize(nt);
  for (size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) tpos_[t][k] = mesh_.wedge_position[mesh_.triangles[t][k]];
  // the triangle lists, in triangle order, each in a block of its own size, a fifth of the pool free
  vt_begin_.assign(np, 0);
  vt_size_.assign(np, 0);
  for (const Corners& c : tpos_)
    for (uint32_t p : c) ++vt_size_[p];
  pool_used_ = 0;
  for (size_t p = 0; p < np; ++p) pool_used_ += 2 + vt_size_[p];
  pool_.assign(pool_used_ + pool_used_ / 4 + 64, 0);
  pool_used_ = 0;
  for (uint32_t p = 0; p < np; ++p) {
    pool_[pool_used_] = p;
    pool_[pool_used_ + 1] = vt_size_[p];
    vt_begin_[p] = uint32_t(pool_used_ + 2);
    pool_used_ += 2 + vt_size_[p];
    vt_size_[p] = 0;
  }
  for (uint32_t t = 0; t < nt; ++t)
    for (uint32_t p : tpos_[t]) pool_[vt_begin_[p] + vt_size_[p]++] = t;
  faces_ = nt;
  endpoint_floor_ = size_t(opt_.endpoint_down_to * double(nt));
  attr_stride_ = 2 * mesh_.uv.size() + (mesh_.has_normals() ? 3 : 0) + (mesh_.has_colors() ? 4 : 0);
  mark_.assign(np, 0);
  last_push_.assign(np, 0);
  cos_max_angle_ = std::cos(opt_.max_normal_angle_deg * M_PI / 180.0);
  double diag = bounding_box(mesh_).diagonal();
  inv_diag2_ = diag > 0 ? 1.0 / (diag * diag) : 1.0;

  classify_vertices(out);

  // default mode: a see-through material's faces weigh in E_shape by its texture weight factor,
  // to texture_shape_exponent, over the least weight among the materials in use (decimate.h)
  std::vector<double> shape_weight;
  if (!opt_.paper && opt_.texture_weight > 0 && opt_.texture_shape_exponent != 0 && !material_tw_.empty()) {
    shape_weight.assign(material_tw_.size(), 1.0);
    std::vector<uint8_t> used(material_tw_.size(), 0);
    double least = kInf, most = 0;
    for (uint32_t m : mesh_.triangle_material) {
      if (m < used.size()) used[m] = 1;
      else least = std::min(least, 1.0), most = std::max(most, 1.0);  // a material past the list weighs 1
    }
    for (size_t m = 0; m < material_tw_.size(); ++m) {
      if (m < see_through_.size() && see_through_[m])
        shape_weight[m] = std::pow(std::max(1.0, material_tw_[m] / opt_.texture_weight), opt_.texture_shape_exponent);
      if (used[m]) least = std::min(least, shape_weight[m]), most = std::max(most, shape_weight[m]);
    }
    if (!(least < most) || !std::isfinite(most)) shape_weight.clear();  // every material weighs alike
    else
      for (double& w : shape_weight) w /= least;
  }
  auto face_weight = [&](uint32_t t) {
    const uint32_t m = mesh_.triangle_material[t];
    return m < shape_weight.size() ? shape_weight[m] : 1.0;
  };
  quadric_.assign(np, Quadric{});
  for (uint32_t t = 0; t < nt; ++t) {
    V3 n;
    double d, area;
    face_plane(t, &n, &d, &area);
    Quadric q;
    q.add_plane(n, d, (opt_.weight == DecimateOptions::Weight::kArea ? area : 1.0) * face_weight(t));
    for (uint32_t p : tpos_[t]) quadric_[p] += q;
  }

  if (!opt_.paper) {
    // open borders (decimate.h): through each border edge, the plane perpendicular to its face,
    // weighted by the edge's squared length; the area weight w stays the faces' own
    for (uint32_t t = 0; t < nt; ++t) {
      const Corners& c = tpos_[t];
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = c[k], b = c[(k + 1) % 3];
        if (kind_[a] == kInterior || kind_[b] == kInterior) continue;
        uint32_t f[3];
        int n;
        edge_faces(a, b, f, &n);
        if (n != 1) continue;
        V3 fn;
        double fd, farea;
        face_plane(t, &fn, &fd, &farea);
        const V3 pa = v3(mesh_.positions[a]), e = v3(mesh_.positions[b]) - pa;
        V3 m = cross(fn, e);
        const double lm = length(m);
        if (!(lm > 0)) continue;
        m = m * (1.0 / lm);
        Quadric q;
        q.add_plane(m, -dot(m, pa), kBorderWeight * dot(e, e) * face_weight(t));
        q.w = 0;
        quadric_[a] += q;
        quadric_[b] += q;
      }
    }
  }
  {
    double sum = 0;
    for (const Quadric& q : quadric_) sum += q.w;
    mean_weight_ = np && sum > 0 ? sum / double(np) : 1.0;
  }
  if (!opt_.paper && opt_.early_reshape) {
    // parts with few seams re-shape them last (decimate.h): each position counts for the part
    // of its first triangle
    // part ids are Asset::parts indices, so a table by id (an id past the triangle count, which
    // no importer makes, takes the sorted list instead)
    uint32_t max_id = 0;
    for (uint32_t id : mesh_.triangle_part) max_id = std::max(max_id, id);
    std::vector<uint32_t> ids, slot;
    if (size_t(max_id) <= nt) {
      slot.assign(size_t(max_id) + 1, kNone);
      for (uint32_t id : mesh_.triangle_part) slot[id] = 0;
      for (uint32_t id = 0; id <= max_id; ++id)
        if (slot[id] == 0) slot[id] = uint32_t(ids.size()), ids.push_back(id);
    } else {
      ids.assign(mesh_.triangle_part.begin(), mesh_.triangle_part.end());
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    }
    auto part_index = [&](uint32_t id) {
      return slot.empty() ? uint32_t(std::lower_bound(ids.begin(), ids.end(), id) - ids.begin()) : slot[id];
    };
    std::vector<uint32_t> part_of(np, kNone), total(ids.size(), 0), seams(ids.size(), 0);
    for (uint32_t p = 0; p < np; ++p) {
      const Tris ts = tris(p);
      if (ts.size() == 0) continue;
      const uint32_t i = part_index(mesh_.triangle_part[*ts.begin()]);
      part_of[p] = i;
      ++total[i];
      seams[i] += kind_[p] != kInterior;
    }
    late_.assign(np, 0);
    for (uint32_t p = 0; p < np; ++p)
      if (part_of[p] != kNone) late_[p] = double(seams[part_of[p]]) < kSparseSeams * double(total[part_of[p]]);
  }
  if (!opt_.paper && opt_.drop_parts_below > 0) find_droppable_parts();
  cos_free_angle_ = std::cos(std::max(opt_.max_normal_angle_deg, 135.0) * M_PI / 180.0);
  std::vector<Stage> stages;
  if (opt_.paper) {
    stages.push_back({opt_.alpha, opt_.epsilon, false, false, opt_.max_normal_angle_deg});
  } else {
    const double a = opt_.max_normal_angle_deg;
    // relaxations 1-4 share one queue ranked by distance; each collapse records the least
    // relaxed stage that allows it (relaxation_of); the last resort (stage 4 at a price above
    // every shape-keeping distance) comes after
    stages.push_back({kInf, std::max(opt_.epsilon, 1.0), true, opt_.early_reshape, a});
    stages.push_back({kInf, 2.0, true, true, std::max(a, 135.0), true});
  }

  // the undo log: a collapse removes two triangles (one on a border); the arrays beside it are
  // sized from what a collapse typically writes, and grow by a quarter when that is not enough
  const size_t expected = nt > opt_.target_faces && opt_.keep_log ? (nt - opt_.target_faces) / 2 * 26 / 25 + 16 : 0;
  out->collapses.reserve(expected);
  out->corner_changes.reserve(expected * 11);
  out->wedge_changes.reserve(expected);
  out->old_attributes.reserve(expected * attr_stride_);

  // E*_shape: the largest E_shape over the input's edges, under the most permissive rules. The
  // same pass fills the first stage's queue: entries that stage does not allow are dropped
  // when popped, since every pop re-scores under the current stage.
  max_shape_ = kInf;
  push_all(Stage{kInf, 2.0, !opt_.paper, false, opt_.max_normal_angle_deg});
  max_shape_ = pushed_max_shape_ > 0 ? pushed_max_shape_ : kInf;

  const bool attribute_terms = !opt_.paper && ((opt_.texture_weight > 0 && !mesh_.uv.empty()) ||
                                               (opt_.normal_weight > 0 && mesh_.has_normals()) ||
                                               opt_.distance_weight > 0);
  size_t steps = 0, total = nt > opt_.target_faces ? nt - opt_.target_faces : 0;
  out->stop = StopReason::kTargetReached;
  for (size_t s = 0; s < stages.size() && faces_ > opt_.target_faces; ++s) {
    const Stage& st = stages[s];
    cos_max_angle_ = std::cos(st.normal_angle_deg * M_PI / 180.0);
    if (s > 0) push_all(st);
    // kEndpoint down to endpoint_down_to of the faces, then the optimum: every queued cost was an
    // endpoint's, so the queue is filled afresh once
    bool to_optimum = opt_.placement == DecimateOptions::Placement::kEndpoint && !opt_.paper && endpoint_floor_ > 0 &&
                      faces_ > endpoint_floor_;
    while (faces_ > opt_.target_faces && (!heap_.empty() || next_drop_ < drops_.size())) {
      if (to_optimum && faces_ <= endpoint_floor_) {
        to_optimum = false;
        push_all(st);
      }
      if (next_drop_cost() <= heap_.min_cost()) {
        drop_next_part();
        continue;
      }
      HeapEntry e = heap_.pop();
      uint32_t a, b;
      if (!entry_edge(e, &a, &b)) continue;
      Candidate c = evaluate(a, b, st);
      if (!(c.cost < kInf)) continue;
      if (c.cost > e.cost + 1e-9 * std::fabs(e.cost) + 1e-300) {
        push({c.cost, e.edge, e.serial & ~kPriced});  // its cost went up since it was queued: price it again
        continue;
      }
      // default mode: the attribute terms need legal()'s wedge map, so an entry is first queued
      // at its geometric cost and priced when it comes up; if the price makes it dearer than
      // queued it goes back marked as priced, and is taken when it comes up again
      // (it is still the cheapest when no queued entry, at the costs they were queued at, is
      // cheaper than its price)
      const bool price = attribute_terms && !(e.serial & kPriced);
      const double bound = std::min(heap_.min_cost(), next_drop_cost());
      double priced = c.cost;
      if (!legal(c, bound, price ? &priced : nullptr)) continue;
      if (price && priced > bound) {
        push({priced, e.edge, e.serial | kPriced});
        continue;
      }
      const int stage = relaxation_of(c, s);
      perform(c, stage);
      out->stage_reached = std::max(out->stage_reached, stage);
      push_edges_of(c.kept, st);
      if (opt_.paper) {
        // the quadrics around v changed: re-score the edges of its ring too
        const uint32_t stamp = next_stamp();
        mark_[c.kept] = stamp;
        for (uint32_t t : tris(c.kept))
          for (uint32_t p : tpos_[t])
            if (mark_[p] != stamp) {
              mark_[p] = stamp;
              push_edges_of(p, st);
            }
      } else if (c.rule == kAlongSeam) {
        // the seam run of u's other seam neighbour now ends at v (v's was re-scored above); no
        // other vertex's seam edges, position or quadric changed
        push_edges_of(c.seam_next, st);
      }
      // a closed mesh has 1.5 edges per face: past two entries per face, a quarter of the queue or
      // more is superseded, and dropping those in one pass costs less than popping them one by
      // one (at three per face: 1.8% more instructions on SheenChair at 20%; the furniture set's
      // results are the same but for the order of equal costs, bookshelf 10%: 0.927 -> 0.928 RMS)
      if ((steps & 1023) == 0 && heap_.size() > 2 * faces_ + 4096) compact_heap();
      if ((++steps & 1023) == 0 && opt_.progress) {
        if (!opt_.progress(total ? double(nt - faces_) / double(total) : 1.0)) {
          out->stop = StopReason::kCancelled;
          return Status(StatusCode::kCancelled, "decimation cancelled");
        }
      }
    }
  }
  if (faces_ > opt_.target_faces) out->stop = opt_.paper ? StopReason::kThresholds : StopReason::kNoLegalCollapse;
  out->faces_out = faces_;
  out->collapse_count = collapse_count_;
  out->max_error = error_max_;
  out->mean_error = collapse_count_ ? error_sum_ / double(collapse_count_) : 0;

  for (uint32_t t = 0; t < nt; ++t)
    if (!alive(t)) mesh_.triangles[t] = {kNone, kNone, kNone};
  out->final_mesh = std::move(mesh_);
  return Status::ok();
}

}  // namespace


const char* stop_reason_name(StopReason r) {
  switch (r) {
    case StopReason::kTargetReached: return "target reached";
    case StopReason::kThresholds: return "the paper's thresholds (alpha, epsilon) allow no more collapses";
    case StopReason::kNoLegalCollapse: return "no legal collapse left";
    case StopReason::kCancelled: return "cancelled";
  }
  return "";
}

Mesh compact(const Mesh& m, CompactMaps* maps) {
  Mesh out;
  out.uv.resize(m.uv.size());
  CompactMaps local;
  CompactMaps& cm = maps ? *maps : local;
  cm.positions.assign(m.positions.size(), kNone);
  cm.wedges.assign(m.wedge_count(), kNone);
  cm.triangles.assign(m.triangles.size(), kNone);
  std::vector<uint32_t>& wmap = cm.wedges;
  std::vector<uint32_t>& pmap = cm.positions;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    const Tri& tri = m.triangles[t];
    if (tri[0] == kNone) continue;
    cm.triangles[t] = uint32_t(out.triangles.size());
    Tri nt;
    for (int k = 0; k < 3; ++k) {
      uint32_t w = tri[k];
      if (wmap[w] == kNone) {
        uint32_t p = m.wedge_position[w];
        if (pmap[p] == kNone) {
          pmap[p] = uint32_t(out.positions.size());
          out.positions.push_back(m.positions[p]);
        }
        wmap[w] = uint32_t(out.wedge_position.size());
        out.wedge_position.push_back(pmap[p]);
        for (size_t s = 0; s < m.uv.size(); ++s) out.uv[s].push_back(m.uv[s][w]);
        if (m.has_normals()) out.normal.push_back(m.normal[w]);
        if (m.has_colors()) out.color.push_back(m.color[w]);
      }
      nt[k] = wmap[w];
    }
    out.triangles.push_back(nt);
    out.triangle_material.push_back(m.triangle_material[t]);
    out.triangle_part.push_back(m.triangle_part[t]);
  }
  return out;
}

void undo_collapse(Mesh& m, const DecimateResult& r, const Collapse& c) {
  const size_t stride = 2 * m.uv.size() + (m.has_normals() ? 3 : 0) + (m.has_colors() ? 4 : 0);
  m.positions[c.kept] = c.kept_before;
  for (uint32_t j = c.moves_end; j-- > c.moves_begin;) m.wedge_position[r.wedge_moves[j].wedge] = r.wedge_moves[j].old_position;
  for (uint32_t j = c.wedges_end; stride && j-- > c.wedges_begin;) {  // no attributes: no rows to restore
    const WedgeChange& wc = r.wedge_changes[j];
    const float* a = &r.old_attributes[size_t(wc.old_slot) * stride];
    size_t k = 0;
    for (auto& set : m.uv) {
      set[wc.wedge][0] = a[k++];
      set[wc.wedge][1] = a[k++];
    }
    if (m.has_normals())
      for (int q = 0; q < 3; ++q) m.normal[wc.wedge][q] = a[k++];
    if (m.has_colors())
      for (int q = 0; q < 4; ++q) m.color[wc.wedge][q] = a[k++];
  }
  for (uint32_t j = c.corners_end; j-- > c.corners_begin;) {
    const CornerChange& cc = r.corner_changes[j];
    m.triangles[cc.corner / 3][cc.corner % 3] = cc.old_wedge;
  }
}

Mesh undo_collapses(const DecimateResult& r, size_t count) {
  Mesh m = r.final_mesh;
  count = std::min(count, r.collapses.size());
  for (size_t i = 0; i < count; ++i) undo_collapse(m, r, r.collapses[r.collapses.size() - 1 - i]);
  return m;
}

namespace {

// The input checks both overloads make.
Status check_input(const Mesh& m) {
  VENEER_RETURN_IF_ERROR(check_mesh(m));
  if (m.triangles.size() > 0x55555555u)  // the queue names an edge by triangle * 3 + corner
    return invalid_input("more triangles than the decimator can index");
  for (const Tri& t : m.triangles)
    if (m.wedge_position[t[0]] == m.wedge_position[t[1]] || m.wedge_position[t[1]] == m.wedge_position[t[2]] ||
        m.wedge_position[t[0]] == m.wedge_position[t[2]])
      return invalid_input("a triangle is degenerate (weld the mesh first)");
  return Status::ok();
}

// The options decimate() refuses (kInvalidInput), before it touches the input.
Status check_options(const DecimateOptions& o) {
  if (!(o.distance_weight >= 0) || !std::isfinite(o.distance_weight)) return invalid_input("distance_weight must be >= 0");
  if (!(o.endpoint_down_to >= 0 && o.endpoint_down_to <= 1)) return invalid_input("endpoint_down_to must be within 0..1");
  if (!(o.texture_shape_exponent >= 0) || !(o.texture_shape_exponent <= 8))
    return invalid_input("texture_shape_exponent must be within 0..8");
  if (!(o.drop_parts_below >= 0) || !std::isfinite(o.drop_parts_below))
    return invalid_input("drop_parts_below must be a fraction of the bounding-box diagonal (0 keeps every part)");
  if (o.drop_parts_below > 0 && o.keep_log)
    return invalid_input("parts cannot be deleted in a progressive record: it rebuilds every part");
  if (o.drop_parts_below > 0 && o.paper) return invalid_input("the paper's method deletes no parts");
  return Status::ok();
}

// The options with material_texture_weight measured on `input` (texture_contrast()), when
// decimate() weighs the texture slides by the input's textures and there is something to weigh.
std::optional<DecimateOptions> with_contrast(const Asset& input, const DecimateOptions& o) {
  if (o.paper || !o.texture_contrast || !(o.texture_weight > 0) || !o.material_texture_weight.empty()) return std::nullopt;
  std::vector<double> w = texture_contrast(input);
  if (w.empty()) return std::nullopt;
  DecimateOptions weighed = o;
  weighed.material_texture_weight = std::move(w);
  return weighed;
}

// DecimateResult::drop_hint for the decimated (compacted) mesh `m` and its target.
DecimateResult::DropHint drop_hint(const Mesh& m, size_t target) {
  constexpr double kLargest = 0.1;  // parts up to a tenth of the diagonal count as small
  std::vector<uint32_t> part_of;
  const size_t n_parts = connected_components(m, &part_of);
  const double diag = bounding_box(m).diagonal();
  if (n_parts < 2 || !(diag > 0) || m.triangle_count() <= target) return {};
  struct Part {
    V3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
    size_t triangles = 0;
  };
  std::vector<Part> parts(n_parts);
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    Part& part = parts[part_of[t]];
    ++part.triangles;
    for (uint32_t w : m.triangles[t]) {
      const V3 q = v3(m.positions[m.wedge_position[w]]);
      part.lo = {std::min(part.lo.x, q.x), std::min(part.lo.y, q.y), std::min(part.lo.z, q.z)};
      part.hi = {std::max(part.hi.x, q.x), std::max(part.hi.y, q.y), std::max(part.hi.z, q.z)};
    }
  }
  std::vector<std::pair<double, size_t>> sizes;  // (diagonal / the model's, triangles)
  for (const Part& part : parts) sizes.push_back({length(part.hi - part.lo) / diag, part.triangles});
  std::sort(sizes.begin(), sizes.end());
  const size_t need = m.triangle_count() - target;
  DecimateResult::DropHint h;
  for (size_t i = 0; i + 1 < sizes.size() && sizes[i].first < kLargest; ++i) {  // never every part
    h.faces += sizes[i].second;
    ++h.parts;
    if (h.faces < need) continue;
    const double x = std::max(sizes[i].first * 1.25, 1e-9);  // a part of one point: any positive value
    const double scale = std::pow(10.0, 1 - std::floor(std::log10(x)));  // two significant digits
    h.below = std::ceil(x * scale) / scale;
    return h;
  }
  return {};
}

// Per material: whether its alphaMode blends or masks (what is behind it shows through).
std::vector<uint8_t> see_through_materials(const nlohmann::json& materials) {
  std::vector<uint8_t> out;
  if (!materials.is_array()) return out;
  for (const nlohmann::json& m : materials) out.push_back(std::string(alpha_mode_name(&m)) != "OPAQUE");
  return out;
}

// The run on `mesh` (the input's, copied or moved in); `rest` is the input without its mesh.
Result<DecimateResult> run_decimator(Mesh mesh, Asset rest, const DecimateOptions& options) {
  DecimateResult r;
  {
    // its working state goes before the output is built
    Decimator d(std::move(mesh), options, see_through_materials(rest.materials));
    Status st = d.run(&r);
    if (!st.is_ok()) return st;
  }
  r.asset = std::move(rest);
  r.asset.mesh = compact(r.final_mesh);
  if (!options.keep_log) r.final_mesh = Mesh{};  // part of the log
  for (const MeshEdge& e : mesh_edges(r.asset.mesh))
    if (e.kind == EdgeKind::kSeam) ++r.seam_edges_out;
  if (!options.paper && !(options.drop_parts_below > 0)) r.drop_hint = drop_hint(r.asset.mesh, options.target_faces);
  return r;
}

}  // namespace

Result<DecimateResult> decimate(const Asset& input, const DecimateOptions& options) {
  if (Status st = check_options(options); !st.is_ok()) return st;
  if (Status st = check_input(input.mesh); !st.is_ok()) return st;
  const std::optional<DecimateOptions> weighed = with_contrast(input, options);
  return run_decimator(input.mesh, without_mesh(input), weighed ? *weighed : options);
}

Result<DecimateResult> decimate(Asset&& input, const DecimateOptions& options) {
  if (Status st = check_options(options); !st.is_ok()) return st;
  if (Status st = check_input(input.mesh); !st.is_ok()) return st;
  const std::optional<DecimateOptions> weighed = with_contrast(input, options);
  Mesh mesh = std::move(input.mesh);
  input.mesh = Mesh{};
  return run_decimator(std::move(mesh), std::move(input), weighed ? *weighed : options);
}

}  // namespace veneer::core
