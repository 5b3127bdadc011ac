// The filesystem store: ids and names that cannot escape, atomic writes, manifest-last
// visibility, versioning, and recovery after a crash (kill -9 leaves temporaries and sources
// without manifests).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "server/build.h"
#include "server/hash.h"
#include "server/store.h"
#include "tests/server/server_fixture.h"

namespace veneer {
namespace {

namespace fs = std::filesystem;
using server::ModelState;
using server::Store;

void write_raw(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

std::vector<std::string> tmp_files(const std::string& root) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.path().filename().string().rfind(".tmp-", 0) == 0) out.push_back(e.path().string());
  return out;
}

TEST(Store, IdsAreThirtyTwoLowerHexAndDeriveFromBytesAndOptions) {
  const std::string a = "same bytes";
  std::string id = server::make_model_id(a.data(), a.size(), "v1;base=0");
  EXPECT_TRUE(server::valid_id(id)) << id;
  EXPECT_EQ(id, server::make_model_id(a.data(), a.size(), "v1;base=0"));
  EXPECT_NE(id, server::make_model_id(a.data(), a.size(), "v1;base=100"));
  EXPECT_NE(id, server::make_model_id("same byteS", 10, "v1;base=0"));
  // FNV-1a-128 of the empty input is its offset basis.
  EXPECT_EQ(server::hash_hex("", 0), "6c62272e07bb014262b821756295c58d");
  EXPECT_EQ(server::hash_hex("a", 1), "d228cb696f1a8caf78912b704e4a8964");
  for (const char* bad : {"", "../../../../etc/passwd", "0123456789ABCDEF0123456789abcdef", "0123456789abcdef0123456789abcde",
                          "0123456789abcdef0123456789abcdef0", "0123456789abcdef/123456789abcdef", "0123456789abcdef..23456789abcdef"})
    EXPECT_FALSE(server::valid_id(bad)) << bad;
}

TEST(Store, FileNamesCannotLeaveTheModelDirectory) {
  for (const char* good : {"0.png", "base.vnb", "batch-00001.vns", "a_b-c.D.jpg"}) EXPECT_TRUE(server::valid_file_name(good)) << good;
  for (const char* bad : {"", ".", "..", "../x", "a/b", "a\\b", ".tmp-123", "x y", "%2e%2e", "\xc3\xa9.png"})
    EXPECT_FALSE(server::valid_file_name(bad)) << bad;
  EXPECT_TRUE(server::valid_relative_path("textures/0.png"));
  EXPECT_FALSE(server::valid_relative_path("textures/../manifest.json"));
  EXPECT_FALSE(server::valid_relative_path("other/0.png"));
  EXPECT_FALSE(server::valid_relative_path("textures/a/b.png"));
}

TEST(Store, WritesAreAtomicAndTheManifestMakesAModelVisible) {
  test::TempDir dir;
  auto store = Store::open(dir.path + "/s");
  ASSERT_TRUE(store.is_ok()) << store.status().to_string();
  Store& s = **store;
  std::ifstream version(dir.path + "/s/VERSION");
  std::string line;
  std::getline(version, line);
  EXPECT_EQ(line, "veneer-store 1");

  const std::string id(32, 'a');
  EXPECT_EQ(s.status(id).state, ModelState::kMissing);
  EXPECT_FALSE(s.write_file(id, "base.vnb", "x", 1).is_ok()) << "no implicit model directory";
  ASSERT_TRUE(s.create_model(id).is_ok());
  server::ModelStatus q;
  q.state = ModelState::kQueued;
  q.options = "v1;base=0;paper=0;batch=32768";
  q.format = "glb";
  ASSERT_TRUE(s.set_status(id, q).is_ok());
  ASSERT_TRUE(s.write_file(id, "source.glb", "glTF", 4).is_ok());
  ASSERT_TRUE(s.write_file(id, "base.vnb", "base", 4).is_ok());
  ASSERT_TRUE(s.write_file(id, "textures/0.png", "png", 3).is_ok());
  EXPECT_EQ(s.status(id).state, ModelState::kQueued);
  EXPECT_EQ(s.status(id).options, q.options);
  EXPECT_TRUE(s.list_ready().empty()) << "everything but the manifest is not a model";
  ASSERT_TRUE(s.write_json(id, "manifest.json", {{"format", 1}}).is_ok());
  EXPECT_EQ(s.status(id).state, ModelState::kReady);
  EXPECT_EQ(s.list_ready(), std::vector<std::string>{id});
  EXPECT_TRUE(tmp_files(dir.path).empty());
  auto back = s.read_file(id, "textures/0.png");
  ASSERT_TRUE(back.is_ok());
  EXPECT_EQ(test::to_string(*back), "png");
  // overwrite replaces the whole file
  ASSERT_TRUE(s.write_file(id, "base.vnb", "replaced", 8).is_ok());
  EXPECT_EQ(test::to_string(*s.read_file(id, "base.vnb")), "replaced");
  // names that try to escape never reach the filesystem
  EXPECT_EQ(s.read_file(id, "../../VERSION").status().code(), StatusCode::kInvalidInput);
  EXPECT_EQ(s.read_file("../" + id.substr(3), "base.vnb").status().code(), StatusCode::kInvalidInput);
  EXPECT_FALSE(s.write_file(id, "textures/../../../evil", "x", 1).is_ok());
  EXPECT_FALSE(fs::exists(dir.path + "/evil"));
  EXPECT_GT(s.size_bytes(), 0u);
  ASSERT_TRUE(s.remove(id).is_ok());
  EXPECT_EQ(s.status(id).state, ModelState::kMissing);
  EXPECT_EQ(s.remove(id).code(), StatusCode::kNotFound);
}

TEST(Store, OtherVersionsAreRefused) {
  test::TempDir dir;
  write_raw(dir.path + "/s/VERSION", "veneer-store 2\n");
  auto store = Store::open(dir.path + "/s");
  ASSERT_FALSE(store.is_ok());
  EXPECT_EQ(store.status().code(), StatusCode::kUnsupportedVersion);
  EXPECT_NE(store.status().message().find("veneer-store 2"), std::string::npos) << store.status().message();
  // models without a VERSION file are not guessed at either
  write_raw(dir.path + "/t/models/" + std::string(32, 'b') + "/manifest.json", "{}");
  auto t = Store::open(dir.path + "/t");
  ASSERT_FALSE(t.is_ok());
  EXPECT_EQ(t.status().code(), StatusCode::kUnsupportedVersion);
}

TEST(Store, OpenCleansWhatACrashLeftAndListsBuildsToResume) {
  test::TempDir dir;
  const std::string root = dir.path + "/s";
  {
    auto store = Store::open(root);
    ASSERT_TRUE(store.is_ok());
  }
  const std::string complete(32, 'c'), pending(32, 'd'), failed(32, 'e'), no_source(32, 'f');
  const std::string m = root + "/models/";
  // a complete model that crashed between the manifest and removing status.json
  write_raw(m + complete + "/manifest.json", "{}");
  write_raw(m + complete + "/status.json", R"({"state":"running"})");
  write_raw(m + complete + "/.tmp-0123", "half a file");
  write_raw(m + complete + "/textures/.tmp-4567", "half a texture");
  // killed mid-build: source and some outputs, no manifest
  write_raw(m + pending + "/status.json", R"({"state":"running","options":"v1;base=0;paper=0;batch=32768","format":"glb"})");
  write_raw(m + pending + "/source.glb", "glTF");
  write_raw(m + pending + "/batch-00000.vns", "partial");
  write_raw(m + pending + "/.tmp-89ab", "half a batch");
  // a failed build stays failed
  write_raw(m + failed + "/status.json", R"({"state":"failed","code":"invalid_input","reason":"NaN"})");
  write_raw(m + failed + "/source.obj", "v 0 0 0");
  // killed mid-upload: nothing to resume
  write_raw(m + no_source + "/status.json", R"({"state":"queued"})");
  write_raw(m + no_source + "/.tmp-cdef", "half an upload");
  write_raw(root + "/.tmp-deleted-0000/x", "a delete that did not finish");
  write_raw(m + "not-an-id/.tmp-1", "left alone: not ours");

  auto store = Store::open(root);
  ASSERT_TRUE(store.is_ok()) << store.status().to_string();
  Store& s = **store;
  EXPECT_EQ(s.recovered(), std::vector<std::string>{pending});
  EXPECT_GE(s.cleaned(), 5u);
  EXPECT_FALSE(fs::exists(m + complete + "/.tmp-0123"));
  EXPECT_FALSE(fs::exists(m + complete + "/textures/.tmp-4567"));
  EXPECT_FALSE(fs::exists(m + complete + "/status.json"));
  EXPECT_FALSE(fs::exists(m + pending + "/.tmp-89ab"));
  EXPECT_FALSE(fs::exists(m + no_source));
  EXPECT_FALSE(fs::exists(root + "/.tmp-deleted-0000"));
  EXPECT_EQ(s.status(complete).state, ModelState::kReady);
  EXPECT_EQ(s.status(pending).state, ModelState::kRunning);
  EXPECT_EQ(s.status(failed).state, ModelState::kFailed);
  EXPECT_EQ(s.status(failed).reason, "NaN");
  EXPECT_EQ(s.list_ready(), std::vector<std::string>{complete});
  // outputs of the interrupted build go before it runs again; the source stays
  ASSERT_TRUE(s.discard_outputs(pending).is_ok());
  EXPECT_FALSE(fs::exists(m + pending + "/batch-00000.vns"));
  EXPECT_TRUE(fs::exists(m + pending + "/source.glb"));
}

TEST(Store, BuildOptionsHaveOneCanonicalString) {
  server::BuildOptions o;
  EXPECT_EQ(o.canonical(), "v1;base=0;paper=0;batch=32768");
  auto p = server::build_options_from_query({{"base_faces", "500"}, {"paper", "1"}});
  ASSERT_TRUE(p.is_ok());
  EXPECT_EQ(p->canonical(), "v1;base=500;paper=1;batch=32768");
  auto back = server::parse_build_options(p->canonical());
  ASSERT_TRUE(back.is_ok());
  EXPECT_EQ(back->canonical(), p->canonical());
  EXPECT_FALSE(server::build_options_from_query({{"base_faces", "-1"}}).is_ok());
  EXPECT_FALSE(server::build_options_from_query({{"bogus", "1"}}).is_ok());
  EXPECT_FALSE(server::build_options_from_query({{"batch_bytes", "10"}}).is_ok());
  EXPECT_FALSE(server::parse_build_options("v2;base=0").is_ok());
  // the endpoint placement is part of the id; the default placement adds nothing, so models
  // built before the option keep their ids
  auto e = server::build_options_from_query({{"placement", "endpoint"}});
  ASSERT_TRUE(e.is_ok());
  EXPECT_EQ(e->canonical(), "v1;base=0;paper=0;batch=32768;placement=endpoint");
  auto e_back = server::parse_build_options(e->canonical());
  ASSERT_TRUE(e_back.is_ok());
  EXPECT_TRUE(e_back->endpoint);
  auto opt = server::build_options_from_query({{"placement", "optimal"}});
  ASSERT_TRUE(opt.is_ok());
  EXPECT_EQ(opt->canonical(), o.canonical());
  EXPECT_FALSE(server::build_options_from_query({{"placement", "middle"}}).is_ok());
  EXPECT_FALSE(server::build_options_from_query({{"placement", "endpoint"}, {"paper", "1"}}).is_ok());
}

TEST(Store, DisplayNamesComeFromFileNamesAndSurviveARebuild) {
  EXPECT_EQ(server::display_name("/models/chairs/Sheen Chair.gltf"), "Sheen Chair");
  EXPECT_EQ(server::display_name("C:\\uploads\\stool.glb"), "stool");
  EXPECT_EQ(server::display_name("catalogue/sofa_03/"), "sofa_03");  // a folder
  EXPECT_EQ(server::display_name("archive.tar.zip"), "archive.tar");
  EXPECT_EQ(server::display_name(".hidden"), ".hidden");
  EXPECT_EQ(server::display_name("  a\x01\x7f\tb .obj"), "ab");
  EXPECT_EQ(server::display_name(""), "");
  // names go into JSON: only well-formed UTF-8 is kept (stray, overlong and surrogate bytes go)
  EXPECT_EQ(server::display_name("\xff\xfe" "ch\xc3" "air\xc0\xaf\xed\xa0\x80.glb"), "chair");
  EXPECT_EQ(server::display_name("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9b\x8b.glb"), "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9b\x8b");
  // at most 100 bytes, cut between UTF-8 characters (each "\xc3\xa9" is one)
  std::string long_name;
  for (int i = 0; i < 80; ++i) long_name += "\xc3\xa9";
  const std::string cut = server::display_name(long_name + ".glb");
  EXPECT_EQ(cut.size(), 100u);
  EXPECT_EQ(cut, long_name.substr(0, 100));

  test::TempDir dir;
  auto store = Store::open(dir.path + "/s");
  ASSERT_TRUE(store.is_ok());
  Store& s = **store;
  const std::string id(32, 'a');
  ASSERT_TRUE(s.create_model(id).is_ok());
  EXPECT_EQ(s.name(id), "");
  ASSERT_TRUE(s.set_name(id, "Wicker\nChair").is_ok());
  EXPECT_EQ(s.name(id), "WickerChair");
  ASSERT_TRUE(s.write_file(id, "info.json", "{}", 2).is_ok());
  ASSERT_TRUE(s.discard_outputs(id).is_ok());  // what a rebuild does first
  EXPECT_FALSE(s.exists(id, "info.json"));
  EXPECT_EQ(s.name(id), "WickerChair");
}

TEST(Store, ByteSizesParse) {
  EXPECT_EQ(*server::parse_byte_size("512MB"), size_t(512) << 20);
  EXPECT_EQ(*server::parse_byte_size("1g"), size_t(1) << 30);
  EXPECT_EQ(*server::parse_byte_size("100k"), size_t(100) << 10);
  EXPECT_EQ(*server::parse_byte_size("4096"), 4096u);
  EXPECT_FALSE(server::parse_byte_size("lots").is_ok());
  EXPECT_FALSE(server::parse_byte_size("5XB").is_ok());
}

}  // namespace
}  // namespace veneer
