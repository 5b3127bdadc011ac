// The bad-input corpus: more than fifty malformed uploads sent to a running server. Each gets a
// 4xx with a JSON {code, message}; the server stays up, the store stays empty, memory bounded.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "core/io/export.h"
#include "tests/server/server_fixture.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Bytes = std::vector<uint8_t>;

Bytes of(const std::string& s) { return {s.begin(), s.end()}; }

// the cube as a self-contained .gltf (JSON + base64 buffer) whose parts the cases break
struct Gltf {
  json doc;
  Bytes bin;
  static Gltf cube() {
    Bytes glb = *core::export_glb(test::make_cube());
    uint32_t jlen, blen;
    std::memcpy(&jlen, glb.data() + 12, 4);
    Gltf g;
    g.doc = json::parse(std::string(reinterpret_cast<const char*>(glb.data() + 20), jlen));
    std::memcpy(&blen, glb.data() + 20 + jlen, 4);
    g.bin.assign(glb.data() + 28 + jlen, glb.data() + 28 + jlen + blen);
    for (auto& im : g.doc["images"]) {
      size_t v = im["bufferView"].get<size_t>();
      const auto& bv = g.doc["bufferViews"][v];
      Bytes b(g.bin.begin() + long(bv["byteOffset"].get<size_t>()),
              g.bin.begin() + long(bv["byteOffset"].get<size_t>() + bv["byteLength"].get<size_t>()));
      im.erase("bufferView");
      im.erase("mimeType");
      im["uri"] = "data:image/png;base64," + test::base64(b);
    }
    return g;
  }
  Bytes bytes() const {
    json d = doc;
    if (!d["buffers"][0].contains("uri")) d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + test::base64(bin);
    return of(d.dump());
  }
  int attribute(const char* n) const { return doc["meshes"][0]["primitives"][0]["attributes"][n].get<int>(); }
  size_t offset_of(int a) const {
    const json& acc = doc["accessors"][a];
    return doc["bufferViews"][acc["bufferView"].get<size_t>()]["byteOffset"].get<size_t>() + acc.value("byteOffset", size_t(0));
  }
  void put_float(int accessor, size_t element, float v) {
    std::memcpy(bin.data() + offset_of(accessor) + element * 4, &v, 4);
    doc["accessors"][accessor].erase("min");
    doc["accessors"][accessor].erase("max");
  }
};

