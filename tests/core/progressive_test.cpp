#include <algorithm>
#include <functional>
#include <gtest/gtest.h>

#include <random>

#include "core/decimate.h"
#include "core/io/export.h"
#include "core/io/import.h"
#include "core/progressive.h"
#include "core/refine.h"
#include "tests/core/test_paths.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

using core::Asset;

// inputs: procedural meshes and every shared model present
std::vector<std::pair<std::string, Asset>> inputs() {
  std::vector<std::pair<std::string, Asset>> out;
  Asset grid = test::make_grid(12);
  out.push_back({"grid", grid});
  Asset cube = test::make_cube();
  core::weld(cube.mesh, 0);
  out.push_back({"cube", cube});
  out.push_back({"bumpy", test::make_bumpy_grid(16)});  // a second material on every other strip
  for (const char* rel : {"models/sofa_03/sofa_03_1k.gltf", "models/painted_wooden_stool/painted_wooden_stool_1k.gltf"}) {
    auto a = core::import_file(test::data_dir() + "/" + rel);
    if (a.is_ok()) out.push_back({rel, std::move(a).value()});
  }
  for (const char* rel : test::kSharedModels) {
    std::string p = test::shared_dir() + "/" + rel;
    if (!test::exists(p) || std::string(rel).find("spot/") == 0) continue;
    if (std::string(rel).find("SheenCloth") != std::string::npos || std::string(rel).find("ToyCar") != std::string::npos)
      continue;  // the largest two are covered by the bench
    auto a = core::import_file(p);
    if (a.is_ok()) out.push_back({rel, std::move(a).value()});
  }
  return out;
}

core::DecimateResult decimate_to_base(const Asset& a) {
  core::DecimateOptions o;
  o.target_faces = 0;
  o.keep_log = true;
  auto r = core::decimate(a, o);
  EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  return std::move(r).value();
}

TEST(Progressive, BasePlusAllSplitsIsTheInputAndPrefixesAreTheDecimatorsMeshes) {
  for (auto& [name, a] : inputs()) {
    SCOPED_TRACE(name);
    core::DecimateResult r = decimate_to_base(a);
    core::ProgressiveMesh pm = core::progressive_from(a, r);
    ASSERT_EQ(pm.splits.size(), r.collapses.size());
    EXPECT_EQ(pm.base.mesh.triangle_count(), r.faces_out);
    Asset full = core::level(pm, pm.splits.size());
    EXPECT_EQ(full.mesh.triangle_count(), a.mesh.triangle_count());
    EXPECT_TRUE(test::canonical_triangles(full.mesh) == test::canonical_triangles(a.mesh)) << "full level differs from the input";
    // snapshots: base + first k splits == the decimator with k collapses left to undo
    const size_t n = pm.splits.size();
    for (size_t k : {size_t(0), n / 7, n / 3, n / 2, n - n / 5}) {
      core::Mesh snap = core::undo_collapses(r, k);
      Asset lvl = core::level(pm, k);
      EXPECT_TRUE(test::canonical_triangles(lvl.mesh) == test::canonical_triangles(core::compact(snap))) << "k = " << k;
      EXPECT_EQ(lvl.mesh.triangle_count(), pm.faces_at(k));
    }
    // errors are non-increasing along the sequence
    for (size_t i = 1; i < n; ++i) ASSERT_LE(pm.splits[i].error, pm.splits[i - 1].error) << "split " << i;
  }
}

TEST(Progressive, RefineThenCoarsenRestoresIdenticalBuffersAndStepSizeDoesNotMatter) {
  for (auto& [name, a] : inputs()) {
    SCOPED_TRACE(name);
    core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
    const size_t n = pm.splits.size();
    core::RenderMesh one = core::render_base(pm), many = core::render_base(pm);
    const auto base_vertices = one.vertices;
    const auto base_indices = one.indices;
    ASSERT_TRUE(core::refine(one, pm, n).is_ok());
    std::mt19937 rng(7);
    while (many.splits_applied < n) {
      size_t step = std::min<size_t>(n - many.splits_applied, 1 + rng() % 9);
      ASSERT_TRUE(core::refine(many, pm, step).is_ok());
    }
    EXPECT_EQ(one.vertices, many.vertices);
    EXPECT_EQ(one.indices, many.indices);
    // coarsen part way, refine again: same buffers
    const auto full_vertices = one.vertices;
    const auto full_indices = one.indices;
    core::coarsen(one, pm, n / 2);
    EXPECT_EQ(one.indices.size() / 3, pm.faces_at(n - n / 2));
    ASSERT_TRUE(core::refine(one, pm, n / 2).is_ok());
    EXPECT_EQ(one.vertices, full_vertices);
    EXPECT_EQ(one.indices, full_indices);
    core::coarsen(one, pm, n);
    EXPECT_EQ(one.vertices, base_vertices);
    EXPECT_EQ(one.indices, base_indices);
    EXPECT_FALSE(core::refine(one, pm, n + 1).is_ok()) << "refining past the end is refused";
  }
}

