// The HTTP service end to end: a real server on 127.0.0.1 and a real httplib client.
// Upload -> poll -> manifest -> base + every batch -> rebuild with proto + core::refine, equal
// to lod.glb at the same level and to the original at the full level; caching headers; every
// error status; auth; path traversal; restart after a crash.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <fstream>
#include <functional>
#include <limits>
#include <thread>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/io/image_info.h"
#include "core/refine.h"
#include "proto/proto.h"
#include "server/routes.h"
#include "server/store.h"
#include "tests/server/server_fixture.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::RunningServer;
using test::status_of;

server::ServiceOptions options_for(const test::TempDir& dir) {
  server::ServiceOptions o;
  o.store = dir.path + "/store";
  o.threads = 4;
  o.build_workers = 2;
  return o;
}

std::vector<uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

httplib::Result post_model(httplib::Client& c, const std::vector<uint8_t>& body, const std::string& query = "",
                           const httplib::Headers& headers = {}) {
  return c.Post(("/v1/models" + query).c_str(), headers, reinterpret_cast<const char*>(body.data()), body.size(),
                "application/octet-stream");
}

// Uploads and waits for the build; returns the id ("" on failure).
std::string upload_and_build(httplib::Client& c, const std::vector<uint8_t>& body, const httplib::Headers& headers = {},
                             const std::string& query = "") {
  auto r = post_model(c, body, query, headers);
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_TRUE(r->status == 202 || r->status == 200) << r->status << " " << r->body;
  json j = test::json_of(r);
  if (!j.is_object() || !j.contains("id")) return "";
  std::string id = j["id"];
  EXPECT_EQ(j.value("status_url", ""), "/v1/models/" + id);
  EXPECT_EQ(test::wait_built(c, id), 200) << id;
  return id;
}

// The cube as a self-contained .gltf (data URIs), ready to break.
json cube_gltf(std::vector<uint8_t>& bin) {
  auto glb = core::export_glb(test::make_cube());
  EXPECT_TRUE(glb.is_ok());
  uint32_t jlen, blen;
  std::memcpy(&jlen, glb->data() + 12, 4);
  json doc = json::parse(std::string(reinterpret_cast<const char*>(glb->data() + 20), jlen));
  std::memcpy(&blen, glb->data() + 20 + jlen, 4);
  bin.assign(glb->data() + 28 + jlen, glb->data() + 28 + jlen + blen);
  return doc;
}

std::vector<uint8_t> gltf_bytes(json doc, const std::vector<uint8_t>& bin) {
  if (!doc["buffers"][0].contains("uri")) doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + test::base64(bin);
  return bytes_of(doc.dump());
}

size_t offset_of(const json& doc, int a) {
  const json& acc = doc["accessors"][a];
  return doc["bufferViews"][acc["bufferView"].get<size_t>()]["byteOffset"].get<size_t>() + acc.value("byteOffset", size_t(0));
}

// A reply's body; "" with the transport error reported when there is no reply.
std::string body_of(const httplib::Result& r) {
  if (!r) {
    ADD_FAILURE() << "no reply: " << httplib::to_string(r.error());
    return "";
  }
  return r->body;
}

std::string error_code(const httplib::Result& r) {
  json j = test::json_of(r);
  return j.is_object() ? j.value("code", "") : "";
}

core::Mesh welded(core::Mesh m) {
  core::weld(m, 0.0);
  return m;
}

// Everything a client does: manifest, base, every batch, decode, refine to each level; each
// level equals lod.glb?level=NAME, the full level the original (up to quantization).
// Served GLBs go to $VENEER_SERVED_LODS_DIR, when set, for the Khronos validator (ctest
// gltf_validator_accepts_served_lods runs this test, then the validator).
void save_served(const std::string& name, const std::string& body) {
  const char* dir = std::getenv("VENEER_SERVED_LODS_DIR");
  if (!dir) return;
  fs::create_directories(dir);
  std::ofstream(std::string(dir) + "/" + name + ".glb", std::ios::binary).write(body.data(), std::streamsize(body.size()));
}

