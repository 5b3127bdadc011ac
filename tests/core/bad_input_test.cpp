// Every kind of broken input gives a specific Status with a one-line message, never a crash.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/io/export.h"
#include "core/io/import.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

using nlohmann::json;

// The cube as a self-contained .gltf: JSON plus its binary buffer, ready to break.
struct Gltf {
  json doc;
  std::vector<uint8_t> bin;

  static Gltf cube() {
    auto glb = core::export_glb(test::make_cube());
    EXPECT_TRUE(glb.is_ok());
    uint32_t jlen;
    std::memcpy(&jlen, glb->data() + 12, 4);
    Gltf g;
    g.doc = json::parse(std::string(reinterpret_cast<const char*>(glb->data() + 20), jlen));
    uint32_t blen;
    std::memcpy(&blen, glb->data() + 20 + jlen, 4);
    g.bin.assign(glb->data() + 28 + jlen, glb->data() + 28 + jlen + blen);
    // images by data URI instead of bufferView
    for (auto& im : g.doc["images"]) {
      size_t v = im["bufferView"].get<size_t>();
      auto& bv = g.doc["bufferViews"][v];
      std::vector<uint8_t> bytes(g.bin.begin() + bv["byteOffset"].get<size_t>(),
                                 g.bin.begin() + bv["byteOffset"].get<size_t>() + bv["byteLength"].get<size_t>());
      im.erase("bufferView");
      im["uri"] = "data:image/png;base64," + test::base64(bytes);
      im.erase("mimeType");
    }
    return g;
  }
  std::vector<uint8_t> bytes() const {
    json d = doc;
    if (!d["buffers"][0].contains("uri")) d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + test::base64(bin);
    std::string s = d.dump();
    return {s.begin(), s.end()};
  }
  // byte offset in bin of accessor a's first element
  size_t offset_of(int a) const {
    const json& acc = doc["accessors"][a];
    return doc["bufferViews"][acc["bufferView"].get<size_t>()]["byteOffset"].get<size_t>() + acc.value("byteOffset", size_t(0));
  }
  int attribute(const char* name) const { return doc["meshes"][0]["primitives"][0]["attributes"][name].get<int>(); }
  int indices() const { return doc["meshes"][0]["primitives"][0]["indices"].get<int>(); }
};

Status import_bytes(const std::vector<uint8_t>& b, bool allow_files = false) {
  core::ImportOptions o;
  o.allow_external_files = allow_files;
  o.base_dir = "/nonexistent-veneer-dir";
  auto r = core::import_memory(b, core::FileFormat::kUnknown, o);
  return r.is_ok() ? Status::ok() : r.status();
}

void expect_error(const Status& st, StatusCode code, const std::string& fragment = "") {
  EXPECT_FALSE(st.is_ok());
  EXPECT_EQ(st.code(), code) << st.to_string();
  EXPECT_EQ(st.message().find('\n'), std::string::npos) << "message is not one line: " << st.message();
  EXPECT_FALSE(st.message().empty());
  if (!fragment.empty()) {
    EXPECT_NE(st.message().find(fragment), std::string::npos) << st.message();
  }
}

TEST(BadInput, TheUnbrokenCubeImports) { EXPECT_TRUE(import_bytes(Gltf::cube().bytes()).is_ok()); }

TEST(BadInput, TruncatedGlbIsCorrupt) {
  auto glb = core::export_glb(test::make_cube());
  std::vector<uint8_t> cut(glb->begin(), glb->begin() + glb->size() / 2);
  expect_error(import_bytes(cut), StatusCode::kCorrupt, "truncated");
  std::vector<uint8_t> tiny(glb->begin(), glb->begin() + 10);
  expect_error(import_bytes(tiny), StatusCode::kCorrupt, "truncated");
}

TEST(BadInput, GlbOfAnotherVersionIsRefused) {
  auto glb = core::export_glb(test::make_cube());
  (*glb)[4] = 1;
  expect_error(import_bytes(*glb), StatusCode::kUnsupportedVersion);
}

