#include "core/io/image_preview.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <memory>
#include <string>

#include <stb_image.h>
#include <stb_image_resize.h>
#include <stb_image_write.h>

#include "core/io/image_info.h"

namespace veneer::core {
namespace {

void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  const auto* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}

}  // namespace

Result<Preview> make_preview(const Image& source, const PreviewOptions& options) {
  const std::string mime = sniff_image_mime(source.bytes, source.mime_type);
  if (mime != "image/png" && mime != "image/jpeg")
    return Status(StatusCode::kUnsupportedFormat, "no preview of " + (mime.empty() ? std::string("an unknown format") : mime));
  if (options.max_side < 1) return invalid_input("preview size must be at least one pixel");
  int w = 0, h = 0, channels = 0;
  if (!image_dimensions(source.bytes, &w, &h, &channels) || w <= 0 || h <= 0) {
    // stb also refuses headers beyond a gigabyte of pixels: say so for a PNG, whose size is
    // at a fixed place
    const auto& b = source.bytes;
    if (mime == "image/png" && b.size() >= 24) {
      auto be32 = [&](size_t at) { return uint64_t(b[at]) << 24 | uint64_t(b[at + 1]) << 16 | uint64_t(b[at + 2]) << 8 | b[at + 3]; };
      if (be32(16) * be32(20) > options.max_source_pixels)
        return too_large("image of " + std::to_string(be32(16)) + "x" + std::to_string(be32(20)) + " pixels is too large to preview");
    }
    return corrupt("image header does not parse");
  }
  if (std::max(w, h) <= options.max_side)
    return Status(StatusCode::kUnsupportedFormat, "image is no larger than its preview would be");
  if (uint64_t(w) * uint64_t(h) > options.max_source_pixels)
    return too_large("image of " + std::to_string(w) + "x" + std::to_string(h) + " pixels is too large to preview");

  // grey and grey+alpha stay as they are; palette and RGB decode to RGB(A)
  const int want = channels <= 2 ? channels : channels == 4 ? 4 : 3;
  int dw = 0, dh = 0, dc = 0;
  std::unique_ptr<stbi_uc, void (*)(void*)> pixels(
      stbi_load_from_memory(source.bytes.data(), int(source.bytes.size()), &dw, &dh, &dc, want), stbi_image_free);
  if (!pixels || dw != w || dh != h) return corrupt("image does not decode");

  const double scale = double(options.max_side) / double(std::max(w, h));
  Preview out;
  out.source_width = w;
  out.source_height = h;
  out.width = std::max(1, int(std::lround(w * scale)));
  out.height = std::max(1, int(std::lround(h * scale)));
  std::vector<uint8_t> small(size_t(out.width) * size_t(out.height) * size_t(want));
  const int alpha = want == 2 ? 1 : want == 4 ? 3 : STBIR_ALPHA_CHANNEL_NONE;
  if (!stbir_resize_uint8_generic(pixels.get(), w, h, 0, small.data(), out.width, out.height, 0, want, alpha, 0,
                                  STBIR_EDGE_CLAMP, STBIR_FILTER_BOX, STBIR_COLORSPACE_LINEAR, nullptr))
    return internal_error("image resize failed");
  pixels.reset();

  bool opaque = true;
  if (alpha != STBIR_ALPHA_CHANNEL_NONE)
    for (size_t i = size_t(alpha); i < small.size() && opaque; i += size_t(want)) opaque = small[i] == 255;
  out.image.name = source.name;
  if (opaque) {
    // drop the alpha channel a JPEG cannot carry
    int comp = want;
    if (alpha != STBIR_ALPHA_CHANNEL_NONE) {
      comp = want - 1;
      size_t n = 0;
      for (size_t i = 0; i < small.size(); i += size_t(want))
        for (int k = 0; k < comp; ++k) small[n++] = small[i + size_t(k)];
      small.resize(n);
    }
    out.image.mime_type = "image/jpeg";
    if (!stbi_write_jpg_to_func(append_bytes, &out.image.bytes, out.width, out.height, comp, small.data(),
                                std::clamp(options.jpeg_quality, 1, 100)))
      return internal_error("JPEG encoding failed");
  } else {
    out.image.mime_type = "image/png";
    if (!stbi_write_png_to_func(append_bytes, &out.image.bytes, out.width, out.height, want, small.data(), out.width * want))
      return internal_error("PNG encoding failed");
  }
  return out;
}

}  // namespace veneer::core
