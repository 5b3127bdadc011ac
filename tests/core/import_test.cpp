#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/io/draco_header.h"
#include "core/io/export.h"
#include "core/io/import.h"
#include "core/mesh_query.h"
#include "tests/core/test_paths.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

using core::Asset;
using test::canonical_triangles;

Asset must_import(const std::string& path, core::ImportOptions o = {}) {
  auto r = core::import_file(path, o);
  EXPECT_TRUE(r.is_ok()) << r.status().to_string();
  if (!r.is_ok()) return Asset{};
  return std::move(r).value();
}

TEST(Import, Sofa03WeldsItsTwoPrimitivesIntoOneMesh) {
  Asset a = must_import(test::data_dir() + "/models/sofa_03/sofa_03_1k.gltf");
  EXPECT_EQ(a.mesh.triangle_count(), 8004u);  // MANIFEST: 8,004 triangles
  EXPECT_EQ(a.mesh.position_count(), 4701u);  // MANIFEST: 4,701 unique positions
  EXPECT_EQ(a.materials.size(), 2u);
  EXPECT_EQ(a.parts.size(), 2u);
  EXPECT_EQ(a.images.size(), 4u);
  EXPECT_TRUE(a.mesh.has_normals());
  EXPECT_EQ(a.mesh.uv_set_count(), 1u);
  // both materials are used, and only they
  std::set<uint32_t> mats(a.mesh.triangle_material.begin(), a.mesh.triangle_material.end());
  EXPECT_EQ(mats, (std::set<uint32_t>{0, 1}));
  core::MeshCensus c = core::census(a.mesh);
  EXPECT_GE(c.seam_vertices, 806u);  // at least the UV seams the MANIFEST counts
  EXPECT_GT(c.seam_edges, 0u);
}

TEST(Import, StoolMatchesManifestCounts) {
  Asset a = must_import(test::data_dir() + "/models/painted_wooden_stool/painted_wooden_stool_1k.gltf");
  EXPECT_EQ(a.mesh.triangle_count(), 676u);
  EXPECT_EQ(a.mesh.position_count(), 384u);
}

TEST(Import, SpotObjWithExplicitTexture) {
  core::ImportOptions o;
  o.obj_texture = "spot_texture.png";
  Asset a = must_import(test::data_dir() + "/models/spot/spot_triangulated.obj", o);
  EXPECT_EQ(a.mesh.triangle_count(), 5856u);
  EXPECT_EQ(a.mesh.position_count(), 2930u);
  ASSERT_EQ(a.materials.size(), 1u);
  ASSERT_EQ(a.images.size(), 1u);
  EXPECT_EQ(a.images[0].mime_type, "image/png");
  EXPECT_TRUE(a.materials[0]["pbrMetallicRoughness"].contains("baseColorTexture"));
  EXPECT_EQ(core::census(a.mesh).seam_vertices, 277u);  // MANIFEST: 277 UV-seam positions
  EXPECT_EQ(core::census(a.mesh).components, 1u);
  EXPECT_EQ(core::census(a.mesh).border_edges, 0u);  // closed genus-0 manifold
}