TEST(BadInput, InvalidJsonIsCorrupt) {
  std::string s = R"({"asset": {"version": "2.0"}, "meshes": [)";
  expect_error(import_bytes({s.begin(), s.end()}), StatusCode::kCorrupt, "JSON");
}

TEST(BadInput, AccessorPastItsBufferViewIsCorrupt) {
  Gltf g = Gltf::cube();
  g.doc["accessors"][g.attribute("POSITION")]["count"] = 100000;
  expect_error(import_bytes(g.bytes()), StatusCode::kCorrupt);
}

TEST(BadInput, AbsurdAccessorCountAllocatesNothing) {
  Gltf g = Gltf::cube();
  g.doc["accessors"][g.attribute("POSITION")]["count"] = 1000000000000LL;
  Status st = import_bytes(g.bytes());
  EXPECT_FALSE(st.is_ok());
  EXPECT_TRUE(st.code() == StatusCode::kTooLarge || st.code() == StatusCode::kCorrupt) << st.to_string();
}

TEST(BadInput, AccessorThatDoesNotExistIsCorrupt) {
  Gltf g = Gltf::cube();
  g.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 99;
  expect_error(import_bytes(g.bytes()), StatusCode::kCorrupt);
}

TEST(BadInput, IndexOutOfRangeIsCorrupt) {
  Gltf g = Gltf::cube();
  uint16_t big = 999;
  std::memcpy(g.bin.data() + g.offset_of(g.indices()), &big, 2);
  expect_error(import_bytes(g.bytes()), StatusCode::kCorrupt, "out of range");
}

TEST(BadInput, NanPositionIsInvalid) {
  Gltf g = Gltf::cube();
  float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(g.bin.data() + g.offset_of(g.attribute("POSITION")) + 4, &nan, 4);
  g.doc["accessors"][g.attribute("POSITION")].erase("min");
  g.doc["accessors"][g.attribute("POSITION")].erase("max");
  expect_error(import_bytes(g.bytes()), StatusCode::kInvalidInput, "NaN");
}

TEST(BadInput, InfiniteUvIsInvalid) {
  Gltf g = Gltf::cube();
  float inf = std::numeric_limits<float>::infinity();
  std::memcpy(g.bin.data() + g.offset_of(g.attribute("TEXCOORD_0")), &inf, 4);
  expect_error(import_bytes(g.bytes()), StatusCode::kInvalidInput, "TEXCOORD");
}

TEST(BadInput, MissingBufferFileIsNotFound) {
  Gltf g = Gltf::cube();
  g.doc["buffers"][0]["uri"] = "missing.bin";
  expect_error(import_bytes(g.bytes(), true), StatusCode::kNotFound);
}

TEST(BadInput, MissingImageFileIsNotFound) {
  Gltf g = Gltf::cube();
  g.doc["images"][0]["uri"] = "missing.png";
  expect_error(import_bytes(g.bytes(), true), StatusCode::kNotFound, "image");
}

TEST(BadInput, ExternalReferencesAreRefusedForUploads) {
  Gltf g = Gltf::cube();
  g.doc["buffers"][0]["uri"] = "../../../../etc/passwd";
  expect_error(import_bytes(g.bytes(), false), StatusCode::kForbidden, "refused");
  Gltf h = Gltf::cube();
  h.doc["images"][0]["uri"] = "/etc/hostname";
  expect_error(import_bytes(h.bytes(), false), StatusCode::kForbidden, "refused");
}

TEST(BadInput, UnsupportedRequiredExtensionIsRefused) {
  Gltf g = Gltf::cube();
  g.doc["extensionsUsed"] = {"EXT_meshopt_compression"};
  g.doc["extensionsRequired"] = {"EXT_meshopt_compression"};
  expect_error(import_bytes(g.bytes()), StatusCode::kUnsupportedFormat, "EXT_meshopt_compression");
}