void check_model(httplib::Client& c, const std::string& id, const core::Asset& original) {
  auto m = c.Get(("/v1/models/" + id).c_str());
  ASSERT_TRUE(m);
  ASSERT_EQ(m->status, 200);
  EXPECT_EQ(m->get_header_value("Content-Type"), "application/json");
  json manifest = json::parse(m->body, nullptr, false);
  ASSERT_FALSE(manifest.is_discarded());
  EXPECT_TRUE(proto::validate_manifest(manifest).is_ok()) << proto::validate_manifest(manifest).to_string();
  // the manifest's urls are relative to /v1/models/{id}/
  auto slash = c.Get(("/v1/models/" + id + "/").c_str());
  ASSERT_TRUE(slash && slash->status == 200);
  EXPECT_EQ(slash->body, m->body);
  EXPECT_EQ(body_of(c.Get(("/v1/models/" + id + "/manifest.json").c_str())), m->body);
  if (manifest.contains("batches") && manifest["batches"].is_array())
    for (const json& b : manifest["batches"])
      if (b.contains("url")) {
        auto r = c.Get(("/v1/models/" + id + "/" + b["url"].get<std::string>()).c_str());
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 200) << b["url"];
        if (b.contains("bytes")) {
          EXPECT_EQ(r->body.size(), b["bytes"].get<size_t>());
        }
      }
  auto info_r = c.Get(("/v1/models/" + id + "/info").c_str());
  ASSERT_TRUE(info_r && info_r->status == 200);
  json info = json::parse(info_r->body);
  EXPECT_EQ(info["faces"].get<size_t>(), original.mesh.triangle_count());

  auto base = c.Get(("/v1/models/" + id + "/base").c_str());
  ASSERT_TRUE(base && base->status == 200);
  EXPECT_EQ(base->get_header_value("Cache-Control"), "no-cache");  // immutable only under ?h= (AUrlIsImmutable...)
  auto state = proto::decode_base(reinterpret_cast<const uint8_t*>(base->body.data()), base->body.size());
  ASSERT_TRUE(state.is_ok()) << state.status().to_string();
  std::string all_batches;
  const size_t n_batches = info["batches"].size();
  EXPECT_GE(n_batches, 1u);
  for (size_t k = 0; k < n_batches; ++k) {
    auto b = c.Get(("/v1/models/" + id + "/batches/" + std::to_string(k)).c_str());
    ASSERT_TRUE(b && b->status == 200) << k;
    all_batches += b->body;
    ASSERT_TRUE(proto::decode_batch(reinterpret_cast<const uint8_t*>(b->body.data()), b->body.size(), *state).is_ok());
    EXPECT_EQ(state->pm.splits.size(), info["batches"][k]["splits_end"].get<size_t>());
  }
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/batches/" + std::to_string(n_batches)).c_str())), 404);
  // the stream is the batches back to back
  auto s = c.Get(("/v1/models/" + id + "/stream?from=0&to=" + std::to_string(n_batches)).c_str());
  ASSERT_TRUE(s && s->status == 200);
  EXPECT_EQ(s->body.size(), all_batches.size());
  EXPECT_TRUE(s->body == all_batches);
  if (n_batches > 1) {
    auto tail = c.Get(("/v1/models/" + id + "/stream?from=1").c_str());
    ASSERT_TRUE(tail && tail->status == 200);
    EXPECT_TRUE(all_batches.size() > tail->body.size() &&
                all_batches.compare(all_batches.size() - tail->body.size(), std::string::npos, tail->body) == 0);
  }

  const core::ProgressiveMesh& pm = state->pm;
  for (const json& level : info["levels"]) {
    const std::string name = level["name"];
    const size_t k = level["splits"];
    core::RenderMesh rm = core::render_base(pm);
    ASSERT_TRUE(core::refine(rm, pm, k).is_ok());
    core::Mesh client = core::to_mesh(rm, pm);
    EXPECT_EQ(client.triangle_count(), level["faces"].get<size_t>()) << name;
    std::string q = name;
    if (!q.empty() && q.back() == '%') q = q.substr(0, q.size() - 1) + "%25";
    auto glb = c.Get(("/v1/models/" + id + "/lod.glb?level=" + q).c_str());
    ASSERT_TRUE(glb);
    ASSERT_EQ(glb->status, 200) << glb->body;
    save_served(id + "-" + std::to_string(k), glb->body);
    EXPECT_EQ(glb->get_header_value("Content-Type"), "model/gltf-binary");
    auto imported = core::import_memory(bytes_of(glb->body), core::FileFormat::kGlb, {});
    ASSERT_TRUE(imported.is_ok()) << imported.status().to_string();
    EXPECT_EQ(test::canonical_triangles(imported->mesh), test::canonical_triangles(welded(client))) << "level " << name;
    EXPECT_EQ(imported->images.size(), original.images.size());
    if (k == pm.splits.size()) {
      // the full level is the original on the quantization grid
      EXPECT_NEAR(double(imported->mesh.triangle_count()), double(original.mesh.triangle_count()),
                  0.01 * double(original.mesh.triangle_count()));
      core::Bounds a = core::bounding_box(original.mesh), b = core::bounding_box(imported->mesh);
      double tol = 1e-3 * a.diagonal();
      for (int d = 0; d < 3; ++d) {
        EXPECT_NEAR(a.min[d], b.min[d], tol);
        EXPECT_NEAR(a.max[d], b.max[d], tol);
      }
      for (size_t i = 0; i < original.images.size() && i < imported->images.size(); ++i)
        EXPECT_TRUE(original.images[i].bytes == imported->images[i].bytes) << "image " << i;
    }
    // the second request is the cached file, byte for byte
    auto again = c.Get(("/v1/models/" + id + "/lod.glb?level=" + q).c_str());
    ASSERT_TRUE(again && again->status == 200);
    EXPECT_TRUE(again->body == glb->body);
    EXPECT_EQ(again->get_header_value("ETag"), glb->get_header_value("ETag"));
  }
  // faces=N is the largest level with at most N faces
  const size_t full = info["faces"], mid = (full + info["base_faces"].get<size_t>()) / 2;
  auto byfaces = c.Get(("/v1/models/" + id + "/lod.glb?faces=" + std::to_string(mid)).c_str());
  ASSERT_TRUE(byfaces && byfaces->status == 200) << body_of(byfaces);
  auto imported = core::import_memory(bytes_of(byfaces->body), core::FileFormat::kGlb, {});
  ASSERT_TRUE(imported.is_ok());
  EXPECT_LE(imported->mesh.triangle_count(), mid);
  EXPECT_GE(imported->mesh.triangle_count() + 2, pm.faces_at(pm.splits_for_target(mid)));
  auto draco = c.Get(("/v1/models/" + id + "/lod.glb?ratio=0.5&draco=1").c_str());
  ASSERT_TRUE(draco && draco->status == 200) << body_of(draco);
  save_served(id + "-half-draco", draco->body);
  auto dimp = core::import_memory(bytes_of(draco->body), core::FileFormat::kGlb, {});
  ASSERT_TRUE(dimp.is_ok()) << dimp.status().to_string();
  EXPECT_NE(draco->body.find("KHR_draco_mesh_compression"), std::string::npos);
  // textures as uploaded
  for (size_t i = 0; i < info["images"].size(); ++i) {
    std::string rel = info["images"][i];
    auto t = c.Get(("/v1/models/" + id + "/" + rel).c_str());
    ASSERT_TRUE(t && t->status == 200) << rel;
    EXPECT_TRUE(bytes_of(t->body) == original.images[i].bytes) << rel;
  }
  // their previews, as the manifest lists them, and a GLB that carries them instead
  const json previews = manifest.value("previews", json::array());
  size_t large = 0;
  for (const core::Image& im : original.images) {
    int w = 0, h = 0, ch = 0;
    if (core::image_dimensions(im.bytes, &w, &h, &ch) && std::max(w, h) > 256) ++large;
  }
  EXPECT_EQ(previews.size(), large);
  EXPECT_EQ(info.value("previews", json::array()).size(), previews.size());
  std::map<size_t, std::string> preview_bytes;
  for (const json& p : previews) {
    const std::string rel = p["uri"];
    auto t = c.Get(("/v1/models/" + id + "/" + rel).c_str());
    ASSERT_TRUE(t && t->status == 200) << rel;
    EXPECT_EQ(t->get_header_value("Content-Type"), p["mimeType"].get<std::string>()) << rel;
    EXPECT_EQ(t->body.size(), p["bytes"].get<size_t>()) << rel;
    EXPECT_FALSE(t->get_header_value("ETag").empty()) << rel;
    int w = 0, h = 0, ch = 0;
    ASSERT_TRUE(core::image_dimensions(bytes_of(t->body), &w, &h, &ch)) << rel;
    EXPECT_EQ(w, p["width"].get<int>());
    EXPECT_EQ(h, p["height"].get<int>());
    preview_bytes[p["image"].get<size_t>()] = t->body;
  }
  auto small = c.Get(("/v1/models/" + id + "/lod.glb?level=full&textures=preview").c_str());
  ASSERT_TRUE(small && small->status == 200) << body_of(small);
  auto sim = core::import_memory(bytes_of(small->body), core::FileFormat::kGlb, {});
  ASSERT_TRUE(sim.is_ok()) << sim.status().to_string();
  save_served(id + "-full-preview", small->body);
  ASSERT_EQ(sim->images.size(), original.images.size());
  for (size_t i = 0; i < sim->images.size(); ++i) {
    auto pv = preview_bytes.find(i);
    EXPECT_TRUE(bytes_of(pv == preview_bytes.end() ? std::string(original.images[i].bytes.begin(), original.images[i].bytes.end()) : pv->second) ==
                sim->images[i].bytes) << "image " << i;
  }
  // the full level on the quantization grid: the importer drops a triangle that the grid made
  // degenerate or repeated (sofa_03: 2 of 8,004)
  EXPECT_NEAR(double(sim->mesh.triangle_count()), double(manifest["full"]["faces"].get<size_t>()),
              0.001 * double(manifest["full"]["faces"].get<size_t>()));
  auto fullglb = c.Get(("/v1/models/" + id + "/lod.glb?level=full").c_str());
  ASSERT_TRUE(fullglb && fullglb->status == 200);
  if (!previews.empty()) {
    EXPECT_LT(small->body.size(), fullglb->body.size() / 2);
  }
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/lod.glb?level=full&textures=tiny").c_str())), 400);
  // normals=refit: the same triangles, positions and UVs as the level, the normals taken again from
  // the full mesh (hard edges add wedges); at the full level there is nothing to refit
  auto plain = c.Get(("/v1/models/" + id + "/lod.glb?faces=" + std::to_string(mid)).c_str());
  auto refit = c.Get(("/v1/models/" + id + "/lod.glb?faces=" + std::to_string(mid) + "&normals=refit").c_str());
  ASSERT_TRUE(plain && plain->status == 200 && refit && refit->status == 200) << body_of(refit);
  save_served(id + "-mid-refit", refit->body);
  auto pim = core::import_memory(bytes_of(plain->body), core::FileFormat::kGlb, {});
  auto rim = core::import_memory(bytes_of(refit->body), core::FileFormat::kGlb, {});
  ASSERT_TRUE(pim.is_ok() && rim.is_ok());
  EXPECT_EQ(rim->mesh.triangle_count(), pim->mesh.triangle_count());
  EXPECT_GE(rim->mesh.wedge_count(), pim->mesh.wedge_count());
  if (pim->mesh.has_normals()) EXPECT_NE(refit->body, plain->body);
  else EXPECT_EQ(refit->body, plain->body);  // nothing to refit (an OBJ without normals)
  auto drop_normals = [](core::Mesh m) {
    m.normal.clear();
    return test::canonical_triangles(m);
  };
  EXPECT_EQ(drop_normals(rim->mesh), drop_normals(pim->mesh));
  auto full_refit = c.Get(("/v1/models/" + id + "/lod.glb?level=full&normals=refit").c_str());
  ASSERT_TRUE(full_refit && full_refit->status == 200);
  EXPECT_EQ(full_refit->body, fullglb->body);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/lod.glb?level=full&normals=smooth").c_str())), 400);
  // positions=fit: the same triangles and UVs as the level, the positions fitted to the full
  // mesh's surface (they move); at the full level there is nothing to fit
  auto fitted = c.Get(("/v1/models/" + id + "/lod.glb?faces=" + std::to_string(mid) + "&positions=fit").c_str());
  ASSERT_TRUE(fitted && fitted->status == 200) << body_of(fitted);
  save_served(id + "-mid-fit", fitted->body);
  auto fim = core::import_memory(bytes_of(fitted->body), core::FileFormat::kGlb, {});
  ASSERT_TRUE(fim.is_ok());
  ASSERT_EQ(fim->mesh.triangle_count(), pim->mesh.triangle_count());
  EXPECT_EQ(fim->mesh.uv, pim->mesh.uv);
  // (a flat grid lies on its full mesh already: nothing moves)
  const core::Bounds fb = core::bounding_box(original.mesh);
  if (fb.max[2] - fb.min[2] > 1e-3 * fb.diagonal()) {
    EXPECT_NE(fim->mesh.positions, pim->mesh.positions);
  }
  auto full_fit = c.Get(("/v1/models/" + id + "/lod.glb?level=full&positions=fit&normals=refit").c_str());
  ASSERT_TRUE(full_fit && full_fit->status == 200);
  EXPECT_EQ(full_fit->body, fullglb->body);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/lod.glb?level=full&positions=smooth").c_str())), 400);
  // a ratio is a plain decimal number in [0, 1]
  for (const char* bad : {"0x1p-1", "%200.5", "inf", "nan", "1.5", "-0.1", "0.5abc"})
    EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/lod.glb?ratio=" + bad).c_str())), 400) << bad;
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/lod.glb?ratio=5e-1").c_str())), 200);
}

