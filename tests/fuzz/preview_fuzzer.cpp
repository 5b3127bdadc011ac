// libFuzzer target: texture previews (core/io/image_preview.h) of arbitrary bytes, as a build
// makes them from an upload's images (libpng and libjpeg-turbo decode untrusted PNG and JPEG
// here), and the decoded pixels texture_contrast() reads. Previews of 16 pixels, so the small
// seeds (tests/data/fuzz-seeds/preview-*) are resized too.
#include <algorithm>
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
  auto d = veneer::core::decode_rgba(im, o.max_side, o.max_source_pixels);
  if (d.is_ok() && (d->width < 1 || d->height < 1 || std::max(d->width, d->height) > o.max_side ||
                    d->rgba.size() != size_t(d->width) * size_t(d->height) * 4))
    __builtin_trap();
  return 0;
}