// core::group_splits: the mesh at the end of every run (so at every level) is the one the
// decimator's order gives (triangles compared up to where their corners start), every prefix
// refines, errors stay non-increasing, the split vertices climb from one split to the next far
// more often than in the decimator's order, and every new triangle s-t-x starts at s.
TEST(Progressive, GroupedSplitsKeepEveryRunsMeshAndClimbInVertexOrder) {
  for (auto& [name, a] : inputs()) {
    SCOPED_TRACE(name);
    const core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
    const size_t n = pm.splits.size(), group = 16;
    core::ProgressiveMesh g = pm;
    const std::vector<size_t> ends = core::group_splits(g, group);
    ASSERT_EQ(g.splits.size(), n);
    ASSERT_FALSE(ends.empty());
    EXPECT_EQ(ends.back(), n);
    EXPECT_EQ(g.verified_splits, n) << "the regrouped record is consistent";
    for (size_t i = 0, at = 0; i < ends.size(); at = ends[i++]) EXPECT_LE(ends[i] - at, group);
    // and a run from split k is at most max(16, k / 8) long, even with groups of 512
    core::ProgressiveMesh wide = pm;
    const std::vector<size_t> wide_ends = core::group_splits(wide, 512);
    for (size_t i = 0, at = 0; i < wide_ends.size(); at = wide_ends[i++])
      EXPECT_LE(wide_ends[i] - at, std::min<size_t>(512, std::max<size_t>(16, at / 8))) << "run from " << at;
    for (const core::Level& l : pm.levels)
      EXPECT_TRUE(std::binary_search(ends.begin(), ends.end(), l.splits) || l.splits == 0) << "level " << l.name;
    for (size_t i = 1; i < n; ++i) ASSERT_LE(g.splits[i].error, g.splits[i - 1].error) << "split " << i;
    // the same mesh at (a sample of) the runs' ends, refining both records one split at a time
    core::RenderMesh want = core::render_base(pm), got = core::render_base(g);
    const size_t every = std::max<size_t>(1, ends.size() / 40);
    size_t checked = 0, turned = 0;
    for (size_t i = 0; i < ends.size(); ++i) {
      while (got.splits_applied < ends[i]) {
        // a new triangle with one corner at s and one at t starts at s, and of two such the one
        // where t follows s comes first
        const core::VertexSplit& sp = g.splits[got.splits_applied];
        const uint32_t t_id = uint32_t(g.base.mesh.position_count() + got.splits_applied);
        auto position_of = [&](uint32_t w) {
          return w < got.wedge_position.size() ? got.wedge_position[w]
                                               : g.new_wedges[w - g.base.mesh.wedge_count()].position;
        };
        int regular = 0, follows_first = -1;
        for (uint32_t r = sp.triangles_begin; r < sp.triangles_end; ++r) {
          const auto& w = g.new_triangles[r].wedge;
          int n_s = 0, n_t = 0;
          for (uint32_t x : w) n_s += position_of(x) == sp.vertex, n_t += position_of(x) == t_id;
          if (n_s != 1 || n_t != 1) continue;
          ++regular;
          ASSERT_EQ(position_of(w[0]), sp.vertex) << "split " << got.splits_applied;
          const bool follows = position_of(w[1]) == t_id;
          if (r == sp.triangles_begin) {
            follows_first = follows;
          } else if (sp.triangles_end - sp.triangles_begin == 2 && follows_first == 0) {
            EXPECT_FALSE(follows) << "split " << got.splits_applied;
          }
        }
        turned += regular;
        ASSERT_TRUE(core::refine(got, g, 1).is_ok()) << "split " << got.splits_applied;
        ASSERT_TRUE(core::refine(want, pm, 1).is_ok());
      }
      if (i % every && i + 1 < ends.size()) continue;
      EXPECT_EQ(got.indices.size(), want.indices.size()) << "run end " << ends[i];
      EXPECT_TRUE(test::canonical_triangles(core::to_mesh(got, g)) == test::canonical_triangles(core::to_mesh(want, pm)))
          << "run end " << ends[i];
      ++checked;
    }
    EXPECT_GE(checked, std::min<size_t>(ends.size(), 40));
    EXPECT_GT(turned, n) << "most splits add two triangles s-t-x";
    Asset full = core::level(g, n);
    EXPECT_TRUE(test::canonical_triangles(full.mesh) == test::canonical_triangles(a.mesh)) << "full level differs from the input";
    size_t climbs = 0, climbs_before = 0;
    for (size_t i = 1; i < n; ++i) {
      climbs += g.splits[i].vertex >= g.splits[i - 1].vertex;
      climbs_before += pm.splits[i].vertex >= pm.splits[i - 1].vertex;
    }
    if (n >= 100) {  // the decimator's order climbs about half the time (a grid's, 88%)
      EXPECT_GT(climbs, climbs_before);
      EXPECT_GE(double(climbs), 0.8 * double(n - 1)) << climbs_before << " before";
    }
  }
  // nothing to do: a group of 1, a record of one split
  core::ProgressiveMesh pm = core::progressive_from(test::make_grid(4), decimate_to_base(test::make_grid(4)));
  const auto before = pm.splits.size();
  EXPECT_TRUE(core::group_splits(pm, 1).empty());
  EXPECT_EQ(pm.splits.size(), before);
}