TEST(Import, ObjWithMtlNegativeIndicesAndQuads) {
  std::string dir = test::output_dir() + "/obj_quads";
  std::filesystem::create_directories(dir);
  auto png = test::checker_png(8, 8, 2);
  std::ofstream(dir + "/t.png", std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
  std::ofstream(dir + "/m.mtl") << "newmtl wood\nKd 0.5 0.4 0.3\nmap_Kd t.png\n";
  std::ofstream(dir + "/q.obj") << "mtllib m.mtl\ng seat\nusemtl wood\n"
                                   "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                   "f -4/-4 -3/-3 -2/-2 -1/-1\n"
                                   "g back\nv 0 0 1\nf 1/1 2/2 5/1\n";
  Asset a = must_import(dir + "/q.obj");
  EXPECT_EQ(a.mesh.triangle_count(), 3u);  // a quad fan-triangulated + one triangle
  EXPECT_EQ(a.parts.size(), 2u);
  EXPECT_EQ(a.parts[0].name, "seat");
  EXPECT_EQ(a.parts[1].name, "back");
  ASSERT_EQ(a.materials.size(), 1u);
  EXPECT_FLOAT_EQ(a.materials[0]["pbrMetallicRoughness"]["baseColorFactor"][0].get<float>(), 0.5f);
  ASSERT_EQ(a.images.size(), 1u);
  // OBJ v runs bottom-up: vt 0 0 is glTF (0, 1)
  bool found = false;
  for (size_t w = 0; w < a.mesh.wedge_count(); ++w)
    if (a.mesh.positions[a.mesh.wedge_position[w]] == core::Vec3{0, 0, 0}) {
      EXPECT_EQ(a.mesh.uv[0][w], (core::Vec2{0, 1}));
      found = true;
    }
  EXPECT_TRUE(found);
}

TEST(Import, TriangleStripAndFanBecomeLists) {
  // a strip of 4 vertices (2 triangles) and a fan of 5 (3 triangles), written as glTF with data URIs
  std::string json_text = R"({"asset":{"version":"2.0"},
    "buffers":[{"byteLength":68,"uri":"data:application/octet-stream;base64,)";
  // positions of 5 points (60 bytes) + 8 bytes of u8 indices 0 1 2 3 4 (padded)
  std::vector<uint8_t> bin(68, 0);
  float pts[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 0.5f, 0};
  std::memcpy(bin.data(), pts, 60);
  uint8_t idx[5] = {0, 1, 3, 2, 4};  // a proper strip over the unit square
  std::memcpy(bin.data() + 60, idx, 5);
  std::string enc = test::base64(bin);
  auto make = [&](int mode, int count) {
    return json_text + enc + R"("}],
    "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":60},{"buffer":0,"byteOffset":60,"byteLength":5}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":5,"type":"VEC3","min":[-1,0,0],"max":[1,1,0]},
                 {"bufferView":1,"componentType":5121,"count":)" + std::to_string(count) + R"(,"type":"SCALAR"}],
    "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":)" + std::to_string(mode) + R"(}]}],
    "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
  };
  std::string s = make(5, 4);
  auto r = core::import_memory(std::vector<uint8_t>(s.begin(), s.end()), core::FileFormat::kGltf, {});
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->mesh.triangle_count(), 2u);
  // a strip keeps one winding: both triangles face +z
  for (const auto& t : r->mesh.triangles) {
    const auto &a = r->mesh.positions[r->mesh.wedge_position[t[0]]], &b = r->mesh.positions[r->mesh.wedge_position[t[1]]],
               &c = r->mesh.positions[r->mesh.wedge_position[t[2]]];
    float nz = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    EXPECT_GT(nz, 0);
  }
  s = make(6, 5);
  r = core::import_memory(std::vector<uint8_t>(s.begin(), s.end()), core::FileFormat::kGltf, {});
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->mesh.triangle_count(), 3u);
  s = make(1, 4);  // lines only: nothing to import
  r = core::import_memory(std::vector<uint8_t>(s.begin(), s.end()), core::FileFormat::kGltf, {});
  EXPECT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
}

TEST(Import, DetectsFormatFromBytes) {
  const uint8_t glb[] = {'g', 'l', 'T', 'F', 2, 0, 0, 0};
  EXPECT_EQ(core::detect_format(glb, sizeof glb, "x.bin"), core::FileFormat::kGlb);
  const uint8_t js[] = {' ', '\n', '{', '}'};
  EXPECT_EQ(core::detect_format(js, sizeof js, ""), core::FileFormat::kGltf);
  const char obj[] = "# comment\nv 0 0 0\n";
  EXPECT_EQ(core::detect_format(reinterpret_cast<const uint8_t*>(obj), sizeof obj - 1, ""), core::FileFormat::kObj);
  const uint8_t junk[] = {0, 1, 2, 3};
  EXPECT_EQ(core::detect_format(junk, sizeof junk, ""), core::FileFormat::kUnknown);
}

