// Zip uploads: a glTF or OBJ with its files in one archive, read from memory only.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "core/io/import.h"
#include "tests/core/test_paths.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

namespace fs = std::filesystem;
using Entries = std::vector<std::pair<std::string, std::vector<uint8_t>>>;

std::vector<uint8_t> file_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

// every file of a model folder, under a top folder like an artist's zip
Entries folder_entries(const std::string& dir, const std::string& prefix) {
  Entries e;
  for (const auto& it : fs::recursive_directory_iterator(dir))
    if (it.is_regular_file())
      e.push_back({prefix + fs::relative(it.path(), dir).generic_string(), file_bytes(it.path())});
  return e;
}

core::ImportOptions upload_options() {
  core::ImportOptions o;
  o.allow_external_files = false;  // as the server reads uploads
  return o;
}

TEST(Zip, GltfWithBinAndTexturesImportsLikeTheFolder) {
  const std::string dir = test::data_dir() + "/models/sofa_03";
  auto want = core::import_file(dir + "/sofa_03_1k.gltf");
  ASSERT_TRUE(want.is_ok());
  for (bool deflate : {true, false}) {
    std::vector<uint8_t> zip = test::make_zip(folder_entries(dir, "sofa/"), deflate);
    ASSERT_EQ(core::detect_format(zip.data(), zip.size(), ""), core::FileFormat::kZip);
    auto got = core::import_memory(zip, core::FileFormat::kUnknown, upload_options());
    ASSERT_TRUE(got.is_ok()) << got.status().to_string();
    EXPECT_EQ(got->mesh.triangle_count(), want->mesh.triangle_count());
    EXPECT_EQ(got->mesh.positions, want->mesh.positions);
    ASSERT_EQ(got->images.size(), want->images.size());
    for (size_t i = 0; i < got->images.size(); ++i) EXPECT_EQ(got->images[i].bytes, want->images[i].bytes);
  }
}

TEST(Zip, ObjWithMtlAndTextureImports) {
  const std::string dir = test::data_dir() + "/models/spot";
  std::string obj = "mtllib spot.mtl\nusemtl spot\n";
  std::vector<uint8_t> body = file_bytes(dir + "/spot_triangulated.obj");
  obj.append(body.begin(), body.end());
  Entries e = {{"cow/spot.obj", {obj.begin(), obj.end()}},
               {"cow/spot.mtl", file_bytes(dir + "/spot.mtl")},
               {"cow/spot_texture.png", file_bytes(dir + "/spot_texture.png")}};
  auto got = core::import_memory(test::make_zip(e), core::FileFormat::kZip, upload_options());
  ASSERT_TRUE(got.is_ok()) << got.status().to_string();
  EXPECT_GT(got->mesh.triangle_count(), 5000u);
  EXPECT_EQ(got->images.size(), 1u);  // spot_texture.png through the MTL
}

TEST(Zip, EntryNamesThatLeaveTheArchiveAreForbidden) {
  for (const char* bad : {"../evil.png", "a/../../evil.png", "/etc/passwd", "C:\\evil"}) {
    Entries e = {{"m.obj", {'v', ' ', '0', '\n'}}, {bad, {1, 2, 3}}};
    auto r = core::import_memory(test::make_zip(e), core::FileFormat::kZip, upload_options());
    ASSERT_FALSE(r.is_ok()) << bad;
    EXPECT_EQ(r.status().code(), StatusCode::kForbidden) << bad << ": " << r.status().to_string();
  }
}

TEST(Zip, BombsAndLiesAreRefusedBeforeInflating) {
  // 64 MB of zeros deflates ~1000:1; the upload limit here is 8 MB
  Entries bomb = {{"m.obj", std::vector<uint8_t>(64u << 20, 0)}};
  core::ImportOptions o = upload_options();
  o.max_bytes = 8u << 20;
  auto r = core::import_memory(test::make_zip(bomb), core::FileFormat::kZip, o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kTooLarge) << r.status().to_string();
  // the same bomb with zeros after its deflate stream, so that the declared sizes look like 160:1
  // (64 MB from 420 KB): the ratio is measured against what the stream uses, and it stops early
  const std::vector<uint8_t> plain = test::make_zip(bomb);
  const uint32_t padding = (64u << 20) / 160 - uint32_t(plain.size());
  r = core::import_memory(test::make_zip(bomb, true, 0, padding), core::FileFormat::kZip, upload_options());
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kTooLarge) << r.status().to_string();
  EXPECT_NE(r.status().message().find("ratio"), std::string::npos) << r.status().to_string();
  // a header that claims 3 GB for a few bytes
  Entries liar = {{"m.obj", {'v', ' ', '0'}}};
  r = core::import_memory(test::make_zip(liar, true, 3000000000u), core::FileFormat::kZip, upload_options());
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kTooLarge) << r.status().to_string();
}

TEST(Zip, TruncatedOrModelFreeArchivesGiveClearErrors) {
  std::vector<uint8_t> zip = test::make_zip(folder_entries(test::data_dir() + "/models/spot", ""));
  zip.resize(zip.size() / 2);
  auto r = core::import_memory(zip, core::FileFormat::kZip, upload_options());
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt) << r.status().to_string();
  r = core::import_memory(test::make_zip({{"readme.txt", {'h', 'i'}}}), core::FileFormat::kZip, upload_options());
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupportedFormat);
  // a glTF whose texture is not in the archive: not found, and never read from the disk
  Entries e = folder_entries(test::data_dir() + "/models/sofa_03", "");
  e.erase(std::remove_if(e.begin(), e.end(), [](const auto& x) { return x.first.find(".jpg") != std::string::npos ||
                                                                         x.first.find(".png") != std::string::npos; }),
          e.end());
  r = core::import_memory(test::make_zip(e), core::FileFormat::kZip, upload_options());
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound) << r.status().to_string();
}

}  // namespace
}  // namespace veneer
