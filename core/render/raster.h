// A deterministic CPU rasterizer for textured assets: the camera rig and renderer behind
// `veneer eval` (core/render/eval.h).
//
// What it draws: every triangle of an Asset with its glTF base colour (baseColorFactor x
// baseColorTexture x vertex colour), either unlit or with one fixed directional light. It is a
// measuring stick, not a viewer: the only goals are that two renders of the same surface give the
// same bits and that a render resembles what a glTF viewer shows for the base colour.
//
// Determinism (same binary + same inputs = same bits; no threads, no global mutable state):
//   - Screen positions are snapped to 1/256 pixel and coverage is decided by exact 64-bit integer
//     edge functions with the top-left fill rule, so a pixel on an edge shared by two triangles
//     is drawn by exactly one of them, whatever their order.
//   - prepare_asset() rotates the corners of each triangle into a canonical order (smallest
//     rotation by corner values), so interpolation sums run in the same order however the wedges,
//     positions or triangle corners were permuted.
//   - The depth test keeps the fragment with the largest 1/w (the nearest); on an exact tie it
//     keeps the fragment whose packed RGBA is smaller. The result at each pixel is therefore the
//     minimum of a total order over its fragments and does not depend on triangle order, even for
//     coplanar overlapping triangles of different parts.
//   - Sampling one pixel centre per pixel; no anti-aliasing.
//
// Texturing:
//   - Texture bytes are sRGB: decoded to linear float once, a box-filtered mip pyramid is built
//     in linear space, and the shaded colour is encoded back to sRGB (exact table, 2^16 entries).
//     Vertex colours and baseColorFactor are linear, as glTF says.
//   - Mip level per pixel from the analytic screen-space derivatives of the perspective-correct
//     UV (the larger of |d(uv)/dx| and |d(uv)/dy| in texels, as GL's rho), trilinear: bilinear in
//     the two nearest levels, blended. Per-pixel rather than per-triangle so that a decimated
//     candidate, whose triangles differ, picks the same level as the reference wherever its UV
//     mapping is the same. Sampler filters (NEAREST...) are ignored; wrap modes are honoured.
//   - glTF UV (0,0) is the top-left texel of the image (the first row stb decodes).
//   - KHR_texture_transform on baseColorTexture (offset, rotation, scale, texCoord) is applied to
//     the corner UVs (it is affine, so per corner is exact).
//   - alphaMode MASK discards fragments with alpha < alphaCutoff (default 0.5). BLEND is treated
//     as MASK with cutoff 0.5: order-independent and deterministic, at the price of hard edges.
//     OPAQUE ignores alpha. Output pixels are always opaque.
//
// Lighting (RenderMode::kLit): colour = base x (0.3 + 0.7 max(0, n.l)), l fixed in camera space
// (from the upper left, slightly toward the viewer), n the interpolated wedge normal normalised,
// or the face normal when the mesh has no normals (or the interpolated one vanishes). Back faces
// of doubleSided materials use the flipped normal; back faces of other materials are culled.
//
// Background: constant sRGB grey (128,128,128), coverage 0.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/asset.h"
#include "core/status.h"