TEST(Http, UploadBuildStreamAndRebuildEqualsLodGlb) {
  test::TempDir dir;
  RunningServer srv(options_for(dir));
  auto c = srv.client();
  struct Case {
    std::string name;
    std::vector<uint8_t> bytes;
  };
  std::vector<Case> cases = {{"grid", *core::export_glb(test::make_grid(24))},
                             {"stool", test::model_glb("painted_wooden_stool/painted_wooden_stool_1k.gltf")},
                             {"sofa", test::model_glb("sofa_03/sofa_03_1k.gltf")}};
  // OBJ straight from the repository, without its MTL (an upload has no neighbouring files)
  std::ifstream obj(test::data_dir() + "/models/spot/spot_triangulated.obj", std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(obj)), {}), kept;
  for (size_t p = 0; p < text.size();) {
    size_t e = text.find('\n', p);
    std::string line = text.substr(p, e == std::string::npos ? std::string::npos : e - p + 1);
    p = e == std::string::npos ? text.size() : e + 1;
    if (line.rfind("mtllib", 0) != 0 && line.rfind("usemtl", 0) != 0) kept += line;
  }
  cases.push_back({"spot.obj", bytes_of(kept)});
  for (const Case& cs : cases) {
    SCOPED_TRACE(cs.name);
    ASSERT_FALSE(cs.bytes.empty());
    auto original = core::import_memory(cs.bytes, core::FileFormat::kUnknown, {});
    ASSERT_TRUE(original.is_ok()) << original.status().to_string();
    std::string id = upload_and_build(c, cs.bytes);
    ASSERT_FALSE(id.empty());
    check_model(c, id, *original);
    // the same bytes again: already there
    auto again = post_model(c, cs.bytes);
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 200);
    EXPECT_EQ(test::json_of(again)["id"], id);
  }
  auto list = c.Get("/v1/models?page=1&per_page=2");
  ASSERT_TRUE(list && list->status == 200);
  json l = json::parse(list->body);
  EXPECT_EQ(l["total"], cases.size());
  EXPECT_EQ(l["models"].size(), 2u);
  auto page2 = c.Get("/v1/models?page=2&per_page=2");
  EXPECT_EQ(json::parse(page2->body)["models"].size(), cases.size() - 2);
  EXPECT_EQ(json::parse(body_of(c.Get("/v1/models?page=9")))["models"].size(), 0u);
  EXPECT_EQ(status_of(c.Get("/v1/models?per_page=0")), 400);
  // a different build option is a different model
  auto opt = post_model(c, cases[0].bytes, "?base_faces=300");
  ASSERT_TRUE(opt);
  EXPECT_EQ(opt->status, 202);
  EXPECT_NE(test::json_of(opt)["id"], test::json_of(post_model(c, cases[0].bytes))["id"]);
  EXPECT_EQ(status_of(post_model(c, cases[0].bytes, "?base_faces=lots")), 400);
  // placement=endpoint: another model, rebuilt just as exactly, in fewer batch bytes
  auto original = core::import_memory(cases[1].bytes, core::FileFormat::kUnknown, {});
  ASSERT_TRUE(original.is_ok());
  const std::string optimal_id = test::json_of(post_model(c, cases[1].bytes))["id"];
  const std::string endpoint_id = upload_and_build(c, cases[1].bytes, {}, "?placement=endpoint");
  ASSERT_FALSE(endpoint_id.empty());
  EXPECT_NE(endpoint_id, optimal_id);
  check_model(c, endpoint_id, *original);
  auto batch_bytes = [&](const std::string& id) {
    json m = json::parse(body_of(c.Get("/v1/models/" + id + "/manifest.json")));
    size_t n = 0;
    for (const auto& b : m["batches"]) n += b["bytes"].get<size_t>();
    return n;
  };
  EXPECT_LT(batch_bytes(endpoint_id), batch_bytes(optimal_id));
  EXPECT_EQ(status_of(post_model(c, cases[1].bytes, "?placement=middle")), 400);
  EXPECT_EQ(status_of(post_model(c, cases[1].bytes, "?placement=endpoint&paper=1")), 400);
}

TEST(Http, UploadsAreNamedAfterTheirFileName) {
  test::TempDir dir;
  RunningServer srv(options_for(dir));
  auto c = srv.client();
  // ?name= is the upload's file name: its base name without the extension names the model in
  // the list and in info.json; control characters are dropped; without it there is no name
  struct Case {
    std::vector<uint8_t> bytes;
    std::string query, name;
  };
  const std::vector<Case> cases = {{*core::export_glb(test::make_grid(6)), "?name=..%2F..%2FMy%20Chair.glb", "My Chair"},
                                   {*core::export_glb(test::make_grid(7)), "?name=sofa%0A%1B3%FF.glb", "sofa3"},
                                   {*core::export_glb(test::make_grid(8)), "", ""}};
  std::map<std::string, std::string> expected;
  for (const Case& cs : cases) {
    auto r = post_model(c, cs.bytes, cs.query);
    ASSERT_TRUE(r && r->status == 202) << (r ? r->body : "no answer");
    const std::string id = test::json_of(r)["id"];
    ASSERT_EQ(test::wait_built(c, id), 200);
    expected[id] = cs.name;
    json info = json::parse(body_of(c.Get(("/v1/models/" + id + "/info").c_str())));
    EXPECT_EQ(info.value("name", ""), cs.name) << cs.query;
  }
  json list = json::parse(body_of(c.Get("/v1/models")));
  ASSERT_EQ(list["models"].size(), cases.size());
  for (const json& m : list["models"]) {
    const std::string id = m["id"];
    EXPECT_EQ(m.value("name", ""), expected[id]) << id;
    EXPECT_EQ(m.contains("name"), !expected[id].empty()) << id;
  }
}

