#include "core/render/raster.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "core/json_read.h"

namespace veneer::core {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSubpixelBits = 8;
constexpr int64_t kSubpixel = int64_t(1) << kSubpixelBits;
// triangles are clipped to |x|,|y| <= kGuardBand * w so snapped coordinates stay far below the
// int64 range of the edge functions (at most ~2^26 subpixels, products ~2^54)
constexpr double kGuardBand = 8.0;
constexpr int kMaxTextureSide = 16384;
constexpr float kAmbient = 0.3f;
constexpr float kDiffuse = 0.7f;

// ---- json access that never throws (core/json_read.h), and more of it ------------------------

bool number_array(const nlohmann::json* j, float* out, size_t n) {
  if (j == nullptr || !j->is_array() || j->size() != n) return false;
  for (size_t i = 0; i < n; ++i) {
    const nlohmann::json& e = (*j)[i];
    if (!e.is_number()) return false;
    double v = e.get<double>();
    if (!std::isfinite(v)) return false;
    out[i] = float(v);
  }
  return true;
}

// ---- colour -----------------------------------------------------------------------------------

double srgb_to_linear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

double linear_to_srgb(double v) {
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

// immutable tables, built once on first use
const float* srgb_decode_table() {
  static const std::vector<float> table = [] {
    std::vector<float> t(256);
    for (int i = 0; i < 256; ++i) t[i] = float(srgb_to_linear(i / 255.0));
    return t;
  }();
  return table.data();
}

constexpr int kEncodeSize = 1 << 16;
const uint8_t* srgb_encode_table() {
  static const std::vector<uint8_t> table = [] {
    std::vector<uint8_t> t(kEncodeSize);
    for (int i = 0; i < kEncodeSize; ++i) {
      double s = linear_to_srgb(double(i) / (kEncodeSize - 1)) * 255.0;
      t[i] = uint8_t(std::clamp(std::lround(s), 0L, 255L));
    }
    return t;
  }();
  return table.data();
}

inline uint8_t encode(const uint8_t* table, float v) {
  // written so that NaN lands on 0
  if (!(v > 0.0f)) return table[0];
  if (v >= 1.0f) return table[kEncodeSize - 1];
  return table[int(v * float(kEncodeSize - 1) + 0.5f)];
}

// ---- textures ---------------------------------------------------------------------------------

RenderTexture build_texture(const uint8_t* pixels, int width, int height) {
  const float* lut = srgb_decode_table();
  RenderTexture tex;
  TextureLevel base;
  base.width = width;
  base.height = height;
  base.texels.resize(size_t(4) * width * height);
  for (size_t i = 0, n = size_t(width) * height; i < n; ++i) {
    base.texels[4 * i + 0] = lut[pixels[4 * i + 0]];
    base.texels[4 * i + 1] = lut[pixels[4 * i + 1]];
    base.texels[4 * i + 2] = lut[pixels[4 * i + 2]];
    base.texels[4 * i + 3] = pixels[4 * i + 3] / 255.0f;
  }
  tex.levels.push_back(std::move(base));
  while (tex.levels.back().width > 1 || tex.levels.back().height > 1) {
    const TextureLevel& src = tex.levels.back();
    TextureLevel dst;
    dst.width = std::max(1, src.width / 2);
    dst.height = std::max(1, src.height / 2);
    dst.texels.resize(size_t(4) * dst.width * dst.height);
    // 2x2 box; an odd last row/column of the source is dropped (clamped reads on 1-wide sides)
    for (int y = 0; y < dst.height; ++y) {
      int y0 = std::min(2 * y, src.height - 1), y1 = std::min(2 * y + 1, src.height - 1);
      for (int x = 0; x < dst.width; ++x) {
        int x0 = std::min(2 * x, src.width - 1), x1 = std::min(2 * x + 1, src.width - 1);
        const float* a = &src.texels[4 * (size_t(y0) * src.width + x0)];
        const float* b = &src.texels[4 * (size_t(y0) * src.width + x1)];
        const float* c = &src.texels[4 * (size_t(y1) * src.width + x0)];
        const float* d = &src.texels[4 * (size_t(y1) * src.width + x1)];
        float* o = &dst.texels[4 * (size_t(y) * dst.width + x)];
        for (int k = 0; k < 4; ++k) o[k] = 0.25f * ((a[k] + b[k]) + (c[k] + d[k]));
      }
    }
    tex.levels.push_back(std::move(dst));
  }
  return tex;
}

WrapMode wrap_mode(const nlohmann::json* j) {
  switch (index_or_none(j)) {
    case 33071: return WrapMode::kClampToEdge;
    case 33648: return WrapMode::kMirroredRepeat;
    default: return WrapMode::kRepeat;
  }
}

// the glTF image a texture shows: "source", or the source of an image-format extension
int64_t texture_source(const nlohmann::json* texture) {
  int64_t source = index_or_none(member(texture, "source"));
  if (source >= 0) return source;
  const nlohmann::json* ext = member(texture, "extensions");
  for (const char* name : {"EXT_texture_webp", "KHR_texture_basisu", "MSFT_texture_dds"}) {
    source = index_or_none(member(member(ext, name), "source"));
    if (source >= 0) return source;
  }
  return -1;
}

class Preparer {
 public:
  explicit Preparer(const Asset& asset) : asset_(asset) {}

  RenderMaterial material(size_t index) {
    RenderMaterial out;
    const nlohmann::json& all = asset_.materials;
    if (!all.is_array() || index >= all.size() || !all[index].is_object()) {
      warn("material " + std::to_string(index) + " is not a JSON object: default material used");
      return out;
    }
    const nlohmann::json* mat = &all[index];
    const nlohmann::json* pbr = member(mat, "pbrMetallicRoughness");
    float factor[4];
    if (number_array(member(pbr, "baseColorFactor"), factor, 4))
      out.base_color_factor = {factor[0], factor[1], factor[2], factor[3]};

    const std::string mode = alpha_mode_name(mat);
    if (mode == "MASK") out.alpha_mode = AlphaMode::kMask;
    else if (mode == "BLEND") out.alpha_mode = AlphaMode::kBlend;
    out.alpha_cutoff = float(number_or(member(mat, "alphaCutoff"), 0.5));
    const nlohmann::json* ds = member(mat, "doubleSided");
    out.double_sided = ds != nullptr && ds->is_boolean() && ds->get<bool>();

    const nlohmann::json* info = member(pbr, "baseColorTexture");
    if (info == nullptr) return out;
    out.uv_set = int(std::max<int64_t>(0, index_or_none(member(info, "texCoord"))));
    const nlohmann::json* xf = member(member(info, "extensions"), "KHR_texture_transform");
    if (xf != nullptr) {
      float offset[2] = {0, 0}, scale[2] = {1, 1};
      number_array(member(xf, "offset"), offset, 2);
      number_array(member(xf, "scale"), scale, 2);
      double r = number_or(member(xf, "rotation"), 0.0);
      float c = float(std::cos(r)), s = float(std::sin(r));
      // KHR_texture_transform: T * R * S with R = [cos sin; -sin cos]
      out.uv_transform = {c * scale[0], s * scale[1], offset[0], -s * scale[0], c * scale[1], offset[1]};
      int64_t tc = index_or_none(member(xf, "texCoord"));
      if (tc >= 0) out.uv_set = int(tc);
    }
    out.uv_set = std::min(out.uv_set, kMaxUvSets);

    int64_t tex_index = index_or_none(member(info, "index"));
    const nlohmann::json& gltf_textures = asset_.textures;
    if (tex_index < 0 || !gltf_textures.is_array() || size_t(tex_index) >= gltf_textures.size()) {
      warn("material " + std::to_string(index) + ": baseColorTexture index out of range, ignored");
      return out;
    }
    const nlohmann::json* texture = &gltf_textures[size_t(tex_index)];
    int64_t sampler = index_or_none(member(texture, "sampler"));
    if (sampler >= 0 && asset_.samplers.is_array() && size_t(sampler) < asset_.samplers.size()) {
      const nlohmann::json* s = &asset_.samplers[size_t(sampler)];
      out.wrap_s = wrap_mode(member(s, "wrapS"));
      out.wrap_t = wrap_mode(member(s, "wrapT"));
    }
    out.texture = image_texture(texture_source(texture), index);
    return out;
  }

  void warn(std::string message) { warnings.push_back(std::move(message)); }

  std::vector<RenderTexture> textures;
  std::vector<std::string> warnings;

 private:
  // decodes an image once however many materials use it; -1 when it cannot be decoded
  int image_texture(int64_t image, size_t material) {
    auto it = decoded_.find(image);
    if (it != decoded_.end()) return it->second;
    int result = -1;
    std::string where = "material " + std::to_string(material) + ": image " + std::to_string(image);
    if (image < 0 || size_t(image) >= asset_.images.size()) {
      warn(where + " does not exist; texture ignored");
    } else {
      const std::vector<uint8_t>& bytes = asset_.images[size_t(image)].bytes;
      int w = 0, h = 0, n = 0;
      if (bytes.empty() || bytes.size() > size_t(std::numeric_limits<int>::max()) ||
          !stbi_info_from_memory(bytes.data(), int(bytes.size()), &w, &h, &n)) {
        warn(where + " is not a PNG/JPEG stb can read; texture ignored");
      } else if (w < 1 || h < 1 || w > kMaxTextureSide || h > kMaxTextureSide) {
        warn(where + " is " + std::to_string(w) + "x" + std::to_string(h) + ", too large; texture ignored");
      } else {
        stbi_uc* pixels = stbi_load_from_memory(bytes.data(), int(bytes.size()), &w, &h, &n, 4);
        if (pixels == nullptr) {
          warn(where + " failed to decode (" + std::string(stbi_failure_reason()) + "); texture ignored");
        } else {
          textures.push_back(build_texture(pixels, w, h));
          stbi_image_free(pixels);
          result = int(textures.size() - 1);
        }
      }
    }
    decoded_[image] = result;
    return result;
  }

  const Asset& asset_;
  std::map<int64_t, int> decoded_;
};

bool finite(const float* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// one triangle corner as the values the renderer reads, in comparison order
struct Corner {
  float v[12];  // position 3, uv 2, colour 4, normal 3
};

bool corner_less(const Corner& a, const Corner& b) {
  for (int i = 0; i < 12; ++i) {
    if (a.v[i] < b.v[i]) return true;
    if (b.v[i] < a.v[i]) return false;
  }
  return false;
}

// the rotation whose corner sequence is lexicographically smallest
int canonical_rotation(const Corner c[3]) {
  int best = 0;
  for (int r = 1; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      const Corner& x = c[(r + k) % 3];
      const Corner& y = c[(best + k) % 3];
      if (corner_less(x, y)) { best = r; break; }
      if (corner_less(y, x)) break;
    }
  }
  return best;
}

}  // namespace

const char* render_mode_name(RenderMode mode) {
  return mode == RenderMode::kLit ? "lit" : "unlit";
}

Result<PreparedAsset> prepare_asset(const Asset& asset) {
  const Mesh& mesh = asset.mesh;
  const size_t np = mesh.positions.size(), nw = mesh.wedge_count(), nt = mesh.triangle_count();
  for (size_t i = 0; i < np; ++i)
    if (!finite(mesh.positions[i].data(), 3))
      return invalid_input("position " + std::to_string(i) + " is not finite");
  for (size_t w = 0; w < nw; ++w)
    if (mesh.wedge_position[w] >= np)
      return corrupt("wedge " + std::to_string(w) + " refers to position " +
                     std::to_string(mesh.wedge_position[w]) + " of " + std::to_string(np));
  for (size_t s = 0; s < mesh.uv.size(); ++s) {
    if (mesh.uv[s].size() != nw)
      return corrupt("uv set " + std::to_string(s) + " has " + std::to_string(mesh.uv[s].size()) +
                     " entries for " + std::to_string(nw) + " wedges");
    for (size_t w = 0; w < nw; ++w)
      if (!finite(mesh.uv[s][w].data(), 2))
        return invalid_input("uv " + std::to_string(s) + " of wedge " + std::to_string(w) + " is not finite");
  }
  if (!mesh.normal.empty() && mesh.normal.size() != nw)
    return corrupt("the mesh has " + std::to_string(mesh.normal.size()) + " normals for " +
                   std::to_string(nw) + " wedges");
  if (!mesh.color.empty() && mesh.color.size() != nw)
    return corrupt("the mesh has " + std::to_string(mesh.color.size()) + " colours for " +
                   std::to_string(nw) + " wedges");
  for (size_t w = 0; w < mesh.normal.size(); ++w)
    if (!finite(mesh.normal[w].data(), 3))
      return invalid_input("normal of wedge " + std::to_string(w) + " is not finite");
  for (size_t w = 0; w < mesh.color.size(); ++w)
    if (!finite(mesh.color[w].data(), 4))
      return invalid_input("colour of wedge " + std::to_string(w) + " is not finite");
  if (!mesh.triangle_material.empty() && mesh.triangle_material.size() != nt)
    return corrupt("the mesh has " + std::to_string(mesh.triangle_material.size()) +
                   " triangle materials for " + std::to_string(nt) + " triangles");
  for (size_t t = 0; t < nt; ++t)
    for (uint32_t w : mesh.triangles[t])
      if (w >= nw)
        return corrupt("triangle " + std::to_string(t) + " refers to wedge " + std::to_string(w) +
                       " of " + std::to_string(nw));

  Preparer prep(asset);
  PreparedAsset out;
  const size_t nm = asset.materials.is_array() ? asset.materials.size() : 0;
  for (size_t m = 0; m < nm; ++m) out.materials.push_back(prep.material(m));
  out.materials.emplace_back();  // the glTF default material
  const uint32_t default_material = uint32_t(out.materials.size() - 1);

  std::vector<bool> missing_uv_warned(out.materials.size(), false);
  size_t bad_material = 0;
  out.corner_position.resize(3 * nt);
  out.corner_uv.resize(3 * nt);
  if (mesh.has_colors()) out.corner_color.resize(3 * nt);
  if (mesh.has_normals()) out.corner_normal.resize(3 * nt);
  out.triangle_material.resize(nt);

  const float inf = std::numeric_limits<float>::infinity();
  Vec3 lo{inf, inf, inf}, hi{-inf, -inf, -inf};
  for (size_t t = 0; t < nt; ++t) {
    uint32_t m = mesh.triangle_material.empty() ? kNoMaterial : mesh.triangle_material[t];
    if (m == kNoMaterial) {
      m = default_material;
    } else if (m >= nm) {
      ++bad_material;
      m = default_material;
    }
    const RenderMaterial& mat = out.materials[m];
    const bool has_uv = size_t(mat.uv_set) < mesh.uv.size();
    if (!has_uv && mat.texture >= 0 && !missing_uv_warned[m]) {
      missing_uv_warned[m] = true;
      prep.warn("material " + std::to_string(m) + " reads TEXCOORD_" + std::to_string(mat.uv_set) +
                " which the mesh does not have: uv (0,0) used");
    }
    Corner c[3];
    for (int k = 0; k < 3; ++k) {
      uint32_t w = mesh.triangles[t][k];
      float* v = c[k].v;
      const Vec3& p = mesh.positions[mesh.wedge_position[w]];
      v[0] = p[0]; v[1] = p[1]; v[2] = p[2];
      float u = 0, vv = 0;
      if (has_uv) { u = mesh.uv[size_t(mat.uv_set)][w][0]; vv = mesh.uv[size_t(mat.uv_set)][w][1]; }
      const auto& x = mat.uv_transform;
      v[3] = x[0] * u + x[1] * vv + x[2];
      v[4] = x[3] * u + x[4] * vv + x[5];
      for (int i = 0; i < 4; ++i) v[5 + i] = mesh.has_colors() ? mesh.color[w][size_t(i)] : 1.0f;
      for (int i = 0; i < 3; ++i) v[9 + i] = mesh.has_normals() ? mesh.normal[w][size_t(i)] : 0.0f;
      for (int i = 0; i < 3; ++i) { lo[i] = std::min(lo[i], p[i]); hi[i] = std::max(hi[i], p[i]); }
    }
    int r = canonical_rotation(c);
    for (int k = 0; k < 3; ++k) {
      const float* v = c[(r + k) % 3].v;
      size_t i = 3 * t + size_t(k);
      out.corner_position[i] = {v[0], v[1], v[2]};
      out.corner_uv[i] = {v[3], v[4]};
      if (mesh.has_colors()) out.corner_color[i] = {v[5], v[6], v[7], v[8]};
      if (mesh.has_normals()) out.corner_normal[i] = {v[9], v[10], v[11]};
    }
    out.triangle_material[t] = m;
  }
  if (nt > 0) {
    out.bounds.min = lo;
    out.bounds.max = hi;
  }
  if (bad_material > 0)
    prep.warn(std::to_string(bad_material) + " triangles use a material index past the " +
              std::to_string(nm) + " materials: default material used");
  out.textures = std::move(prep.textures);
  out.warnings = std::move(prep.warnings);
  return out;
}

std::vector<Camera> make_views(const Bounds& bounds, int count, int width, int height) {
  assert(count >= 1 && width >= 1 && height >= 1);
  const Vec3 center = bounds.center();
  double radius = 0.5 * bounds.diagonal();
  if (!(radius > 0) || !std::isfinite(radius)) radius = 1.0;
  const double fov_y = 40.0 * kPi / 180.0;
  const double aspect = double(width) / height;
  const double half = std::min(0.5 * fov_y, std::atan(std::tan(0.5 * fov_y) * aspect));
  const double distance = 1.05 * radius / std::sin(half);

  const int n_high = count >= 5 ? std::max(1, int(std::lround(count / 5.0))) : 0;
  const int n_ring = count - n_high;
  std::vector<Camera> views;
  for (int i = 0; i < count; ++i) {
    double az, el;
    if (i < n_ring) {
      az = 360.0 * i / n_ring;
      el = 15.0;
    } else {
      az = 30.0 + 360.0 * (i - n_ring) / n_high;
      el = 55.0;
    }
    double a = az * kPi / 180.0, e = el * kPi / 180.0;
    double dir[3] = {std::sin(a) * std::cos(e), std::sin(e), std::cos(a) * std::cos(e)};
    Camera cam;
    cam.target = center;
    for (int k = 0; k < 3; ++k) cam.eye[size_t(k)] = float(center[size_t(k)] + distance * dir[k]);
    cam.up = {0, 1, 0};
    cam.fov_y = fov_y;
    cam.near_plane = std::max(0.5 * (distance - radius), 1e-3 * distance);
    cam.far_plane = distance + radius;
    cam.azimuth_deg = az;
    cam.elevation_deg = el;
    views.push_back(cam);
  }
  return views;
}

namespace {

// attributes carried through clipping: u, v, r, g, b, a, nx, ny, nz
constexpr int kAttrs = 9;

struct ClipVertex {
  double x, y, w;  // clip space: x and y in [-w, w] are on screen; w is the view depth
  float a[kAttrs];
};

struct ScreenVertex {
  int64_t x, y;  // subpixels
  double inv_w;
  const float* a;
};

struct Sampler {
  const RenderTexture* tex = nullptr;
  WrapMode ws = WrapMode::kRepeat, wt = WrapMode::kRepeat;
};

// i is in [-1, 2n] after the coordinate reductions in sample()
inline int wrap_index(int i, int n, WrapMode mode) {
  switch (mode) {
    case WrapMode::kClampToEdge:
      return i < 0 ? 0 : (i >= n ? n - 1 : i);
    case WrapMode::kMirroredRepeat:
      if (i < 0) i += 2 * n;
      if (i >= 2 * n) i -= 2 * n;
      return i >= n ? 2 * n - 1 - i : i;
    case WrapMode::kRepeat:
    default:
      if (i < 0) return i + n;
      return i >= n ? i - n : i;
  }
}

inline double reduce(double u, WrapMode mode) {
  switch (mode) {
    case WrapMode::kClampToEdge: return std::clamp(u, 0.0, 1.0);
    case WrapMode::kMirroredRepeat: return u - 2.0 * std::floor(0.5 * u);
    case WrapMode::kRepeat:
    default: return u - std::floor(u);
  }
}

inline void bilinear(const TextureLevel& level, WrapMode ws, WrapMode wt, double u, double v,
                     float out[4]) {
  double x = u * level.width - 0.5, y = v * level.height - 0.5;
  int x0 = int(x), y0 = int(y);
  if (x < x0) --x0;
  if (y < y0) --y0;
  float fx = float(x - x0), fy = float(y - y0);
  int xa = wrap_index(x0, level.width, ws), xb = wrap_index(x0 + 1, level.width, ws);
  int ya = wrap_index(y0, level.height, wt), yb = wrap_index(y0 + 1, level.height, wt);
  const float* t = level.texels.data();
  const float* p00 = t + 4 * (size_t(ya) * level.width + xa);
  const float* p10 = t + 4 * (size_t(ya) * level.width + xb);
  const float* p01 = t + 4 * (size_t(yb) * level.width + xa);
  const float* p11 = t + 4 * (size_t(yb) * level.width + xb);
  for (int k = 0; k < 4; ++k) {
    float top = p00[k] + fx * (p10[k] - p00[k]);
    float bottom = p01[k] + fx * (p11[k] - p01[k]);
    out[k] = top + fy * (bottom - top);
  }
}

// trilinear sample at level-of-detail `lod` (log2 of texels per pixel at level 0)
inline void sample(const Sampler& s, double u, double v, float lod, float out[4]) {
  if (!std::isfinite(u)) u = 0;
  if (!std::isfinite(v)) v = 0;
  u = reduce(u, s.ws);
  v = reduce(v, s.wt);
  const auto& levels = s.tex->levels;
  const int last = int(levels.size()) - 1;
  if (!(lod > 0.0f)) {
    bilinear(levels[0], s.ws, s.wt, u, v, out);
    return;
  }
  if (lod >= float(last)) {
    bilinear(levels[size_t(last)], s.ws, s.wt, u, v, out);
    return;
  }
  int l0 = int(lod);
  float t = lod - float(l0);
  float a[4], b[4];
  bilinear(levels[size_t(l0)], s.ws, s.wt, u, v, a);
  bilinear(levels[size_t(l0) + 1], s.ws, s.wt, u, v, b);
  for (int k = 0; k < 4; ++k) out[k] = a[k] + t * (b[k] - a[k]);
}

class Rasterizer {
 public:
  Rasterizer(const PreparedAsset& asset, const Camera& camera, int width, int height, RenderMode mode)
      : asset_(asset), width_(width), height_(height), lit_(mode == RenderMode::kLit),
        encode_(srgb_encode_table()) {
    depth_.assign(size_t(width) * height, 0.0f);
    color_.assign(size_t(width) * height, pack(kRenderBackground, kRenderBackground, kRenderBackground));
    coverage_.assign(size_t(width) * height, 0);
    set_camera(camera);
  }

