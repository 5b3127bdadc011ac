// Texture-preserving edge-collapse decimation on a compact indexed structure.
//
// References:
//   Z.-G. Pan, C.-H. Xian et al., Texture-preserving decimation of furniture models, JCST 2019.
//   M. Garland, P. Heckbert, Surface simplification using quadric error metrics, SIGGRAPH 1997.
//   H. Hoppe, Progressive meshes, SIGGRAPH 1996.
//   H. Hoppe, New quadric metric for simplifying meshes with appearance attributes, VIS 1999.
//
// note: OpenMesh's halfedge kernel is not used in the hot loop. A collapse here touches a few
// arrays (triangle corners, a per-position triangle list, a quadric) and the priority queue is
// lazy: entries are re-scored when popped and re-queued when their cost went up, so a collapse
// only pushes the edges around the kept vertex.
#include "core/decimate.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <queue>

#include "core/mesh_query.h"

namespace veneer::core {
namespace {

constexpr uint32_t kNone = 0xffffffffu;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct V3 {
  double x, y, z;
};
V3 v3(const Vec3& p) { return {p[0], p[1], p[2]}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator*(V3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double length(V3 a) { return std::sqrt(dot(a, a)); }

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
};

struct Candidate {
  double cost = kInf;
  double shape = 0;  // E_shape, normalised
  double dist2 = 0;  // mean squared plane distance of the placement, of the diagonal squared
  uint32_t removed = kNone, kept = kNone;
  Rule rule = kForbidden;
  V3 pos{0, 0, 0};
};

struct HeapEntry {
  double cost;
  uint32_t a, b;
  bool operator<(const HeapEntry& o) const { return cost > o.cost; }  // min-heap
};

class Decimator {
 public:
  Decimator(const Asset& in, const DecimateOptions& o) : opt_(o), mesh_(in.mesh) {
    separate_parts_at_nonmanifold_edges(mesh_);
  }

  Status run(DecimateResult* out);

 private:
  // topology helpers
  uint32_t pos_of(uint32_t t, int k) const { return mesh_.wedge_position[mesh_.triangles[t][k]]; }
  int corner_of(uint32_t t, uint32_t p) const {
    for (int k = 0; k < 3; ++k)
      if (pos_of(t, k) == p) return k;
    return -1;
  }
  void edge_faces(uint32_t a, uint32_t b, uint32_t* f, int* n) const {
    *n = 0;
    for (uint32_t t : vtris_[a])
      if (corner_of(t, b) >= 0) {
        if (*n < 3) f[*n] = t;
        ++*n;
      }
  }
  bool edge_on_seam(uint32_t a, uint32_t b) const;
  int seam_neighbours(uint32_t v, uint32_t* out, int max) const;
  void face_plane(uint32_t t, V3* n, double* d, double* area) const;
  Quadric current_quadric(uint32_t v) const;

  Candidate evaluate(uint32_t a, uint32_t b, const Stage& st) const;
  Candidate evaluate_direction(uint32_t removed, uint32_t kept, Rule rule, const Stage& st) const;
  bool legal(const Candidate& c);
  void interpolate_attributes(const Candidate& c);
  void perform(const Candidate& c, int stage);
  void push_edges_of(uint32_t v, const Stage& st);
  void push_all(const Stage& st);

  const DecimateOptions& opt_;
  Mesh mesh_;
  std::vector<char> tri_alive_;
  std::vector<std::vector<uint32_t>> vtris_;
  std::vector<uint8_t> kind_;
  std::vector<Quadric> quadric_;
  std::priority_queue<HeapEntry> heap_;
  double inv_diag2_ = 1;
  double max_shape_ = 0;
  double mean_weight_ = 1;
  double pushed_max_shape_ = 0;  // largest E_shape push_all queued
  double cos_max_angle_ = 0;
  size_t faces_ = 0;
  size_t attr_stride_ = 0;

  // scratch, reused between collapses
  std::vector<uint32_t> mark_;
  uint32_t stamp_ = 0;
  std::vector<std::pair<uint32_t, uint32_t>> wedge_map_;
  std::vector<uint32_t> rehome_;  // wedges of u that move to v (kFree)
  std::vector<float> new_attr_;  // attributes for the kept wedge (general collapses)
  uint32_t new_attr_wedge_ = kNone;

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
  if (n != 2) return true;  // a border (or non-manifold) edge counts as a seam
  uint32_t wa0 = mesh_.triangles[f[0]][corner_of(f[0], a)], wa1 = mesh_.triangles[f[1]][corner_of(f[1], a)];
  uint32_t wb0 = mesh_.triangles[f[0]][corner_of(f[0], b)], wb1 = mesh_.triangles[f[1]][corner_of(f[1], b)];
  if (mesh_.triangle_material[f[0]] != mesh_.triangle_material[f[1]]) return true;
  return !((wa0 == wa1 || mesh_.same_attributes(wa0, wa1)) && (wb0 == wb1 || mesh_.same_attributes(wb0, wb1)));
}

int Decimator::seam_neighbours(uint32_t v, uint32_t* out, int max) const {
  int n = 0;
  for (uint32_t t : vtris_[v]) {
    int k = corner_of(t, v);
    for (int j = 1; j <= 2; ++j) {
      uint32_t w = pos_of(t, (k + j) % 3);
      bool seen = false;
      for (int i = 0; i < std::min(n, max); ++i) seen |= out[i] == w;
      if (seen || !edge_on_seam(v, w)) continue;
      if (n < max) out[n] = w;
      ++n;
    }
  }
  return n;
}

void Decimator::face_plane(uint32_t t, V3* n, double* d, double* area) const {
  V3 p0 = v3(mesh_.positions[pos_of(t, 0)]), p1 = v3(mesh_.positions[pos_of(t, 1)]), p2 = v3(mesh_.positions[pos_of(t, 2)]);
  V3 c = cross(p1 - p0, p2 - p0);
  double len = length(c);
  *area = 0.5 * len;
  *n = len > 0 ? c * (1.0 / len) : V3{0, 0, 0};
  *d = -dot(*n, p0);
}

Quadric Decimator::current_quadric(uint32_t v) const {
  Quadric q;
  for (uint32_t t : vtris_[v]) {
    V3 n;
    double d, area;
    face_plane(t, &n, &d, &area);
    q.add_plane(n, d, opt_.weight == DecimateOptions::Weight::kArea ? area : 1.0);
  }
  return q;
}

Candidate Decimator::evaluate_direction(uint32_t u, uint32_t v, Rule rule, const Stage& st) const {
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
  // paper: the weighted mean over the faces around u and v; default: the weighted total (in units
  // of an average vertex's weight), so collapses among small faces cost less than among large
  // ones, as they change fewer pixels
  double w = opt_.paper ? (q.w > 0 ? q.w : 1.0) : mean_weight_;
  double qp = q.eval(p);
  c.shape = qp / w * inv_diag2_;
  c.dist2 = qp / (q.w > 0 ? q.w : 1.0) * inv_diag2_;
  if (c.shape > st.alpha * max_shape_) return Candidate{};
  c.pos = p;
  // the paper ranks by its mixed energy; the default mode ranks by distance (shape error plus how
  // far a seam or border line moves), keeping E_seam as a legality threshold per stage
  c.cost = opt_.paper ? opt_.lambda * c.shape + (1 - opt_.lambda) * seam : c.shape + chord + (rule == kFree ? 1.0 : 0.0);
  return c;
}

Candidate Decimator::evaluate(uint32_t a, uint32_t b, const Stage& st) const {
  bool on_seam = edge_on_seam(a, b);
  Rule ab = kRules[kind_[a]][kind_[b]][on_seam], ba = kRules[kind_[b]][kind_[a]][on_seam];
  auto gate = [&](Rule r) { return (r == kOntoSeam && !st.onto_seam) || (r == kFree && !st.free) ? kForbidden : r; };
  ab = gate(ab);
  ba = gate(ba);
  Candidate best;
  if (ab == kGeneral) return evaluate_direction(a, b, ab, st);  // symmetric
  if (ab != kForbidden) best = evaluate_direction(a, b, ab, st);
  if (ba != kForbidden) {
    Candidate c = evaluate_direction(b, a, ba, st);
    if (c.cost < best.cost) best = c;
  }
  return best;
}

// signed area of a triangle in UV set s
double uv_area(const Vec2& a, const Vec2& b, const Vec2& c) {
  return 0.5 * ((double(b[0]) - a[0]) * (double(c[1]) - a[1]) - (double(b[1]) - a[1]) * (double(c[0]) - a[0]));
}

bool Decimator::legal(const Candidate& c) {
  const uint32_t u = c.removed, v = c.kept;
  uint32_t ef[3];
  int nef;
  edge_faces(u, v, ef, &nef);
  if (nef < 1 || nef > 2) return false;

  // link condition: the vertices adjacent to both u and v are exactly the edge faces' apexes
  if (++stamp_ == 0) {
    std::fill(mark_.begin(), mark_.end(), 0);
    stamp_ = 1;
  }
  for (uint32_t t : vtris_[u])
    for (int k = 0; k < 3; ++k) mark_[pos_of(t, k)] = stamp_;
  int common = 0;
  for (uint32_t t : vtris_[v])
    for (int k = 0; k < 3; ++k) {
      uint32_t p = pos_of(t, k);
      if (p != u && p != v && mark_[p] == stamp_) {
        mark_[p] = 0;  // count each vertex once
        ++common;
      }
    }
  if (common != nef) return false;
  // a part never shrinks below a fan of its own, and no apex of a removed face is left bare
  size_t surviving = vtris_[u].size() + vtris_[v].size() - 2 * size_t(nef);
  if (surviving < (nef == 1 ? 2u : 3u)) return false;
  for (int i = 0; i < nef; ++i)
    for (int k = 0; k < 3; ++k) {
      uint32_t p = pos_of(ef[i], k);
      if (p != u && p != v && vtris_[p].size() < 2) return false;
    }

  // wedge map: u's wedges become v's wedges, read off the edge faces
  wedge_map_.clear();
  for (int i = 0; i < nef; ++i) {
    uint32_t wu = mesh_.triangles[ef[i]][corner_of(ef[i], u)], wv = mesh_.triangles[ef[i]][corner_of(ef[i], v)];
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
  rehome_.clear();
  auto mapped = [&](uint32_t w) -> uint32_t {
    for (auto& [from, to] : wedge_map_)
      if (from == w && to != kNone) return to;
    if (c.rule != kFree) return kNone;
    if (std::find(rehome_.begin(), rehome_.end(), w) == rehome_.end()) rehome_.push_back(w);
    return w;
  };

  if (c.rule == kGeneral) interpolate_attributes(c);
  else new_attr_wedge_ = kNone;

  // per surviving face: geometry, UV orientation, identical UVs, stretch
  const size_t uv_sets = mesh_.uv.size();
  const V3 pnew = c.pos;
  auto check_face = [&](uint32_t t) -> bool {
    Vec3 p_old[3];
    V3 q_old[3], q_new[3];
    uint32_t w_new[3];
    bool changed_uv = false;
    for (int k = 0; k < 3; ++k) {
      uint32_t w = mesh_.triangles[t][k];
      uint32_t p = mesh_.wedge_position[w];
      p_old[k] = mesh_.positions[p];
      q_old[k] = v3(p_old[k]);
      q_new[k] = (p == u || p == v) ? pnew : q_old[k];
      w_new[k] = w;
      if (p == u) {
        w_new[k] = mapped(w);
        if (w_new[k] == kNone) return false;  // a side of u that no edge face carries over
        changed_uv = true;
      }
      if (w_new[k] == new_attr_wedge_ && new_attr_wedge_ != kNone) changed_uv = true;
    }
    V3 n_old = cross(q_old[1] - q_old[0], q_old[2] - q_old[0]);
    V3 n_new = cross(q_new[1] - q_new[0], q_new[2] - q_new[0]);
    double l_old = length(n_old), l_new = length(n_new);
    if (l_new <= 1e-14 * l_old || l_new == 0) return false;  // degenerate
    if (l_old > 0 && dot(n_old, n_new) < cos_max_angle_ * l_old * l_new) return false;
    if (!changed_uv) return true;
    for (size_t s = 0; s < uv_sets; ++s) {
      Vec2 a_old[3], a_new[3];
      for (int k = 0; k < 3; ++k) {
        a_old[k] = mesh_.uv[s][mesh_.triangles[t][k]];
        a_new[k] = (w_new[k] == new_attr_wedge_ && new_attr_wedge_ != kNone)
                       ? Vec2{new_attr_[2 * s], new_attr_[2 * s + 1]}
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
  };
  for (uint32_t t : vtris_[u]) {
    if (t == ef[0] || (nef > 1 && t == ef[1])) continue;
    if (!check_face(t)) return false;
  }
  if (c.rule == kGeneral)  // v moves and its wedge changes; seam rules leave v's faces alone
    for (uint32_t t : vtris_[v]) {
      if (t == ef[0] || (nef > 1 && t == ef[1])) continue;
      if (!check_face(t)) return false;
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
  auto consider = [&](uint32_t t) {
    V3 a = v3(mesh_.positions[pos_of(t, 0)]), b = v3(mesh_.positions[pos_of(t, 1)]), cc = v3(mesh_.positions[pos_of(t, 2)]);
    // closest point on triangle (Ericson, Real-Time Collision Detection 5.1.5)
    V3 ab = b - a, ac = cc - a, ap = c.pos - a;
    double d1 = dot(ab, ap), d2 = dot(ac, ap);
    double w0, w1, w2;
    V3 bp = c.pos - b, cp = c.pos - cc;
    double d3 = dot(ab, bp), d4 = dot(ac, bp), d5 = dot(ab, cp), d6 = dot(ac, cp);
    double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
    if (d1 <= 0 && d2 <= 0) { w0 = 1; w1 = 0; w2 = 0; }
    else if (d3 >= 0 && d4 <= d3) { w0 = 0; w1 = 1; w2 = 0; }
    else if (vc <= 0 && d1 >= 0 && d3 <= 0) { double s = d1 / (d1 - d3); w0 = 1 - s; w1 = s; w2 = 0; }
    else if (d6 >= 0 && d5 <= d6) { w0 = 0; w1 = 0; w2 = 1; }
    else if (vb <= 0 && d2 >= 0 && d6 <= 0) { double s = d2 / (d2 - d6); w0 = 1 - s; w1 = 0; w2 = s; }
    else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) { double s = (d4 - d3) / ((d4 - d3) + (d5 - d6)); w0 = 0; w1 = 1 - s; w2 = s; }
    else { double den = 1.0 / (va + vb + vc); w1 = vb * den; w2 = vc * den; w0 = 1 - w1 - w2; }
    if (!std::isfinite(w0 + w1 + w2)) return;
    V3 q = a * w0 + b * w1 + cc * w2;
    double dist = length(q - c.pos);
    if (dist < best) {
      best = dist;
      best_t = t;
      bw[0] = w0, bw[1] = w1, bw[2] = w2;
    }
  };
  for (uint32_t t : vtris_[u]) consider(t);
  for (uint32_t t : vtris_[v]) consider(t);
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

void Decimator::perform(const Candidate& c, int stage) {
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

  uint32_t ef[3];
  int nef;
  edge_faces(u, v, ef, &nef);
  for (int i = 0; i < nef; ++i) {
    uint32_t t = ef[i];
    rec.removed_triangles[i] = t;
    tri_alive_[t] = 0;
    for (int k = 0; k < 3; ++k) r.corner_changes.push_back({t * 3 + k, mesh_.triangles[t][k]});
    --faces_;
  }
  for (uint32_t t : vtris_[u]) {
    if (!tri_alive_[t]) continue;
    int k = corner_of(t, u);
    uint32_t w = mesh_.triangles[t][k];
    uint32_t to = kNone;
    for (auto& [from, dst] : wedge_map_)
      if (from == w) to = dst;
    if (to == kNone) continue;  // rehomed: the corner keeps its wedge, the wedge moves to v
    r.corner_changes.push_back({t * 3 + uint32_t(k), w});
    mesh_.triangles[t][k] = to;
  }
  rec.moves_begin = uint32_t(r.wedge_moves.size());
  for (uint32_t w : rehome_) {
    r.wedge_moves.push_back({w, mesh_.wedge_position[w]});
    mesh_.wedge_position[w] = v;
  }
  rec.moves_end = uint32_t(r.wedge_moves.size());
  if (new_attr_wedge_ != kNone) {
    uint32_t w = new_attr_wedge_;
    r.wedge_changes.push_back({w, uint32_t(r.old_attributes.size() / std::max<size_t>(attr_stride_, 1))});
    for (auto& set : mesh_.uv) {
      r.old_attributes.push_back(set[w][0]);
      r.old_attributes.push_back(set[w][1]);
    }
    if (mesh_.has_normals()) r.old_attributes.insert(r.old_attributes.end(), mesh_.normal[w].begin(), mesh_.normal[w].end());
    if (mesh_.has_colors()) r.old_attributes.insert(r.old_attributes.end(), mesh_.color[w].begin(), mesh_.color[w].end());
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
  r.collapses.push_back(rec);

  // v's triangle list becomes the alive triangles of both
  auto& lv = vtris_[v];
  lv.erase(std::remove_if(lv.begin(), lv.end(), [&](uint32_t t) { return !tri_alive_[t]; }), lv.end());
  for (uint32_t t : vtris_[u])
    if (tri_alive_[t]) lv.push_back(t);
  std::vector<uint32_t>().swap(vtris_[u]);
  for (int i = 0; i < nef; ++i)
    for (int k = 0; k < 3; ++k) {
      uint32_t p = pos_of(ef[i], k);
      if (p == u || p == v) continue;
      auto& l = vtris_[p];
      l.erase(std::remove(l.begin(), l.end(), ef[i]), l.end());
    }
  kind_[u] = kLocked;
  if (c.rule == kFree && kind_[v] == kInterior) kind_[v] = kSeam;  // v now carries u's seam

  if (opt_.paper) {
    // memoryless: the quadrics of v and its ring come from the current faces
    quadric_[v] = current_quadric(v);
    for (uint32_t t : vtris_[v])
      for (int k = 0; k < 3; ++k) {
        uint32_t p = pos_of(t, k);
        if (p != v) quadric_[p] = current_quadric(p);
      }
  } else {
    quadric_[v] += quadric_[u];
  }
}

void Decimator::push_edges_of(uint32_t v, const Stage& st) {
  for (uint32_t t : vtris_[v]) {
    int k = corner_of(t, v);
    // each neighbour appears in two faces (interior) — push from the face where it follows v
    uint32_t w = pos_of(t, (k + 1) % 3);
    Candidate c = evaluate(v, w, st);
    if (c.cost < kInf) heap_.push({c.cost, v, w});
    if (kind_[v] == kInterior) continue;  // no border edges at an interior vertex
    uint32_t w2 = pos_of(t, (k + 2) % 3);
    uint32_t f[3];
    int n;
    edge_faces(v, w2, f, &n);
    if (n == 1) {  // border edge: it follows v in no face
      Candidate c2 = evaluate(v, w2, st);
      if (c2.cost < kInf) heap_.push({c2.cost, v, w2});
    }
  }
}

void Decimator::push_all(const Stage& st) {
  heap_ = {};
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  edges.reserve(faces_ * 3);
  for (uint32_t t = 0; t < mesh_.triangles.size(); ++t) {
    if (!tri_alive_[t]) continue;
    for (int k = 0; k < 3; ++k) {
      uint32_t a = pos_of(t, k), b = pos_of(t, (k + 1) % 3);
      edges.push_back({std::min(a, b), std::max(a, b)});
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::vector<HeapEntry> entries;
  entries.reserve(edges.size());
  pushed_max_shape_ = 0;
  for (auto [a, b] : edges) {
    Candidate c = evaluate(a, b, st);
    if (c.cost < kInf) {
      entries.push_back({c.cost, a, b});
      pushed_max_shape_ = std::max(pushed_max_shape_, c.shape);
    }
  }
  heap_ = std::priority_queue<HeapEntry>(std::less<HeapEntry>(), std::move(entries));
}

Status Decimator::run(DecimateResult* out) {
  out_ = out;
  const size_t np = mesh_.positions.size(), nt = mesh_.triangles.size();
  out->faces_in = nt;
  out->target = opt_.target_faces;
  tri_alive_.assign(nt, 1);
  vtris_.assign(np, {});
  for (uint32_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) vtris_[pos_of(t, k)].push_back(t);
  faces_ = nt;
  attr_stride_ = 2 * mesh_.uv.size() + (mesh_.has_normals() ? 3 : 0) + (mesh_.has_colors() ? 4 : 0);
  mark_.assign(np, 0);
  cos_max_angle_ = std::cos(opt_.max_normal_angle_deg * M_PI / 180.0);
  double diag = bounding_box(mesh_).diagonal();
  inv_diag2_ = diag > 0 ? 1.0 / (diag * diag) : 1.0;

  // vertex kinds: seams (wedge or material discontinuity), borders, non-manifold
  kind_.assign(np, kInterior);
  std::vector<bool> seam = seam_vertices(mesh_);
  for (size_t i = 0; i < np; ++i)
    if (seam[i]) kind_[i] = kSeam;
  std::vector<uint32_t> border_count(np, 0);
  for (const MeshEdge& e : mesh_edges(mesh_)) {
    if (e.kind == EdgeKind::kSeam) ++out->seam_edges_in;
    if (e.kind == EdgeKind::kBorder) {
      ++border_count[e.a];
      ++border_count[e.b];
    }
    if (e.kind == EdgeKind::kNonManifold) kind_[e.a] = kind_[e.b] = kLocked;
  }
  for (size_t i = 0; i < np; ++i) {
    if (border_count[i] > 2) kind_[i] = kLocked;  // several border loops meet: non-manifold vertex
    else if (border_count[i] && kind_[i] == kInterior) kind_[i] = kSeam;
  }
  // a fan that is not one disk (bowtie) is locked too: faces = edges for a closed fan,
  // faces = edges - 1 for an open one
  for (uint32_t p = 0; p < np; ++p) {
    if (kind_[p] == kLocked || vtris_[p].empty()) continue;
    size_t f = vtris_[p].size();
    if (++stamp_ == 0) stamp_ = 1;
    size_t neighbours = 0;
    for (uint32_t t : vtris_[p])
      for (int k = 0; k < 3; ++k) {
        uint32_t q = pos_of(t, k);
        if (q != p && mark_[q] != stamp_) {
          mark_[q] = stamp_;
          ++neighbours;
        }
      }
    size_t expect = border_count[p] ? f + 1 : f;
    if (neighbours != expect) kind_[p] = kLocked;
  }

  quadric_.assign(np, Quadric{});
  for (uint32_t t = 0; t < nt; ++t) {
    V3 n;
    double d, area;
    face_plane(t, &n, &d, &area);
    Quadric q;
    q.add_plane(n, d, opt_.weight == DecimateOptions::Weight::kArea ? area : 1.0);
    for (int k = 0; k < 3; ++k) quadric_[pos_of(t, k)] += q;
  }

  {
    double sum = 0;
    for (const Quadric& q : quadric_) sum += q.w;
    mean_weight_ = np && sum > 0 ? sum / double(np) : 1.0;
  }
  std::vector<Stage> stages;
  if (opt_.paper) {
    stages.push_back({opt_.alpha, opt_.epsilon, false, false, opt_.max_normal_angle_deg});
  } else {
    const double a = opt_.max_normal_angle_deg;
    stages.push_back({opt_.alpha, opt_.epsilon, false, false, a});
    stages.push_back({kInf, opt_.epsilon, false, false, a});
    stages.push_back({kInf, std::max(opt_.epsilon, 1.0), false, false, a});
    stages.push_back({kInf, std::max(opt_.epsilon, 1.0), true, false, a});
    stages.push_back({kInf, 2.0, true, true, std::max(a, 135.0)});
  }

  // E*_shape: the largest E_shape over the input's edges, under the most permissive rules. The
  // same pass fills the first stage's queue: entries that stage does not allow are dropped
  // when popped, since every pop re-scores under the current stage.
  max_shape_ = kInf;
  push_all(Stage{kInf, 2.0, !opt_.paper, false, opt_.max_normal_angle_deg});
  max_shape_ = pushed_max_shape_ > 0 ? pushed_max_shape_ : kInf;

  size_t steps = 0, total = nt > opt_.target_faces ? nt - opt_.target_faces : 0;
  out->stop = StopReason::kTargetReached;
  for (size_t s = 0; s < stages.size() && faces_ > opt_.target_faces; ++s) {
    const Stage& st = stages[s];
    cos_max_angle_ = std::cos(st.normal_angle_deg * M_PI / 180.0);
    if (s > 0) push_all(st);
    while (faces_ > opt_.target_faces && !heap_.empty()) {
      HeapEntry e = heap_.top();
      heap_.pop();
      if (vtris_[e.a].empty() || vtris_[e.b].empty()) continue;
      Candidate c = evaluate(e.a, e.b, st);
      if (!(c.cost < kInf)) continue;
      if (c.cost > e.cost + 1e-9 * std::fabs(e.cost) + 1e-300) {
        heap_.push({c.cost, e.a, e.b});  // its cost went up since it was queued
        continue;
      }
      if (!legal(c)) continue;
      perform(c, int(s));
      out->stage_reached = int(s);
      push_edges_of(c.kept, st);
      if (c.rule == kAlongSeam || opt_.paper) {
        // neighbours' seam runs or quadrics changed: re-score around them too
        for (uint32_t t : vtris_[c.kept])
          for (int k = 0; k < 3; ++k) {
            uint32_t p = pos_of(t, k);
            if (p != c.kept && (opt_.paper || kind_[p] == kSeam)) push_edges_of(p, st);
          }
      }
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
  double sum = 0, mx = 0;
  for (const Collapse& c : out->collapses) {
    sum += c.error;
    mx = std::max(mx, double(c.error));
  }
  out->max_error = mx;
  out->mean_error = out->collapses.empty() ? 0 : sum / double(out->collapses.size());

  for (uint32_t t = 0; t < nt; ++t)
    if (!tri_alive_[t]) mesh_.triangles[t] = {kNone, kNone, kNone};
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

Mesh compact(const Mesh& m) {
  Mesh out;
  out.uv.resize(m.uv.size());
  std::vector<uint32_t> wmap(m.wedge_count(), kNone), pmap(m.positions.size(), kNone);
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    const Tri& tri = m.triangles[t];
    if (tri[0] == kNone) continue;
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

Mesh undo_collapses(const DecimateResult& r, size_t count) {
  Mesh m = r.final_mesh;
  size_t stride = 2 * m.uv.size() + (m.has_normals() ? 3 : 0) + (m.has_colors() ? 4 : 0);
  count = std::min(count, r.collapses.size());
  for (size_t i = 0; i < count; ++i) {
    const Collapse& c = r.collapses[r.collapses.size() - 1 - i];
    m.positions[c.kept] = c.kept_before;
    for (uint32_t j = c.moves_end; j-- > c.moves_begin;) m.wedge_position[r.wedge_moves[j].wedge] = r.wedge_moves[j].old_position;
    for (uint32_t j = c.wedges_end; j-- > c.wedges_begin;) {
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
  return m;
}

Result<DecimateResult> decimate(const Asset& input, const DecimateOptions& options) {
  const Mesh& m = input.mesh;
  if (m.triangle_material.size() != m.triangles.size() || m.triangle_part.size() != m.triangles.size())
    return invalid_input("per-triangle arrays do not match the triangle count");
  for (const auto& set : m.uv)
    if (set.size() != m.wedge_count()) return invalid_input("a UV set does not match the wedge count");
  if ((!m.normal.empty() && m.normal.size() != m.wedge_count()) || (!m.color.empty() && m.color.size() != m.wedge_count()))
    return invalid_input("wedge attributes do not match the wedge count");
  for (uint32_t p : m.wedge_position)
    if (p >= m.positions.size()) return invalid_input("a wedge names a position out of range");
  for (const Tri& t : m.triangles)
    for (uint32_t w : t)
      if (w >= m.wedge_count()) return invalid_input("a triangle names a wedge out of range");
  for (const Tri& t : m.triangles)
    if (m.wedge_position[t[0]] == m.wedge_position[t[1]] || m.wedge_position[t[1]] == m.wedge_position[t[2]] ||
        m.wedge_position[t[0]] == m.wedge_position[t[2]])
      return invalid_input("a triangle is degenerate (weld the mesh first)");
  DecimateResult r;
  Decimator d(input, options);
  Status st = d.run(&r);
  if (!st.is_ok()) return st;
  r.asset = input;
  r.asset.mesh = compact(r.final_mesh);
  r.seam_edges_out = census(r.asset.mesh).seam_edges;
  return r;
}

}  // namespace veneer::core
