// core::fit_positions and core::refit_normals: the decimated mesh's positions and normals fitted
// again to the original surface.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/decimate.h"
#include "core/geometry_internal.h"
#include "core/io/import.h"
#include "core/surface_refit.h"
#include "core/render/eval.h"
#include "tests/core/test_paths.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

using core::Vec3;

double angle_deg(const Vec3& a, const Vec3& b) {
  const double la = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const double lb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  const double c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb);
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

Vec3 face_normal(const core::Mesh& m, size_t t) {
  const Vec3& a = m.positions[m.wedge_position[m.triangles[t][0]]];
  const Vec3& b = m.positions[m.wedge_position[m.triangles[t][1]]];
  const Vec3& c = m.positions[m.wedge_position[m.triangles[t][2]]];
  const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  return {float(u[1] * v[2] - u[2] * v[1]), float(u[2] * v[0] - u[0] * v[2]), float(u[0] * v[1] - u[1] * v[0])};
}

// A board with rounded edges and corners (half extents 1 x 0.2 x 0.7, edge radius 0.15), one
// smooth surface: one wedge per position, its normal the exact normal of the rounded shape. The
// grid on each side is denser towards the edges, so the rounding has rows of its own, as a
// modelled bevel has.
core::Asset make_rounded_board(int n) {
  core::Asset a;
  a.materials.push_back(nlohmann::json{{"name", "paint"}});
  a.parts.push_back(core::Part{"board", 0, 0, 0, nullptr});
  core::Mesh& m = a.mesh;
  const double h[3] = {1.0, 0.2, 0.7}, r = 0.15;
  std::map<int, uint32_t> at;  // lattice point -> position
  auto vertex = [&](int i, int j, int k) {
    const int key = (i * (n + 1) + j) * (n + 1) + k;
    auto it = at.find(key);
    if (it != at.end()) return it->second;
    const int l[3] = {i, j, k};
    double s[3], d[3], len = 0;
    for (int ax = 0; ax < 3; ++ax) {
      s[ax] = std::sin(M_PI / 2 * (2.0 * l[ax] / n - 1)) * h[ax];
      const double inner = std::clamp(s[ax], -(h[ax] - r), h[ax] - r);
      d[ax] = s[ax] - inner;
      s[ax] = inner;
      len += d[ax] * d[ax];
    }
    len = std::sqrt(len);
    const uint32_t id = uint32_t(m.positions.size());
    m.positions.push_back({float(s[0] + r * d[0] / len), float(s[1] + r * d[1] / len), float(s[2] + r * d[2] / len)});
    m.wedge_position.push_back(id);
    m.normal.push_back({float(d[0] / len), float(d[1] / len), float(d[2] / len)});
    at[key] = id;
    return id;
  };
  for (int ax = 0; ax < 3; ++ax)
    for (int side = 0; side <= n; side += n)
      for (int u = 0; u < n; ++u)
        for (int v = 0; v < n; ++v) {
          uint32_t q[4];
          const int du[4] = {0, 1, 1, 0}, dv[4] = {0, 0, 1, 1};
          for (int c = 0; c < 4; ++c) {
            int l[3];
            l[ax] = side;
            l[(ax + 1) % 3] = u + du[c];
            l[(ax + 2) % 3] = v + dv[c];
            q[c] = vertex(l[0], l[1], l[2]);
          }
          // outward: the quad's normal along +ax on the far side
          core::Tri t0{q[0], q[1], q[2]}, t1{q[0], q[2], q[3]};
          if (side == 0) t0 = {q[0], q[2], q[1]}, t1 = {q[0], q[3], q[2]};
          m.triangles.push_back(t0);
          m.triangles.push_back(t1);
          m.triangle_material.push_back(0);
          m.triangle_material.push_back(0);
          m.triangle_part.push_back(0);
          m.triangle_part.push_back(0);
        }
  return a;
}