TEST(Http, BytesThatAreNotUtf8NeverBreakTheJsonOrTheServer) {
  test::TempDir dir;
  RunningServer srv(options_for(dir));
  auto c = srv.client();
  // an OBJ's material and group names are raw bytes: the model builds, and every JSON answer
  // (list, info, manifest) stays valid JSON, with U+FFFD for what is not UTF-8
  const std::string obj = "g part\xff\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl wood\xc3\x28\xfe\nf 1 2 3\nf 2 4 3\n";
  auto r = post_model(c, bytes_of(obj), "?name=chair.obj");
  ASSERT_TRUE(r && r->status == 202) << (r ? r->body : "no answer");
  const std::string id = test::json_of(r)["id"];
  ASSERT_EQ(test::wait_built(c, id), 200);
  for (const std::string& url : std::vector<std::string>{"/v1/models", "/v1/models/" + id, "/v1/models/" + id + "/info"}) {
    auto g = c.Get(url.c_str());
    ASSERT_TRUE(g && g->status == 200) << url;
    EXPECT_FALSE(json::parse(g->body, nullptr, false).is_discarded()) << url;
  }
  const json manifest = json::parse(body_of(c.Get(("/v1/models/" + id).c_str())));
  EXPECT_NE(manifest.dump().find("wood\xef\xbf\xbd"), std::string::npos) << manifest.dump();
  auto lod = c.Get(("/v1/models/" + id + "/lod.glb?ratio=1").c_str());
  ASSERT_TRUE(lod && lod->status == 200) << (lod ? lod->body : "");
  EXPECT_TRUE(core::import_memory(bytes_of(lod->body), core::FileFormat::kGlb, {}).is_ok());
  // a glTF whose JSON is not UTF-8 is refused by the importer: 422 with its message, not a 500
  auto bad = post_model(c, bytes_of("{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [{\"name\": \"\xff\xfe\"}]}"), "?name=x.gltf");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 422) << bad->body;
  EXPECT_FALSE(json::parse(bad->body, nullptr, false).is_discarded()) << bad->body;
  auto health = c.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

TEST(Http, EtagsRangesAndCacheHeaders) {
  test::TempDir dir;
  RunningServer srv(options_for(dir));
  auto c = srv.client();
  std::string id = upload_and_build(c, *core::export_glb(test::make_grid(16)));
  ASSERT_FALSE(id.empty());
  const std::string url = "/v1/models/" + id + "/base";
  auto r = c.Get(url.c_str());
  ASSERT_TRUE(r && r->status == 200);
  std::string etag = r->get_header_value("ETag");
  ASSERT_EQ(etag.size(), 18u) << etag;  // the quoted content hash of the manifest (16 hex characters)
  EXPECT_EQ(etag.front(), '"');
  auto not_modified = c.Get(url.c_str(), {{"If-None-Match", etag}});
  ASSERT_TRUE(not_modified);
  EXPECT_EQ(not_modified->status, 304);
  EXPECT_TRUE(not_modified->body.empty());
  EXPECT_EQ(not_modified->get_header_value("ETag"), etag);
  EXPECT_EQ(status_of(c.Get(url.c_str(), {{"If-None-Match", "\"00000000000000000000000000000000\", " + etag}})), 304);
  EXPECT_EQ(status_of(c.Get(url.c_str(), {{"If-None-Match", "\"00000000000000000000000000000000\""}})), 200);
  // "*" alone matches any current representation; a value with a star in it is just a value
  EXPECT_EQ(status_of(c.Get(url.c_str(), {{"If-None-Match", "*"}})), 304);
  EXPECT_EQ(status_of(c.Get(url.c_str(), {{"If-None-Match", "\"nope*\""}})), 200);
  EXPECT_EQ(status_of(c.Get(url.c_str(), {{"If-None-Match", "\"a\", *"}})), 304);
  // the manifest and lod.glb carry ETags too
  auto m = c.Get(("/v1/models/" + id).c_str());
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id).c_str(), {{"If-None-Match", m->get_header_value("ETag")}})), 304);
  auto lod = c.Get(("/v1/models/" + id + "/lod.glb?level=base").c_str());
  ASSERT_TRUE(lod && lod->status == 200);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/lod.glb?level=base").c_str(), {{"If-None-Match", lod->get_header_value("ETag")}})),
            304);
  // byte ranges
  auto part = c.Get(url.c_str(), {{"Range", "bytes=2-11"}});
  ASSERT_TRUE(part);
  EXPECT_EQ(part->status, 206);
  EXPECT_EQ(part->body, r->body.substr(2, 10));
  EXPECT_EQ(part->get_header_value("Content-Range"), "bytes 2-11/" + std::to_string(r->body.size()));
  auto suffix = c.Get(url.c_str(), {{"Range", "bytes=-4"}});
  ASSERT_TRUE(suffix && suffix->status == 206);
  EXPECT_EQ(suffix->body, r->body.substr(r->body.size() - 4));
  const std::string size = std::to_string(r->body.size());
  // a range past the end is cut to the end (and says so)
  auto beyond = c.Get(url.c_str(), {{"Range", "bytes=5-99999999"}});
  ASSERT_TRUE(beyond && beyond->status == 206);
  EXPECT_EQ(beyond->body, r->body.substr(5));
  EXPECT_EQ(beyond->get_header_value("Content-Range"), "bytes 5-" + std::to_string(r->body.size() - 1) + "/" + size);
  auto open_end = c.Get(url.c_str(), {{"Range", "bytes=7-"}});
  ASSERT_TRUE(open_end && open_end->status == 206);
  EXPECT_EQ(open_end->body, r->body.substr(7));
  auto longer = c.Get(url.c_str(), {{"Range", "bytes=-99999999"}});  // a suffix longer than the file: all of it
  ASSERT_TRUE(longer && longer->status == 206);
  EXPECT_EQ(longer->body, r->body);
  // nothing to send: 416 with the size, a JSON error, not cached
  for (const char* bad : {"bytes=-0", "bytes=99999999-"}) {
    auto none = c.Get(url.c_str(), {{"Range", bad}});
    ASSERT_TRUE(none) << bad;
    EXPECT_EQ(none->status, 416) << bad;
    EXPECT_EQ(none->get_header_value("Content-Range"), "bytes */" + size) << bad;
    EXPECT_EQ(none->get_header_value("Cache-Control"), "no-store") << bad;
    EXPECT_EQ(error_code(none), "range_not_satisfiable") << bad;
  }
  // several ranges: the whole body (a header httplib cannot parse, "items=0-3" or "bytes=5-2",
  // it answers 416 itself before any route)
  for (const char* whole : {"bytes=0-1,4-5", "bytes=0-1, 3-"}) {
    auto all = c.Get(url.c_str(), {{"Range", whole}});
    ASSERT_TRUE(all) << whole;
    EXPECT_EQ(all->status, 200) << whole;
    EXPECT_TRUE(all->body == r->body) << whole;
  }
  // status documents are not cached; health, metrics, openapi answer
  auto health = c.Get("/healthz");
  ASSERT_TRUE(health && health->status == 200);
  EXPECT_EQ(json::parse(health->body)["status"], "ok");
  auto metrics = c.Get("/metrics");
  ASSERT_TRUE(metrics && metrics->status == 200);
  EXPECT_NE(metrics->body.find("veneer_http_requests_total{route=\"model_base\",status=\"304\"}"), std::string::npos)
      << metrics->body;
  EXPECT_NE(metrics->body.find("veneer_http_request_duration_seconds_bucket{route=\"model_base\",le=\"+Inf\"}"),
            std::string::npos);
  EXPECT_NE(metrics->body.find("veneer_builds_completed_total 1"), std::string::npos);
  EXPECT_NE(metrics->body.find("veneer_store_bytes "), std::string::npos);
  EXPECT_NE(metrics->body.find("veneer_http_response_bytes_total "), std::string::npos);
  auto api = c.Get("/v1/openapi.json");
  ASSERT_TRUE(api && api->status == 200);
  json doc = json::parse(api->body);
  EXPECT_EQ(doc["openapi"], "3.0.3");
  EXPECT_TRUE(doc["paths"].contains("/v1/models/{id}/lod.glb"));
}

