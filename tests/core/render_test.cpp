// Tests of the CPU rasterizer and the RMS-of-luminance evaluation (core/render/).
//
// The scene is built in code: a textured, vertex-coloured UV sphere (a generated PNG with a
// checker and gradients) and two coplanar, overlapping, double-sided quads of different
// materials in front of it, so that depth ties between parts are exercised.
//
// Golden file: tests/data/golden/render-tiny-v1.png is the unlit render stacked over the lit
// render of the scene at 64x48 (so 64x96). Regenerate with VENEER_UPDATE_GOLDEN=1 after an
// intended change of the renderer's output, look at the file, and bump the version in the name
// if earlier results are no longer comparable.
#include <gtest/gtest.h>

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "core/asset.h"
#include "core/io/import.h"
#include "core/render/eval.h"
#include "core/render/raster.h"

namespace veneer::core {
namespace {

constexpr double kPi = 3.14159265358979323846;

void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  const auto* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}

std::vector<uint8_t> encode_png(int w, int h, const std::vector<uint8_t>& rgba) {
  std::vector<uint8_t> bytes;
  stbi_write_png_to_func(append_bytes, &bytes, w, h, 4, rgba.data(), 4 * w);
  return bytes;
}

// 128x128: 8x8 checker of bright and dark cells, red growing to the right, green downward
std::vector<uint8_t> pattern_png() {
  const int n = 128;
  std::vector<uint8_t> rgba(size_t(4) * n * n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      uint8_t* p = &rgba[4 * (size_t(y) * n + x)];
      bool dark = ((x / 16) + (y / 16)) % 2 == 1;
      p[0] = uint8_t(2 * x);
      p[1] = uint8_t(2 * y);
      p[2] = dark ? 40 : 230;
      p[3] = 255;
    }
  return encode_png(n, n, rgba);
}

uint32_t add_position(Mesh& m, Vec3 p) {
  m.positions.push_back(p);
  return uint32_t(m.positions.size() - 1);
}

uint32_t add_wedge(Mesh& m, uint32_t pos, Vec2 uv, Vec3 n, Vec4 c) {
  m.wedge_position.push_back(pos);
  m.uv[0].push_back(uv);
  m.normal.push_back(n);
  m.color.push_back(c);
  return uint32_t(m.wedge_position.size() - 1);
}

void add_triangle(Mesh& m, uint32_t a, uint32_t b, uint32_t c, uint32_t material, uint32_t part) {
  m.triangles.push_back({a, b, c});
  m.triangle_material.push_back(material);
  m.triangle_part.push_back(part);
}

// the sphere (rings x segments quads, material 0) plus the two decal quads (materials 1 and 2)
Asset make_scene(int rings = 24, int segments = 48) {
  Asset a;
  Mesh& m = a.mesh;
  m.uv.resize(1);
  std::vector<uint32_t> pos((rings + 1) * segments);
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j < segments; ++j) {
      if ((i == 0 || i == rings) && j > 0) {
        pos[size_t(i * segments + j)] = pos[size_t(i * segments)];
        continue;
      }
      double th = kPi * i / rings, ph = 2 * kPi * j / segments;
      pos[size_t(i * segments + j)] =
          add_position(m, {float(std::sin(th) * std::cos(ph)), float(std::cos(th)), float(-std::sin(th) * std::sin(ph))});
    }
  std::vector<uint32_t> wedge((rings + 1) * (segments + 1));
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j <= segments; ++j) {
      uint32_t p = pos[size_t(i * segments + (j % segments))];
      const Vec3 x = m.positions[p];
      float shade = 0.6f + 0.4f * x[1];
      wedge[size_t(i * (segments + 1) + j)] =
          add_wedge(m, p, {2.0f * j / segments, float(i) / rings}, x, {1.0f, shade, 1.0f - 0.3f * shade, 1.0f});
    }
  auto w = [&](int i, int j) { return wedge[size_t(i * (segments + 1) + j)]; };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      // counter-clockwise seen from outside: (i, j) (i+1, j) (i+1, j+1) goes that way here
      uint32_t a0 = w(i, j), b0 = w(i + 1, j), c0 = w(i + 1, j + 1), d0 = w(i, j + 1);
      if (i != rings - 1) add_triangle(m, a0, b0, c0, 0, 0);
      if (i != 0) add_triangle(m, a0, c0, d0, 0, 0);
    }
  // two coplanar overlapping quads at z = 1.25, facing +z
  auto quad = [&](float x0, float y0, float x1, float y1, uint32_t material) {
    const float z = 1.25f;
    uint32_t q[4];
    const float xs[4] = {x0, x1, x1, x0}, ys[4] = {y0, y0, y1, y1};
    for (int k = 0; k < 4; ++k)
      q[k] = add_wedge(m, add_position(m, {xs[k], ys[k], z}), {0, 0}, {0, 0, 1}, {1, 1, 1, 1});
    add_triangle(m, q[0], q[1], q[2], material, material);
    add_triangle(m, q[0], q[2], q[3], material, material);
  };
  quad(-0.8f, -0.5f, 0.3f, 0.4f, 1);
  quad(-0.3f, -0.2f, 0.8f, 0.7f, 2);

  a.materials = nlohmann::json::array({
      {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}},
      {{"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.1, 0.1, 1.0}}}}, {"doubleSided", true}},
      {{"pbrMetallicRoughness", {{"baseColorFactor", {0.1, 0.2, 0.9, 1.0}}}}, {"doubleSided", true}},
  });
  a.textures = nlohmann::json::array({{{"source", 0}, {"sampler", 0}}});
  a.samplers = nlohmann::json::array({{{"wrapS", 10497}, {"wrapT", 10497}}});
  Image img;
  img.mime_type = "image/png";
  img.bytes = pattern_png();
  a.images.push_back(img);
  a.parts.resize(3);
  return a;
}