// The largest angle between a corner's normal and its face's normal over the faces of the
// board's top and bottom (face normal within 5 degrees of +-y): how far a smooth normal from a
// collapsed rounding spreads over the flat board.
double worst_flat_corner_deg(const core::Mesh& m) {
  double worst = 0;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    const Vec3 n = face_normal(m, t);
    if (std::min(angle_deg(n, {0, 1, 0}), angle_deg(n, {0, -1, 0})) > 1) continue;
    for (uint32_t w : m.triangles[t]) worst = std::max(worst, angle_deg(m.normal[w], n));
  }
  return worst;
}

// distance_weight 0: the ranking these cases were chosen with, where the roundings collapse into
// sharp edges by these face counts (the default ranking keeps them longer)
core::Mesh decimated_board(const core::Asset& board, size_t faces) {
  core::DecimateOptions o;
  o.target_faces = faces;
  o.distance_weight = 0;
  auto r = core::decimate(board, o);
  EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  return r.is_ok() ? r->asset.mesh : core::Mesh{};
}

TEST(NormalRefit, ARoundedEdgeMadeSharpGetsAHardEdgeInsteadOfTheRoundingsNormal) {
  const core::Asset board = make_rounded_board(16);
  ASSERT_EQ(board.mesh.triangle_count(), 6u * 16 * 16 * 2);
  EXPECT_LT(worst_flat_corner_deg(board.mesh), 1.0);  // the original's flat faces are flat-shaded
  core::Mesh m = decimated_board(board, 60);
  ASSERT_LE(m.triangle_count(), 60u);
  // decimation leaves the roundings' normals at the board's corners, tilted over its top
  const double before = worst_flat_corner_deg(m);
  EXPECT_GT(before, 20.0);
  const size_t wedges = m.wedge_count(), triangles = m.triangle_count();
  core::NormalRefitStats st;
  ASSERT_TRUE(core::refit_normals(m, board.mesh, {}, &st).is_ok());
  EXPECT_LT(worst_flat_corner_deg(m), 6.0) << "before: " << before;
  EXPECT_GT(st.wedges_added, 0u);
  EXPECT_EQ(m.wedge_count(), wedges + st.wedges_added);
  EXPECT_EQ(m.triangle_count(), triangles);
  EXPECT_EQ(st.samples_missed, 0u);
  EXPECT_EQ(st.corners_sampled, 3 * triangles);
}

TEST(NormalRefit, AMeshLeftAloneKeepsItsOwnNormalsAndWedges) {
  // the reference itself, and a coarse smooth cylinder-like rounding (about 20 degrees per face)
  for (int n : {16, 6}) {
    const core::Asset board = make_rounded_board(n);
    core::Mesh m = board.mesh;
    core::NormalRefitStats st;
    ASSERT_TRUE(core::refit_normals(m, board.mesh, {}, &st).is_ok());
    EXPECT_EQ(st.wedges_added, 0u) << n;
    ASSERT_EQ(m.wedge_count(), board.mesh.wedge_count());
    double worst = 0;
    for (size_t w = 0; w < m.wedge_count(); ++w) worst = std::max(worst, angle_deg(m.normal[w], board.mesh.normal[w]));
    EXPECT_LT(worst, 0.01) << n;
  }
}