// "full" and "base" are always in the level table: a percentage or a requested face count that
// lands on the base's (or the full mesh's) split count does not take its name.
TEST(Progressive, FullAndBaseKeepTheirNamesWhenAnotherLevelLandsOnThem) {
  Asset a = test::make_bumpy_grid(16);
  core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  const size_t n = pm.splits.size();
  ASSERT_GT(n, 4u);
  // a face count just under the first split's lands on the base, one over the full mesh's on it
  core::make_levels(pm, {pm.faces_at(1) - 1, pm.faces_at(n) + 10});
  auto named = [&](const std::string& name) -> const core::Level* {
    for (const core::Level& l : pm.levels)
      if (l.name == name) return &l;
    return nullptr;
  };
  ASSERT_TRUE(named("base"));
  ASSERT_TRUE(named("full"));
  EXPECT_EQ(named("base")->splits, 0u);
  EXPECT_EQ(named("full")->splits, n);
  EXPECT_FALSE(named(std::to_string(pm.faces_at(1) - 1))) << "it is the base";
  for (size_t i = 1; i < pm.levels.size(); ++i) EXPECT_LT(pm.levels[i].splits, pm.levels[i - 1].splits);
  // a record with no splits has both names on its one mesh
  core::ProgressiveMesh flat = pm;
  flat.splits.clear();
  flat.new_wedges.clear();
  flat.new_triangles.clear();
  flat.moved_corners.clear();
  flat.wedge_updates.clear();
  flat.wedge_moves.clear();
  flat.verified_splits = 0;
  core::make_levels(flat, {});
  ASSERT_EQ(flat.levels.size(), 2u);
  EXPECT_EQ(flat.levels.front().name, "full");
  EXPECT_EQ(flat.levels.back().name, "base");
}