  void draw_all() {
    for (size_t t = 0; t < asset_.triangle_count(); ++t) draw_triangle(t);
  }

  RenderImage finish() {
    RenderImage img;
    img.width = width_;
    img.height = height_;
    img.rgba.resize(size_t(4) * width_ * height_);
    for (size_t i = 0; i < color_.size(); ++i) {
      uint32_t c = color_[i];
      img.rgba[4 * i + 0] = uint8_t(c);
      img.rgba[4 * i + 1] = uint8_t(c >> 8);
      img.rgba[4 * i + 2] = uint8_t(c >> 16);
      img.rgba[4 * i + 3] = 255;
    }
    img.coverage = std::move(coverage_);
    return img;
  }

 private:
  static uint32_t pack(uint8_t r, uint8_t g, uint8_t b) {
    return uint32_t(r) | uint32_t(g) << 8 | uint32_t(b) << 16 | 0xff000000u;
  }

  void set_camera(const Camera& cam) {
    for (int k = 0; k < 3; ++k) eye_[k] = cam.eye[size_t(k)];
    double f[3], up[3] = {cam.up[0], cam.up[1], cam.up[2]};
    for (int k = 0; k < 3; ++k) f[k] = double(cam.target[size_t(k)]) - eye_[k];
    normalize(f);
    double r[3];
    cross(f, up, r);
    if (!normalize(r)) {
      // looking along up: any perpendicular will do
      double alt[3] = {0, 0, 1};
      if (std::fabs(f[2]) > 0.9) { alt[1] = 1; alt[2] = 0; }
      cross(f, alt, r);
      normalize(r);
    }
    double u[3];
    cross(r, f, u);
    double fov = cam.fov_y > 1e-6 && cam.fov_y < kPi - 1e-6 ? cam.fov_y : 40.0 * kPi / 180.0;
    double focal = 1.0 / std::tan(0.5 * fov);
    double aspect = double(width_) / height_;
    for (int k = 0; k < 3; ++k) {
      row_x_[k] = r[k] * focal / aspect;
      row_y_[k] = u[k] * focal;
      row_w_[k] = f[k];
    }
    near_ = cam.near_plane > 0 ? cam.near_plane : 1e-6;
    // light from the camera's upper left, a little toward the viewer
    double l[3];
    for (int k = 0; k < 3; ++k) l[k] = -0.45 * r[k] + 0.55 * u[k] - 0.70 * f[k];
    normalize(l);
    for (int k = 0; k < 3; ++k) light_[k] = float(l[k]);
  }

