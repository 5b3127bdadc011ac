#include <gtest/gtest.h>

#include "core/io/import.h"
#include "core/mesh_query.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

TEST(MeshQuery, CubeSeamsAreEveryEdgeAfterWelding) {
  core::Asset a = test::make_cube();
  core::weld(a.mesh, 0);
  core::MeshCensus c = core::census(a.mesh);
  EXPECT_EQ(c.positions, 8u);
  EXPECT_EQ(c.edges, 18u);       // 12 cube edges + 6 face diagonals
  EXPECT_EQ(c.seam_edges, 12u);  // every cube edge separates faces with different UVs/normals
  EXPECT_EQ(c.border_edges, 0u);
  EXPECT_EQ(c.nonmanifold_edges, 0u);
  EXPECT_EQ(c.seam_vertices, 8u);
  EXPECT_EQ(c.components, 1u);
}

TEST(MeshQuery, GridHasBordersAndNoSeams) {
  core::Asset a = test::make_grid(4);
  core::MeshCensus c = core::census(a.mesh);
  EXPECT_EQ(c.seam_vertices, 0u);
  EXPECT_EQ(c.seam_edges, 0u);
  EXPECT_EQ(c.border_edges, 16u);
  EXPECT_EQ(c.edges, 4u * 5 * 2 + 16);  // horizontal + vertical + diagonals
}

TEST(MeshQuery, MaterialBorderIsASeamEvenWithContinuousUvs) {
  core::Asset a = test::make_grid(2);
  a.materials.push_back(a.materials[0]);
  a.mesh.triangle_material[0] = 1;
  core::MeshCensus c = core::census(a.mesh);
  EXPECT_GT(c.seam_edges, 0u);
  EXPECT_EQ(c.seam_vertices, 3u);  // the corners of the re-materialled triangle
}

TEST(MeshQuery, ThreeTrianglesOnOneEdgeAreNonManifold) {
  core::Asset a = test::make_tetrahedron();
  core::Mesh& m = a.mesh;
  m.positions.push_back({0, 0, 5});
  m.wedge_position.push_back(4);
  m.triangles.push_back({0, 1, 4});  // a fin on edge 0-1
  m.triangle_material.push_back(0);
  m.triangle_part.push_back(0);
  core::MeshCensus c = core::census(m);
  EXPECT_EQ(c.nonmanifold_edges, 1u);
  EXPECT_EQ(c.border_edges, 2u);
}

TEST(MeshQuery, ComponentsCountSeparateParts) {
  core::Asset a = test::make_tetrahedron();
  core::Mesh& m = a.mesh;
  size_t n = m.positions.size();
  for (size_t i = 0; i < n; ++i) {
    auto p = m.positions[i];
    p[0] += 10;
    m.positions.push_back(p);
    m.wedge_position.push_back(uint32_t(n + i));
  }
  for (size_t t = 0; t < 4; ++t) {
    auto tri = m.triangles[t];
    for (auto& w : tri) w += uint32_t(n);
    m.triangles.push_back(tri);
    m.triangle_material.push_back(0);
    m.triangle_part.push_back(1);
  }
  std::vector<uint32_t> comp;
  EXPECT_EQ(core::connected_components(m, &comp), 2u);
  EXPECT_EQ(comp[0], 0u);
  EXPECT_EQ(comp[7], 1u);
}

}  // namespace
}  // namespace veneer
