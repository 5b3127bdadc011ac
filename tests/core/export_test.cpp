#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/io/export.h"
#include "core/io/import.h"
#include "tests/core/test_paths.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

core::ImportOptions no_files() {
  core::ImportOptions o;
  o.allow_external_files = false;
  return o;
}

TEST(Export, CubeRoundTripsThroughGlbExactly) {
  core::Asset a = test::make_cube();
  core::Mesh welded = a.mesh;
  core::weld(welded, 0);
  auto glb = core::export_glb(a);
  ASSERT_TRUE(glb.is_ok()) << glb.status().to_string();
  auto b = core::import_memory(*glb, core::FileFormat::kGlb, no_files());
  ASSERT_TRUE(b.is_ok()) << b.status().to_string();
  EXPECT_EQ(b->mesh.triangle_count(), 12u);
  EXPECT_EQ(b->mesh.position_count(), 8u);   // welded back across the two materials
  EXPECT_EQ(b->mesh.wedge_count(), 24u);     // every face has its own UVs and normal
  EXPECT_EQ(test::canonical_triangles(welded), test::canonical_triangles(b->mesh));
  EXPECT_EQ(b->materials, a.materials);
  ASSERT_EQ(b->images.size(), 1u);
  EXPECT_EQ(b->images[0].bytes, a.images[0].bytes);
}

TEST(Export, GltfWithSideFilesRoundTrips) {
  core::Asset a = test::make_cube();
  std::string dir = test::output_dir() + "/gltf_side";
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(core::export_file(a, dir + "/cube.gltf").is_ok());
  EXPECT_TRUE(test::exists(dir + "/cube.bin"));
  auto b = core::import_file(dir + "/cube.gltf");
  ASSERT_TRUE(b.is_ok()) << b.status().to_string();
  core::Mesh welded = a.mesh;
  core::weld(welded, 0);
  EXPECT_EQ(test::canonical_triangles(welded), test::canonical_triangles(b->mesh));
  // the same file refuses to load when external files are not allowed (uploads)
  auto c = core::import_file(dir + "/cube.gltf", no_files());
  ASSERT_FALSE(c.is_ok());
  EXPECT_EQ(c.status().code(), StatusCode::kForbidden);
}

TEST(Export, ObjRoundTripKeepsTrianglesAndMaterials) {
  core::Asset a = test::make_cube();
  std::string dir = test::output_dir() + "/obj_side";
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(core::export_file(a, dir + "/cube.obj").is_ok());
  auto b = core::import_file(dir + "/cube.obj");
  ASSERT_TRUE(b.is_ok()) << b.status().to_string();
  EXPECT_EQ(b->mesh.triangle_count(), 12u);
  EXPECT_EQ(b->mesh.position_count(), 8u);
  EXPECT_EQ(b->materials.size(), 2u);
  EXPECT_EQ(b->images.size(), 1u);  // only the textured material names an image
  std::set<uint32_t> mats(b->mesh.triangle_material.begin(), b->mesh.triangle_material.end());
  EXPECT_EQ(mats.size(), 2u);
}

TEST(Export, DracoGlbDecodesToTheSameTrianglesWithinQuantization) {
  core::Asset a = test::make_grid(16);
  core::ExportOptions eo;
  eo.draco = true;
  auto glb = core::export_glb(a, eo);
  ASSERT_TRUE(glb.is_ok()) << glb.status().to_string();
  auto plain = core::export_glb(a);
  EXPECT_LT(glb->size(), plain->size());
  auto b = core::import_memory(*glb, core::FileFormat::kGlb, no_files());
  ASSERT_TRUE(b.is_ok()) << b.status().to_string();
  EXPECT_EQ(b->mesh.triangle_count(), a.mesh.triangle_count());
  EXPECT_EQ(b->mesh.position_count(), a.mesh.position_count());
  // 14-bit positions over a unit square: error at most about half a step
  double worst = 0;
  for (const auto& p : b->mesh.positions) {
    double best = 1e9;
    for (const auto& q : a.mesh.positions)
      best = std::min(best, std::hypot(double(p[0]) - q[0], double(p[1]) - q[1], double(p[2]) - q[2]));
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 1.0 / (1 << 13));
}

TEST(Export, UnknownExtensionIsRefused) {
  core::Asset a = test::make_cube();
  Status st = core::export_file(a, test::output_dir() + "/cube.fbx");
  EXPECT_EQ(st.code(), StatusCode::kUnsupportedFormat);
}

TEST(Export, BrokenMeshIsRefusedNotWritten) {
  core::Asset a = test::make_cube();
  a.mesh.triangles[0][0] = 999;
  auto glb = core::export_glb(a);
  ASSERT_FALSE(glb.is_ok());
  EXPECT_EQ(glb.status().code(), StatusCode::kInvalidInput);
}

}  // namespace
}  // namespace veneer