// positions, wedges and triangles permuted, and each triangle's corners rotated, by a fixed seed
Asset shuffled(const Asset& in, uint32_t seed) {
  std::mt19937 rng(seed);
  auto permutation = [&](size_t n) {
    std::vector<uint32_t> p(n);
    for (size_t i = 0; i < n; ++i) p[i] = uint32_t(i);
    for (size_t i = n; i > 1; --i) std::swap(p[i - 1], p[rng() % i]);  // rng() is portable
    return p;
  };
  const Mesh& m = in.mesh;
  Asset out = in;
  Mesh& o = out.mesh;
  std::vector<uint32_t> pp = permutation(m.positions.size());  // new index of old position
  for (size_t i = 0; i < pp.size(); ++i) o.positions[pp[i]] = m.positions[i];
  std::vector<uint32_t> wp = permutation(m.wedge_count());
  for (size_t i = 0; i < wp.size(); ++i) {
    o.wedge_position[wp[i]] = pp[m.wedge_position[i]];
    for (size_t s = 0; s < m.uv.size(); ++s) o.uv[s][wp[i]] = m.uv[s][i];
    if (m.has_normals()) o.normal[wp[i]] = m.normal[i];
    if (m.has_colors()) o.color[wp[i]] = m.color[i];
  }
  std::vector<uint32_t> tp = permutation(m.triangle_count());
  for (size_t t = 0; t < tp.size(); ++t) {
    int r = int(rng() % 3);
    for (int k = 0; k < 3; ++k) o.triangles[tp[t]][size_t(k)] = wp[m.triangles[t][size_t((k + r) % 3)]];
    o.triangle_material[tp[t]] = m.triangle_material[t];
    o.triangle_part[tp[t]] = m.triangle_part[t];
  }
  return out;
}

EvalOptions small_options() {
  EvalOptions opt;
  opt.width = 200;
  opt.height = 150;
  return opt;
}

