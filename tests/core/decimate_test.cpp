#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include "core/decimate.h"
#include "core/io/import.h"
#include "core/mesh_query.h"
#include "core/progressive.h"
#include "core/render/eval.h"
#include "core/surface_refit.h"
#include "tests/core/test_paths.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

using core::Asset;
using core::DecimateOptions;

// n x n grid whose triangles in chart B take UVs shifted by (0.5, 0): the chart border is a
// UV seam. `straight`: chart B is x >= n/2 (a straight seam); otherwise the cells with
// i + j >= n (a staircase seam that turns 90 degrees at every vertex).
Asset seamed_grid(int n, bool straight) {
  Asset a = test::make_grid(n);
  core::Mesh& m = a.mesh;
  core::Mesh out = m;
  out.triangles.clear();
  out.triangle_material.clear();
  out.triangle_part.clear();
  std::vector<uint32_t> shifted(m.wedge_count(), 0xffffffffu);
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    int cell = int(t / 2), i = cell % n, j = cell / n;
    bool b = straight ? (i >= n / 2) : (i + j >= n);
    core::Tri tri = m.triangles[t];
    if (b)
      for (auto& w : tri) {
        if (shifted[w] == 0xffffffffu) {
          shifted[w] = uint32_t(out.wedge_position.size());
          out.wedge_position.push_back(m.wedge_position[w]);
          out.uv[0].push_back({m.uv[0][w][0] + 0.5f, m.uv[0][w][1]});
          out.normal.push_back(m.normal[w]);
        }
        w = shifted[w];
      }
    out.triangles.push_back(tri);
    out.triangle_material.push_back(0);
    out.triangle_part.push_back(0);
  }
  a.mesh = out;
  core::weld(a.mesh, 0);
  return a;
}

size_t uv_seam_vertices(const core::Mesh& m) {
  auto s = core::seam_vertices(m);
  return size_t(std::count(s.begin(), s.end(), true));
}

core::DecimateResult run(const Asset& a, size_t target, bool paper, DecimateOptions o = {}) {
  o.target_faces = target;
  o.paper = paper;
  o.keep_log = true;  // the tests read the collapse log
  auto r = core::decimate(a, o);
  EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  return std::move(r).value();
}

// the wedge-level seam flags of the input, plus its border vertices
std::vector<bool> seam_or_border(const core::Mesh& m) {
  std::vector<bool> s = core::seam_vertices(m);
  for (const auto& e : core::mesh_edges(m))
    if (e.kind != core::EdgeKind::kInterior) s[e.a] = s[e.b] = true;
  return s;
}

TEST(Decimate, StraightSeamCollapsesAndFoldedSeamDoesNot) {
  Asset straight = seamed_grid(12, true), folded = seamed_grid(12, false);
  size_t s0 = uv_seam_vertices(straight.mesh), f0 = uv_seam_vertices(folded.mesh);
  ASSERT_EQ(s0, 13u);
  ASSERT_GT(f0, 20u);
  auto rs = run(straight, 60, true);
  auto rf = run(folded, 60, true);
  EXPECT_LT(uv_seam_vertices(rs.asset.mesh), s0) << "a straight seam shortens (E_seam = 0)";
  EXPECT_EQ(uv_seam_vertices(rf.asset.mesh), f0) << "a 90-degree seam stays (E_seam = 1 > epsilon)";
}

TEST(Decimate, PaperModeNeverCollapsesOneSeamVertexEdgesDefaultModeMay) {
  Asset a = seamed_grid(12, false);
  std::vector<bool> seam = seam_or_border(a.mesh);
  auto paper = run(a, 20, true);
  for (const auto& c : paper.collapses) EXPECT_EQ(seam[c.removed], seam[c.kept]) << "collapse " << c.removed << "->" << c.kept;
  auto def = run(a, 4, false);
  bool mixed = false;
  for (const auto& c : def.collapses) mixed |= !seam[c.removed] && seam[c.kept];
  EXPECT_TRUE(mixed) << "default mode's last stage collapses interior vertices onto seams";
  EXPECT_LT(def.faces_out, paper.faces_out);
  EXPECT_GE(def.stage_reached, 3);
}

TEST(Decimate, PaperModeReportsWhenThresholdsStopIt) {
  Asset a = seamed_grid(12, false);
  auto paper = run(a, 4, true);
  EXPECT_GT(paper.faces_out, 4u);
  EXPECT_EQ(paper.stop, core::StopReason::kThresholds);
}

TEST(Decimate, MirroredUvEdgeNeverCollapses) {
  // u = |x - 1/2|: the texture is mirrored at the middle column, so the vertices left and right
  // of it share texture coordinates
  Asset a = test::make_grid(10);
  for (size_t w = 0; w < a.mesh.wedge_count(); ++w) {
    float x = a.mesh.positions[a.mesh.wedge_position[w]][0];
    a.mesh.uv[0][w][0] = std::fabs(x - 0.5f);
  }
  auto identical = [](const core::Mesh& m, size_t t) {
    const auto& tri = m.triangles[t];
    auto uv = [&](int k) { return m.uv[0][tri[k]]; };
    return uv(0) == uv(1) || uv(1) == uv(2) || uv(0) == uv(2);
  };
  for (size_t t = 0; t < a.mesh.triangle_count(); ++t) ASSERT_FALSE(identical(a.mesh, t));
  for (bool paper : {true, false}) {
    auto r = run(a, 8, paper);
    EXPECT_LT(r.faces_out, a.mesh.triangle_count());
    for (size_t t = 0; t < r.asset.mesh.triangle_count(); ++t)
      EXPECT_FALSE(identical(r.asset.mesh, t)) << "triangle " << t << (paper ? " (paper)" : " (default)");
  }
}