namespace veneer::core {

enum class RenderMode { kUnlit, kLit };

// "unlit" / "lit".
const char* render_mode_name(RenderMode mode);

inline constexpr uint8_t kRenderBackground = 128;  // sRGB grey of pixels nothing covers
inline constexpr int kMaxRenderSize = 16384;         // largest width or height render() accepts

// A pinhole camera looking from `eye` at `target`. World units are the asset's.
struct Camera {
  Vec3 eye{0, 0, 1};
  Vec3 target{0, 0, 0};
  Vec3 up{0, 1, 0};
  double fov_y = 0.6981317007977318;  // vertical field of view, radians (40 degrees)
  // Near clip distance along the view direction (> 0); geometry closer is clipped away exactly.
  double near_plane = 0.01;
  // Farthest depth of the framed bounds. Informational: nothing is clipped at far (depth is 1/w).
  double far_plane = 100.0;
  // Where the view sits on the rig, for reports (degrees; azimuth 0 looks from +Z, 90 from +X).
  double azimuth_deg = 0.0;
  double elevation_deg = 0.0;
};

// The evaluation rig, depending only on `reference_bounds` and the image aspect:
//   count = 10 (the default): 8 views around the model (azimuth every 45 degrees from 0,
//   elevation 15 degrees) and 2 from above (elevation 55 degrees, azimuths 30 and 210).
//   Other counts: count/5 rounded (at least 1 when count >= 5, else 0) views from above, evenly
//   spread from azimuth 30, and the rest evenly around at 15 degrees.
// Every camera looks at the centre of the bounds with a 40-degree vertical field of view from
// the distance at which the bounding sphere (radius = diagonal / 2) fits both the vertical and
// horizontal field of view with a 5% margin; up is +Y (glTF). Empty bounds frame a unit sphere.
// Preconditions: count >= 1, width >= 1, height >= 1.
std::vector<Camera> make_views(const Bounds& reference_bounds, int count, int width, int height);

enum class AlphaMode { kOpaque, kMask, kBlend };
enum class WrapMode { kRepeat, kClampToEdge, kMirroredRepeat };

// One mip level: linear-light RGBA floats (alpha not premultiplied), row-major, row 0 on top.
struct TextureLevel {
  int width = 0;
  int height = 0;
  std::vector<float> texels;  // 4 * width * height
};

// A decoded image with its mip pyramid: level 0 is the image, each next level halves both
// sizes (rounded down, at least 1) by averaging 2x2 texels, down to 1x1.
struct RenderTexture {
  std::vector<TextureLevel> levels;
};

// The base colour part of a glTF material, resolved.
struct RenderMaterial {
  Vec4 base_color_factor{1, 1, 1, 1};  // linear RGBA
  int texture = -1;                    // index into PreparedAsset::textures, -1 for none
  WrapMode wrap_s = WrapMode::kRepeat;
  WrapMode wrap_t = WrapMode::kRepeat;
  int uv_set = 0;                      // TEXCOORD_n the texture reads (after KHR_texture_transform)
  // KHR_texture_transform as u' = m[0] u + m[1] v + m[2], v' = m[3] u + m[4] v + m[5].
  std::array<float, 6> uv_transform{1, 0, 0, 0, 1, 0};
  AlphaMode alpha_mode = AlphaMode::kOpaque;
  float alpha_cutoff = 0.5f;  // MASK only; BLEND uses 0.5
  bool double_sided = false;
};

// An asset turned into what render() reads, built once and rendered from many cameras.
// Triangles are expanded to corners (3 per triangle) in canonical corner order. Memory: about
// 64-148 bytes per triangle (by which attributes the mesh has) and 21 bytes per texel of each
// base colour image (float RGBA plus mips).
struct PreparedAsset {
  std::vector<RenderTexture> textures;
  std::vector<RenderMaterial> materials;     // the asset's, then one default material at the end
  std::vector<Vec3> corner_position;         // 3 per triangle
  std::vector<Vec2> corner_uv;               // 3 per triangle, the material's set, transformed
  std::vector<Vec4> corner_color;            // 3 per triangle, or empty (then white)
  std::vector<Vec3> corner_normal;           // 3 per triangle, or empty (then face normals)
  std::vector<uint32_t> triangle_material;   // index into materials, always valid
  Bounds bounds;                             // of the positions triangles use (bounding_box())
  std::vector<std::string> warnings;         // images not decoded, material indices repaired...

  size_t triangle_count() const { return triangle_material.size(); }
};

// Resolves materials, decodes base colour images (stb) and expands the triangles.
// Errors: kCorrupt when the mesh is inconsistent (index out of range, attribute arrays of the
// wrong length), kInvalidInput for a non-finite position, UV, normal or colour. Problems in the
// material JSON or image bytes are not errors: the part falls back (no texture, default material)
// and a warning says so, because the render should still show what is there.
Result<PreparedAsset> prepare_asset(const Asset& asset);

// An 8-bit sRGB RGBA image (always opaque) with one coverage flag per pixel.
struct RenderImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;      // 4 * width * height, row-major, row 0 on top
  std::vector<uint8_t> coverage;  // width * height; 1 where a triangle was drawn, 0 background
};

// Renders `asset` seen by `camera` into a width x height image.
// Preconditions: 1 <= width, height <= kMaxRenderSize. Never fails; output depends only on the
// arguments (see the determinism notes above).
RenderImage render(const PreparedAsset& asset, const Camera& camera, int width, int height,
                   RenderMode mode);

// Writes the image as an RGBA PNG. Errors: kIoError when the file cannot be written.
Status write_png(const std::string& path, const RenderImage& image);

}  // namespace veneer::core