TEST(RenderTest, IdenticalModelsScoreExactlyZero) {
  Asset a = make_scene();
  Asset b = a;
  Result<EvalReport> r = evaluate(a, b, small_options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(r->views.size(), 20u);  // 10 views x 2 modes
  EXPECT_TRUE(r->warnings.empty());
  for (const ViewScore& v : r->views) {
    EXPECT_EQ(v.rms, 0.0) << "view " << v.view << " " << render_mode_name(v.mode);
    EXPECT_EQ(v.coverage_difference, 0.0);
  }
  for (const ModeSummary& s : r->summary) EXPECT_EQ(s.mean_rms, 0.0);
}

TEST(RenderTest, ShuffledTriangleOrderScoresExactlyZero) {
  // about 4K sphere triangles meeting at shared edges, plus coplanar overlapping quads whose depth
  // ties must not be settled by draw order
  Asset a = make_scene(32, 64);
  for (uint32_t seed : {1u, 2u, 3u}) {
    Asset b = shuffled(a, seed);
    Result<EvalReport> r = evaluate(a, b, small_options());
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    for (const ViewScore& v : r->views) {
      EXPECT_EQ(v.rms, 0.0) << "seed " << seed << " view " << v.view << " " << render_mode_name(v.mode);
      EXPECT_EQ(v.coverage_difference, 0.0);
    }
  }
}

TEST(RenderTest, PerturbedUvsGrowRmsMonotonically) {
  Asset a = make_scene();
  EvalOptions opt = small_options();
  opt.modes = {RenderMode::kUnlit};
  double previous = 0;
  for (float amount : {0.002f, 0.01f, 0.05f}) {
    Asset b = a;
    std::mt19937 rng(7);  // the same directions for every amount
    for (Vec2& uv : b.mesh.uv[0]) {
      double angle = 2 * kPi * double(rng()) / 4294967296.0;
      uv[0] += amount * float(std::cos(angle));
      uv[1] += amount * float(std::sin(angle));
    }
    Result<EvalReport> r = evaluate(a, b, opt);
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    double rms = r->summary[0].mean_rms;
    EXPECT_GT(rms, previous) << "uv noise " << amount;
    EXPECT_EQ(r->summary[0].mean_coverage_difference, 0.0);  // geometry did not move
    previous = rms;
  }
}

TEST(RenderTest, ModelMovedByOneDiagonalChangesSilhouette) {
  Asset a = make_scene();
  Asset b = a;
  const float d = float(bounding_box(a.mesh).diagonal());
  for (Vec3& p : b.mesh.positions) p[0] += d;
  Result<EvalReport> r = evaluate(a, b, small_options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  for (const ModeSummary& s : r->summary) {
    EXPECT_GT(s.mean_coverage_difference, 0.05);
    EXPECT_GT(s.mean_rms, 5.0);
  }
}

// A model's unit is its own: the scene and a moved copy, in units 2^100 times smaller or 2^90
// times larger (exact in floats), score as they do in metres. Past what 32-bit cameras can stand
// back from, eval says so instead of drawing nothing and scoring 0.
TEST(RenderTest, TheScoreDoesNotDependOnTheModelsUnit) {
  Asset a = make_scene();
  Asset b = a;
  const float d = float(bounding_box(a.mesh).diagonal());
  for (Vec3& p : b.mesh.positions) p[0] += 0.1f * d;
  auto scaled = [](Asset x, int e) {
    for (Vec3& p : x.mesh.positions)
      for (float& c : p) c = std::ldexp(c, e);
    return x;
  };
  Result<EvalReport> unit = evaluate(a, b, small_options());
  ASSERT_TRUE(unit.is_ok()) << unit.status().to_string();
  ASSERT_GT(unit->summary[0].mean_rms, 1.0);
  for (int e : {-100, 90}) {
    SCOPED_TRACE(e);
    Result<EvalReport> r = evaluate(scaled(a, e), scaled(b, e), small_options());
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    ASSERT_EQ(r->summary.size(), unit->summary.size());
    for (size_t i = 0; i < r->summary.size(); ++i) {
      EXPECT_NEAR(r->summary[i].mean_rms, unit->summary[i].mean_rms, 1e-3 * unit->summary[i].mean_rms);
      EXPECT_NEAR(r->summary[i].mean_coverage_difference, unit->summary[i].mean_coverage_difference, 1e-4);
    }
  }
  Result<EvalReport> far = evaluate(scaled(a, 126), scaled(b, 126), small_options());
  ASSERT_FALSE(far.is_ok());
  EXPECT_EQ(far.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(far.status().message().find("scale both models down"), std::string::npos) << far.status().message();
}

TEST(RenderTest, UvOriginIsTheTopLeftOfTheImage) {
  // a camera-facing quad with uv (0,0) at its top-left corner and a texture whose top half is
  // red and bottom half blue: the top of the render must be red
  Asset a;
  Mesh& m = a.mesh;
  m.uv.resize(1);
  const Vec3 corner[4] = {{-1, 1, 0}, {1, 1, 0}, {1, -1, 0}, {-1, -1, 0}};
  const Vec2 uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  uint32_t w[4];
  for (int k = 0; k < 4; ++k) {
    m.positions.push_back(corner[k]);
    m.wedge_position.push_back(uint32_t(k));
    m.uv[0].push_back(uv[k]);
    w[k] = uint32_t(k);
  }
  add_triangle(m, w[0], w[3], w[2], 0, 0);  // counter-clockwise seen from +z
  add_triangle(m, w[0], w[2], w[1], 0, 0);
  std::vector<uint8_t> rgba(4 * 8 * 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      uint8_t* p = &rgba[4 * size_t(y * 8 + x)];
      p[0] = y < 4 ? 255 : 0;
      p[1] = 0;
      p[2] = y < 4 ? 0 : 255;
      p[3] = 255;
    }
  a.materials = nlohmann::json::array({{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}});
  a.textures = nlohmann::json::array({{{"source", 0}}});
  Image img;
  img.bytes = encode_png(8, 8, rgba);
  a.images.push_back(img);
  Result<PreparedAsset> p = prepare_asset(a);
  ASSERT_TRUE(p.is_ok()) << p.status().to_string();
  Camera cam;
  cam.eye = {0, 0, 4};
  cam.near_plane = 0.1;
  RenderImage out = render(*p, cam, 64, 64, RenderMode::kUnlit);
  const uint8_t* top = &out.rgba[4 * (20 * 64 + 32)];
  const uint8_t* bottom = &out.rgba[4 * (44 * 64 + 32)];
  EXPECT_GT(top[0], 200);
  EXPECT_LT(top[2], 50);
  EXPECT_LT(bottom[0], 50);
  EXPECT_GT(bottom[2], 200);
}

TEST(RenderTest, FineGridLeavesNoCracksAndBackFacesAreCulled) {
  // 2 x 100^2 triangles covering a camera-facing square: every pixel inside is drawn (shared
  // edges leave no gaps); seen from behind the single-sided grid vanishes
  const int n = 100;
  Asset a;
  Mesh& m = a.mesh;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      m.positions.push_back({-1.0f + 2.0f * x / n, -1.0f + 2.0f * y / n, 0.0f});
      m.wedge_position.push_back(uint32_t(m.positions.size() - 1));
    }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      uint32_t i = uint32_t(y * (n + 1) + x);
      add_triangle(m, i, i + 1, i + n + 2, kNoMaterial, 0);
      add_triangle(m, i, i + n + 2, i + n + 1, kNoMaterial, 0);
    }
  Result<PreparedAsset> p = prepare_asset(a);
  ASSERT_TRUE(p.is_ok()) << p.status().to_string();
  Camera front;
  front.eye = {0.0f, 0.0f, 3.0f};
  front.near_plane = 0.1;
  RenderImage img = render(*p, front, 128, 128, RenderMode::kUnlit);
  // the square spans about +-0.9 of the half-height at distance 3 with a 40 degree fov
  for (int y = 24; y < 104; ++y)
    for (int x = 24; x < 104; ++x) ASSERT_EQ(img.coverage[size_t(y * 128 + x)], 1) << x << "," << y;
  Camera back = front;
  back.eye = {0.0f, 0.0f, -3.0f};
  RenderImage hidden = render(*p, back, 128, 128, RenderMode::kUnlit);
  EXPECT_EQ(std::count(hidden.coverage.begin(), hidden.coverage.end(), 1), 0);
}

TEST(RenderTest, SharedEdgePixelsBelongToExactlyOneTriangle) {
  // a fan of 8 triangles around the point that projects onto the centre of pixel (32, 24) of a
  // 65x49 image, so the edges along the axes run exactly through pixel centres: rendered one
  // triangle at a time, every pixel of the fan is drawn by exactly one of them (top-left rule)
  const int w = 65, h = 49;
  const Vec3 rim[8] = {{1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {-1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}, {0, -1, 0}, {1, -1, 0}};
  Camera cam;
  cam.eye = {0, 0, 3};
  cam.near_plane = 0.1;
  auto one = [](const std::vector<std::array<Vec3, 3>>& tris) {
    Asset a;
    for (const auto& t : tris) {
      uint32_t base = uint32_t(a.mesh.positions.size());
      for (int k = 0; k < 3; ++k) {
        a.mesh.positions.push_back(t[size_t(k)]);
        a.mesh.wedge_position.push_back(base + uint32_t(k));
      }
      add_triangle(a.mesh, base, base + 1, base + 2, kNoMaterial, 0);
    }
    return a;
  };
  std::vector<std::array<Vec3, 3>> fan;
  for (int k = 0; k < 8; ++k) fan.push_back({Vec3{0, 0, 0}, rim[k], rim[(k + 1) % 8]});
  Result<PreparedAsset> whole = prepare_asset(one(fan));
  ASSERT_TRUE(whole.is_ok());
  RenderImage all = render(*whole, cam, w, h, RenderMode::kUnlit);
  std::vector<int> count(size_t(w) * h, 0);
  for (const auto& t : fan) {
    Result<PreparedAsset> p = prepare_asset(one({t}));
    ASSERT_TRUE(p.is_ok());
    RenderImage img = render(*p, cam, w, h, RenderMode::kUnlit);
    for (size_t i = 0; i < count.size(); ++i) count[i] += img.coverage[i];
  }
  ASSERT_EQ(count[size_t(24 * w + 32)], 1);  // the centre vertex itself
  for (size_t i = 0; i < count.size(); ++i) {
    ASSERT_LE(count[i], 1) << "pixel " << i % w << "," << i / w << " drawn twice";
    ASSERT_EQ(count[i], int(all.coverage[i])) << "pixel " << i % w << "," << i / w;
  }
}

TEST(RenderTest, NearPlaneClipsTrianglesThroughTheCamera) {
  // a large floor that passes under and behind the camera must still cover the lower half
  Asset a;
  Mesh& m = a.mesh;
  const Vec3 c[4] = {{-50, 0, -50}, {-50, 0, 50}, {50, 0, 50}, {50, 0, -50}};
  for (int k = 0; k < 4; ++k) {
    m.positions.push_back(c[k]);
    m.wedge_position.push_back(uint32_t(k));
  }
  add_triangle(m, 0, 1, 2, kNoMaterial, 0);  // counter-clockwise seen from above
  add_triangle(m, 0, 2, 3, kNoMaterial, 0);
  Result<PreparedAsset> p = prepare_asset(a);
  ASSERT_TRUE(p.is_ok());
  Camera cam;
  cam.eye = {0, 1, 0};
  cam.target = {0, 1, -1};
  cam.near_plane = 0.05;
  RenderImage img = render(*p, cam, 64, 48, RenderMode::kUnlit);
  for (int y = 26; y < 48; ++y)
    for (int x = 0; x < 64; ++x) ASSERT_EQ(img.coverage[size_t(y * 64 + x)], 1) << x << "," << y;
  for (int y = 0; y < 22; ++y)
    for (int x = 0; x < 64; ++x) ASSERT_EQ(img.coverage[size_t(y * 64 + x)], 0) << x << "," << y;
}

TEST(RenderTest, InconsistentMeshIsAStatusNotACrash) {
  Asset a = make_scene(4, 8);
  a.mesh.triangles[3][1] = 1u << 30;
  Result<EvalReport> r = evaluate(a, make_scene(4, 8), small_options());
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt);
  Result<EvalReport> c = evaluate(make_scene(4, 8), a, small_options());
  ASSERT_FALSE(c.is_ok());
  EXPECT_NE(c.status().message().find("candidate"), std::string::npos);

  Asset bad_image = make_scene(4, 8);
  bad_image.images[0].bytes.resize(20);  // truncated PNG: a warning, the render goes on
  Result<EvalReport> w = evaluate(bad_image, bad_image, small_options());
  ASSERT_TRUE(w.is_ok()) << w.status().to_string();
  EXPECT_FALSE(w->warnings.empty());
}

TEST(RenderTest, TinySceneMatchesGoldenPng) {
  Asset a = make_scene();
  Result<PreparedAsset> p = prepare_asset(a);
  ASSERT_TRUE(p.is_ok()) << p.status().to_string();
  const int w = 64, h = 48;
  Camera cam = make_views(p->bounds, 10, w, h)[1];  // azimuth 45, elevation 15
  RenderImage unlit = render(*p, cam, w, h, RenderMode::kUnlit);
  RenderImage lit = render(*p, cam, w, h, RenderMode::kLit);
  std::vector<uint8_t> got = unlit.rgba;
  got.insert(got.end(), lit.rgba.begin(), lit.rgba.end());

  const std::string path = std::string(VENEER_TEST_DATA_DIR) + "/golden/render-tiny-v1.png";
  const char* update = std::getenv("VENEER_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
    ASSERT_TRUE(stbi_write_png(path.c_str(), w, 2 * h, 4, got.data(), 4 * w)) << "cannot write " << path;
    GTEST_SKIP() << "rewrote " << path;
  }
  int gw = 0, gh = 0, gn = 0;
  stbi_uc* golden = stbi_load(path.c_str(), &gw, &gh, &gn, 4);
  ASSERT_NE(golden, nullptr) << "cannot read " << path
                             << "; run with VENEER_UPDATE_GOLDEN=1 to create it";
  std::vector<uint8_t> want(golden, golden + size_t(4) * gw * gh);
  stbi_image_free(golden);
  ASSERT_EQ(gw, w);
  ASSERT_EQ(gh, 2 * h);
  // tolerance for libm differences between machines (pow, log2, trig in the camera)
  int max_diff = 0;
  double sum = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    int d = std::abs(int(got[i]) - int(want[i]));
    max_diff = std::max(max_diff, d);
    sum += double(d) * d;
  }
  double rms = std::sqrt(sum / double(got.size()));
  EXPECT_LE(max_diff, 2) << "render differs from " << path
                         << " (rerun with VENEER_UPDATE_GOLDEN=1 to rewrite it after an intended change)";
  EXPECT_LT(rms, 0.5) << "render differs from " << path
                      << " (rerun with VENEER_UPDATE_GOLDEN=1 to rewrite it after an intended change)";
}