  static void cross(const double a[3], const double b[3], double o[3]) {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
  }
  static bool normalize(double v[3]) {
    double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(len > 1e-300)) return false;
    for (int k = 0; k < 3; ++k) v[k] /= len;
    return true;
  }

  void draw_triangle(size_t t) {
    const RenderMaterial& mat = asset_.materials[asset_.triangle_material[t]];
    ClipVertex v[3];
    unsigned out_all = 0x3f, out_any = 0;
    for (int k = 0; k < 3; ++k) {
      size_t i = 3 * t + size_t(k);
      const Vec3& p = asset_.corner_position[i];
      double d[3] = {p[0] - eye_[0], p[1] - eye_[1], p[2] - eye_[2]};
      ClipVertex& c = v[k];
      c.x = row_x_[0] * d[0] + row_x_[1] * d[1] + row_x_[2] * d[2];
      c.y = row_y_[0] * d[0] + row_y_[1] * d[1] + row_y_[2] * d[2];
      c.w = row_w_[0] * d[0] + row_w_[1] * d[1] + row_w_[2] * d[2];
      c.a[0] = asset_.corner_uv[i][0];
      c.a[1] = asset_.corner_uv[i][1];
      for (int j = 0; j < 4; ++j) c.a[2 + j] = asset_.corner_color.empty() ? 1.0f : asset_.corner_color[i][size_t(j)];
      for (int j = 0; j < 3; ++j) c.a[6 + j] = asset_.corner_normal.empty() ? 0.0f : asset_.corner_normal[i][size_t(j)];
      // bits 0-4: outside the visible frustum (for rejection); 5: outside near or guard band
      unsigned code = 0;
      if (c.w < near_) code |= 1;
      if (c.x > c.w) code |= 2;
      if (c.x < -c.w) code |= 4;
      if (c.y > c.w) code |= 8;
      if (c.y < -c.w) code |= 16;
      if (c.w < near_ || std::fabs(c.x) > kGuardBand * c.w || std::fabs(c.y) > kGuardBand * c.w) code |= 32;
      out_all &= code;
      out_any |= code;
    }
    if (out_all & 31) return;  // wholly outside one plane of the view frustum

    // the face normal (world space, front side), for lighting meshes without normals
    float face_n[3] = {0, 0, 1};
    if (lit_) {
      const Vec3& p0 = asset_.corner_position[3 * t];
      const Vec3& p1 = asset_.corner_position[3 * t + 1];
      const Vec3& p2 = asset_.corner_position[3 * t + 2];
      double e1[3], e2[3], n[3];
      for (int k = 0; k < 3; ++k) { e1[k] = double(p1[size_t(k)]) - p0[size_t(k)]; e2[k] = double(p2[size_t(k)]) - p0[size_t(k)]; }
      cross(e1, e2, n);
      if (normalize(n))
        for (int k = 0; k < 3; ++k) face_n[k] = float(n[k]);
    }

    if (!(out_any & 32)) {
      raster(v[0], v[1], v[2], mat, face_n);
      return;
    }
    ClipVertex poly[2][8];
    int n = 3;
    for (int k = 0; k < 3; ++k) poly[0][k] = v[k];
    int cur = 0;
    for (int plane = 0; plane < 5 && n >= 3; ++plane) {
      n = clip(poly[cur], n, plane, poly[1 - cur]);
      cur = 1 - cur;
    }
    for (int k = 1; k + 1 < n; ++k) raster(poly[cur][0], poly[cur][k], poly[cur][k + 1], mat, face_n);
  }