TEST(BadInput, ZeroTrianglesIsInvalid) {
  Gltf g = Gltf::cube();
  g.doc["accessors"][g.indices()]["count"] = 0;
  for (auto& p : g.doc["meshes"][0]["primitives"]) p["indices"] = g.indices();
  g.doc["meshes"][0]["primitives"] = json::array({g.doc["meshes"][0]["primitives"][0]});
  expect_error(import_bytes(g.bytes()), StatusCode::kInvalidInput, "no triangles");
}

TEST(BadInput, GarbageAndEmptyFilesAreUnsupported) {
  expect_error(import_bytes({0x00, 0x13, 0x37, 0xff, 0x42}), StatusCode::kUnsupportedFormat);
  expect_error(import_bytes({}), StatusCode::kUnsupportedFormat);
}

TEST(BadInput, WrongGltfVersionIsRefused) {
  Gltf g = Gltf::cube();
  g.doc["asset"]["version"] = "1.0";
  expect_error(import_bytes(g.bytes()), StatusCode::kUnsupportedVersion);
}

TEST(BadInput, ObjFaceIndexOutOfRangeIsCorrupt) {
  std::string s = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n";
  expect_error(import_bytes({s.begin(), s.end()}), StatusCode::kCorrupt, "out of range");
  std::string z = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n";
  expect_error(import_bytes({z.begin(), z.end()}), StatusCode::kCorrupt);
}

TEST(BadInput, ObjNanVertexIsInvalid) {
  std::string s = "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n";
  expect_error(import_bytes({s.begin(), s.end()}), StatusCode::kInvalidInput, "NaN");
}

// 20,000 nested arrays in "extras" overflowed tinygltf's recursive parser (a crash of veneer
// serve on upload); 200 levels are still read
TEST(BadInput, DeeplyNestedJsonIsCorruptNotACrash) {
  for (size_t depth : {200u, 20000u}) {
    SCOPED_TRACE(depth);
    std::vector<uint8_t> b = Gltf::cube().bytes();
    std::string text(b.begin(), b.end());
    ASSERT_EQ(text.back(), '}');
    text.pop_back();
    text += ", \"extras\": " + std::string(depth, '[') + std::string(depth, ']') + "}";
    Status st = import_bytes({text.begin(), text.end()});
    if (depth == 200u) {
      EXPECT_TRUE(st.is_ok()) << st.to_string();
    } else {
      expect_error(st, StatusCode::kCorrupt, "nests deeper");
    }
  }
  // brackets inside strings do not count
  std::vector<uint8_t> b = Gltf::cube().bytes();
  std::string text(b.begin(), b.end());
  text.pop_back();
  text += ", \"extras\": {\"note\": \"" + std::string(5000, '[') + "\\\"\"}}";
  EXPECT_TRUE(import_bytes({text.begin(), text.end()}).is_ok());
}

// a node scale of 1e39 takes float positions past the float range: refused at import, where
// it used to fail the build later as an internal error
TEST(BadInput, ATransformBeyondTheFloatRangeIsInvalid) {
  Gltf g = Gltf::cube();
  g.doc["nodes"][0]["scale"] = {1e39, 1e39, 1e39};
  g.doc["nodes"][0].erase("matrix");
  expect_error(import_bytes(g.bytes()), StatusCode::kInvalidInput, "float range");
  g.doc["nodes"][0]["scale"] = {1e30, 1e30, 1e30};
  EXPECT_TRUE(import_bytes(g.bytes()).is_ok());
}

// 100,000 copies of one triangle made the decimator take 23 s (and a 12 MB file ran for
// hours, holding the build queue): repeats are dropped on import; the other winding, the
// back of a two-sided card, stays
TEST(BadInput, RepeatedTrianglesAreDroppedAndTheBackFaceKept) {
  std::string s = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
  for (int i = 0; i < 100000; ++i) s += i % 3 == 0 ? "f 1 2 3\n" : i % 3 == 1 ? "f 2 3 1\n" : "f 3 1 2\n";
  s += "f 1 3 2\nf 2 4 3\n";
  core::ImportOptions o;
  o.allow_external_files = false;
  auto a = core::import_memory({s.begin(), s.end()}, core::FileFormat::kObj, o);
  ASSERT_TRUE(a.is_ok()) << a.status().to_string();
  EXPECT_EQ(a->mesh.triangle_count(), 3u);  // one of the copies, its back, and the other triangle
  bool warned = false;
  for (const std::string& w : a->warnings) warned |= w.find("99999 degenerate or repeated") != std::string::npos;
  EXPECT_TRUE(warned);
}

