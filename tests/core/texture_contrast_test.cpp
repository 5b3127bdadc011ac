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

}  // namespace
}  // namespace veneer