TEST(Progressive, EveryLevelIsValid) {
  for (auto& [name, a] : inputs()) {
    SCOPED_TRACE(name);
    core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
    ASSERT_GE(pm.levels.size(), 2u);
    auto identical_uv = [](const core::Mesh& m) {
      size_t n = 0;
      if (m.uv.empty()) return n;
      for (const auto& t : m.triangles)
        n += m.uv[0][t[0]] == m.uv[0][t[1]] || m.uv[0][t[1]] == m.uv[0][t[2]] || m.uv[0][t[0]] == m.uv[0][t[2]];
      return n;
    };
    const size_t identical_in = identical_uv(a.mesh);
    EXPECT_EQ(pm.levels.front().name, "full");
    EXPECT_EQ(pm.levels.back().name, "base");
    for (const core::Level& l : pm.levels) {
      Asset lvl = core::level(pm, l.splits);
      const core::Mesh& m = lvl.mesh;
      EXPECT_EQ(m.triangle_count(), l.faces);
      size_t degenerate = 0, identical = 0;
      for (const auto& t : m.triangles) {
        uint32_t p0 = m.wedge_position[t[0]], p1 = m.wedge_position[t[1]], p2 = m.wedge_position[t[2]];
        if (p0 == p1 || p1 == p2 || p0 == p2) ++degenerate;
      }
      identical = identical_uv(m);
      EXPECT_EQ(degenerate, 0u) << l.name;
      EXPECT_LE(identical, identical_in) << l.name << ": a level has triangles with identical UVs the input did not have";
      auto glb = core::export_glb(lvl);
      ASSERT_TRUE(glb.is_ok()) << l.name;
      auto back = core::import_memory(*glb, core::FileFormat::kGlb, {});
      ASSERT_TRUE(back.is_ok()) << l.name << ": " << back.status().to_string();
      EXPECT_EQ(back->mesh.triangle_count(), l.faces);
    }
  }
}

void expect_same_buffers(const core::RenderMesh& got, const core::RenderMesh& want) {
  EXPECT_EQ(got.vertices, want.vertices);
  EXPECT_EQ(got.indices, want.indices);
  EXPECT_EQ(got.triangle_material, want.triangle_material);
  EXPECT_EQ(got.triangle_part, want.triangle_part);
}

// refine() has a fast path for records whose rows follow each other split after split; a record
// laid out otherwise must give the same mesh through the checked path.
TEST(Progressive, RowsOutOfOrderRefineToTheSameMesh) {
  Asset a = test::make_bumpy_grid(16);
  core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  ASSERT_GT(pm.splits.size(), 10u);
  core::ProgressiveMesh shuffled = pm;
  // swap the triangle rows of two neighbouring splits with as many triangles each
  size_t k = 1;
  auto tris = [&](size_t i) { return pm.splits[i].triangles_end - pm.splits[i].triangles_begin; };
  while (k + 1 < pm.splits.size() && tris(k) != tris(k + 1)) ++k;
  ASSERT_LT(k + 1, pm.splits.size());
  core::VertexSplit& s1 = shuffled.splits[k];
  core::VertexSplit& s2 = shuffled.splits[k + 1];
  const uint32_t nt = tris(k), b1 = s1.triangles_begin, b2 = s2.triangles_begin;
  for (uint32_t i = 0; i < nt; ++i) std::swap(shuffled.new_triangles[b1 + i], shuffled.new_triangles[b2 + i]);
  s1.triangles_begin = b2;
  s1.triangles_end = b2 + nt;
  s2.triangles_begin = b1;
  s2.triangles_end = b1 + nt;
  shuffled.verified_splits = k;  // edited in place from split k on
  const size_t n = pm.splits.size();
  core::RenderMesh want = core::render_base(pm), got = core::render_base(shuffled);
  ASSERT_TRUE(core::refine(want, pm, n).is_ok());
  ASSERT_TRUE(core::refine(got, shuffled, n).is_ok());
  expect_same_buffers(got, want);
  core::coarsen(got, shuffled, n);
  expect_same_buffers(got, core::render_base(pm));
}

// A bad index in the middle of a long run: the splits before it are applied, nothing of it.
TEST(Progressive, CorruptSplitInALongRunStopsThereAndKeepsWhatCameBefore) {
  Asset a = test::make_bumpy_grid(16);
  core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  const size_t n = pm.splits.size(), bad = n / 2;
  ASSERT_GT(n, 10u);
  core::ProgressiveMesh corrupt = pm;
  // the first split at or after `bad` with a moved corner names a corner past every triangle
  size_t k = bad;
  while (k < n && corrupt.splits[k].corners_begin == corrupt.splits[k].corners_end) ++k;
  ASSERT_LT(k, n);
  corrupt.moved_corners[corrupt.splits[k].corners_begin].corner = uint32_t(3 * pm.faces_at(n) + 3);
  corrupt.verified_splits = bad;  // edited in place from there on
  core::RenderMesh want = core::render_base(pm), got = core::render_base(corrupt);
  ASSERT_TRUE(core::refine(want, pm, k).is_ok());
  Status st = core::refine(got, corrupt, n);
  EXPECT_EQ(st.code(), StatusCode::kInvalidInput);
  EXPECT_EQ(got.splits_applied, k);
  expect_same_buffers(got, want);
  // and the mesh still coarsens back to the base
  core::coarsen(got, corrupt, k);
  expect_same_buffers(got, core::render_base(pm));
}