  double plane_distance(const ClipVertex& v, int plane) const {
    switch (plane) {
      case 0: return v.w - near_;
      case 1: return kGuardBand * v.w - v.x;
      case 2: return kGuardBand * v.w + v.x;
      case 3: return kGuardBand * v.w - v.y;
      default: return kGuardBand * v.w + v.y;
    }
  }

  // Sutherland-Hodgman against one plane; the crossing point is always computed from the inside
  // vertex toward the outside one, so the neighbour sharing the edge gets the very same point
  int clip(const ClipVertex* in, int n, int plane, ClipVertex* out) const {
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const ClipVertex& a = in[i];
      const ClipVertex& b = in[(i + 1) % n];
      double da = plane_distance(a, plane), db = plane_distance(b, plane);
      bool ia = da >= 0, ib = db >= 0;
      if (ia != ib) {
        const ClipVertex& inside = ia ? a : b;
        const ClipVertex& outside = ia ? b : a;
        double di = ia ? da : db, dout = ia ? db : da;
        double s = di / (di - dout);
        ClipVertex& c = out[m++];
        c.x = inside.x + s * (outside.x - inside.x);
        c.y = inside.y + s * (outside.y - inside.y);
        c.w = inside.w + s * (outside.w - inside.w);
        if (plane == 0) c.w = std::max(c.w, near_);
        float fs = float(s);
        for (int k = 0; k < kAttrs; ++k) c.a[k] = inside.a[k] + fs * (outside.a[k] - inside.a[k]);
      }
      if (ib) out[m++] = b;
    }
    return m;
  }