std::vector<std::pair<std::string, Bytes>> corpus() {
  std::vector<std::pair<std::string, Bytes>> c;
  const Bytes glb = *core::export_glb(test::make_grid(8));
  // truncated GLBs
  for (size_t cut : {size_t(4), size_t(11), size_t(12), size_t(19), size_t(20), glb.size() / 4, glb.size() / 2, glb.size() - 1})
    c.push_back({"glb truncated at " + std::to_string(cut), Bytes(glb.begin(), glb.begin() + long(cut))});
  // broken GLB headers
  for (auto [name, at, value] : std::vector<std::tuple<std::string, size_t, uint8_t>>{
           {"glb version 1", 4, 1}, {"glb version 9", 4, 9}, {"glb total length huge", 11, 0x7f}, {"glb json length huge", 15, 0x7f},
           {"glb json chunk type", 16, 'X'}, {"glb json length zero", 12, 0}}) {
    Bytes b = glb;
    b[at] = value;
    if (name == "glb json length zero") b[13] = b[14] = b[15] = 0;
    c.push_back({name, b});
  }
  // JSON-level breakage
  for (const char* s : {"{", "{\"asset\":{\"version\":\"2.0\"}", "{\"asset\":{\"version\":\"1.0\"},\"meshes\":[]}", "{}", "[]",
                        "{\"asset\":{\"version\":\"2.0\"},\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":7}}]}]}",
                        "{\"asset\":{\"version\":\"2.0\"},\"extensionsRequired\":[\"EXT_unknown_magic\"]}"})
    c.push_back({std::string("json ") + s, of(s)});
  c.push_back({"json nested 100000 deep", of(std::string(100000, '[') + std::string(100000, ']'))});
  // accessors and buffers
  {
    Gltf g = Gltf::cube();
    g.doc["accessors"][g.attribute("POSITION")]["count"] = 1000000000000LL;
    c.push_back({"accessor count 10^12", g.bytes()});
  }
  {
    Gltf g = Gltf::cube();
    g.doc["accessors"][g.attribute("POSITION")]["count"] = 100000;
    c.push_back({"accessor past its buffer view", g.bytes()});
  }
  {
    Gltf g = Gltf::cube();
    g.doc["bufferViews"][0]["byteOffset"] = 1u << 30;
    c.push_back({"buffer view past its buffer", g.bytes()});
  }
  {
    Gltf g = Gltf::cube();
    g.doc["accessors"][g.attribute("POSITION")]["componentType"] = 5130;  // double: not glTF
    c.push_back({"position component type double", g.bytes()});
  }
  {
    Gltf g = Gltf::cube();
    uint16_t big = 999;
    int ia = g.doc["meshes"][0]["primitives"][0]["indices"].get<int>();
    std::memcpy(g.bin.data() + g.offset_of(ia), &big, 2);
    c.push_back({"index out of range", g.bytes()});
  }
  // NaN / Inf
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    Gltf g = Gltf::cube();
    g.put_float(g.attribute("POSITION"), 1, bad);
    c.push_back({"position " + std::to_string(bad), g.bytes()});
    Gltf h = Gltf::cube();
    h.put_float(h.attribute("TEXCOORD_0"), 0, bad);
    c.push_back({"uv " + std::to_string(bad), h.bytes()});
  }
  // degenerate: every triangle collapsed onto one point
  {
    Gltf g = Gltf::cube();
    for (const auto& prim : json(g.doc["meshes"][0]["primitives"])) {
      int pa = prim["attributes"]["POSITION"].get<int>();
      size_t n = g.doc["accessors"][pa]["count"].get<size_t>();
      for (size_t i = 0; i < n * 3; ++i) g.put_float(pa, i, 0.5f);
    }
    c.push_back({"all triangles degenerate", g.bytes()});
  }
  // external references an upload may not read, and missing textures
  for (const char* uri : {"../secret.bin", "/etc/passwd", "file:///etc/passwd", "http://127.0.0.1:1/x.bin", "..%2F..%2Fetc%2Fpasswd"}) {
    Gltf g = Gltf::cube();
    g.doc["buffers"][0]["uri"] = uri;
    c.push_back({std::string("buffer uri ") + uri, g.bytes()});
    Gltf h = Gltf::cube();
    h.doc["images"][0]["uri"] = uri;
    c.push_back({std::string("image uri ") + uri, h.bytes()});
  }
  {
    Gltf g = Gltf::cube();
    g.doc["images"][0]["uri"] = "data:image/png;base64,!!!!";
    c.push_back({"image data uri not base64", g.bytes()});
  }
  // OBJ
  for (const char* s : {"v 0 0 0\nv 1 0 0\nf 1 2 3\n", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 999999\n", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -7 2 3\n", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 1\n",
                        "mtllib ../../etc/passwd\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "v 1e40 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                        "v 0 0 0\n"})
    c.push_back({std::string("obj ") + s, of(s)});
  // zips
  c.push_back({"zip traversal", test::make_zip({{"m.obj", of("v 0 0 0\n")}, {"../../evil", of("x")}})});
  c.push_back({"zip absolute", test::make_zip({{"/etc/passwd", of("x")}, {"m.obj", of("v 0 0 0\n")}})});
  c.push_back({"zip bomb", test::make_zip({{"m.obj", Bytes(48u << 20, ' ')}})});
  c.push_back({"zip lying size", test::make_zip({{"m.obj", of("v 0 0 0\n")}}, true, 3000000000u)});
  c.push_back({"zip without a model", test::make_zip({{"readme.txt", of("hello")}})});
  c.push_back({"zip with two models", test::make_zip({{"a.obj", of("v 0 0 0\n")}, {"b.obj", of("v 0 0 0\n")}})});
  {
    Bytes z = test::make_zip({{"m.obj", of("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")}});
    z.resize(z.size() - 10);
    c.push_back({"zip truncated", z});
  }
  // garbage
  c.push_back({"random bytes", [] {
                 Bytes b(4096);
                 uint32_t x = 12345;
                 for (auto& v : b) v = uint8_t((x = x * 1664525u + 1013904223u) >> 24);
                 return b;
               }()});
  c.push_back({"png instead of a model", test::checker_png(8, 8, 2)});
  return c;
}

long rss_kb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

TEST(BadUploads, EveryMalformedUploadGetsA4xxAndTheStoreStaysEmpty) {
  test::TempDir dir;
  server::ServiceOptions o;
  o.store = dir.path + "/store";
  o.threads = 4;
  o.max_upload = 64u << 20;
  test::RunningServer srv(o);
  auto c = srv.client();
  const auto cases = corpus();
  ASSERT_GE(cases.size(), 50u);
  const long rss0 = rss_kb();
  std::map<int, int> by_status;
  for (const auto& [name, body] : cases) {
    auto r = c.Post("/v1/models", reinterpret_cast<const char*>(body.data()), body.size(), "application/octet-stream");
    ASSERT_TRUE(r) << name << ": no answer (server down?)";
    int status = r->status;
    json j = json::parse(r->body, nullptr, false);
    if (status == 202 || status == 200) {  // accepted for building: the build must fail cleanly
      ASSERT_TRUE(j.is_object() && j.contains("id")) << name;
      status = test::wait_built(c, j["id"]);
      auto st = c.Get(("/v1/models/" + j["id"].get<std::string>()).c_str());
      ASSERT_TRUE(st);
      j = json::parse(st->body, nullptr, false);
    }
    ++by_status[status];
    EXPECT_GE(status, 400) << name << ": " << r->body;
    EXPECT_LT(status, 500) << name << ": " << r->body;
    EXPECT_TRUE(j.is_object() && j.contains("code") && j.contains("message")) << name << ": " << r->body;
    ASSERT_EQ(test::status_of(c.Get("/healthz")), 200) << "server unhealthy after " << name;
  }
  // nothing of the refused uploads is visible as a model
  auto list = c.Get("/v1/models");
  ASSERT_TRUE(list && list->status == 200);
  EXPECT_EQ(json::parse(list->body)["total"], 0);
  const long grown_mb = (rss_kb() - rss0) / 1024;
  EXPECT_LT(grown_mb, 512) << "memory grew by " << grown_mb << " MB over the corpus";
  std::printf("%zu malformed uploads:", cases.size());
  for (auto [s, n] : by_status) std::printf(" %d x%d", s, n);
  std::printf(", memory +%ld MB\n", grown_mb);
}

}  // namespace
}  // namespace veneer