// refine() checks a split the first time a mesh applies it and replays it unchecked after a
// coarsen; a mesh handed another record starts checking again.
TEST(Progressive, ReplayedSplitsMatchAndAnotherRecordIsCheckedAgain) {
  Asset a = test::make_bumpy_grid(12);
  core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  const size_t n = pm.splits.size();
  ASSERT_GT(n, 10u);
  core::RenderMesh m = core::render_base(pm);
  ASSERT_TRUE(core::refine(m, pm, n).is_ok());
  const core::RenderMesh full = m;
  core::coarsen(m, pm, n);
  // replayed in uneven steps, partly past the checked prefix
  core::coarsen(m, pm, 0);
  ASSERT_TRUE(core::refine(m, pm, n / 3).is_ok());
  core::coarsen(m, pm, n / 3);
  ASSERT_TRUE(core::refine(m, pm, 2).is_ok());
  ASSERT_TRUE(core::refine(m, pm, n - 2).is_ok());
  expect_same_buffers(m, full);
  core::coarsen(m, pm, n);
  expect_same_buffers(m, core::render_base(pm));
  // the same mesh, now following a corrupt copy of the record
  core::ProgressiveMesh corrupt = pm;
  const size_t k = n / 2;
  corrupt.splits[k].vertex = 1u << 30;
  corrupt.verified_splits = k;  // the contract for editing a record in place
  Status st = core::refine(m, corrupt, n);
  EXPECT_EQ(st.code(), StatusCode::kInvalidInput);
  EXPECT_EQ(m.splits_applied, k);
}

TEST(Progressive, CorruptSplitIsRefusedAndNothingOfItApplied) {
  Asset a = test::make_grid(8);
  core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  ASSERT_GT(pm.splits.size(), 2u);
  pm.splits[1].vertex = 1u << 30;
  pm.verified_splits = 1;
  core::RenderMesh m = core::render_base(pm);
  ASSERT_TRUE(core::refine(m, pm, 1).is_ok());
  auto vertices = m.vertices;
  auto indices = m.indices;
  Status st = core::refine(m, pm, 1);
  EXPECT_EQ(st.code(), StatusCode::kInvalidInput);
  EXPECT_EQ(m.splits_applied, 1u);
  EXPECT_EQ(m.vertices, vertices);
  EXPECT_EQ(m.indices, indices);
}

// coarsen() keeps the undo entries of what it undoes and refine() replays those splits without
// rewriting them: any walk up and down the sequence lands on the buffers of a direct refine.
TEST(Progressive, ZoomingInAndOutInAnyStepsGivesTheBuffersOfADirectRefine) {
  Asset a = test::make_bumpy_grid(12);
  const core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  const size_t n = pm.splits.size();
  ASSERT_GT(n, 20u);
  core::RenderMesh m = core::render_base(pm);
  std::mt19937 rng(7);
  for (int step = 0; step < 40; ++step) {
    const size_t to = std::uniform_int_distribution<size_t>(0, n)(rng);
    if (to > m.splits_applied)
      ASSERT_TRUE(core::refine(m, pm, to - m.splits_applied).is_ok());
    else
      core::coarsen(m, pm, m.splits_applied - to);
    core::RenderMesh want = core::render_base(pm);
    ASSERT_TRUE(core::refine(want, pm, to).is_ok());
    SCOPED_TRACE("step " + std::to_string(step) + " at " + std::to_string(to));
    expect_same_buffers(m, want);
  }
  core::coarsen(m, pm, m.splits_applied);
  expect_same_buffers(m, core::render_base(pm));
}

