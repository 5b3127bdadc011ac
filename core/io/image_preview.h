// Small stand-ins for a model's texture images: what a client can show on its first frames,
// long before the full images arrive (a furniture model's textures are usually ten times the
// bytes of its whole geometry).
#pragma once

#include <cstdint>

#include "core/asset.h"
#include "core/status.h"

namespace veneer::core {

struct PreviewOptions {
  int max_side = 256;        // the preview's longer side, in pixels
  int jpeg_quality = 80;     // for images without transparency
  // Images with more pixels than this are not decoded (a header may claim any size).
  uint64_t max_source_pixels = uint64_t(1) << 26;  // 64 M
};

struct Preview {
  Image image;          // name as the source's, mime_type "image/jpeg" or "image/png"
  int width = 0, height = 0;
  int source_width = 0, source_height = 0;
};

// A downscaled copy of `source` whose longer side is options.max_side (the aspect ratio kept,
// each side at least one pixel), box-filtered (stb_image_resize, in the image's own encoding).
// It is a JPEG when every pixel is opaque, else a PNG with the alpha channel; grey stays grey.
// Decoding is libpng's and libjpeg-turbo's, never stb_image's: the bytes are an upload's.
// Errors (the caller then serves the full image alone): kUnsupportedFormat for a format other
// than PNG and JPEG (WebP, KTX2, ...), a CMYK JPEG, or an image already no larger than the
// preview would be; kTooLarge beyond max_source_pixels; kCorrupt for bytes that do not decode;
// kInvalidInput for max_side < 1.
Result<Preview> make_preview(const Image& source, const PreviewOptions& options = {});

// `source` decoded as above into 8-bit RGBA (grey expanded, alpha 255 where the image has none)
// and, when its longer side is above max_side pixels, box-filtered down to it (the aspect ratio
// kept; a JPEG is decoded at the smallest DCT scaling that keeps max_side first). For reading a
// texture's content (texture_contrast()). Errors: kUnsupportedFormat for a format other than
// PNG and JPEG or a CMYK JPEG; kTooLarge beyond max_source_pixels; kCorrupt for bytes that do
// not decode; kInvalidInput for max_side < 1. A small image is returned as it is.
struct DecodedImage {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // width * height * 4, rows top to bottom
};
Result<DecodedImage> decode_rgba(const Image& source, int max_side, uint64_t max_source_pixels = uint64_t(1) << 26);

}  // namespace veneer::core
