#include "core/texture_contrast.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>

#include "core/io/image_preview.h"
#include "core/json_read.h"

namespace veneer::core {
namespace {

// A material's luminance as seen, on a grid over its base colour texture: |grad L|^2 per UV
// unit squared at each texel (central differences, wrapping as REPEAT does), and its means
// over 2x2, 4x4, ... blocks (a mip pyramid), so that a face reads the mean over its footprint.
struct ContrastGrid {
  struct Level {
    int width, height;
    std::vector<float> g;
  };
  std::vector<Level> levels;
  // the mean around (u, v) over about `texels` texels of the finest level
  double at(float u, float v, double texels) const {
    int k = 0;
    while (k + 1 < int(levels.size()) && std::ldexp(1.0, 2 * k) < texels) ++k;  // level k: 4^k texels each
    const Level& l = levels[size_t(k)];
    const double x = double(u) - std::floor(double(u)), y = double(v) - std::floor(double(v));
    const int i = std::min(l.width - 1, int(x * l.width)), j = std::min(l.height - 1, int(y * l.height));
    return l.g[size_t(j) * size_t(l.width) + size_t(i)];
  }
};

// the luminance (Rec. 601 luma of the 8-bit colour, 0..255) of base colour factor times texel,
// composited over mid-grey where the material is see-through
ContrastGrid contrast_grid(const DecodedImage& img, const double factor[4], int alpha_mode, double cutoff) {
  ContrastGrid c;
  const size_t n = size_t(img.width) * size_t(img.height);
  std::vector<float> lum(n);
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* p = &img.rgba[i * 4];
    double l = factor[0] * (0.299 * p[0]) + factor[1] * (0.587 * p[1]) + factor[2] * (0.114 * p[2]);
    double a = factor[3] * p[3] / 255.0;
    if (alpha_mode == 2) a = a >= cutoff ? 1.0 : 0.0;
    if (alpha_mode != 0) l = a * l + (1 - a) * 127.5;
    lum[i] = float(l);
  }
  const int w = img.width, h = img.height;
  ContrastGrid::Level top{w, h, std::vector<float>(n)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      auto L = [&](int xx, int yy) { return double(lum[size_t((yy + h) % h) * size_t(w) + size_t((xx + w) % w)]); };
      const double gx = 0.5 * (L(x + 1, y) - L(x - 1, y)) * w, gy = 0.5 * (L(x, y + 1) - L(x, y - 1)) * h;
      top.g[size_t(y) * size_t(w) + size_t(x)] = float(gx * gx + gy * gy);
    }
  c.levels.push_back(std::move(top));
  while (c.levels.back().width > 1 || c.levels.back().height > 1) {
    const ContrastGrid::Level& f = c.levels.back();
    ContrastGrid::Level next{(f.width + 1) / 2, (f.height + 1) / 2, {}};
    next.g.assign(size_t(next.width) * size_t(next.height), 0.f);
    for (int y = 0; y < next.height; ++y)
      for (int x = 0; x < next.width; ++x) {
        double sum = 0;
        int count = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx)
            if (2 * x + dx < f.width && 2 * y + dy < f.height) {
              sum += f.g[size_t(2 * y + dy) * size_t(f.width) + size_t(2 * x + dx)];
              ++count;
            }
        next.g[size_t(y) * size_t(next.width) + size_t(x)] = float(sum / count);
      }
    c.levels.push_back(std::move(next));
  }
  return c;
}

}  // namespace