// The undo entries kept past the applied splits belong to the record that wrote them: a mesh
// handed another record writes its own, so coarsening that record still restores the base.
TEST(Progressive, AnotherRecordDoesNotReplayTheUndoEntriesOfTheFirst) {
  Asset a = test::make_bumpy_grid(12);
  const core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  const size_t n = pm.splits.size();
  size_t k = n / 2;
  while (k < n && pm.splits[k].corners_end - pm.splits[k].corners_begin < 1) ++k;
  ASSERT_LT(k, n);
  // the other record moves a different corner at split k (one of the base's, still valid)
  core::ProgressiveMesh other = pm;
  core::MovedCorner& mc = other.moved_corners[other.splits[k].corners_begin];
  mc.corner = mc.corner == 0 ? 3 : 0;
  other.verified_splits = k;
  core::RenderMesh m = core::render_base(pm);
  ASSERT_TRUE(core::refine(m, pm, n).is_ok());
  core::coarsen(m, pm, n - k);
  ASSERT_TRUE(core::refine(m, other, n - k).is_ok());
  core::RenderMesh want = core::render_base(other);
  ASSERT_TRUE(core::refine(want, other, n).is_ok());
  expect_same_buffers(m, want);
  core::coarsen(m, other, n - k);
  core::coarsen(want, other, n - k);
  expect_same_buffers(m, want);
  core::coarsen(m, other, k);
  expect_same_buffers(m, core::render_base(pm));
}

TEST(Progressive, VerifySplitsVouchesForAValidRecordAndStopsAtTheFirstBadSplit) {
  Asset a = test::make_bumpy_grid(12);
  const core::ProgressiveMesh pm = core::progressive_from(a, decimate_to_base(a));
  const size_t n = pm.splits.size();
  ASSERT_GT(n, 10u);
  EXPECT_EQ(pm.verified_splits, n);
  core::ProgressiveMesh again = pm;
  again.verified_splits = 0;
  ASSERT_TRUE(core::verify_splits(again).is_ok());
  EXPECT_EQ(again.verified_splits, n);

  const size_t k = n / 2;
  const core::VertexSplit& s = pm.splits[k];
  ASSERT_LT(s.triangles_begin, s.triangles_end);
  ASSERT_LT(s.corners_begin, s.corners_end);
  ASSERT_LT(s.wedges_begin, s.wedges_end);
  const size_t wedges_after = pm.wedges_at(k + 1), corners_after = 3 * pm.faces_at(k + 1);
  // each edit names an index one past what split k sees, or breaks the row order
  std::vector<std::function<void(core::ProgressiveMesh&)>> edits = {
      [&](core::ProgressiveMesh& r) { r.splits[k].vertex = uint32_t(r.base.mesh.position_count() + k); },
      [&](core::ProgressiveMesh& r) { r.new_triangles[s.triangles_begin].wedge[1] = uint32_t(wedges_after); },
      [&](core::ProgressiveMesh& r) { r.moved_corners[s.corners_begin].corner = uint32_t(corners_after); },
      [&](core::ProgressiveMesh& r) { r.moved_corners[s.corners_begin].wedge = uint32_t(wedges_after); },
      [&](core::ProgressiveMesh& r) { r.new_wedges[s.wedges_begin].position = uint32_t(r.base.mesh.position_count() + k + 1); },
      [&](core::ProgressiveMesh& r) { r.splits[k].corners_begin += 1; },
  };
  const size_t reordered = edits.size() - 1;  // rows elsewhere are legal for refine, which runs such a split alone
  for (size_t e = 0; e < edits.size(); ++e) {
    SCOPED_TRACE("edit " + std::to_string(e));
    core::ProgressiveMesh bad = pm;
    edits[e](bad);
    bad.verified_splits = 0;
    Status st = core::verify_splits(bad);
    EXPECT_EQ(st.code(), StatusCode::kInvalidInput);
    EXPECT_EQ(bad.verified_splits, k);
    // a render mesh trusts the verified prefix and checks the rest itself
    if (e == reordered) continue;
    core::RenderMesh m = core::render_base(bad);
    EXPECT_EQ(core::refine(m, bad, n).code(), StatusCode::kInvalidInput);
    EXPECT_EQ(m.splits_applied, k);
  }
}

}  // namespace
}  // namespace veneer
