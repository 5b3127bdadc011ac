// libFuzzer target: texture previews (core/io/image_preview.h) of arbitrary bytes, as a build
// makes them from an upload's images: stb_image decodes untrusted PNG and JPEG here. Previews of
// 16 pixels, so the small seeds (tests/data/fuzz-seeds/preview-*) are resized too.
#include <cstddef>
#include <cstdint>

#include "core/io/image_info.h"
#include "core/io/image_preview.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  veneer::core::Image im;
  im.bytes.assign(data, data + size);
  im.mime_type = veneer::core::sniff_image_mime(im.bytes, "image/png");
  veneer::core::PreviewOptions o;
  o.max_side = 16;
  o.max_source_pixels = 1u << 22;  // 4 M: keeps each run fast
  auto p = veneer::core::make_preview(im, o);
  if (p.is_ok()) {
    int w = 0, h = 0, c = 0;
    // what it wrote must be an image of the size it says
    if (!veneer::core::image_dimensions(p->image.bytes, &w, &h, &c) || w != p->width || h != p->height ||
        std::max(w, h) != o.max_side)
      __builtin_trap();
  }
  return 0;
}