TEST(Import, WeldEpsilonMergesNearbyPositions) {
  core::Asset a = test::make_grid(2);
  // split the grid into two parts whose shared column is off by 1e-6
  core::Mesh& m = a.mesh;
  size_t n = m.positions.size();
  m.positions.push_back({0.5f + 1e-6f, 0.5f, 0});
  m.wedge_position.push_back(uint32_t(n));
  m.uv[0].push_back({0.5f, 0.5f});
  m.normal.push_back({0, 0, 1});
  m.triangles.push_back({4, 5, uint32_t(m.wedge_count() - 1)});  // degenerate-ish sliver near 4
  m.triangle_material.push_back(0);
  m.triangle_part.push_back(0);
  core::Mesh exact = m, loose = m;
  core::weld(exact, 0.0);
  core::weld(loose, 1e-3);
  EXPECT_EQ(exact.position_count(), 10u);
  EXPECT_EQ(loose.position_count(), 9u);
  EXPECT_EQ(loose.triangle_count(), 8u);  // the sliver collapsed and was dropped
}

// ---- the shared model set (skipped when absent) -----------------------------------------------

// An upload's import options: no files beside it.
core::ImportOptions no_upload_files() {
  core::ImportOptions o;
  o.allow_external_files = false;
  return o;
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
  ASSERT_TRUE(core::import_memory(*glb, core::FileFormat::kGlb, no_upload_files()).is_ok());
  core::ImportOptions small = no_upload_files();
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
  auto r = core::import_memory(huge, core::FileFormat::kGlb, no_upload_files());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt) << r.status().to_string();
  EXPECT_NE(r.status().message().find("claims"), std::string::npos) << r.status().message();

  std::vector<uint8_t> old = *glb;
  old[at + 6] = 1;  // bitstream 2.1
  r = core::import_memory(old, core::FileFormat::kGlb, no_upload_files());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupportedFormat) << r.status().to_string();
  std::vector<uint8_t> meta = *glb;
  meta[at + 10] = 0x80;  // metadata
  r = core::import_memory(meta, core::FileFormat::kGlb, no_upload_files());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupportedFormat) << r.status().to_string();
}

class SharedModel : public ::testing::TestWithParam<const char*> {};

TEST_P(SharedModel, ImportsAndRoundTripsThroughGlbExactly) {
  std::string path = test::shared_dir() + "/" + GetParam();
  if (!test::exists(path)) GTEST_SKIP() << "shared models not present: " << path;
  core::ImportOptions o;
  if (std::string(GetParam()).find("spot/") == 0) o.obj_texture = "spot_texture.png";
  Asset a = must_import(path, o);
  ASSERT_GT(a.mesh.triangle_count(), 0u);
  auto glb = core::export_glb(a);
  ASSERT_TRUE(glb.is_ok()) << glb.status().to_string();
  auto b = core::import_memory(*glb, core::FileFormat::kGlb, core::ImportOptions{false, "", 0, uint64_t(2) << 30, ""});
  ASSERT_TRUE(b.is_ok()) << b.status().to_string();
  EXPECT_EQ(b->mesh.triangle_count(), a.mesh.triangle_count());
  EXPECT_EQ(b->mesh.position_count(), a.mesh.position_count());
  EXPECT_EQ(b->mesh.wedge_count(), a.mesh.wedge_count());
  EXPECT_EQ(b->materials, a.materials);
  EXPECT_EQ(b->textures, a.textures);
  ASSERT_EQ(b->images.size(), a.images.size());
  for (size_t i = 0; i < a.images.size(); ++i) EXPECT_EQ(b->images[i].bytes, a.images[i].bytes);
  EXPECT_TRUE(canonical_triangles(a.mesh) == canonical_triangles(b->mesh)) << "triangles or attributes changed";
}