// The model id names the model's bytes and build options, not the code that built it: a model
// deleted and built again by a newer Veneer keeps its URLs with other bytes. So only a URL
// naming the file's content hash (the manifest's `hash`, as `?h=`) is immutable, and once the
// file has other bytes that URL is a 404: a cache can never mix the files of two builds.
TEST(Http, AUrlIsImmutableOnlyWhileItNamesTheFilesHash) {
  test::TempDir dir;
  RunningServer srv(options_for(dir));
  auto c = srv.client();
  std::string id = upload_and_build(c, *core::export_glb(test::make_grid(16)));
  ASSERT_FALSE(id.empty());
  const std::string model = "/v1/models/" + id;
  const std::string immutable = "public, max-age=31536000, immutable";
  auto m = c.Get(model.c_str());
  ASSERT_TRUE(m && m->status == 200);
  EXPECT_EQ(m->get_header_value("Cache-Control"), "no-cache");  // the manifest is revalidated
  EXPECT_FALSE(m->get_header_value("ETag").empty());
  EXPECT_EQ(status_of(c.Get(model.c_str(), {{"If-None-Match", m->get_header_value("ETag")}})), 304);
  json manifest = json::parse(m->body);
  struct File {
    std::string url, hash;
    size_t bytes;
  };
  std::vector<File> files = {{manifest["base"]["url"], manifest["base"]["hash"], manifest["base"]["bytes"]}};
  for (const json& b : manifest["batches"]) files.push_back({b["url"], b["hash"], b["bytes"]});
  for (const json& im : manifest["gltf"]["images"]) files.push_back({im["uri"], im["hash"], im["bytes"]});
  ASSERT_GE(files.size(), 3u);
  EXPECT_GE(manifest["gltf"]["images"].size(), 1u);
  for (const File& f : files) {
    auto hashed = c.Get((model + "/" + f.url + "?h=" + f.hash).c_str());
    ASSERT_TRUE(hashed) << f.url;
    ASSERT_EQ(hashed->status, 200) << f.url << " " << hashed->body;
    EXPECT_EQ(hashed->body.size(), f.bytes) << f.url;
    EXPECT_EQ(proto::content_hash(hashed->body.data(), hashed->body.size()), f.hash) << f.url;
    EXPECT_EQ(hashed->get_header_value("Cache-Control"), immutable) << f.url;
    EXPECT_EQ(hashed->get_header_value("ETag"), "\"" + f.hash + "\"") << f.url;
    auto again = c.Get((model + "/" + f.url + "?h=" + f.hash).c_str(), {{"If-None-Match", "\"" + f.hash + "\""}});
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 304) << f.url;
    EXPECT_EQ(again->get_header_value("Cache-Control"), immutable) << f.url;
    auto plain = c.Get((model + "/" + f.url).c_str());
    ASSERT_TRUE(plain && plain->status == 200) << f.url;
    EXPECT_EQ(plain->get_header_value("Cache-Control"), "no-cache") << f.url;
    EXPECT_TRUE(plain->body == hashed->body) << f.url;
  }
  // a hash that is not the file's: 404, not stored by caches; not a hash at all: 400
  auto other = c.Get((model + "/base?h=0123456789abcdef").c_str());
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 404);
  EXPECT_EQ(error_code(other), "not_found");
  EXPECT_EQ(other->get_header_value("Cache-Control"), "no-store");
  EXPECT_NE(other->body.find("fetch the manifest again"), std::string::npos) << other->body;
  for (const char* bad : {"XYZ", "0123456789ABCDEF", "0123456789abcde", "", "0123456789abcdef0"}) {
    auto r = c.Get((model + "/base?h=" + bad).c_str());
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 400) << bad;
  }
  // what depends on the builder and has no hash to name is revalidated
  auto info = c.Get((model + "/info").c_str());
  ASSERT_TRUE(info && info->status == 200);
  EXPECT_EQ(info->get_header_value("Cache-Control"), "no-cache");
  auto lod = c.Get((model + "/lod.glb?level=base").c_str());
  ASSERT_TRUE(lod && lod->status == 200);
  EXPECT_EQ(lod->get_header_value("Cache-Control"), "no-cache");
  auto cached_lod = c.Get((model + "/lod.glb?level=base").c_str());  // from the store's copy: the same ETag
  ASSERT_TRUE(cached_lod && cached_lod->status == 200);
  EXPECT_EQ(cached_lod->get_header_value("ETag"), lod->get_header_value("ETag"));
  auto stream = c.Get((model + "/stream").c_str());
  ASSERT_TRUE(stream && stream->status == 200);
  EXPECT_EQ(stream->get_header_value("Cache-Control"), "no-cache");

  // a newer build writes other bytes under the same id: the old hash no longer answers
  const std::string batch0 = dir.path + "/store/models/" + id + "/batch-00000.vns";  // Store::path
  ASSERT_TRUE(fs::exists(batch0));
  std::string rebuilt = files[1].url == "batches/0" ? c.Get((model + "/batches/1").c_str())->body : "";
  ASSERT_FALSE(rebuilt.empty());
  rebuilt += "x";  // other bytes, other size
  std::ofstream(batch0, std::ios::binary | std::ios::trunc) << rebuilt;
  auto stale = c.Get((model + "/" + files[1].url + "?h=" + files[1].hash).c_str());
  ASSERT_TRUE(stale);
  EXPECT_EQ(stale->status, 404) << "a cache would keep the old build's hash for the new bytes";
  auto fresh = c.Get((model + "/batches/0").c_str());
  ASSERT_TRUE(fresh && fresh->status == 200);
  EXPECT_TRUE(fresh->body == rebuilt);
  const std::string new_hash = proto::content_hash(rebuilt.data(), rebuilt.size());
  EXPECT_EQ(fresh->get_header_value("ETag"), "\"" + new_hash + "\"");
  auto by_new = c.Get((model + "/batches/0?h=" + new_hash).c_str());
  ASSERT_TRUE(by_new && by_new->status == 200);
  EXPECT_EQ(by_new->get_header_value("Cache-Control"), immutable);
}