  ScreenVertex project(const ClipVertex& c) const {
    ScreenVertex s;
    s.inv_w = 1.0 / c.w;
    double sx = (c.x * s.inv_w * 0.5 + 0.5) * width_;
    double sy = (0.5 - c.y * s.inv_w * 0.5) * height_;
    s.x = std::llround(sx * double(kSubpixel));
    s.y = std::llround(sy * double(kSubpixel));
    s.a = c.a;
    return s;
  }

  static int64_t floor_div(int64_t a, int64_t b) {
    int64_t q = a / b;
    return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
  }

  struct Setup {
    ScreenVertex v[3];
    int64_t A[3], B[3], bias[3];
    double k[3];  // inv_w_i / area2
    bool back;
    int x0, x1, y0, y1;
  };

  void raster(const ClipVertex& c0, const ClipVertex& c1, const ClipVertex& c2,
              const RenderMaterial& mat, const float face_n[3]) {
    Setup s;
    s.v[0] = project(c0);
    s.v[1] = project(c1);
    s.v[2] = project(c2);
    int64_t area2 = (s.v[1].x - s.v[0].x) * (s.v[2].y - s.v[0].y) -
                    (s.v[1].y - s.v[0].y) * (s.v[2].x - s.v[0].x);
    if (area2 == 0) return;
    // counter-clockwise in y-up NDC is clockwise (negative) in y-down subpixels
    const bool front = area2 < 0;
    if (!front && !mat.double_sided) return;
    s.back = !front;
    if (area2 < 0) {
      std::swap(s.v[1], s.v[2]);
      area2 = -area2;
    }
    int64_t min_x = std::min({s.v[0].x, s.v[1].x, s.v[2].x}), max_x = std::max({s.v[0].x, s.v[1].x, s.v[2].x});
    int64_t min_y = std::min({s.v[0].y, s.v[1].y, s.v[2].y}), max_y = std::max({s.v[0].y, s.v[1].y, s.v[2].y});
    const int64_t half = kSubpixel / 2;
    // pixel x is sampled at x * 256 + 128
    int64_t x0 = -floor_div(-(min_x - half), kSubpixel), x1 = floor_div(max_x - half, kSubpixel);
    int64_t y0 = -floor_div(-(min_y - half), kSubpixel), y1 = floor_div(max_y - half, kSubpixel);
    x0 = std::max<int64_t>(x0, 0);
    y0 = std::max<int64_t>(y0, 0);
    x1 = std::min<int64_t>(x1, width_ - 1);
    y1 = std::min<int64_t>(y1, height_ - 1);
    if (x0 > x1 || y0 > y1) return;
    s.x0 = int(x0); s.x1 = int(x1); s.y0 = int(y0); s.y1 = int(y1);
    for (int i = 0; i < 3; ++i) {
      const ScreenVertex& a = s.v[(i + 1) % 3];
      const ScreenVertex& b = s.v[(i + 2) % 3];
      s.A[i] = a.y - b.y;
      s.B[i] = b.x - a.x;
      // top-left rule: pixels exactly on a left or top edge belong to this triangle
      bool owned = s.A[i] > 0 || (s.A[i] == 0 && s.B[i] > 0);
      s.bias[i] = owned ? 0 : -1;
      s.k[i] = s.v[i].inv_w / double(area2);
    }
    const bool textured = mat.texture >= 0;
    const bool colors = !asset_.corner_color.empty();
    if (textured) {
      if (lit_) colors ? fill<true, true, true>(s, mat, face_n) : fill<true, true, false>(s, mat, face_n);
      else colors ? fill<true, false, true>(s, mat, face_n) : fill<true, false, false>(s, mat, face_n);
    } else {
      if (lit_) colors ? fill<false, true, true>(s, mat, face_n) : fill<false, true, false>(s, mat, face_n);
      else colors ? fill<false, false, true>(s, mat, face_n) : fill<false, false, false>(s, mat, face_n);
    }
  }

