// core::texture_contrast and the decimator's use of it (DecimateOptions::material_texture_weight).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/decimate.h"
#include "core/texture_contrast.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

using core::Asset;
using nlohmann::json;

// Adds an image and a material whose base colour texture it is; returns the material's index.
uint32_t add_material(Asset& a, std::vector<uint8_t> png, const char* alpha_mode = "OPAQUE") {
  core::Image im;
  im.mime_type = "image/png";
  im.bytes = std::move(png);
  a.images.push_back(std::move(im));
  a.textures.push_back(json{{"source", a.images.size() - 1}});
  a.materials.push_back(json{{"alphaMode", alpha_mode},
                             {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", a.textures.size() - 1}}}}}});
  return uint32_t(a.materials.size() - 1);
}

// make_grid(n) with no material, then the triangles of column band b (of `bands`) on material b
Asset banded_grid(int n, int bands) {
  Asset a = test::make_grid(n);
  a.materials = json::array();
  a.images.clear();
  a.textures = json::array();
  for (size_t t = 0; t < a.mesh.triangles.size(); ++t) {
    const int x = int(t / 2) % n;
    a.mesh.triangle_material[t] = uint32_t(x * bands / n);
  }
  return a;
}

std::vector<uint8_t> plain_png() { return test::checker_png(64, 64, 1); }

TEST(TextureContrast, AChequeredTextureWeighsMoreThanAPlainOneAndTheUnknownWeighOne) {
  Asset a = banded_grid(8, 4);
  add_material(a, test::checker_png(64, 64, 8));  // 0: busy
  add_material(a, plain_png());                   // 1: one colour
  a.materials.push_back(json{{"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.5, 0.5, 1}}}}});  // 2: no texture
  add_material(a, {0x89, 'P', 'N', 'G', 1, 2, 3});  // 3: bytes that do not decode
  const core::TextureContrastOptions o;
  const std::vector<double> w = core::texture_contrast(a, o);
  ASSERT_EQ(w.size(), a.materials.size());
  EXPECT_GT(w[0], 1.0);
  EXPECT_LE(w[0], o.max_weight);
  EXPECT_EQ(w[1], o.min_weight);  // no gradient at all
  EXPECT_EQ(w[2], 1.0);
  EXPECT_EQ(w[3], 1.0);

  // the weight follows the gradient: half the contrast, a quarter of the weight (below the clamp)
  core::TextureContrastOptions wide = o;
  wide.max_weight = 1e9;
  const double full = core::texture_contrast(a, wide)[0];
  Asset dim = a;
  dim.materials[0]["pbrMetallicRoughness"]["baseColorFactor"] = {0.5, 0.5, 0.5, 1.0};
  EXPECT_NEAR(core::texture_contrast(dim, wide)[0], full / 4, full * 0.01);
}

TEST(TextureContrast, NothingToWeighGivesNoWeights) {
  Asset a = banded_grid(4, 2);
  a.materials.push_back(json{{"name", "grey"}});
  a.materials.push_back(json{{"name", "red"}});
  EXPECT_TRUE(core::texture_contrast(a).empty());
  EXPECT_TRUE(core::texture_contrast(test::make_tetrahedron()).empty());
}

TEST(TextureContrast, SeeThroughTexelsCountWhereTheMaterialBlends) {
  // one colour, alpha in stripes: a weave that only a blended material shows
  auto stripes = test::rgba_png(64, 64, [](int x, int, uint8_t* p) {
    p[0] = p[1] = p[2] = 30;
    p[3] = (x / 4) % 2 ? 255 : 0;
  });
  Asset a = banded_grid(8, 2);
  add_material(a, stripes, "OPAQUE");
  add_material(a, stripes, "BLEND");
  const core::TextureContrastOptions o;
  const std::vector<double> w = core::texture_contrast(a, o);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0], o.min_weight);
  EXPECT_GT(w[1], 1.0);
}

// A flat grid whose UVs are jittered (so every collapse slides the texture a little), its left
// half under a busy texture and its right half under a plain one: weighed by contrast, the
// decimator takes its collapses from the plain half.
TEST(TextureContrast, DecimationKeepsTheFacesOfTheBusyTexture) {
  const int n = 24;
  Asset a = banded_grid(n, 2);
  add_material(a, test::checker_png(256, 256, 32));
  add_material(a, plain_png());
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> jitter(-0.3f / n, 0.3f / n);
  for (core::Vec2& uv : a.mesh.uv[0]) uv = {uv[0] + jitter(rng), uv[1] + jitter(rng)};
  auto faces_per_material = [&](bool contrast) {
    core::DecimateOptions o;
    o.target_faces = a.mesh.triangles.size() * 3 / 10;
    o.texture_contrast = contrast;
    auto r = core::decimate(a, o);
    EXPECT_TRUE(r.is_ok()) << r.status().message();
    std::vector<size_t> count(2, 0);
    for (uint32_t m : r->asset.mesh.triangle_material) ++count[m];
    return count;
  };
  const std::vector<size_t> plain = faces_per_material(false), weighed = faces_per_material(true);
  EXPECT_GT(double(weighed[0]), 1.5 * double(weighed[1]));
  EXPECT_GT(weighed[0], plain[0]);
}

// Two bands of a bumpy grid, the left one under a busy texture, both of one alpha mode; the
// positions move with smooth bumps, the UVs stay the grid's (x, y) / n, so the collapses cost
// shape more than texture slide.
Asset bumpy_bands(const char* alpha_mode) {
  const int n = 24;
  Asset a = banded_grid(n, 2);
  add_material(a, test::checker_png(256, 256, 32), alpha_mode);
  add_material(a, plain_png(), alpha_mode);
  for (core::Vec3& p : a.mesh.positions) p[2] = 0.04f * std::sin(9.0f * p[0]) * std::cos(7.0f * p[1]);
  return a;
}

core::Mesh decimated(const Asset& a, double exponent) {
  core::DecimateOptions o;
  o.target_faces = a.mesh.triangles.size() * 3 / 10;
  o.texture_shape_exponent = exponent;
  auto r = core::decimate(a, o);
  EXPECT_TRUE(r.is_ok()) << r.status().message();
  return r.is_ok() ? r->asset.mesh : core::Mesh{};
}

size_t faces_of(const core::Mesh& m, uint32_t material) {
  size_t n = 0;
  for (uint32_t t : m.triangle_material) n += t == material;
  return n;
}

TEST(TextureContrast, ASeeThroughBusyTextureKeepsItsShapeToo) {
  const Asset a = bumpy_bands("BLEND");
  const core::Mesh area_only = decimated(a, 0), weighed = decimated(a, 2);
  ASSERT_GT(faces_of(area_only, 0), 0u);
  // the busy band's shape now weighs by its contrast weight squared, the plain band's (weight
  // 1 or less) by area: the busy band keeps faces the plain one gives up
  EXPECT_GT(double(faces_of(weighed, 0)), 1.3 * double(faces_of(area_only, 0)));
  EXPECT_LT(faces_of(weighed, 1), faces_of(area_only, 1));
}

TEST(TextureContrast, OpaqueMaterialsWeighTheirShapeByAreaAlone) {
  const Asset a = bumpy_bands("OPAQUE");
  EXPECT_EQ(test::canonical_triangles(decimated(a, 2)), test::canonical_triangles(decimated(a, 0)));
}

TEST(TextureContrast, TheShapeExponentMustBeSensible) {
  const Asset a = bumpy_bands("BLEND");
  for (double bad : {-1.0, 9.0, std::nan("")}) {
    core::DecimateOptions o;
    o.target_faces = 100;
    o.texture_shape_exponent = bad;
    auto r = core::decimate(a, o);
    ASSERT_FALSE(r.is_ok()) << bad;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  }
}

}  // namespace
}  // namespace veneer