// A chunked upload says no length, and httplib would read it whole, past --max-upload: it is
// refused (411) before its body is read, as is an upload without the token (401); a body with
// a Content-Length over the limit gets 413 as before.
TEST(Http, ChunkedAndUnauthorizedUploadsAreRefusedBeforeTheirBody) {
  test::TempDir dir;
  auto o = options_for(dir);
  o.token = "s3cret-token";
  o.max_upload = 2 << 20;
  RunningServer srv(o);
  auto c = srv.client();
  const httplib::Headers auth = {{"Authorization", "Bearer s3cret-token"}};
  const std::string big(3 << 20, 'v');
  size_t sent = 0;
  auto chunked = [&](const httplib::Headers& h) {
    sent = 0;
    return c.Post("/v1/models", h, [&](size_t, httplib::DataSink& sink) {
      const size_t n = std::min<size_t>(64 << 10, big.size() - sent);
      if (n) sink.write(big.data() + sent, n), sent += n;
      if (sent == big.size()) sink.done();
      return true;
    }, "application/octet-stream");
  };
  for (const httplib::Headers& h : {auth, httplib::Headers{}}) {
    auto r = chunked(h);
    if (r) {  // the server may close the connection before the client has sent it all
      EXPECT_EQ(r->status, 411);
      EXPECT_EQ(error_code(r), "length_required");
    }
  }
  // PUT and PATCH have no route: answered at once, not after the read timeout
  const auto t0 = std::chrono::steady_clock::now();
  for (const char* method : {"PUT", "PATCH"}) {
    httplib::Request rq;
    rq.method = method;
    rq.path = "/v1/models";
    auto r = c.send(rq);
    ASSERT_TRUE(r) << method;
    EXPECT_EQ(r->status, 405) << method;
    EXPECT_EQ(error_code(r), "method_not_allowed") << method;
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 4.0);
  auto over = post_model(c, bytes_of(big), "", auth);
  ASSERT_TRUE(over);
  EXPECT_EQ(over->status, 413);
  auto anonymous = post_model(c, bytes_of(std::string(900 << 10, 'v')));  // small: read, then answered
  ASSERT_TRUE(anonymous);
  EXPECT_EQ(anonymous->status, 401);
  EXPECT_EQ(error_code(anonymous), "unauthorized");
  auto large = post_model(c, bytes_of(std::string(1536 << 10, 'v')));  // refused before its body
  if (large) {
    EXPECT_EQ(large->status, 401);
  }
  EXPECT_EQ(json::parse(body_of(c.Get("/v1/models")))["total"], 0);
  // an upload with its length and the token still works
  EXPECT_FALSE(upload_and_build(c, *core::export_glb(test::make_grid(8)), auth).empty());
}

TEST(Http, WritesNeedTheTokenReadsDoNot) {
  test::TempDir dir;
  std::ofstream(dir.path + "/token") << "s3cret-token\n";
  auto o = options_for(dir);
  auto token = server::read_token_file(dir.path + "/token");
  ASSERT_TRUE(token.is_ok());
  o.token = *token;
  RunningServer srv(o);
  auto c = srv.client();
  auto body = *core::export_glb(test::make_grid(12));
  auto none = post_model(c, body);
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(error_code(none), "unauthorized");
  EXPECT_FALSE(none->get_header_value("WWW-Authenticate").empty());
  auto wrong = post_model(c, body, "", {{"Authorization", "Bearer s3cret-tokem"}});
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 403);
  EXPECT_EQ(error_code(wrong), "forbidden");
  EXPECT_EQ(status_of(post_model(c, body, "", {{"Authorization", "Bearer s3cret"}})), 403);
  EXPECT_EQ(status_of(post_model(c, body, "", {{"Authorization", "Basic czNjcmV0LXRva2Vu"}})), 401);
  const httplib::Headers auth = {{"Authorization", "Bearer s3cret-token"}};
  std::string id = upload_and_build(c, body, auth);
  ASSERT_FALSE(id.empty());
  // reads need nothing
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id).c_str())), 200);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/base").c_str())), 200);
  EXPECT_EQ(status_of(c.Get("/v1/models")), 200);
  // deletes do
  EXPECT_EQ(status_of(c.Delete(("/v1/models/" + id).c_str())), 401);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id).c_str())), 200);
  EXPECT_EQ(status_of(c.Delete(("/v1/models/" + id).c_str(), auth)), 204);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id).c_str())), 404);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + id + "/base").c_str())), 404);
  EXPECT_EQ(status_of(c.Delete(("/v1/models/" + id).c_str(), auth)), 404);
}

TEST(Http, EveryErrorHasItsStatusAndCode) {
  test::TempDir dir;
  auto o = options_for(dir);
  o.max_upload = 64 * 1024;
  RunningServer srv(o);
  auto c = srv.client();
  // 413: larger than --max-upload
  std::vector<uint8_t> big(100 * 1024, 'v');
  auto too_big = post_model(c, big);
  ASSERT_TRUE(too_big);
  EXPECT_EQ(too_big->status, 413);
  EXPECT_EQ(error_code(too_big), "too_large");
  // 415: not a model at all
  auto garbage = post_model(c, bytes_of(std::string("\x89PNG\r\n\x1a\n not a model", 20)));
  ASSERT_TRUE(garbage);
  EXPECT_EQ(garbage->status, 415) << garbage->body;
  EXPECT_EQ(error_code(garbage), "unsupported_format");
  EXPECT_EQ(status_of(post_model(c, {})), 400);
  // curl --data-binary sends form encoding: the body is still the file, never parameters
  auto form = c.Post("/v1/models", "hello", "application/x-www-form-urlencoded");
  ASSERT_TRUE(form);
  EXPECT_EQ(form->status, 415) << form->body;
  auto big_form = c.Post("/v1/models", std::string(20000, 'v'), "application/x-www-form-urlencoded");
  ASSERT_TRUE(big_form);
  EXPECT_EQ(big_form->status, 413);
  EXPECT_NE(big_form->body.find("application/octet-stream"), std::string::npos) << big_form->body;
  // 422: a GLB-shaped file the importer refuses, with its message
  std::vector<uint8_t> bin;
  json doc = cube_gltf(bin);
  int pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
  float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<uint8_t> nan_bin = bin;
  std::memcpy(nan_bin.data() + offset_of(doc, pos) + 4, &nan, 4);
  json nan_doc = doc;
  nan_doc["accessors"][pos].erase("min");
  nan_doc["accessors"][pos].erase("max");
  auto nan_r = post_model(c, gltf_bytes(nan_doc, nan_bin));
  ASSERT_TRUE(nan_r);
  EXPECT_EQ(nan_r->status, 422) << nan_r->body;
  EXPECT_EQ(error_code(nan_r), "invalid_input");
  EXPECT_NE(test::json_of(nan_r)["message"].get<std::string>().find("NaN"), std::string::npos) << nan_r->body;
  json empty = doc;
  int idx = empty["meshes"][0]["primitives"][0]["indices"];
  empty["accessors"][idx]["count"] = 0;
  empty["meshes"][0]["primitives"] = json::array({empty["meshes"][0]["primitives"][0]});
  auto empty_r = post_model(c, gltf_bytes(empty, bin));
  ASSERT_TRUE(empty_r);
  EXPECT_EQ(empty_r->status, 422) << empty_r->body;
  EXPECT_NE(empty_r->body.find("no triangles"), std::string::npos);
  std::vector<uint8_t> cut = *core::export_glb(test::make_cube());
  cut.resize(40);
  auto truncated = post_model(c, cut);
  ASSERT_TRUE(truncated);
  EXPECT_EQ(truncated->status, 422) << truncated->body;
  EXPECT_EQ(error_code(truncated), "corrupt");
  // an upload that names a file on the server is refused, not read
  json external = doc;
  external["buffers"][0]["uri"] = "../../../../etc/passwd";
  auto ext = post_model(c, gltf_bytes(external, bin));
  ASSERT_TRUE(ext);
  EXPECT_EQ(ext->status, 422);
  EXPECT_EQ(error_code(ext), "forbidden");
  // nothing of the refused uploads reached the store
  EXPECT_TRUE(fs::is_empty(o.store + "/models"));
  // 404s are JSON too
  auto unknown = c.Get("/v1/nothing-here");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  EXPECT_EQ(error_code(unknown), "not_found");
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + std::string(32, '0')).c_str())), 404);
  EXPECT_EQ(status_of(c.Get(("/v1/models/" + std::string(32, '0') + "/lod.glb?faces=10").c_str())), 404);
}