  template <bool kTextured, bool kLit, bool kColors>
  void fill(const Setup& s, const RenderMaterial& mat, const float face_n[3]) {
    const float* a0 = s.v[0].a;
    const float* a1 = s.v[1].a;
    const float* a2 = s.v[2].a;
    Sampler sampler;
    double tex_w = 1, tex_h = 1;
    double dsdx = 0, dsdy = 0, dUdx = 0, dUdy = 0, dVdx = 0, dVdy = 0;
    if (kTextured) {
      sampler.tex = &asset_.textures[size_t(mat.texture)];
      sampler.ws = mat.wrap_s;
      sampler.wt = mat.wrap_t;
      tex_w = sampler.tex->levels[0].width;
      tex_h = sampler.tex->levels[0].height;
      // p_i = e_i k_i is linear in the pixel position: its steps give exact uv derivatives
      const float* a[3] = {a0, a1, a2};
      for (int i = 0; i < 3; ++i) {
        double px = double(s.A[i] * kSubpixel) * s.k[i];
        double py = double(s.B[i] * kSubpixel) * s.k[i];
        dsdx += px; dsdy += py;
        dUdx += px * a[i][0]; dUdy += py * a[i][0];
        dVdx += px * a[i][1]; dVdy += py * a[i][1];
      }
    }
    const float cutoff = mat.alpha_mode == AlphaMode::kMask ? mat.alpha_cutoff : 0.5f;
    const bool alpha_test = mat.alpha_mode != AlphaMode::kOpaque;
    const Vec4& factor = mat.base_color_factor;
    const float sign = s.back ? -1.0f : 1.0f;

    const int64_t step_x[3] = {s.A[0] * kSubpixel, s.A[1] * kSubpixel, s.A[2] * kSubpixel};
    const int64_t step_y[3] = {s.B[0] * kSubpixel, s.B[1] * kSubpixel, s.B[2] * kSubpixel};
    const int64_t px0 = int64_t(s.x0) * kSubpixel + kSubpixel / 2;
    const int64_t py0 = int64_t(s.y0) * kSubpixel + kSubpixel / 2;
    int64_t row[3];
    for (int i = 0; i < 3; ++i) {
      const ScreenVertex& a = s.v[(i + 1) % 3];
      row[i] = s.A[i] * (px0 - a.x) + s.B[i] * (py0 - a.y) + s.bias[i];
    }
    for (int y = s.y0; y <= s.y1; ++y) {
      int64_t e0 = row[0], e1 = row[1], e2 = row[2];
      size_t pix = size_t(y) * width_ + size_t(s.x0);
      for (int x = s.x0; x <= s.x1; ++x, ++pix, e0 += step_x[0], e1 += step_x[1], e2 += step_x[2]) {
        if ((e0 | e1 | e2) < 0) continue;
        double p0 = double(e0 - s.bias[0]) * s.k[0];
        double p1 = double(e1 - s.bias[1]) * s.k[1];
        double p2 = double(e2 - s.bias[2]) * s.k[2];
        double sum = p0 + p1 + p2;
        float depth = float(sum);
        if (!(depth > 0.0f) || depth < depth_[pix]) continue;
        double inv = 1.0 / sum;
        float b0 = float(p0 * inv), b1 = float(p1 * inv), b2 = float(p2 * inv);
        float c[4] = {factor[0], factor[1], factor[2], factor[3]};
        if (kColors) {
          for (int k = 0; k < 4; ++k) c[k] *= b0 * a0[2 + k] + b1 * a1[2 + k] + b2 * a2[2 + k];
        }
        if (kTextured) {
          double u = double(b0) * a0[0] + double(b1) * a1[0] + double(b2) * a2[0];
          double v = double(b0) * a0[1] + double(b1) * a1[1] + double(b2) * a2[1];
          double dudx = (dUdx - u * dsdx) * inv, dudy = (dUdy - u * dsdy) * inv;
          double dvdx = (dVdx - v * dsdx) * inv, dvdy = (dVdy - v * dsdy) * inv;
          double rx = (dudx * tex_w) * (dudx * tex_w) + (dvdx * tex_h) * (dvdx * tex_h);
          double ry = (dudy * tex_w) * (dudy * tex_w) + (dvdy * tex_h) * (dvdy * tex_h);
          double rho2 = std::max(rx, ry);
          float lod = rho2 > 1.0 ? 0.5f * std::log2(float(rho2)) : 0.0f;
          float t[4];
          sample(sampler, u, v, lod, t);
          for (int k = 0; k < 4; ++k) c[k] *= t[k];
        }
        if (alpha_test && c[3] < cutoff) continue;
        if (kLit) {
          float n[3];
          for (int k = 0; k < 3; ++k) n[k] = b0 * a0[6 + k] + b1 * a1[6 + k] + b2 * a2[6 + k];
          float len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
          if (len2 > 1e-12f) {
            float il = sign / std::sqrt(len2);
            for (int k = 0; k < 3; ++k) n[k] *= il;
          } else {
            for (int k = 0; k < 3; ++k) n[k] = sign * face_n[k];
          }
          float ndl = n[0] * light_[0] + n[1] * light_[1] + n[2] * light_[2];
          float shade = kAmbient + kDiffuse * std::max(0.0f, ndl);
          for (int k = 0; k < 3; ++k) c[k] *= shade;
        }
        uint32_t packed = pack(encode(encode_, c[0]), encode(encode_, c[1]), encode(encode_, c[2]));
        // equal depth: the smaller colour wins, so the outcome does not depend on draw order
        if (depth == depth_[pix] && packed >= color_[pix]) continue;
        depth_[pix] = depth;
        color_[pix] = packed;
        coverage_[pix] = 1;
      }
      for (int i = 0; i < 3; ++i) row[i] += step_y[i];
    }
  }

  const PreparedAsset& asset_;
  const int width_, height_;
  const bool lit_;
  const uint8_t* encode_;
  double eye_[3];
  double row_x_[3], row_y_[3], row_w_[3];
  double near_ = 1e-3;
  float light_[3];
  std::vector<float> depth_;  // 1/w of the kept fragment, 0 = nothing
  std::vector<uint32_t> color_;
  std::vector<uint8_t> coverage_;
};

}  // namespace

RenderImage render(const PreparedAsset& asset, const Camera& camera, int width, int height,
                   RenderMode mode) {
  assert(width >= 1 && height >= 1 && width <= kMaxRenderSize && height <= kMaxRenderSize);
  Rasterizer r(asset, camera, width, height, mode);
  r.draw_all();
  return r.finish();
}

Status write_png(const std::string& path, const RenderImage& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgba.size() != size_t(4) * image.width * image.height)
    return invalid_input("write_png: the image is empty or inconsistent");
  if (!stbi_write_png(path.c_str(), image.width, image.height, 4, image.rgba.data(), 4 * image.width))
    return io_error("cannot write " + path);
  return Status::ok();
}

}  // namespace veneer::core