// A texture index past the textures, an image or sampler past theirs: passed through, each made
// every GLB the server wrote of the model invalid glTF; now the upload is refused
TEST(BadInput, TextureReferencesPastTheirArraysAreCorrupt) {
  Gltf g = Gltf::cube();
  ASSERT_FALSE(g.doc["materials"].empty());
  ASSERT_FALSE(g.doc["textures"].empty());
  {
    Gltf b = g;
    b.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 99}};
    expect_error(import_bytes(b.bytes()), StatusCode::kCorrupt, "baseColorTexture");
  }
  {
    Gltf b = g;  // deep inside an extension
    b.doc["materials"][0]["extensions"]["KHR_materials_sheen"]["sheenColorTexture"] = {{"index", 7}};
    expect_error(import_bytes(b.bytes()), StatusCode::kCorrupt, "sheenColorTexture");
  }
  {
    Gltf b = g;
    b.doc["textures"][0]["source"] = 99;
    expect_error(import_bytes(b.bytes()), StatusCode::kCorrupt, "image");
  }
  {
    Gltf b = g;
    b.doc["textures"][0]["sampler"] = 9;
    expect_error(import_bytes(b.bytes()), StatusCode::kCorrupt, "sampler");
  }
  {
    Gltf b = g;
    b.doc["textures"][0]["source"] = -1;
    expect_error(import_bytes(b.bytes()), StatusCode::kCorrupt, "image");
  }
  EXPECT_TRUE(import_bytes(g.bytes()).is_ok());
}

// tinygltf keeps these as int: 2^40 and 2^63 came out as 0 and the sparse values were
// silently not applied
TEST(BadInput, SparseCountsAndOffsetsBeyondTheirRangeAreCorrupt) {
  Gltf g = Gltf::cube();
  const int pos = g.attribute("POSITION");
  const json sparse = {{"count", 1}, {"indices", {{"bufferView", 0}, {"componentType", 5125}}}, {"values", {{"bufferView", 0}}}};
  for (const auto& [path, value] : std::vector<std::pair<std::string, json>>{
           {"/count", json(1099511627776ULL)}, {"/indices/byteOffset", json(9223372036854775808ULL)},
           {"/values/byteOffset", json(4294967296ULL)}, {"/count", json(0)}, {"/count", json(-3)}}) {
    SCOPED_TRACE(path + " = " + value.dump());
    Gltf b = g;
    b.doc["accessors"][pos]["sparse"] = sparse;
    b.doc["accessors"][pos]["sparse"][json::json_pointer(path)] = value;
    expect_error(import_bytes(b.bytes()), StatusCode::kCorrupt, "sparse");
  }
}

TEST(BadInput, ObjMtllibIsRefusedForUploads) {
  std::string s = "mtllib ../../secret.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  expect_error(import_bytes({s.begin(), s.end()}, false), StatusCode::kForbidden);
}

TEST(BadInput, BitFlippedGlbNeverCrashes) {
  auto glb = core::export_glb(test::make_cube());
  // flip one bit at many positions; each import either succeeds or fails cleanly
  for (size_t i = 0; i < glb->size(); i += 7) {
    std::vector<uint8_t> b = *glb;
    b[i] ^= uint8_t(1u << (i % 8));
    Status st = import_bytes(b);
    if (!st.is_ok()) {
      EXPECT_EQ(st.message().find('\n'), std::string::npos);
    }
  }
}

}  // namespace
}  // namespace veneer