TEST(RenderTest, RealSofaAgainstItselfScoresZero) {
#ifdef VENEER_SHARED_MODELS_DIR
  const std::string shared = VENEER_SHARED_MODELS_DIR;
#else
  const std::string shared = "/work/shared/data/models";
#endif
  const std::string path = shared + "/sofa_03/sofa_03_1k.gltf";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is not present";
  Result<Asset> a = import_file(path);
  ASSERT_TRUE(a.is_ok()) << a.status().to_string();
  EvalOptions opt = small_options();
  opt.views = 3;
  Result<EvalReport> r = evaluate(*a, *a, opt);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_TRUE(r->warnings.empty()) << r->warnings.front();
  for (const ViewScore& v : r->views) EXPECT_EQ(v.rms, 0.0);
  // and the model is drawn, textured: not one flat colour
  Result<PreparedAsset> p = prepare_asset(*a);
  ASSERT_TRUE(p.is_ok());
  EXPECT_FALSE(p->textures.empty());
  RenderImage img = render(*p, make_views(p->bounds, 10, 200, 150)[0], 200, 150, RenderMode::kUnlit);
  EXPECT_GT(std::count(img.coverage.begin(), img.coverage.end(), 1), 200 * 150 / 10);
}

}  // namespace
}  // namespace veneer::core
