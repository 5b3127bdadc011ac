#include <gtest/gtest.h>

#include <cstring>

#include <cmath>
#include <filesystem>

#include "core/io/draco_header.h"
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

// Draco sizes its buffers by the counts a block claims before reading what they count, so an
// upload's Draco block is read first (core/io/draco_header.h): counts that its bytes cannot hold,
// or over the import's memory limit, and versions other than KHR_draco_mesh_compression's 2.2
// are refused before Draco allocates anything (a 5-byte count asked it for 48 GB).
TEST(Import, ADracoBlockClaimingMoreThanItsBytesHoldIsRefusedBeforeDecoding) {
  core::Asset a = test::make_grid(16);
  core::ExportOptions eo;
  eo.draco = true;
  auto glb = core::export_glb(a, eo);
  ASSERT_TRUE(glb.is_ok()) << glb.status().to_string();
  size_t at = 0;
  while (at + 5 <= glb->size() && std::memcmp(glb->data() + at, "DRACO", 5) != 0) ++at;
  ASSERT_LT(at + 16, glb->size());
  auto header = core::read_draco_header(glb->data() + at, glb->size() - at);
  ASSERT_TRUE(header.is_ok()) << header.status().to_string();
  EXPECT_EQ(header->faces, a.mesh.triangle_count());
  EXPECT_GT(header->points, 0u);
  ASSERT_TRUE(core::import_memory(*glb, core::FileFormat::kGlb, no_files()).is_ok());
  core::ImportOptions small = no_files();
  small.max_bytes = 1 << 14;  // 512 faces and 289 points at 64 bytes each are over 16 KB
  EXPECT_EQ(core::import_memory(*glb, core::FileFormat::kGlb, small).status().code(), StatusCode::kTooLarge);

  // the first count (edgebreaker: after the traversal byte) as a 5-byte varint of 2^32 - 1, in
  // place of its bytes: the block's length is unchanged, its counts are absurd
  const size_t count_at = at + 11 + (header->method == 1 ? 1 : 0);
  size_t count_len = 1;
  while ((*glb)[count_at + count_len - 1] & 0x80) ++count_len;
  ASSERT_LE(count_len, 2u);
  std::vector<uint8_t> huge = *glb;
  const uint8_t big[] = {0xff, 0xff, 0xff, 0xff, 0x0f};
  std::memcpy(huge.data() + count_at, big, sizeof big);
  auto r = core::import_memory(huge, core::FileFormat::kGlb, no_files());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt) << r.status().to_string();
  EXPECT_NE(r.status().message().find("claims"), std::string::npos) << r.status().message();

  std::vector<uint8_t> old = *glb;
  old[at + 6] = 1;  // bitstream 2.1
  r = core::import_memory(old, core::FileFormat::kGlb, no_files());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupportedFormat) << r.status().to_string();
  std::vector<uint8_t> meta = *glb;
  meta[at + 10] = 0x80;  // metadata
  r = core::import_memory(meta, core::FileFormat::kGlb, no_files());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupportedFormat) << r.status().to_string();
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