// largest distance from the input's vertices to the output surface, by brute force
double max_distance(const core::Mesh& from, const core::Mesh& to) {
  double worst = 0;
  for (const auto& p : from.positions) {
    double best = 1e30;
    for (const auto& t : to.triangles) {
      const auto& a = to.positions[to.wedge_position[t[0]]];
      const auto& b = to.positions[to.wedge_position[t[1]]];
      const auto& c = to.positions[to.wedge_position[t[2]]];
      // distance to the triangle's plane when the projection falls inside, else to its edges
      double ab[3], ac[3], ap[3], n[3];
      for (int k = 0; k < 3; ++k) ab[k] = b[k] - a[k], ac[k] = c[k] - a[k], ap[k] = p[k] - a[k];
      n[0] = ab[1] * ac[2] - ab[2] * ac[1];
      n[1] = ab[2] * ac[0] - ab[0] * ac[2];
      n[2] = ab[0] * ac[1] - ab[1] * ac[0];
      double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (nl == 0) continue;
      double d = (ap[0] * n[0] + ap[1] * n[1] + ap[2] * n[2]) / nl;
      double q[3] = {p[0] - d * n[0] / nl, p[1] - d * n[1] / nl, p[2] - d * n[2] / nl};
      auto inside = [&](const core::Vec3& u, const core::Vec3& v) {
        double e[3] = {v[0] - u[0], v[1] - u[1], v[2] - u[2]}, r[3] = {q[0] - u[0], q[1] - u[1], q[2] - u[2]};
        double c0 = e[1] * r[2] - e[2] * r[1], c1 = e[2] * r[0] - e[0] * r[2], c2 = e[0] * r[1] - e[1] * r[0];
        return c0 * n[0] + c1 * n[1] + c2 * n[2] >= 0;
      };
      double dist;
      if (inside(a, b) && inside(b, c) && inside(c, a)) {
        dist = std::fabs(d);
      } else {
        dist = 1e30;
        const core::Vec3* vs[3] = {&a, &b, &c};
        for (int k = 0; k < 3; ++k) {
          const auto& u = *vs[k];
          const auto& v = *vs[(k + 1) % 3];
          double e[3] = {v[0] - u[0], v[1] - u[1], v[2] - u[2]}, r[3] = {p[0] - u[0], p[1] - u[1], p[2] - u[2]};
          double ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
          double s = ee > 0 ? std::clamp((r[0] * e[0] + r[1] * e[1] + r[2] * e[2]) / ee, 0.0, 1.0) : 0.0;
          double x = r[0] - s * e[0], y = r[1] - s * e[1], z = r[2] - s * e[2];
          dist = std::min(dist, std::sqrt(x * x + y * y + z * z));
        }
      }
      best = std::min(best, dist);
    }
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(Decimate, AreaWeightBeatsUniformWeightOnSliverHeavyModel) {
  // a bumpy height field on a grid whose columns are squeezed into slivers on one side: with
  // w = 1 the many thin faces outvote the few large ones
  const int n = 24;
  Asset a = test::make_grid(n);
  for (auto& p : a.mesh.positions) {
    double x = p[0];
    p[0] = float(x < 0.5 ? x * 0.1 : 0.05 + (x - 0.5) * 1.9);
    p[2] = float(0.08 * std::sin(6.0 * p[0]) * std::cos(5.0 * p[1]));
  }
  DecimateOptions area, uniform;
  uniform.weight = DecimateOptions::Weight::kUniform;
  auto ra = run(a, 120, true, area);
  auto ru = run(a, 120, true, uniform);
  // within one collapse of each other (the last collapse may remove one triangle or two)
  ASSERT_LE(std::max(ra.faces_out, ru.faces_out) - std::min(ra.faces_out, ru.faces_out), 2u);
  double ea = max_distance(a.mesh, ra.asset.mesh), eu = max_distance(a.mesh, ru.asset.mesh);
  EXPECT_LT(ea, eu) << "area " << ea << " uniform " << eu;
}

// The face of `out` (a mesh in the plane z = 0) that holds point p, with p's barycentric
// weights in it; false when none does.
bool locate_on_plane(const core::Mesh& out, const core::Vec3& p, core::Tri* face, double w[3]) {
  for (const core::Tri& t : out.triangles) {
    core::Vec3 a = out.positions[out.wedge_position[t[0]]], b = out.positions[out.wedge_position[t[1]]],
               c = out.positions[out.wedge_position[t[2]]];
    double det = (double(b[0]) - a[0]) * (double(c[1]) - a[1]) - (double(c[0]) - a[0]) * (double(b[1]) - a[1]);
    if (std::fabs(det) < 1e-12) continue;
    w[1] = ((double(p[0]) - a[0]) * (double(c[1]) - a[1]) - (double(c[0]) - a[0]) * (double(p[1]) - a[1])) / det;
    w[2] = ((double(b[0]) - a[0]) * (double(p[1]) - a[1]) - (double(p[0]) - a[0]) * (double(b[1]) - a[1])) / det;
    w[0] = 1 - w[1] - w[2];
    if (w[0] < -1e-6 || w[1] < -1e-6 || w[2] < -1e-6) continue;
    *face = t;
    return true;
  }
  return false;
}

// The texture term of the default mode's ranking: on a flat plane every collapse is free
// geometrically, so only the texture term can keep a non-affine UV map where it was.
double mean_uv_error_on_plane(const Asset& original, const core::Mesh& out) {
  double sum = 0;
  int n = 0;
  const core::Mesh& m = original.mesh;
  for (size_t w = 0; w < m.wedge_count(); ++w) {
    core::Tri t;
    double l[3];
    if (!locate_on_plane(out, m.positions[m.wedge_position[w]], &t, l)) continue;
    double u = l[0] * out.uv[0][t[0]][0] + l[1] * out.uv[0][t[1]][0] + l[2] * out.uv[0][t[2]][0];
    double v = l[0] * out.uv[0][t[0]][1] + l[1] * out.uv[0][t[1]][1] + l[2] * out.uv[0][t[2]][1];
    sum += std::hypot(u - m.uv[0][w][0], v - m.uv[0][w][1]);
    ++n;
  }
  return n ? sum / n : 1e9;
}

TEST(Decimate, TextureTermKeepsANonAffineTextureInPlaceWhereGeometryCostsNothing) {
  Asset a = test::make_grid(24);
  for (size_t w = 0; w < a.mesh.wedge_count(); ++w) {
    float x = a.mesh.positions[a.mesh.wedge_position[w]][0];
    a.mesh.uv[0][w][0] = x * x * x;  // stretched along x, affine along y
  }
  DecimateOptions o;
  o.target_faces = a.mesh.triangle_count() / 5;
  o.texture_weight = 0;
  o.normal_weight = 0;  // the grid's normals are all the same anyway
  auto geometric = core::decimate(a, o);
  o.texture_weight = 0.3;
  auto textured = core::decimate(a, o);
  ASSERT_TRUE(geometric.is_ok() && textured.is_ok());
  for (const auto* r : {&*geometric, &*textured}) {
    EXPECT_LE(r->faces_out, o.target_faces);
    EXPECT_GE(r->faces_out + 2, o.target_faces);  // a collapse removes one or two faces
  }
  double e0 = mean_uv_error_on_plane(a, geometric->asset.mesh), e1 = mean_uv_error_on_plane(a, textured->asset.mesh);
  EXPECT_LT(e1, 0.5 * e0) << "mean UV error at the input's vertices: geometry only " << e0 << ", with the texture term " << e1;
  // paper mode ignores the weight
  o.paper = true;
  auto p1 = core::decimate(a, o);
  o.texture_weight = 0;
  auto p0 = core::decimate(a, o);
  ASSERT_TRUE(p0.is_ok() && p1.is_ok());
  EXPECT_EQ(p0->asset.mesh.triangles, p1->asset.mesh.triangles);
}

// The normal-turn term: a flat panel whose normals bend (soft shading authored on a box) keeps
// the vertices that carry the bend.
TEST(Decimate, NormalTermKeepsSoftNormalsOnAFlatPanel) {
  Asset a = test::make_grid(24);
  for (size_t w = 0; w < a.mesh.wedge_count(); ++w) {
    float x = a.mesh.positions[a.mesh.wedge_position[w]][0];
    float nx = 0.8f * x * x * x * x;  // bends only near one side
    float l = std::sqrt(nx * nx + 1.f);
    a.mesh.normal[w] = {nx / l, 0.f, 1.f / l};
  }
  auto mean_normal_error = [&](const core::Mesh& out) {
    // at every input vertex: the normal the output interpolates there
    double sum = 0;
    int n = 0;
    for (size_t w = 0; w < a.mesh.wedge_count(); ++w) {
      core::Tri t;
      double l[3];
      if (!locate_on_plane(out, a.mesh.positions[a.mesh.wedge_position[w]], &t, l)) continue;
      double d = 0;
      for (int k = 0; k < 3; ++k) {
        double v = l[0] * out.normal[t[0]][k] + l[1] * out.normal[t[1]][k] + l[2] * out.normal[t[2]][k];
        d += (v - a.mesh.normal[w][k]) * (v - a.mesh.normal[w][k]);
      }
      sum += std::sqrt(d);
      ++n;
    }
    return n ? sum / n : 1e9;
  };
  DecimateOptions o;
  o.target_faces = a.mesh.triangle_count() / 5;
  o.texture_weight = 0;  // UVs are affine here: only the normals tell collapses apart
  o.normal_weight = 0;
  auto geometric = core::decimate(a, o);
  o.normal_weight = 0.003;
  auto shaded = core::decimate(a, o);
  ASSERT_TRUE(geometric.is_ok() && shaded.is_ok());
  for (const auto* r : {&*geometric, &*shaded}) {
    EXPECT_LE(r->faces_out, o.target_faces);
    EXPECT_GE(r->faces_out + 2, o.target_faces);
  }
  double e0 = mean_normal_error(geometric->asset.mesh), e1 = mean_normal_error(shaded->asset.mesh);
  EXPECT_LT(e1, 0.5 * e0) << "mean normal error at the input's vertices: geometry only " << e0 << ", with the normal term " << e1;
}

// The log is for progressive_from(); without it decimate() takes the same collapses and keeps
// no undo record.
TEST(Decimate, WithoutTheLogTheResultIsTheSameAndHoldsNoUndoRecord) {
  Asset a = seamed_grid(12, true);
  core::weld(a.mesh, 0);
  DecimateOptions o;
  o.target_faces = a.mesh.triangle_count() / 4;
  auto lean = core::decimate(a, o);
  o.keep_log = true;
  auto logged = core::decimate(a, o);
  ASSERT_TRUE(lean.is_ok() && logged.is_ok());
  EXPECT_EQ(lean->asset.mesh.triangles, logged->asset.mesh.triangles);
  EXPECT_EQ(lean->asset.mesh.positions, logged->asset.mesh.positions);
  EXPECT_EQ(lean->asset.mesh.uv, logged->asset.mesh.uv);
  EXPECT_EQ(lean->faces_out, logged->faces_out);
  EXPECT_EQ(lean->collapse_count, logged->collapses.size());
  EXPECT_GT(lean->collapse_count, 0u);
  EXPECT_EQ(lean->max_error, logged->max_error);
  EXPECT_EQ(lean->mean_error, logged->mean_error);
  EXPECT_TRUE(lean->collapses.empty() && lean->corner_changes.empty() && lean->wedge_changes.empty() &&
              lean->old_attributes.empty() && lean->final_mesh.triangles.empty());
  EXPECT_FALSE(logged->corner_changes.empty());
  // a record from the lean result is its mesh alone
  core::ProgressiveMesh pm = core::progressive_from(a, *lean);
  EXPECT_TRUE(pm.splits.empty());
  EXPECT_EQ(pm.base.mesh.triangles, lean->asset.mesh.triangles);
}

// decimate(Asset&&) works on the input's own mesh: the same result as the copying call, the input
// left without its mesh but with its materials in the result; an input the checks refuse is
// left as it was.
TEST(Decimate, AMovedInInputGivesTheSameResultAsACopiedOne) {
  Asset a = seamed_grid(12, true);
  core::weld(a.mesh, 0);
  a.materials = nlohmann::json::array({{{"name", "fabric"}}});
  a.images.push_back({"weave", "image/png", "weave.png", {1, 2, 3}});
  DecimateOptions o;
  o.target_faces = a.mesh.triangle_count() / 4;
  auto copied = core::decimate(a, o);
  Asset own = a;
  auto moved = core::decimate(std::move(own), o);
  ASSERT_TRUE(copied.is_ok() && moved.is_ok());
  EXPECT_EQ(moved->asset.mesh.triangles, copied->asset.mesh.triangles);
  EXPECT_EQ(moved->asset.mesh.positions, copied->asset.mesh.positions);
  EXPECT_EQ(moved->asset.mesh.uv, copied->asset.mesh.uv);
  EXPECT_EQ(moved->asset.mesh.wedge_position, copied->asset.mesh.wedge_position);
  EXPECT_EQ(moved->faces_out, copied->faces_out);
  EXPECT_EQ(moved->max_error, copied->max_error);
  EXPECT_EQ(moved->seam_edges_out, copied->seam_edges_out);
  EXPECT_EQ(moved->asset.materials, a.materials);
  ASSERT_EQ(moved->asset.images.size(), a.images.size());
  EXPECT_EQ(moved->asset.images.back().bytes, a.images.back().bytes);
  EXPECT_EQ(own.mesh.triangle_count(), 0u);  // NOLINT(bugprone-use-after-move): the contract says so

  Asset bad = a;
  bad.mesh.triangles[3][1] = uint32_t(bad.mesh.wedge_count());  // out of range
  const auto before = bad.mesh.triangles;
  auto refused = core::decimate(std::move(bad), o);
  ASSERT_FALSE(refused.is_ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidInput);
  EXPECT_EQ(bad.mesh.triangles, before);  // NOLINT(bugprone-use-after-move)
}

TEST(Decimate, UndoLogRestoresTheInputExactly) {
  for (Asset a : {test::make_grid(6), seamed_grid(10, true), seamed_grid(10, false)}) {
    core::weld(a.mesh, 0);
    auto r = run(a, 4, false);
    ASSERT_GT(r.collapses.size(), 0u);
    core::Mesh back = core::undo_collapses(r, r.collapses.size());
    EXPECT_EQ(back.triangles, a.mesh.triangles);
    EXPECT_EQ(back.positions, a.mesh.positions);
    EXPECT_EQ(back.uv, a.mesh.uv);
    EXPECT_EQ(back.normal, a.mesh.normal);
    EXPECT_EQ(back.wedge_position, a.mesh.wedge_position);
  }
}

TEST(Decimate, TinyPartsAreNotDeleted) {
  // a tetrahedron (closed, cannot lose a vertex) beside a big grid: it survives any target
  Asset a = test::make_grid(8);
  core::Asset t = test::make_tetrahedron();
  core::Mesh& m = a.mesh;
  uint32_t p0 = uint32_t(m.positions.size()), w0 = uint32_t(m.wedge_count());
  for (auto p : t.mesh.positions) m.positions.push_back({p[0] * 0.01f + 3, p[1] * 0.01f, p[2] * 0.01f});
  for (uint32_t w = 0; w < 4; ++w) {
    m.wedge_position.push_back(p0 + w);
    m.uv[0].push_back({0.9f, 0.1f * float(w)});
    m.normal.push_back({0, 0, 1});
  }
  for (auto tri : t.mesh.triangles) {
    for (auto& w : tri) w += w0;
    m.triangles.push_back(tri);
    m.triangle_material.push_back(0);
    m.triangle_part.push_back(1);
  }
  a.parts.push_back(core::Part{"tiny", 1, 1, 0, nullptr});
  auto r = run(a, 0, false);
  size_t tiny = std::count(r.asset.mesh.triangle_part.begin(), r.asset.mesh.triangle_part.end(), 1u);
  EXPECT_EQ(tiny, 4u);
  EXPECT_GT(r.asset.mesh.triangle_count(), 4u);
}

// A torus whose every quad is its own UV island (a chain link in a chopped atlas): every vertex
// is a junction of four seam edges, so no seam edge can slide along its seam either way. Stage 4
// re-shapes those too, as it does seam vertices off the seam edges. Without that it stopped at 80
// faces (checked), with it at 18: a torus takes at least 14.
Asset chopped_torus(int rings, int segments) {
  Asset a = test::make_grid(1);
  core::Mesh& m = a.mesh;
  m.positions.clear(), m.wedge_position.clear(), m.uv[0].clear(), m.normal.clear();
  m.triangles.clear(), m.triangle_material.clear(), m.triangle_part.clear();
  const double kPi = 3.14159265358979, R = 1.0, r = 0.3;
  for (int i = 0; i < segments; ++i)
    for (int j = 0; j < rings; ++j) {
      const double u = 2 * kPi * i / segments, v = 2 * kPi * j / rings;
      m.positions.push_back({float((R + r * std::cos(v)) * std::cos(u)), float((R + r * std::cos(v)) * std::sin(u)),
                             float(r * std::sin(v))});
    }
  auto at = [&](int i, int j) { return uint32_t(((i + segments) % segments) * rings + (j + rings) % rings); };
  const float cell = 1.0f / float(std::max(rings, segments) + 1);
  for (int i = 0; i < segments; ++i)
    for (int j = 0; j < rings; ++j) {
      const uint32_t q[4] = {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)};
      const float du[4] = {0, 0.8f, 0.8f, 0}, dv[4] = {0, 0, 0.8f, 0.8f};
      const uint32_t base = uint32_t(m.wedge_position.size());
      for (int k = 0; k < 4; ++k) {
        m.wedge_position.push_back(q[k]);
        m.uv[0].push_back({cell * (float(i) + du[k]), cell * (float(j) + dv[k])});
        const core::Vec3& p = m.positions[q[k]];
        const double c = std::atan2(double(p[1]), double(p[0]));
        const double nx = p[0] - R * std::cos(c), ny = p[1] - R * std::sin(c), nz = p[2];
        const double l = std::sqrt(nx * nx + ny * ny + nz * nz);
        m.normal.push_back({float(nx / l), float(ny / l), float(nz / l)});
      }
      m.triangles.push_back({base, base + 1, base + 2});
      m.triangles.push_back({base, base + 2, base + 3});
      for (int t = 0; t < 2; ++t) m.triangle_material.push_back(0), m.triangle_part.push_back(0);
    }
  return a;
}

TEST(Decimate, SeamEdgesThatCannotSlideReshapeInStageFour) {
  Asset a = chopped_torus(12, 24);
  ASSERT_EQ(a.mesh.triangle_count(), 576u);
  auto r = run(a, 8, false);
  EXPECT_EQ(r.stop, core::StopReason::kNoLegalCollapse);  // a torus cannot go that far
  EXPECT_LT(r.asset.mesh.triangle_count(), 40u);
  // still a torus: V - E + F = 0
  std::set<std::pair<uint32_t, uint32_t>> edges;
  std::set<uint32_t> vertices;
  const core::Mesh& m = r.asset.mesh;
  for (const core::Tri& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      uint32_t p = m.wedge_position[t[k]], q = m.wedge_position[t[(k + 1) % 3]];
      vertices.insert(p);
      edges.insert({std::min(p, q), std::max(p, q)});
    }
  EXPECT_EQ(long(vertices.size()) - long(edges.size()) + long(m.triangle_count()), 0);
  // and no UV triangle flipped or collapsed: the input's all wind one way in UV
  auto uv_area = [](const core::Mesh& mm, const core::Tri& t) {
    const auto &a0 = mm.uv[0][t[0]], &a1 = mm.uv[0][t[1]], &a2 = mm.uv[0][t[2]];
    return (double(a1[0]) - a0[0]) * (double(a2[1]) - a0[1]) - (double(a1[1]) - a0[1]) * (double(a2[0]) - a0[0]);
  };
  const double sign = uv_area(a.mesh, a.mesh.triangles[0]) > 0 ? 1 : -1;
  for (const core::Tri& t : a.mesh.triangles) ASSERT_GT(sign * uv_area(a.mesh, t), 0);
  for (const core::Tri& t : m.triangles) EXPECT_GT(sign * uv_area(m, t), 0);
}


// A textured sheet with `bolts` small closed boxes (1% of the sheet's size) standing on it apart:
// hardware that can lose no more faces once it is a box.
Asset sheet_with_bolts(int bolts) {
  Asset a = test::make_grid(16);
  core::Mesh& m = a.mesh;
  const Asset cube = test::make_cube();
  for (int b = 0; b < bolts; ++b) {
    const uint32_t p0 = uint32_t(m.positions.size()), w0 = uint32_t(m.wedge_position.size());
    for (const core::Vec3& p : cube.mesh.positions)
      m.positions.push_back({0.1f + 0.8f * float(b) / float(bolts) + 0.01f * p[0], 0.5f + 0.01f * p[1], 0.01f * p[2]});
    for (size_t w = 0; w < cube.mesh.wedge_position.size(); ++w) {
      m.wedge_position.push_back(p0 + cube.mesh.wedge_position[w]);
      m.uv[0].push_back(cube.mesh.uv[0][w]);
      m.normal.push_back(cube.mesh.normal[w]);
    }
    for (const core::Tri& t : cube.mesh.triangles) {
      m.triangles.push_back({w0 + t[0], w0 + t[1], w0 + t[2]});
      m.triangle_material.push_back(0);
      m.triangle_part.push_back(0);
    }
  }
  return a;
}

size_t positions_used(const core::Mesh& m) {
  std::set<uint32_t> used;
  for (const core::Tri& t : m.triangles)
    for (uint32_t w : t) used.insert(m.wedge_position[w]);
  return used.size();
}

// Tiny parts are deleted only when asked (drop_parts_below), and then only when that is the
// cheapest change left: a target the sheet can meet alone keeps every bolt.
TEST(Decimate, TinyPartsAreDeletedOnlyWhenAskedAndWhenCheapest) {
  const int bolts = 6;
  Asset a = sheet_with_bolts(bolts);
  const size_t sheet_faces = 2 * 16 * 16, faces = a.mesh.triangle_count();
  ASSERT_EQ(faces, sheet_faces + 12u * bolts);
  // below what the sheet (two faces at least) and the boxes (tetrahedra at least) can reach
  const size_t low = 12;
  auto kept = run(a, low, false);
  EXPECT_EQ(kept.parts_dropped, 0u);
  EXPECT_GE(kept.asset.mesh.triangle_count(), 2u + 4u * bolts) << "every bolt is kept";
  EXPECT_EQ(kept.stop, core::StopReason::kNoLegalCollapse);
  DecimateOptions o;
  o.drop_parts_below = 0.02;
  o.keep_log = false;
  o.target_faces = low;
  auto dropped = core::decimate(a, o);
  ASSERT_TRUE(dropped.is_ok()) << dropped.status().to_string();
  // the flat sheet's collapses cost nothing and go first; then the bolts, one at a time, until
  // deleting the next would take the count below the target
  EXPECT_GE(dropped->parts_dropped, size_t(bolts - 1));
  EXPECT_LE(dropped->parts_dropped, size_t(bolts));
  EXPECT_GE(dropped->faces_dropped, 4u * dropped->parts_dropped);
  EXPECT_EQ(dropped->asset.mesh.triangle_count(), low);
  EXPECT_EQ(dropped->stop, core::StopReason::kTargetReached);
  std::set<uint32_t> raised;  // positions of the bolts left
  for (const core::Tri& t : dropped->asset.mesh.triangles)
    for (uint32_t w : t)
      if (dropped->asset.mesh.positions[dropped->asset.mesh.wedge_position[w]][2] > 1e-6f)
        raised.insert(dropped->asset.mesh.wedge_position[w]);
  EXPECT_LE(raised.size(), 8u * (size_t(bolts) - dropped->parts_dropped));
  // half the faces: the sheet's flat cells go first, every bolt stays
  o.target_faces = faces / 2;
  auto half = core::decimate(a, o);
  ASSERT_TRUE(half.is_ok());
  EXPECT_EQ(half->parts_dropped, 0u);
  EXPECT_EQ(half->asset.mesh.triangle_count(), faces / 2);
  EXPECT_GE(positions_used(half->asset.mesh), 8u * bolts);
}

// A target the rules cannot reach because small parts sit at their simplest shape comes with a
// hint: which parts hold the faces that are missing, and the drop_parts_below that deletes them;
// asked for, that value reaches the target.
TEST(Decimate, AMissedTargetSaysWhichSmallPartsHoldTheFacesAndTheValueThatDeletesThem) {
  const int bolts = 6;
  Asset a = sheet_with_bolts(bolts);
  const size_t low = 12;
  auto kept = run(a, low, false);
  ASSERT_GT(kept.faces_out, low);
  const auto& h = kept.drop_hint;
  ASSERT_GT(h.below, 0);
  EXPECT_LT(h.below, 0.1);
  EXPECT_GE(h.faces, kept.faces_out - low) << "the parts named hold the faces that are missing";
  EXPECT_GE(h.parts, 1u);
  EXPECT_LE(h.parts, size_t(bolts)) << "the sheet is never among them";
  EXPECT_GE(h.faces, 4u * h.parts);
  DecimateOptions o;
  o.target_faces = low;
  o.keep_log = false;
  o.drop_parts_below = h.below;
  auto dropped = core::decimate(a, o);
  ASSERT_TRUE(dropped.is_ok()) << dropped.status().to_string();
  EXPECT_EQ(dropped->faces_out, low);
  EXPECT_GE(dropped->parts_dropped, 1u);
  EXPECT_LE(dropped->parts_dropped, size_t(bolts));
  EXPECT_EQ(dropped->drop_hint.below, 0) << "no hint once parts may be deleted";
  // no hint where the target is met, in paper mode, or for a model of one part
  EXPECT_EQ(run(a, a.mesh.triangle_count() / 2, false).drop_hint.below, 0);
  o.drop_parts_below = 0;
  o.paper = true;
  auto paper = core::decimate(a, o);
  ASSERT_TRUE(paper.is_ok());
  EXPECT_GT(paper->faces_out, low);
  EXPECT_EQ(paper->drop_hint.below, 0);
  auto single = run(sheet_with_bolts(0), 1, false);
  EXPECT_GT(single.faces_out, 1u);
  EXPECT_EQ(single.drop_hint.below, 0);
}

TEST(Decimate, DeletingPartsIsRefusedWhereItCannotApply) {
  Asset a = sheet_with_bolts(2);
  DecimateOptions o;
  o.target_faces = 40;
  o.drop_parts_below = 0.02;
  o.keep_log = true;  // a progressive record rebuilds every part
  auto r = core::decimate(a, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  o.keep_log = false;
  o.paper = true;
  EXPECT_FALSE(core::decimate(a, o).is_ok());
  o.paper = false;
  for (double bad : {-0.1, std::nan("")}) {
    o.drop_parts_below = bad;
    auto b = core::decimate(a, o);
    ASSERT_FALSE(b.is_ok());
    EXPECT_EQ(b.status().code(), StatusCode::kInvalidInput);
  }
}


// A part where few vertices lie on a seam (a zig-zag UV seam across a large grid: 9% of its
// vertices with the border) re-shapes its seams last, as with early_reshape off: on a smooth
// chart early re-shaping trades texture for little.
TEST(Decimate, APartWithFewSeamsReshapesThemLast) {
  Asset a = seamed_grid(64, false);
  const size_t target = a.mesh.triangle_count() / 40;
  DecimateOptions late;
  late.early_reshape = false;
  auto lazy = run(a, target, false, late);
  auto def = run(a, target, false);
  // (checked: with every part allowed to re-shape early, stage 4 is used before this target and
  // the results differ)
  EXPECT_EQ(def.stage_reached, 3) << "no seam re-shaping was needed before the target";
  EXPECT_EQ(def.asset.mesh.triangles, lazy.asset.mesh.triangles);
  EXPECT_EQ(def.asset.mesh.positions, lazy.asset.mesh.positions);
}

// An open sheet with a wavy outline (a rug): its faces are coplanar, so the face planes say
// nothing about its border; the border's constraint planes keep the outline where it was over
// many collapses. Measured: how far the original border vertices lie from the result's border.
TEST(Decimate, AFlatSheetKeepsItsWavyOutline) {
  const int n = 24;
  Asset a = test::make_grid(n);
  const double kPi = 3.14159265358979;
  for (auto& p : a.mesh.positions) {
    const float x = p[0], y = p[1];
    if (y == 0 || y == 1) p[1] += float((y == 0 ? -1 : 1) * 0.02 * std::sin(2 * kPi * 5 * x));
    if (x == 0 || x == 1) p[0] += float((x == 0 ? -1 : 1) * 0.02 * std::sin(2 * kPi * 5 * y));
  }
  std::vector<core::Vec3> outline;
  for (auto& p : a.mesh.positions)
    if (p[0] <= 0.03f || p[0] >= 0.97f || p[1] <= 0.03f || p[1] >= 0.97f) outline.push_back(p);
  // the border planes against the shape terms: the checker's texture slides weigh as a plain
  // texture's would (weighed by their contrast, 10x, they outbid the outline: 0.0035)
  DecimateOptions o;
  o.texture_contrast = false;
  auto r = run(a, a.mesh.triangle_count() / 10, false, o);
  const core::Mesh& m = r.asset.mesh;
  std::map<std::pair<uint32_t, uint32_t>, int> edges;  // by position, counted over faces
  for (const core::Tri& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      uint32_t p = m.wedge_position[t[k]], q = m.wedge_position[t[(k + 1) % 3]];
      ++edges[{std::min(p, q), std::max(p, q)}];
    }
  double worst = 0;
  for (const core::Vec3& o : outline) {
    double best = 1e30;
    for (const auto& [e, faces] : edges) {
      if (faces != 1) continue;
      const core::Vec3 &p = m.positions[e.first], &q = m.positions[e.second];
      const double dx = q[0] - p[0], dy = q[1] - p[1], l2 = dx * dx + dy * dy;
      const double s = l2 > 0 ? std::clamp(((o[0] - p[0]) * dx + (o[1] - p[1]) * dy) / l2, 0.0, 1.0) : 0.0;
      const double ex = o[0] - (p[0] + s * dx), ey = o[1] - (p[1] + s * dy);
      best = std::min(best, std::sqrt(ex * ex + ey * ey));
    }
    worst = std::max(worst, best);
  }
  // without the border planes: 0.0035 (the collapses along the border straighten the waves)
  EXPECT_LT(worst, 1e-3) << "the outline's waves (amplitude 0.02) are kept";
}

// Seam-dense parts beside a smooth surface: in default mode they give up faces by re-shaping
// their seams while the surface still has cheap collapses, instead of keeping them until the
// surface runs out; with early_reshape off they keep them. Small ones (feet, handles: 0.25% of
// the surface's area) and large ones (a toy car's body beside its ground cloth: 25%) alike.
TEST(Decimate, SeamDensePartsGiveUpFacesBeforeTheSmoothSurfaceDoes) {
  for (const float scale : {0.05f, 0.5f}) {
    SCOPED_TRACE(scale);
    Asset a = test::make_bumpy_grid(16);
    // the part: an 8 x 8 grid, `scale` of the surface's size, every 2 x 2 block of cells its own
    // UV island; once its seams are straightened only seam re-shaping (stage 4) can shrink it
    const core::Asset small = test::make_grid(8);
    core::Mesh& m = a.mesh;
    const uint32_t p0 = uint32_t(m.positions.size());
    for (auto p : small.mesh.positions) m.positions.push_back({p[0] * scale + 0.3f, p[1] * scale - 0.15f - scale, p[2]});
    std::map<std::pair<uint32_t, int>, uint32_t> wedge_of;  // (position, block) -> wedge
    for (size_t t = 0; t < small.mesh.triangle_count(); ++t) {
      const int cell = int(t / 2), block = (cell % 8) / 2 + 4 * ((cell / 8) / 2);
      core::Tri tri = small.mesh.triangles[t];
      for (auto& w : tri) {
        const uint32_t p = small.mesh.wedge_position[w];
        auto [it, fresh] = wedge_of.try_emplace({p, block}, uint32_t(m.wedge_count()));
        if (fresh) {
          m.wedge_position.push_back(p0 + p);
          m.uv[0].push_back({small.mesh.uv[0][w][0] * 0.2f + 0.25f * float(block % 4), small.mesh.uv[0][w][1] * 0.2f + 0.25f * float(block / 4)});
          m.normal.push_back(small.mesh.normal[w]);
        }
        w = it->second;
      }
      m.triangles.push_back(tri);
      m.triangle_material.push_back(0);
      m.triangle_part.push_back(1);
    }
    a.parts.push_back(core::Part{"hardware", 1, 1, 0, nullptr});
    const size_t target = m.triangle_count() / 16;
    auto count = [](const core::DecimateResult& r, uint32_t part) {
      return size_t(std::count(r.asset.mesh.triangle_part.begin(), r.asset.mesh.triangle_part.end(), part));
    };
    DecimateOptions off;
    off.early_reshape = false;
    auto kept = run(a, target, false, off);
    auto early = run(a, target, false);
    for (const auto* r : {&kept, &early}) {  // the target is met (a collapse removes one or two faces)
      ASSERT_LE(r->asset.mesh.triangle_count(), target);
      ASSERT_GE(r->asset.mesh.triangle_count() + 1, target);
    }
    EXPECT_LE(count(early, 1) + 5, count(kept, 1)) << "the seam-dense part gives up faces";
    EXPECT_GT(count(early, 1), 0u);  // and is not deleted
    EXPECT_GT(count(early, 0), count(kept, 0)) << "the surface keeps what the part gave up";
    EXPECT_GT(early.stage_reached, 3);
    EXPECT_EQ(kept.stage_reached, 3) << "without the rule seam re-shaping never starts at this target";
  }
}

TEST(Decimate, InvalidMeshIsRefused) {
  Asset a = test::make_cube();
  a.mesh.triangles[3][1] = 1000;
  auto r = core::decimate(a, DecimateOptions{});
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
}

// ---- the furniture set -------------------------------------------------------------------------

struct Furniture {
  const char* path;  // in tests/data (bundled) or the shared set
  bool bundled;
  double floor = 0;  // a known lowest ratio, where topology stops it (see the test)
};

const Furniture kFurniture[] = {
    {"models/sofa_03/sofa_03_1k.gltf", true},
    {"models/painted_wooden_stool/painted_wooden_stool_1k.gltf", true},
    {"GlamVelvetSofa/glTF-Binary/GlamVelvetSofa.glb", false},
    {"SheenChair/glTF/SheenChair.gltf", false},
    // 78 components: thin closed tubes and chain links welded into non-manifold junctions. Below
    // ~11% every remaining collapse would change topology (link condition) or touch a locked
    // vertex, so 10% takes deleting tiny parts (drop_parts_below, tested below)
    {"WickerChair/glTF-Binary/WickerChair.glb", false, 0.11},
    {"wooden_bookshelf_worn/wooden_bookshelf_worn_1k.gltf", false},
    {"painted_wooden_cabinet/painted_wooden_cabinet_1k.gltf", false},
};

class FurnitureDecimation : public ::testing::TestWithParam<Furniture> {};

TEST_P(FurnitureDecimation, ReachesHalfFifthAndTenthWithoutUvFlipsOrIdenticalUvs) {
  std::string path = (GetParam().bundled ? test::data_dir() : test::shared_dir()) + "/" + GetParam().path;
  if (!test::exists(path)) GTEST_SKIP() << "not present: " << path;
  auto in = core::import_file(path);
  ASSERT_TRUE(in.is_ok()) << in.status().to_string();
  const core::Mesh& m0 = in->mesh;
  for (double ratio : {0.5, 0.2, 0.1}) {
    size_t target = size_t(std::llround(ratio * double(m0.triangle_count())));
    auto r = run(*in, target, false);
    if (ratio >= GetParam().floor) {
      EXPECT_LE(r.faces_out, target) << "ratio " << ratio << ": " << core::stop_reason_name(r.stop);
    } else {
      EXPECT_EQ(r.stop, core::StopReason::kNoLegalCollapse);
      EXPECT_LE(r.faces_out, size_t(GetParam().floor * double(m0.triangle_count())));
      // asked to delete parts below 2% of the diagonal, it reaches the target
      DecimateOptions o;
      o.target_faces = target;
      o.drop_parts_below = 0.02;
      auto dropped = core::decimate(*in, o);
      ASSERT_TRUE(dropped.is_ok()) << dropped.status().to_string();
      EXPECT_LE(dropped->faces_out, target);
      EXPECT_GT(dropped->parts_dropped, 0u);
      EXPECT_EQ(dropped->asset.mesh.triangle_count(), dropped->faces_out);
    }
    // triangle ids persist through decimation: compare every survivor with itself in the input
    const core::Mesh& m1 = r.final_mesh;
    size_t flips = 0, identical = 0;
    for (size_t t = 0; t < m1.triangles.size(); ++t) {
      if (m1.triangles[t][0] == 0xffffffffu) continue;
      for (size_t s = 0; s < m0.uv.size(); ++s) {
        auto area = [&](const core::Mesh& m) {
          const auto& a = m.uv[s][m.triangles[t][0]];
          const auto& b = m.uv[s][m.triangles[t][1]];
          const auto& c = m.uv[s][m.triangles[t][2]];
          return (double(b[0]) - a[0]) * (double(c[1]) - a[1]) - (double(b[1]) - a[1]) * (double(c[0]) - a[0]);
        };
        double a0 = area(m0), a1 = area(m1);
        if (a0 != 0 && (a1 == 0 || (a0 > 0) != (a1 > 0))) ++flips;
      }
      auto same = [&](const core::Mesh& m) {
        const auto& tri = m.triangles[t];
        return m.uv[0][tri[0]] == m.uv[0][tri[1]] || m.uv[0][tri[1]] == m.uv[0][tri[2]] || m.uv[0][tri[0]] == m.uv[0][tri[2]];
      };
      if (!m0.uv.empty() && same(m1) && !same(m0)) ++identical;
    }
    EXPECT_EQ(flips, 0u) << "ratio " << ratio;
    EXPECT_EQ(identical, 0u) << "ratio " << ratio;
    // the undo log takes the result back to the input
    core::Mesh back = core::undo_collapses(r, r.collapses.size());
    EXPECT_TRUE(test::canonical_triangles(back) == test::canonical_triangles(m0))
        << "undo log does not restore the input at ratio " << ratio;
  }
}

std::string furniture_name(const ::testing::TestParamInfo<Furniture>& info) {
  std::string s = info.param.path;
  std::string out;
  s = s.substr(s.find_last_of('/') + 1);
  for (char c : s) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return out;
}

INSTANTIATE_TEST_SUITE_P(Set, FurnitureDecimation, ::testing::ValuesIn(kFurniture), furniture_name);

// The removed vertex's distance to the new faces (DecimateOptions::distance_weight): the quadrics
// alone let a collapse cut a thin board's corner off (the kept vertex lies in the top's and the
// front's planes), and painted_wooden_stool at 68 faces lost a quarter of its seat that way.
TEST(Decimate, TheRemovedVertexsDistanceToTheNewFacesKeepsTheStoolsSeat) {
  auto in = core::import_file(test::data_dir() + "/models/painted_wooden_stool/painted_wooden_stool_1k.gltf", {});
  ASSERT_TRUE(in.is_ok()) << in.status().to_string();
  core::DecimateOptions with, without;
  with.target_faces = without.target_faces = 68;
  without.distance_weight = 0;
  ASSERT_GT(with.distance_weight, 0);
  auto a = core::decimate(*in, with), b = core::decimate(*in, without);
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  EXPECT_LE(a->faces_out, 68u);
  EXPECT_LE(b->faces_out, 68u);
  core::EvalOptions eo;
  eo.width = 400, eo.height = 300;
  eo.modes = {core::RenderMode::kUnlit};
  auto ea = core::evaluate(*in, a->asset, eo), eb = core::evaluate(*in, b->asset, eo);
  ASSERT_TRUE(ea.is_ok() && eb.is_ok());
  const double rms_with = ea->summary[0].mean_rms, rms_without = eb->summary[0].mean_rms;
  EXPECT_LT(rms_with, 0.95 * rms_without) << rms_with << " against " << rms_without;
  // and the outline stays closer to the original's, seen from above (views 8 and 9)
  ASSERT_EQ(ea->views.size(), 10u);
  EXPECT_LT(ea->views[8].coverage_difference + ea->views[9].coverage_difference,
            eb->views[8].coverage_difference + eb->views[9].coverage_difference);
}


// DecimateOptions::Placement::kEndpoint: a collapse keeps one end where it is while the mesh has
// more than endpoint_down_to of the input's faces, so down to there every vertex of the result
// sits exactly at a position of the input; the quadric optimum (the default, and kEndpoint
// below endpoint_down_to) moves the vertices of smooth regions off them (spot: a smooth surface
// with few seams; the stool's boxes are nearly all seams and borders, whose collapses keep an end
// in either mode). Every run reaches its target.
TEST(Decimate, EndpointPlacementLeavesEveryVertexAtAnInputPosition) {
  std::vector<std::pair<std::string, Asset>> inputs;
  for (const char* rel : {"models/spot/spot_triangulated.obj", "models/painted_wooden_stool/painted_wooden_stool_1k.gltf"}) {
    auto a = core::import_file(test::data_dir() + "/" + rel, {});
    ASSERT_TRUE(a.is_ok()) << rel << ": " << a.status().to_string();
    inputs.push_back({rel, std::move(a).value()});
  }
  for (const auto& [name, in] : inputs) {
    SCOPED_TRACE(name);
    const bool smooth = name.find("spot") != std::string::npos;
    std::set<std::array<float, 3>> input_positions;
    for (const auto& p : in.mesh.positions) input_positions.insert({p[0], p[1], p[2]});
    auto off_input = [&](const core::Mesh& m) {
      size_t n = 0;
      for (const auto& p : m.positions) n += input_positions.count({p[0], p[1], p[2]}) == 0;
      return n;
    };
    DecimateOptions all, fine, optimal;
    all.placement = fine.placement = DecimateOptions::Placement::kEndpoint;
    all.endpoint_down_to = 0;
    ASSERT_EQ(fine.endpoint_down_to, 0.25);
    const size_t n = in.mesh.triangle_count(), fifth = n / 5, third = n / 3;
    core::DecimateResult r_all = run(in, fifth, false, all), r_opt = run(in, fifth, false, optimal),
                         r_fine = run(in, fifth, false, fine), r_fine_third = run(in, third, false, fine);
    for (const auto* r : {&r_all, &r_opt, &r_fine}) EXPECT_LE(r->faces_out, fifth);
    EXPECT_LE(r_fine_third.faces_out, third);
    EXPECT_EQ(off_input(r_all.asset.mesh), 0u);
    EXPECT_EQ(off_input(r_fine_third.asset.mesh), 0u);  // every collapse above a quarter of the faces
    if (smooth) {
      EXPECT_GT(off_input(r_opt.asset.mesh), r_opt.asset.mesh.positions.size() / 2);
      EXPECT_GT(off_input(r_fine.asset.mesh), 0u);  // the optimum from a quarter of the faces down
      EXPECT_LT(off_input(r_fine.asset.mesh), off_input(r_opt.asset.mesh));
    }
    // paper mode places by its own rule: the option changes nothing there
    core::DecimateResult pe = run(in, fifth, true, all), po = run(in, fifth, true, optimal);
    EXPECT_EQ(pe.asset.mesh.positions, po.asset.mesh.positions);
  }
  DecimateOptions bad;
  bad.target_faces = 10;
  for (double d : {-0.1, 1.5, std::nan("")}) {
    bad.endpoint_down_to = d;
    EXPECT_EQ(core::decimate(inputs[0].second, bad).status().code(), StatusCode::kInvalidInput) << d;
  }
}

// A vertex of high valence finds its seam edges another way (DecimateOptions::high_valence: a
// slot per position, and its last answer kept while the mesh is unchanged; a search per corner
// made a 5,000-triangle fan take a minute). A disk of four rings of 600 segments around one
// centre, its upper half in one UV chart and its lower half in another, decimated by 90%: the
// result is the same whichever way every vertex looks (so the kept answers are never stale), and
// the seam along the x axis, through the centre, and the rim survive.
TEST(Decimate, AHubOfHighValenceKeepsItsSeamAndRim) {
  const int n = 600, rings = 4;
  Asset a;
  core::Mesh& m = a.mesh;
  m.uv.resize(1);
  // per point: its wedge in the upper chart and in the lower one (the same wedge off the axis)
  struct Point {
    uint32_t up, low;
  };
  auto add_wedge = [&](uint32_t p, bool lower) {
    const core::Vec3& q = m.positions[p];
    m.wedge_position.push_back(p);
    m.uv[0].push_back({0.5f + 0.5f * q[0] + (lower ? 2.f : 0.f), 0.5f + 0.5f * q[1]});
    return uint32_t(m.wedge_position.size() - 1);
  };
  auto add = [&](double x, double y, bool on_axis) {
    m.positions.push_back({float(x), float(y), 0.f});
    const uint32_t p = uint32_t(m.positions.size() - 1);
    if (on_axis) return Point{add_wedge(p, false), add_wedge(p, true)};
    const uint32_t w = add_wedge(p, y < 0);
    return Point{w, w};
  };
  const Point hub = add(0, 0, true);
  std::vector<std::vector<Point>> ring(rings + 1);
  for (int r = 1; r <= rings; ++r)
    for (int i = 0; i < n; ++i) {
      const double t = 2 * M_PI * i / n, rad = double(r) / rings;
      ring[size_t(r)].push_back(add(rad * std::cos(t), rad * std::sin(t), i == 0 || i == n / 2));
    }
  auto tri = [&](Point p, Point q, Point s, bool lower) {
    m.triangles.push_back(lower ? core::Tri{p.low, q.low, s.low} : core::Tri{p.up, q.up, s.up});
    m.triangle_material.push_back(0);
    m.triangle_part.push_back(0);
  };
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const bool lower = i >= n / 2;
    tri(hub, ring[1][size_t(i)], ring[1][size_t(j)], lower);
    for (int r = 1; r < rings; ++r) {
      const auto &in = ring[size_t(r)], &out = ring[size_t(r + 1)];
      tri(in[size_t(i)], out[size_t(i)], out[size_t(j)], lower);
      tri(in[size_t(i)], out[size_t(j)], in[size_t(j)], lower);
    }
  }
  a.materials = nlohmann::json::array({{{"name", "top"}}});
  a.parts.push_back(core::Part{"top", 0, 0, 0, nullptr});
  ASSERT_TRUE(core::check_mesh(m).is_ok());
  const size_t target = m.triangle_count() / 10;
  const core::DecimateResult r = run(a, target, false);
  EXPECT_LE(r.faces_out, target);
  for (bool paper : {false, true}) {
    const core::DecimateResult reference = paper ? run(a, target, true) : r;
    for (size_t high : {size_t(0), std::numeric_limits<size_t>::max()}) {
      SCOPED_TRACE(std::to_string(high) + (paper ? " paper" : ""));
      DecimateOptions o;
      o.high_valence = high;
      const core::DecimateResult other = run(a, target, paper, o);
      EXPECT_EQ(other.asset.mesh.triangles, reference.asset.mesh.triangles);
      EXPECT_EQ(other.asset.mesh.positions, reference.asset.mesh.positions);
      EXPECT_EQ(other.asset.mesh.uv, reference.asset.mesh.uv);
      EXPECT_EQ(other.collapses.size(), reference.collapses.size());
    }
  }
  const core::Mesh& o = r.asset.mesh;
  size_t border_edges = 0;
  for (const auto& e : core::mesh_edges(o))
    if (e.kind == core::EdgeKind::kBorder) {
      ++border_edges;
      for (uint32_t p : {e.a, e.b}) {  // the rim stays on the circle
        const core::Vec3& q = o.positions[p];
        EXPECT_NEAR(std::hypot(q[0], q[1]), 1.0, 1e-5) << "border vertex " << p;
      }
    }
  EXPECT_GE(border_edges, 3u);
  size_t spanning = 0, off_half = 0, flipped = 0;
  for (const core::Tri& t : o.triangles) {
    const bool lower = o.uv[0][t[0]][0] > 1.5f;
    double area = 0;
    for (int k = 0; k < 3; ++k) {
      const auto& p = o.uv[0][t[size_t(k)]];
      const auto& q = o.uv[0][t[size_t((k + 1) % 3)]];
      spanning += (p[0] > 1.5f) != lower;
      area += double(p[0]) * q[1] - double(q[0]) * p[1];
      // its chart's half of the disk: the seam stays on the x axis
      const core::Vec3& pos = o.positions[o.wedge_position[t[size_t(k)]]];
      off_half += lower ? pos[1] > 1e-6f : pos[1] < -1e-6f;
    }
    flipped += !(area > 0);
  }
  EXPECT_EQ(spanning, 0u) << "corners of triangles spanning both charts";
  EXPECT_EQ(off_half, 0u) << "corners off their chart's half of the disk";
  EXPECT_EQ(flipped, 0u) << "flipped UV triangles";
}

// A model's unit is its own: the stool in units 2^60 times smaller or larger (exact in floats)
// decimates, fits and refits to the same triangles, its positions scaled by the same factor and
// its normals unchanged. (An absolute floor on face areas once made models spanning under about
// 1e-12 units keep nearly every seam vertex and skip the position fit.)
TEST(Decimate, TheResultDoesNotDependOnTheModelsUnit) {
  auto in = core::import_file(test::data_dir() + "/models/painted_wooden_stool/painted_wooden_stool_1k.gltf", {});
  ASSERT_TRUE(in.is_ok()) << in.status().to_string();
  auto simplify = [](const Asset& a) {
    core::DecimateOptions o;
    o.target_faces = a.mesh.triangle_count() / 5;
    auto r = core::decimate(a, o);
    EXPECT_TRUE(r.is_ok()) << r.status().to_string();
    core::Mesh m = std::move(r->asset.mesh);
    core::PositionFitStats fs;
    EXPECT_TRUE(core::fit_positions(m, a.mesh, {}, &fs).is_ok());
    EXPECT_GT(fs.moves, 0u);
    EXPECT_TRUE(core::refit_normals(m, a.mesh, {}).is_ok());
    return m;
  };
  const core::Mesh unit = simplify(*in);
  for (int e : {-60, 60}) {
    SCOPED_TRACE(e);
    const float f = std::ldexp(1.0f, e);
    Asset scaled = *in;
    for (auto& p : scaled.mesh.positions)
      for (float& x : p) x *= f;
    const core::Mesh m = simplify(scaled);
    EXPECT_EQ(m.triangles, unit.triangles);
    EXPECT_EQ(m.wedge_position, unit.wedge_position);
    EXPECT_EQ(m.uv, unit.uv);
    EXPECT_EQ(m.normal, unit.normal);
    ASSERT_EQ(m.positions.size(), unit.positions.size());
    size_t off = 0;
    for (size_t i = 0; i < m.positions.size(); ++i)
      for (int k = 0; k < 3; ++k) off += m.positions[i][size_t(k)] != unit.positions[i][size_t(k)] * f;
    EXPECT_EQ(off, 0u) << "of " << m.positions.size() * 3 << " coordinates";
  }
}

}  // namespace
}  // namespace veneer