TEST(Http, PathTraversalNeverReadsAFile) {
  test::TempDir dir;
  auto o = options_for(dir);
  fs::create_directories(dir.path + "/web/js");
  std::ofstream(dir.path + "/web/index.html") << "<!doctype html><title>viewer</title>";
  std::ofstream(dir.path + "/web/js/app.mjs") << "export const x = 1;";
  std::ofstream(dir.path + "/secret.txt") << "TOP-SECRET";
  o.web_dir = dir.path + "/web";
  RunningServer srv(o);
  auto c = srv.client();
  std::string id = upload_and_build(c, *core::export_glb(test::make_grid(10)));
  ASSERT_FALSE(id.empty());
  std::ofstream(o.store + "/secret.txt") << "TOP-SECRET";
  std::ofstream(o.store + "/models/" + id + "/textures-secret") << "TOP-SECRET";
  const std::string m = "/v1/models/" + id;
  const std::vector<std::string> paths = {std::string("/v1/models/..%2F..%2Fsecret.txt"), std::string("/v1/models/../../secret.txt/base"),
        std::string("/v1/models/%2e%2e/base"), std::string("/v1/models/") + std::string(32, 'A') + "/base",
        m + "/textures/..%2F..%2F..%2Fsecret.txt", m + "/textures/..", m + "/textures/%2e%2e", m + "/textures/.tmp-x",
        m + "/textures/..%2Fmanifest.json", m + "/textures/" + "%2F..%2Ftextures-secret", m + "/batches/-1",
        m + "/batches/99999999999999999999", "/web/../secret.txt", "/web/..%2Fsecret.txt", "/web/%2e%2e/secret.txt",
        "/web/js/../../secret.txt", "/web/.hidden"};
  for (const std::string& path : paths) {
    auto r = c.Get(path.c_str());
    ASSERT_TRUE(r) << path;
    EXPECT_TRUE(r->status == 400 || r->status == 404) << path << " -> " << r->status;
    EXPECT_EQ(r->body.find("TOP-SECRET"), std::string::npos) << path;
    EXPECT_EQ(r->body.find("\"format\""), std::string::npos) << path << ": served the manifest";
  }
  // the viewer itself is served with its types
  auto index = c.Get("/");
  ASSERT_TRUE(index && index->status == 200);
  EXPECT_EQ(index->get_header_value("Content-Type"), "text/html; charset=utf-8");
  auto mjs = c.Get("/web/js/app.mjs");
  ASSERT_TRUE(mjs && mjs->status == 200);
  EXPECT_EQ(mjs->get_header_value("Content-Type"), "text/javascript");
  EXPECT_EQ(status_of(c.Get("/web/missing.js")), 404);
}

TEST(Http, CorsForConfiguredOriginsOnly) {
  test::TempDir dir;
  auto o = options_for(dir);
  o.cors = {"https://shop.example"};
  RunningServer srv(o);
  auto c = srv.client();
  auto ok = c.Get("/healthz", {{"Origin", "https://shop.example"}});
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->get_header_value("Access-Control-Allow-Origin"), "https://shop.example");
  auto other = c.Get("/healthz", {{"Origin", "https://evil.example"}});
  ASSERT_TRUE(other);
  EXPECT_FALSE(other->has_header("Access-Control-Allow-Origin"));
  auto pre = c.Options("/v1/models", {{"Origin", "https://shop.example"}, {"Access-Control-Request-Method", "POST"}});
  ASSERT_TRUE(pre);
  EXPECT_EQ(pre->status, 204);
  EXPECT_NE(pre->get_header_value("Access-Control-Allow-Methods").find("POST"), std::string::npos);
  EXPECT_NE(pre->get_header_value("Access-Control-Allow-Headers").find("Authorization"), std::string::npos);
  // errors carry the header too, so the browser can read the JSON
  auto err = c.Get("/v1/models/zzz", {{"Origin", "https://shop.example"}});
  ASSERT_TRUE(err);
  EXPECT_EQ(err->status, 400);
  EXPECT_EQ(err->get_header_value("Access-Control-Allow-Origin"), "https://shop.example");
}

// Runs `n` requests at once, each from a client of its own: each one's status (-1: no answer),
// body and the value of `header`.
struct Answer {
  int status = -1;
  std::string body, header;
};
std::vector<Answer> at_once(RunningServer& srv, size_t n, const std::function<httplib::Result(httplib::Client&, size_t)>& request,
                            const char* header = "") {
  std::vector<Answer> out(n);
  std::vector<std::thread> threads;
  for (size_t i = 0; i < n; ++i)
    threads.emplace_back([&, i] {
      auto c = srv.client();
      auto r = request(c, i);
      if (!r) return;
      out[i].status = r->status;
      out[i].body = r->body;
      if (*header) out[i].header = r->get_header_value(header);
    });
  for (auto& t : threads) t.join();
  return out;
}

// The same new model uploaded by many clients at once: every one gets 202 or 200 and one id.
// A build that started while another request was still writing its copy of the source removed
// that request's temporary file, and the request failed with a 500 (io_error).
TEST(Http, ConcurrentUploadsOfTheSameModelAllSucceed) {
  test::TempDir dir;
  RunningServer srv(options_for(dir));
  std::string obj;  // a 300 x 300 grid as OBJ text, about 7 MB
  const int n = 300;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) obj += "v " + std::to_string(x) + " " + std::to_string(y) + " " + std::to_string((x * y) % 7) + "\n";
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int a = y * (n + 1) + x + 1, b = a + 1, c = a + n + 1, d = c + 1;
      obj += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(d) + "\nf " + std::to_string(a) + " " +
             std::to_string(d) + " " + std::to_string(c) + "\n";
    }
  const std::vector<uint8_t> body = bytes_of(obj);
  const std::vector<Answer> answers = at_once(srv, 12, [&](httplib::Client& c, size_t) { return post_model(c, body, "?name=grid.obj"); });
  std::string id;
  for (size_t i = 0; i < answers.size(); ++i) {
    EXPECT_TRUE(answers[i].status == 202 || answers[i].status == 200) << "request " << i << ": " << answers[i].status;
    json j = json::parse(answers[i].body, nullptr, false);
    const std::string got = j.is_object() ? j.value("id", "") : "";
    if (i == 0) id = got;
    EXPECT_EQ(got, id);
  }
  auto c = srv.client();
  EXPECT_EQ(test::wait_built(c, id), 200);
}

// Heavy requests (an upload's check, a level's first GLB) take at most ServiceOptions::
// heavy_requests places at once: a place is held until left, and a request that finds none in
// time gets 503 + Retry-After instead of a thread and memory.
TEST(Http, HeavyRequestsWaitForAPlaceOrGet503) {
  server::Gate g;
  g.set_limit(1);
  ASSERT_TRUE(g.enter(0));
  EXPECT_FALSE(g.enter(0.05));  // full: times out
  std::thread later([&] { std::this_thread::sleep_for(std::chrono::milliseconds(50)); g.leave(); });
  EXPECT_TRUE(g.enter(5));  // the place comes free while it waits
  later.join();
  EXPECT_EQ(g.used(), 1u);
  g.leave();

  test::TempDir dir;
  auto o = options_for(dir);
  o.heavy_requests = 1;
  o.heavy_wait_seconds = 0;
  RunningServer srv(o);
  auto c = srv.client();
  std::string id = upload_and_build(c, *core::export_glb(test::make_grid(160)));
  ASSERT_FALSE(id.empty());
  int health = 0;
  std::thread probe([&] {  // answers while they run
    auto ch = srv.client();
    auto h = ch.Get("/healthz");
    health = h ? h->status : -1;
  });
  const std::vector<Answer> answers = at_once(srv, 6, [&](httplib::Client& ci, size_t i) {
    return ci.Get(("/v1/models/" + id + "/lod.glb?faces=" + std::to_string(20000 + 1000 * i)).c_str());
  }, "Retry-After");
  probe.join();
  EXPECT_EQ(health, 200);
  size_t served = 0;
  for (size_t i = 0; i < answers.size(); ++i) {
    EXPECT_TRUE(answers[i].status == 200 || (answers[i].status == 503 && answers[i].header == "5")) << i << ": " << answers[i].status;
    served += answers[i].status == 200;
  }
  EXPECT_GE(served, 1u);
}

