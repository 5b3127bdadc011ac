// How much a texture slide shows, per material: the weight decimate() gives the texture-slide
// term of each material's faces (DecimateOptions::material_texture_weight).
//
// A slide of the texture by a distance d (in object space) changes a pixel's luminance L by
// about |grad L| d, so its squared cost is |grad L|^2 d^2. The ranking prices d^2 alone (times
// texture_weight); this weighs it, per material, by the mean of |grad L|^2 over the material's
// faces (per object-space unit, L as seen: base colour factor times texture, composited over
// mid-grey where the material is see-through) against a reference gradient. A wicker weave of
// dark strands on a see-through background then counts for far more than a frame in one plain
// brown from the same atlas.
#pragma once

#include <vector>

#include "core/asset.h"

namespace veneer::core {

struct TextureContrastOptions {
  // the base colour images are read box-filtered down to this longer side: the scale at which
  // a showroom sees them (a texel of a 1024 image is finer than a pixel of a whole chair)
  int image_side = 256;
  // the gradient that weighs 1, in luma levels (0..255) per thousandth of the bounding-box
  // diagonal (the furniture set's opaque materials measure 0.5-2.6; texture_weight's default
  // was tuned with this one)
  double reference_gradient = 1.0;
  // every weight is clamped to [min_weight, max_weight]: a slide never becomes free and never
  // dwarfs the shape terms (sofa_03's fringe measures 16 levels per thousandth, 265 unclamped;
  // WickerChair's weave 3.7, 14)
  double min_weight = 0.1, max_weight = 4.0;
};

// One weight per entry of asset.materials, or empty when no material has a base colour texture
// that decodes. A material without one (a plain colour, its texture on another UV set than the
// slide term's set 0, an image that is not a PNG or JPEG that decodes, or one of more than
// 4096 x 4096 pixels) weighs 1: what its slides change is not known. REPEAT wrapping;
// KHR_texture_transform is not applied. The asset's own indices must be in range (as import
// and decimate() check); its materials, textures and images may be anything: what does not
// parse or decode weighs 1. Never fails.
std::vector<double> texture_contrast(const Asset& asset, const TextureContrastOptions& options = {});

}  // namespace veneer::core