std::vector<double> texture_contrast(const Asset& asset, const TextureContrastOptions& options) {
  const Mesh& m = asset.mesh;
  if (m.uv.empty() || !asset.materials.is_array() || asset.materials.empty()) return {};
  const size_t nm = asset.materials.size();
  std::vector<uint8_t> used(nm, 0);
  for (uint32_t mat : m.triangle_material)
    if (mat < nm) used[mat] = 1;

  // each used material's grid; images decoded once
  std::map<int64_t, std::unique_ptr<DecodedImage>> images;
  std::vector<std::unique_ptr<ContrastGrid>> grids(nm);
  bool any = false;
  for (size_t i = 0; i < nm; ++i) {
    if (!used[i]) continue;
    const nlohmann::json* mat = &asset.materials[i];
    const nlohmann::json* pbr = member(mat, "pbrMetallicRoughness");
    double factor[4] = {1, 1, 1, 1};
    if (const nlohmann::json* f = member(pbr, "baseColorFactor"); f && f->is_array() && f->size() == 4)
      for (int k = 0; k < 4; ++k) factor[k] = std::clamp(number_or(&(*f)[size_t(k)], 1.0), 0.0, 1.0);
    const nlohmann::json* info = member(pbr, "baseColorTexture");
    if (!info || index_or_none(member(info, "texCoord")) > 0) continue;  // plain colour, or another UV set
    const int64_t tex = index_or_none(member(info, "index"));
    if (tex < 0 || !asset.textures.is_array() || size_t(tex) >= asset.textures.size()) continue;
    const int64_t src = index_or_none(member(&asset.textures[size_t(tex)], "source"));
    if (src < 0 || size_t(src) >= asset.images.size()) continue;
    auto it = images.find(src);
    if (it == images.end()) {
      // up to 4096 x 4096 (a larger image counts as plain colour: 64 MB of pixels is enough to
      // spend on a weight)
      auto decoded = decode_rgba(asset.images[size_t(src)], options.image_side, uint64_t(1) << 24);
      it = images.emplace(src, decoded.is_ok() ? std::make_unique<DecodedImage>(std::move(*decoded)) : nullptr).first;
    }
    if (!it->second) continue;
    const std::string mode_name = alpha_mode_name(mat);
    const int alpha_mode = mode_name == "BLEND" ? 1 : mode_name == "MASK" ? 2 : 0;
    grids[i] = std::make_unique<ContrastGrid>(
        contrast_grid(*it->second, factor, alpha_mode, number_or(member(mat, "alphaCutoff"), 0.5)));
    any = true;
  }
  if (!any) return {};

  // per material: sum over its faces of area * |grad L|^2 per object-space unit squared, and
  // the area; |grad L|^2 per UV unit (sampled at four points of the face's UV triangle) times
  // the UV area per object-space area
  std::vector<double> num(nm, 0.0), den(nm, 0.0);
  const std::vector<Vec2>& uv = m.uv[0];
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    const uint32_t mat = m.triangle_material[t];
    if (mat >= nm) continue;
    const Tri& tri = m.triangles[t];
    const Vec3 &p0 = m.positions[m.wedge_position[tri[0]]], &p1 = m.positions[m.wedge_position[tri[1]]],
               &p2 = m.positions[m.wedge_position[tri[2]]];
    const double e1[3] = {double(p1[0]) - p0[0], double(p1[1]) - p0[1], double(p1[2]) - p0[2]};
    const double e2[3] = {double(p2[0]) - p0[0], double(p2[1]) - p0[1], double(p2[2]) - p0[2]};
    const double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2], cz = e1[0] * e2[1] - e1[1] * e2[0];
    const double area = 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
    if (!(area > 0) || !std::isfinite(area)) continue;
    den[mat] += area;
    if (!grids[mat]) continue;
    const Vec2 &a = uv[tri[0]], &b = uv[tri[1]], &c = uv[tri[2]];
    const double uv_area = 0.5 * std::fabs((double(b[0]) - a[0]) * (double(c[1]) - a[1]) - (double(b[1]) - a[1]) * (double(c[0]) - a[0]));
    if (!std::isfinite(uv_area) || !std::isfinite(double(a[0]) + a[1] + b[0] + b[1] + c[0] + c[1])) continue;
    const ContrastGrid& grid = *grids[mat];
    const double texels = uv_area * double(grid.levels[0].width) * double(grid.levels[0].height);
    const double g = grid.at((a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3, texels);
    num[mat] += g * uv_area;  // area * g * (uv_area / area)
  }
  // |grad L|^2 per (diagonal / 1000)^2 against the reference
  const double diag = bounding_box(m).diagonal();
  if (!(diag > 0) || !std::isfinite(diag)) return {};
  const double scale = diag * diag * 1e-6 / (options.reference_gradient * options.reference_gradient);
  std::vector<double> w(nm, 1.0);
  for (size_t i = 0; i < nm; ++i)
    if (grids[i] && den[i] > 0) w[i] = std::clamp(num[i] / den[i] * scale, options.min_weight, options.max_weight);
  return w;
}

}  // namespace veneer::core