TEST(Http, FullQueueAnswers503WithRetryAfter) {
  test::TempDir dir;
  auto o = options_for(dir);
  o.queue_capacity = 0;
  RunningServer srv(o);
  auto c = srv.client();
  auto r = post_model(c, *core::export_glb(test::make_grid(10)));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  EXPECT_EQ(error_code(r), "queue_full");
  EXPECT_FALSE(r->get_header_value("Retry-After").empty());
  EXPECT_TRUE(fs::is_empty(o.store + "/models"));
}

// A kill -9 mid-build leaves a source without a manifest and stray temporaries; the next start
// cleans up and builds the model again.
TEST(Http, RestartAfterACrashRebuildsTheModel) {
  test::TempDir dir;
  auto o = options_for(dir);
  std::vector<uint8_t> body = *core::export_glb(test::make_grid(14));
  std::string id;
  {
    RunningServer srv(o);
    auto c = srv.client();
    id = upload_and_build(c, body);
    ASSERT_FALSE(id.empty());
  }
  const std::string md = o.store + "/models/" + id;
  ASSERT_TRUE(fs::exists(md + "/manifest.json"));
  std::string manifest_before;
  {
    std::ifstream f(md + "/manifest.json");
    manifest_before.assign(std::istreambuf_iterator<char>(f), {});
  }
  // what the crash left: no manifest, a half-written batch, a running status
  fs::remove(md + "/manifest.json");
  fs::remove(md + "/info.json");
  std::ofstream(md + "/.tmp-deadbeef") << "half a batch";
  std::ofstream(md + "/batch-00000.vns") << "truncated";
  std::ofstream(md + "/status.json") << R"({"state":"running","progress":0.4,"options":"v1;base=0;paper=0;batch=32768","format":"glb"})";
  {
    RunningServer srv(o);
    auto c = srv.client();
    EXPECT_FALSE(fs::exists(md + "/.tmp-deadbeef"));
    EXPECT_EQ(test::wait_built(c, id), 200);
    std::ifstream f(md + "/manifest.json");
    std::string after((std::istreambuf_iterator<char>(f)), {});
    EXPECT_EQ(json::parse(after), json::parse(manifest_before)) << "a rebuild is deterministic";
    // the build removes its status file right after the manifest makes the model visible
    for (int i = 0; i < 100 && fs::exists(md + "/status.json"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_FALSE(fs::exists(md + "/status.json"));
    auto original = core::import_memory(body, core::FileFormat::kGlb, {});
    check_model(c, id, *original);
  }
}

// The real thing: `veneer build` killed with SIGKILL while it builds, then a server on the same
// store: the store is consistent (no temporaries, no half model visible) and the model is
// rebuilt to completion.
TEST(Http, KillDashNineDuringABuildThenRestart) {
  test::TempDir dir;
  auto o = options_for(dir);
  const std::string model = dir.path + "/big.glb";
  {
    auto glb = core::export_glb(test::make_grid(160));  // 51200 triangles: long enough to interrupt
    ASSERT_TRUE(glb.is_ok());
    std::ofstream(model, std::ios::binary).write(reinterpret_cast<const char*>(glb->data()), std::streamsize(glb->size()));
  }
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    int devnull = ::open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    dup2(devnull, 2);
    execl(VENEER_CLI, VENEER_CLI, "build", model.c_str(), "--store", o.store.c_str(), "-j", "1", (char*)nullptr);
    _exit(127);
  }
  // wait (bounded) until the build runs, then kill it
  bool saw_running = false;
  auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(o.store + "/models", ec)) {
      std::ifstream st(e.path() / "status.json");
      std::string text((std::istreambuf_iterator<char>(st)), {});
      if (text.find("running") != std::string::npos) saw_running = true;
    }
    if (saw_running) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ::kill(pid, SIGKILL);
  int wstatus = 0;
  ::waitpid(pid, &wstatus, 0);
  EXPECT_TRUE(saw_running) << "the build never reported running";
  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(o.store + "/models")) ids.push_back(e.path().filename().string());
  ASSERT_EQ(ids.size(), 1u);
  const bool finished_anyway = fs::exists(o.store + "/models/" + ids[0] + "/manifest.json");
  std::printf("kill -9 landed %s the build finished\n", finished_anyway ? "after" : "before");
  // the killed build's temporaries (the resumed build may write new ones at once, so compare
  // against the ones left by the crash)
  std::vector<fs::path> leftovers;
  for (const auto& e : fs::recursive_directory_iterator(o.store))
    if (e.path().filename().string().rfind(".tmp-", 0) == 0) leftovers.push_back(e.path());
  RunningServer srv(o);
  auto c = srv.client();
  for (const auto& p : leftovers) EXPECT_FALSE(fs::exists(p)) << "left over after restart: " << p;
  if (!finished_anyway) {
    EXPECT_EQ(srv.service->store().recovered(), ids);
  }
  EXPECT_EQ(test::wait_built(c, ids[0]), 200);
  auto lod = c.Get(("/v1/models/" + ids[0] + "/lod.glb?level=full").c_str());
  ASSERT_TRUE(lod && lod->status == 200);
  auto imported = core::import_memory(bytes_of(lod->body), core::FileFormat::kGlb, {});
  ASSERT_TRUE(imported.is_ok());
  EXPECT_EQ(imported->mesh.triangle_count(), 51200u);
}

}  // namespace
}  // namespace veneer

namespace veneer {
namespace {

std::vector<uint8_t> read_all(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

TEST(Http, ZipUploadsBuildAndZipTricksAreRefused) {
  test::TempDir dir;
  RunningServer srv(options_for(dir));
  auto c = srv.client();
  // an artist's zip: the glTF, its .bin and textures under a folder
  std::vector<std::pair<std::string, std::vector<uint8_t>>> entries;
  const std::string model_dir = test::data_dir() + "/models/painted_wooden_stool";
  for (const auto& e : fs::recursive_directory_iterator(model_dir))
    if (e.is_regular_file()) entries.push_back({"stool/" + fs::relative(e.path(), model_dir).generic_string(), read_all(e.path())});
  std::string id = upload_and_build(c, test::make_zip(entries));
  ASSERT_FALSE(id.empty());
  auto m = c.Get(("/v1/models/" + id).c_str());
  ASSERT_TRUE(m && m->status == 200);
  json manifest = json::parse(m->body);
  EXPECT_EQ(manifest["full"]["faces"], 676);
  EXPECT_GE(manifest["gltf"]["images"].size(), 1u);
  // path traversal inside the archive, and a bomb: a 4xx with the importer's code, nothing stored
  auto traversal = post_model(c, test::make_zip({{"m.gltf", bytes_of("{}")}, {"../../etc/passwd", bytes_of("x")}}));
  ASSERT_TRUE(traversal);
  std::string bad_id = test::json_of(traversal).value("id", "");
  int status = bad_id.empty() ? traversal->status : test::wait_built(c, bad_id);
  EXPECT_GE(status, 400);
  EXPECT_LT(status, 500);
  auto list = c.Get("/v1/models");
  ASSERT_TRUE(list && list->status == 200);
  EXPECT_EQ(json::parse(list->body)["total"], 1) << "a refused upload must not become a model";
}

}  // namespace
}  // namespace veneer