TEST(NormalRefit, TheDecimatedStoolIsLitCloserToTheOriginal) {
  // painted_wooden_stool at 121 faces: the seat's rounded edges are gone, and without the refit
  // their normals shade a dark wedge across the seat (seen from above, about 20 luma levels RMS)
  auto in = core::import_file(test::data_dir() + "/models/painted_wooden_stool/painted_wooden_stool_1k.gltf", {});
  ASSERT_TRUE(in.is_ok()) << in.status().to_string();
  core::DecimateOptions o;
  o.target_faces = 121;
  o.distance_weight = 0;  // as decimated_board()
  auto r = core::decimate(*in, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  core::Asset refit = r->asset;
  ASSERT_TRUE(core::refit_normals(refit.mesh, in->mesh).is_ok());
  core::EvalOptions eo;
  eo.width = 400, eo.height = 300;
  auto before = core::evaluate(*in, r->asset, eo), after = core::evaluate(*in, refit, eo);
  ASSERT_TRUE(before.is_ok() && after.is_ok());
  ASSERT_EQ(before->summary.size(), 2u);
  const double unlit0 = before->summary[0].mean_rms, lit0 = before->summary[1].mean_rms;
  const double unlit1 = after->summary[0].mean_rms, lit1 = after->summary[1].mean_rms;
  EXPECT_DOUBLE_EQ(unlit1, unlit0);  // the same geometry and UVs
  EXPECT_LT(lit1, 0.8 * lit0) << "lit RMS " << lit0 << " -> " << lit1;
}

TEST(NormalRefit, CornersKeepTheirPositionsUvsAndColoursOnNewWedges) {
  core::Asset board = make_rounded_board(16);
  board.mesh.uv.assign(1, {});
  board.mesh.color.clear();
  for (uint32_t p : board.mesh.wedge_position) {
    const Vec3& x = board.mesh.positions[p];
    board.mesh.uv[0].push_back({x[0] * 0.5f + 0.5f, x[2] * 0.5f + 0.5f});
    board.mesh.color.push_back({x[0], x[1], x[2], 1});
  }
  core::Mesh m = decimated_board(board, 120);
  const core::Mesh before = m;
  core::NormalRefitStats st;
  ASSERT_TRUE(core::refit_normals(m, board.mesh, {}, &st).is_ok());
  ASSERT_GT(st.wedges_added, 0u);
  ASSERT_EQ(m.uv[0].size(), m.wedge_count());
  ASSERT_EQ(m.color.size(), m.wedge_count());
  ASSERT_EQ(m.triangle_count(), before.triangle_count());
  for (size_t t = 0; t < m.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = before.triangles[t][k], b = m.triangles[t][k];
      EXPECT_EQ(m.wedge_position[b], before.wedge_position[a]);
      EXPECT_EQ(m.uv[0][b], before.uv[0][a]);
      EXPECT_EQ(m.color[b], before.color[a]);
    }
  EXPECT_EQ(m.triangle_material, before.triangle_material);
  EXPECT_EQ(m.positions, before.positions);
}

TEST(NormalRefit, TheResultIsTheSameOnOneThreadAndOnSeveral) {
  const core::Asset board = make_rounded_board(16);
  const core::Mesh d = decimated_board(board, 60);
  // forty copies of the decimated board in one mesh: enough corners and wedges to be split
  // between threads
  core::Mesh m = d;
  for (int copy = 1; copy < 40; ++copy) {
    const uint32_t pbase = uint32_t(m.positions.size()), wbase = uint32_t(m.wedge_count());
    m.positions.insert(m.positions.end(), d.positions.begin(), d.positions.end());
    for (uint32_t p : d.wedge_position) m.wedge_position.push_back(p + pbase);
    m.normal.insert(m.normal.end(), d.normal.begin(), d.normal.end());
    for (core::Tri t : d.triangles) m.triangles.push_back({t[0] + wbase, t[1] + wbase, t[2] + wbase});
    m.triangle_material.insert(m.triangle_material.end(), d.triangle_material.begin(), d.triangle_material.end());
    m.triangle_part.insert(m.triangle_part.end(), d.triangle_part.begin(), d.triangle_part.end());
  }
  ASSERT_GT(m.triangle_count(), 2000u);
  core::Mesh one = m, three = m;
  core::NormalRefitOptions o;
  o.threads = 1;
  ASSERT_TRUE(core::refit_normals(one, board.mesh, o).is_ok());
  o.threads = 3;
  ASSERT_TRUE(core::refit_normals(three, board.mesh, o).is_ok());
  EXPECT_GT(one.wedge_count(), m.wedge_count());
  EXPECT_EQ(one.triangles, three.triangles);
  EXPECT_EQ(one.normal, three.normal);
  EXPECT_EQ(one.wedge_position, three.wedge_position);
}

TEST(NormalRefit, APreparedReferenceGivesWhatTheMeshGivesForEveryLevel) {
  const core::Asset board = make_rounded_board(16);
  const core::SurfaceReference prepared(board.mesh);
  for (size_t faces : {60, 120, 400}) {
    core::Mesh a = decimated_board(board, faces), b = a;
    core::NormalRefitStats sa, sb;
    ASSERT_TRUE(core::refit_normals(a, board.mesh, {}, &sa).is_ok());
    ASSERT_TRUE(core::refit_normals(b, prepared, {}, &sb).is_ok());
    EXPECT_EQ(a.normal, b.normal) << faces;
    EXPECT_EQ(a.triangles, b.triangles) << faces;
    EXPECT_EQ(sa.wedges_added, sb.wedges_added) << faces;
  }
  core::Mesh bad = board.mesh;
  bad.wedge_position[0] = uint32_t(bad.positions.size());
  const core::SurfaceReference broken(bad);
  core::Mesh m = board.mesh;
  const Status s = core::refit_normals(m, broken);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.to_string();
  EXPECT_NE(s.message().find("reference: "), std::string::npos) << s.message();
}

TEST(NormalRefit, TheBackOfATwoSidedCardAndOtherMaterialsAreNotSampled) {
  // a card 0.1 thick: its front (+z, material 0) at z = 0, its back (-z) at z = -0.1, and a
  // decal of material 1 (normals tilted 45 degrees) on the front; the decal and the back come
  // first, so they would win ties. The mesh refitted lies at z = -0.07, nearer the back.
  const core::Asset front = test::make_grid(4);
  const core::Mesh& f = front.mesh;
  core::Mesh ref;
  ref.uv.resize(f.uv.size());
  for (int layer = 0; layer < 3; ++layer) {
    const uint32_t pbase = uint32_t(ref.positions.size()), wbase = uint32_t(ref.wedge_count());
    for (Vec3 p : f.positions) ref.positions.push_back({p[0], p[1], layer == 1 ? -0.1f : 0.0f});
    for (uint32_t w = 0; w < f.wedge_count(); ++w) {
      ref.wedge_position.push_back(f.wedge_position[w] + pbase);
      for (size_t set = 0; set < f.uv.size(); ++set) ref.uv[set].push_back(f.uv[set][w]);
      ref.normal.push_back(layer == 0 ? Vec3{0, 0.7071f, 0.7071f} : layer == 1 ? Vec3{0, 0, -1} : f.normal[w]);
    }
    for (size_t t = 0; t < f.triangle_count(); ++t) {
      core::Tri tr = f.triangles[t];
      for (auto& w : tr) w += wbase;
      if (layer == 1) std::swap(tr[1], tr[2]);  // the back faces the other way
      ref.triangles.push_back(tr);
      ref.triangle_material.push_back(layer == 0 ? 1 : 0);
      ref.triangle_part.push_back(0);
    }
  }
  ASSERT_EQ(f.triangle_material[0], 0u);
  core::Mesh m = f;
  for (auto& p : m.positions) p[2] = -0.07f;
  for (auto& n : m.normal) n = {1, 0, 0};  // wrong on purpose: the refit must restore +z
  ASSERT_TRUE(core::refit_normals(m, ref).is_ok());
  for (const Vec3& n : m.normal) EXPECT_LT(angle_deg(n, {0, 0, 1}), 0.01);
}

TEST(NormalRefit, OutOfRangeIndicesAndMissingNormalsAreHandled) {
  const core::Asset board = make_rounded_board(4);
  core::Mesh bad = board.mesh;
  bad.triangles[3][1] = uint32_t(bad.wedge_count());
  Status s = core::refit_normals(bad, board.mesh);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.to_string();
  core::Mesh m = board.mesh;
  s = core::refit_normals(m, bad);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.to_string();
  core::Mesh short_uvs = board.mesh;  // a UV set one short: a new wedge would copy past its end
  short_uvs.uv.assign(1, std::vector<core::Vec2>(short_uvs.wedge_count() - 1, core::Vec2{0, 0}));
  const core::Mesh kept = short_uvs;
  s = core::refit_normals(short_uvs, board.mesh);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.to_string();
  EXPECT_NE(s.message().find("mesh: "), std::string::npos) << s.message();
  EXPECT_EQ(short_uvs.normal, kept.normal);
  core::Mesh bare = board.mesh;
  bare.normal.clear();
  core::NormalRefitStats st;
  EXPECT_TRUE(core::refit_normals(bare, board.mesh, {}, &st).is_ok());
  EXPECT_FALSE(bare.has_normals());
  EXPECT_EQ(st.wedges_added, 0u);
}

// ---- fit_positions ----------------------------------------------------------------------------

// RMS distance from points spread over `m`'s faces (a 6 x 6 barycentric grid each, weighted by
// the face's area) to the closest point of `ref`'s surface: how far the decimated surface lies
// from the original.
double rms_distance_to(const core::Mesh& m, const core::Mesh& ref) {
  using namespace core::geom;
  auto at = [](const core::Mesh& x, uint32_t w) { return v3(x.positions[x.wedge_position[w]]); };
  double sum = 0, area_sum = 0;
  for (const core::Tri& t : m.triangles) {
    const V3 a = at(m, t[0]), b = at(m, t[1]), c = at(m, t[2]);
    const double area = 0.5 * length(cross(b - a, c - a));
    for (int i = 0; i <= 5; ++i)
      for (int j = 0; i + j <= 5; ++j) {
        const V3 s = a * ((5 - i - j) / 5.0) + b * (i / 5.0) + c * (j / 5.0);
        double best = 1e300;
        for (const core::Tri& r : ref.triangles) {
          const V3 ra = at(ref, r[0]), rb = at(ref, r[1]), rc = at(ref, r[2]);
          double w[3];
          if (!closest_weights(s, ra, rb, rc, w)) continue;
          const V3 d = ra * w[0] + rb * w[1] + rc * w[2] - s;
          best = std::min(best, dot(d, d));
        }
        sum += area * best;
        area_sum += area;
      }
  }
  return std::sqrt(sum / area_sum);
}

// painted_wooden_stool and its default-mode decimation to `faces` (both empty on a failure)
std::pair<core::Asset, core::Asset> stool_at(size_t faces) {
  auto in = core::import_file(test::data_dir() + "/models/painted_wooden_stool/painted_wooden_stool_1k.gltf", {});
  EXPECT_TRUE(in.is_ok()) << in.status().to_string();
  if (!in.is_ok()) return {};
  core::DecimateOptions o;
  o.target_faces = faces;
  auto r = core::decimate(*in, o);
  EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  if (!r.is_ok()) return {};
  return {std::move(*in), std::move(r->asset)};
}

TEST(PositionFit, TheDecimatedStoolsSurfaceMovesOntoTheOriginal) {
  // painted_wooden_stool at 20% (134 faces): the fit moves the decimator's vertices so that the
  // faces lie closer to the original, and the original closer to them (its boards' outlines)
  const auto [in, decimated] = stool_at(134);
  ASSERT_TRUE(in.mesh.triangle_count() > 0 && decimated.mesh.triangle_count() > 0);
  core::Mesh m = decimated.mesh;
  const core::Mesh before = m;
  const double out0 = rms_distance_to(m, in.mesh), in0 = rms_distance_to(in.mesh, m);
  core::PositionFitStats st;
  ASSERT_TRUE(core::fit_positions(m, in.mesh, {}, &st).is_ok());
  const double out1 = rms_distance_to(m, in.mesh), in1 = rms_distance_to(in.mesh, m);
  EXPECT_LT(out1, 0.9 * out0) << "decimated to original, RMS " << out0 << " -> " << out1;
  EXPECT_LT(in1, 0.8 * in0) << "original to decimated, RMS " << in0 << " -> " << in1;
  EXPECT_GT(st.moves, 0u);
  EXPECT_GT(st.samples, 0u);
  EXPECT_GT(st.residual_before, 0.0);
  // only positions change
  EXPECT_EQ(m.triangles, before.triangles);
  EXPECT_EQ(m.wedge_position, before.wedge_position);
  EXPECT_EQ(m.uv, before.uv);
  EXPECT_EQ(m.normal, before.normal);
  EXPECT_NE(m.positions, before.positions);
}

TEST(PositionFit, AMeshFittedToItselfStaysWhereItIs) {
  for (int n : {16, 6}) {
    const core::Asset board = make_rounded_board(n);
    core::Mesh m = board.mesh;
    ASSERT_TRUE(core::fit_positions(m, board.mesh).is_ok());
    double worst = 0;
    for (size_t p = 0; p < m.positions.size(); ++p)
      for (int k = 0; k < 3; ++k) worst = std::max(worst, double(std::fabs(m.positions[p][k] - board.mesh.positions[p][k])));
    EXPECT_LT(worst, 1e-5) << n;  // the board is about 2 units across
  }
}

// A flat n x n grid of unit squares in z = 0, one material, one wedge per position.
core::Mesh flat_grid(int n) {
  core::Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      m.wedge_position.push_back(uint32_t(m.positions.size()));
      m.positions.push_back({float(i), float(j), 0.f});
    }
  auto at = [&](int i, int j) { return uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  m.triangle_material.assign(m.triangles.size(), 0);
  m.triangle_part.assign(m.triangles.size(), 0);
  return m;
}

TEST(PositionFit, NoMoveTurnsAFaceByMoreThanSixtyDegreesOrFlattensIt) {
  // a 24 x 24 grid whose six faces around its middle vertex are of a second material; in the
  // reference those six faces float 2.5 units above the grid, so the whole least-squares move
  // (step 1) lifts the middle vertex far enough to tip its faces up steeply: those moves are
  // taken back
  const int n = 24;
  core::Mesh m0 = flat_grid(n);
  const uint32_t mid = uint32_t((n / 2) * (n + 1) + n / 2);
  std::vector<size_t> around;
  for (size_t t = 0; t < m0.triangle_count(); ++t)
    for (uint32_t w : m0.triangles[t])
      if (w == mid) around.push_back(t);
  ASSERT_EQ(around.size(), 6u);
  for (size_t t : around) m0.triangle_material[t] = 1;
  core::Mesh ref = m0;
  std::map<uint32_t, uint32_t> copy;
  for (size_t t : around)
    for (uint32_t& w : ref.triangles[t]) {
      if (!copy.count(w)) {
        copy[w] = uint32_t(ref.positions.size());
        Vec3 p = ref.positions[w];
        p[2] = 2.5f;
        ref.positions.push_back(p);
        ref.wedge_position.push_back(copy[w]);
      }
      w = copy[w];
    }
  core::Mesh m = m0;
  core::PositionFitOptions fo;
  fo.iterations = 1;
  fo.step = 1;
  core::PositionFitStats st;
  ASSERT_TRUE(core::fit_positions(m, ref, fo, &st).is_ok());
  EXPECT_GT(st.moves_undone, 0u);
  double worst = 0;
  for (size_t t = 0; t < m.triangle_count(); ++t) {
    const Vec3 n0 = face_normal(m0, t), n1 = face_normal(m, t);
    const double l0 = std::hypot(n0[0], n0[1], n0[2]), l1 = std::hypot(n1[0], n1[1], n1[2]);
    EXPECT_GT(l1, 1e-6 * l0) << "face " << t << " flattened";
    worst = std::max(worst, angle_deg(n0, n1));
  }
  EXPECT_LE(worst, 60.0 + 1e-3);
  EXPECT_EQ(m.triangles, m0.triangles);
}

TEST(PositionFit, TheFittedStoolLooksCloserToTheOriginal) {
  // painted_wooden_stool at 20% (134 faces): the seat's and legs' boards are thinner and their
  // corners cut in the decimated mesh; fitted (then its normals refitted, as veneer simplify
  // does) it is closer to the original in both the unlit and the lit RMS
  const auto [in, decimated] = stool_at(134);
  ASSERT_TRUE(in.mesh.triangle_count() > 0 && decimated.mesh.triangle_count() > 0);
  core::Asset plain = decimated, fitted = decimated;
  const core::SurfaceReference ref(in.mesh);
  ASSERT_TRUE(core::fit_positions(fitted.mesh, ref).is_ok());
  ASSERT_TRUE(core::refit_normals(fitted.mesh, ref).is_ok());
  ASSERT_TRUE(core::refit_normals(plain.mesh, ref).is_ok());
  core::EvalOptions eo;
  eo.width = 400, eo.height = 300;
  auto a = core::evaluate(in, plain, eo), b = core::evaluate(in, fitted, eo);
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  ASSERT_EQ(a->summary.size(), 2u);
  EXPECT_LT(b->summary[0].mean_rms, 0.97 * a->summary[0].mean_rms) << "unlit " << a->summary[0].mean_rms << " -> " << b->summary[0].mean_rms;
  EXPECT_LT(b->summary[1].mean_rms, 0.97 * a->summary[1].mean_rms) << "lit " << a->summary[1].mean_rms << " -> " << b->summary[1].mean_rms;
}

TEST(PositionFit, TheResultIsTheSameOnOneThreadAndOnSeveral) {
  const core::Asset board = make_rounded_board(16);
  const core::Mesh d = decimated_board(board, 400);
  ASSERT_GT(d.triangle_count(), 300u);
  core::Mesh one = d, three = d;
  core::PositionFitOptions o;
  o.threads = 1;
  ASSERT_TRUE(core::fit_positions(one, board.mesh, o).is_ok());
  o.threads = 3;
  ASSERT_TRUE(core::fit_positions(three, board.mesh, o).is_ok());
  EXPECT_NE(one.positions, d.positions);
  EXPECT_EQ(one.positions, three.positions);
}

TEST(PositionFit, BadOptionsAndIndicesAreRefusedAndTheMeshIsLeftAsItWas) {
  const core::Asset board = make_rounded_board(6);
  const core::Mesh d = decimated_board(board, 60);
  for (double step : {0.0, -0.5, 1.5, std::nan("")}) {
    core::Mesh m = d;
    core::PositionFitOptions o;
    o.step = step;
    const Status s = core::fit_positions(m, board.mesh, o);
    EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << step;
    EXPECT_EQ(m.positions, d.positions) << step;
  }
  core::PositionFitOptions negative;
  negative.iterations = -1;
  core::Mesh m = d;
  EXPECT_EQ(core::fit_positions(m, board.mesh, negative).code(), StatusCode::kInvalidInput);
  core::Mesh bad = d;
  bad.triangles[2][0] = uint32_t(bad.wedge_count() + 5);
  Status s = core::fit_positions(bad, board.mesh);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.to_string();
  EXPECT_NE(s.message().find("mesh: "), std::string::npos) << s.message();
  core::Mesh bad_ref = board.mesh;
  bad_ref.wedge_position[1] = uint32_t(bad_ref.positions.size());
  m = d;
  s = core::fit_positions(m, bad_ref);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.to_string();
  EXPECT_NE(s.message().find("reference: "), std::string::npos) << s.message();
  EXPECT_EQ(m.positions, d.positions);
  core::PositionFitOptions none;  // zero iterations: a valid no-op
  none.iterations = 0;
  EXPECT_TRUE(core::fit_positions(m, board.mesh, none).is_ok());
  EXPECT_EQ(m.positions, d.positions);
}

}  // namespace
}  // namespace veneer