INSTANTIATE_TEST_SUITE_P(All, SharedModel, ::testing::ValuesIn(test::kSharedModels),
                         [](const auto& info) {
                           std::string s = info.param;
                           std::string out;
                           for (char c : s) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
                           return out;
                         });

TEST(SharedModels, DracoAndQuantizedDuckMatchThePlainDuck) {
  std::string d = test::shared_dir() + "/Duck";
  if (!test::exists(d)) GTEST_SKIP() << "shared models not present";
  Asset plain = must_import(d + "/glTF/Duck.gltf");
  Asset draco = must_import(d + "/glTF-Draco/Duck.gltf");
  Asset quant = must_import(d + "/glTF-Quantized/Duck.gltf");
  EXPECT_EQ(plain.mesh.triangle_count(), 4212u);
  EXPECT_EQ(draco.mesh.triangle_count(), 4212u);
  EXPECT_EQ(quant.mesh.triangle_count(), 4212u);
  // same shape within Draco's / the quantizer's precision; the node's 0.01 scale is applied
  core::Bounds bp = core::bounding_box(plain.mesh), bd = core::bounding_box(draco.mesh), bq = core::bounding_box(quant.mesh);
  EXPECT_LT(bp.diagonal(), 3.0);  // raw POSITION values span ~240 units; scaled they are ~2.4
  EXPECT_NEAR(bd.diagonal(), bp.diagonal(), 0.01 * bp.diagonal());
  EXPECT_NEAR(bq.diagonal(), bp.diagonal(), 0.01 * bp.diagonal());
  EXPECT_EQ(draco.images.size(), 1u);
  {  // its Draco block as read before decoding (core/io/draco_header.h): edgebreaker, the counts
    std::ifstream in(d + "/glTF-Draco/Duck.bin", std::ios::binary);
    std::string bin((std::istreambuf_iterator<char>(in)), {});
    const size_t at = bin.find("DRACO");
    ASSERT_NE(at, std::string::npos);
    auto h = core::read_draco_header(reinterpret_cast<const uint8_t*>(bin.data()) + at, bin.size() - at);
    ASSERT_TRUE(h.is_ok()) << h.status().to_string();
    EXPECT_EQ(h->method, 1);
    EXPECT_EQ(h->faces, 4212u);
    EXPECT_EQ(h->points, 2108u);  // the encoded vertices
  }
  // the quantized Duck keeps its texture transform, which rescales its integer UVs
  EXPECT_TRUE(quant.materials[0].dump().find("KHR_texture_transform") != std::string::npos);
}

TEST(SharedModels, SheenChairKeepsBothUvSetsAndVariants) {
  std::string p = test::shared_dir() + "/SheenChair/glTF/SheenChair.gltf";
  if (!test::exists(p)) GTEST_SKIP() << "shared models not present";
  Asset a = must_import(p);
  EXPECT_EQ(a.mesh.uv_set_count(), 2u);
  EXPECT_TRUE(a.root_extensions.contains("KHR_materials_variants"));
  bool mapped = false;
  for (const auto& part : a.parts) mapped |= part.extensions.is_object() && part.extensions.contains("KHR_materials_variants");
  EXPECT_TRUE(mapped);
}

TEST(SharedModels, ToyCarNodeTransformsAreApplied) {
  std::string p = test::shared_dir() + "/ToyCar/glTF/ToyCar.gltf";
  if (!test::exists(p)) GTEST_SKIP() << "shared models not present";
  Asset a = must_import(p);
  EXPECT_EQ(a.mesh.triangle_count(), 108936u);
  // the car is a few centimetres in world space after its node scales; raw values are ~100x that
  EXPECT_LT(core::bounding_box(a.mesh).diagonal(), 1.0);
}

}  // namespace
}  // namespace veneer
