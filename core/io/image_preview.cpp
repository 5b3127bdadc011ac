// Decoding and encoding go through libpng (its simplified API) and libjpeg-turbo (TurboJPEG):
// these are uploaded, untrusted images, and both libraries are maintained and fuzzed for such
// input, where stb_image is not (a 600-byte JPEG made the stb_image build in Debian's libraries
// read out of bounds: tests/data/fuzz-regressions/preview-stb-jpeg-segv.jpg). Only the scaling,
// plain arithmetic on buffers of known size, is stb's.
#include "core/io/image_preview.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <png.h>
#include <stb_image_resize.h>
#include <turbojpeg.h>

#include "core/io/image_info.h"

namespace veneer::core {
namespace {

struct Pixels {
  int width = 0, height = 0, channels = 0;  // channels: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA
  std::vector<uint8_t> data;
};

Status too_big(uint64_t w, uint64_t h) {
  return too_large("image of " + std::to_string(w) + "x" + std::to_string(h) + " pixels is too large to preview");
}

// A read that fails frees what it allocated; the destructor covers every return.
struct PngReader {
  png_image image;
  PngReader() {
    std::memset(&image, 0, sizeof image);
    image.version = PNG_IMAGE_VERSION;
  }
  ~PngReader() { png_image_free(&image); }
};

// The decoders: with `too_small` (make_preview) an image no larger than max_side is not decoded
// and sets it; without (decode_rgba) every image is, a JPEG at the smallest DCT scaling that
// keeps max_side.
Result<Pixels> decode_png(const std::vector<uint8_t>& bytes, const PreviewOptions& o, bool* too_small) {
  PngReader r;
  if (!png_image_begin_read_from_memory(&r.image, bytes.data(), bytes.size())) return corrupt("PNG header does not parse");
  const uint64_t w = r.image.width, h = r.image.height;
  if (w == 0 || h == 0) return corrupt("PNG has no pixels");
  if (too_small && std::max(w, h) <= uint64_t(o.max_side)) {
    *too_small = true;
    return Pixels{};
  }
  if (w * h > o.max_source_pixels) return too_big(w, h);
  const bool colour = r.image.format & PNG_FORMAT_FLAG_COLOR, alpha = r.image.format & PNG_FORMAT_FLAG_ALPHA;
  r.image.format = colour ? (alpha ? PNG_FORMAT_RGBA : PNG_FORMAT_RGB) : (alpha ? PNG_FORMAT_GA : PNG_FORMAT_GRAY);
  Pixels p;
  p.width = int(w);
  p.height = int(h);
  p.channels = int(PNG_IMAGE_PIXEL_CHANNELS(r.image.format));
  p.data.resize(size_t(PNG_IMAGE_SIZE(r.image)));
  if (!png_image_finish_read(&r.image, nullptr, p.data.data(), 0, nullptr)) return corrupt("PNG does not decode");
  return p;
}

struct Tj {
  tjhandle h;
  explicit Tj(tjhandle handle) : h(handle) {}
  ~Tj() {
    if (h) tjDestroy(h);
  }
};

Result<Pixels> decode_jpeg(const std::vector<uint8_t>& bytes, const PreviewOptions& o, bool* too_small) {
  Tj tj(tjInitDecompress());
  if (!tj.h) return internal_error("cannot start a JPEG decoder");
  int w = 0, h = 0, subsamp = 0, space = 0;
  if (bytes.size() > 0xffffffffu || tjDecompressHeader3(tj.h, bytes.data(), (unsigned long)bytes.size(), &w, &h, &subsamp, &space) != 0 ||
      w <= 0 || h <= 0)
    return corrupt("JPEG header does not parse");
  if (too_small && std::max(w, h) <= o.max_side) {
    *too_small = true;
    return Pixels{};
  }
  if (uint64_t(w) * uint64_t(h) > o.max_source_pixels) return too_big(uint64_t(w), uint64_t(h));
  if (space == TJCS_CMYK || space == TJCS_YCCK) return Status(StatusCode::kUnsupportedFormat, "no preview of a CMYK JPEG");
  if (!too_small) {
    int n = 0;
    const tjscalingfactor* f = tjGetScalingFactors(&n);
    int best_w = w, best_h = h;
    for (int i = 0; f && i < n; ++i) {
      const int sw = TJSCALED(w, f[i]), sh = TJSCALED(h, f[i]);
      if (std::max(sw, sh) >= o.max_side && sw * uint64_t(sh) < best_w * uint64_t(best_h)) best_w = sw, best_h = sh;
    }
    w = best_w;
    h = best_h;
  }
  Pixels p;
  p.width = w;
  p.height = h;
  p.channels = space == TJCS_GRAY ? 1 : 3;
  p.data.resize(size_t(w) * size_t(h) * size_t(p.channels));
  // a warning (corrupt data the decoder could step over) counts as an error: no half image
  if (tjDecompress2(tj.h, bytes.data(), (unsigned long)bytes.size(), p.data.data(), w, 0, h, p.channels == 1 ? TJPF_GRAY : TJPF_RGB,
                    TJFLAG_STOPONWARNING) != 0)
    return corrupt("JPEG does not decode");
  return p;
}

Status encode_jpeg(const Pixels& p, int quality, std::vector<uint8_t>* out) {
  Tj tj(tjInitCompress());
  if (!tj.h) return internal_error("cannot start a JPEG encoder");
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  const bool grey = p.channels == 1;
  if (tjCompress2(tj.h, p.data.data(), p.width, 0, p.height, grey ? TJPF_GRAY : TJPF_RGB, &buf, &size, grey ? TJSAMP_GRAY : TJSAMP_420,
                  std::clamp(quality, 1, 100), 0) != 0) {
    if (buf) tjFree(buf);
    return internal_error("JPEG encoding failed");
  }
  out->assign(buf, buf + size);
  tjFree(buf);
  return Status::ok();
}

Status encode_png(const Pixels& p, std::vector<uint8_t>* out) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(p.width);
  image.height = png_uint_32(p.height);
  image.format = p.channels == 4 ? PNG_FORMAT_RGBA : p.channels == 3 ? PNG_FORMAT_RGB : p.channels == 2 ? PNG_FORMAT_GA : PNG_FORMAT_GRAY;
  png_alloc_size_t size = 0;
  if (!png_image_write_to_memory(&image, nullptr, &size, 0, p.data.data(), 0, nullptr)) return internal_error("PNG encoding failed");
  out->resize(size_t(size));
  if (!png_image_write_to_memory(&image, out->data(), &size, 0, p.data.data(), 0, nullptr)) return internal_error("PNG encoding failed");
  out->resize(size_t(size));
  return Status::ok();
}

// `src` box-filtered to dst_w x dst_h (alpha, if any, as stb's alpha channel).
Result<Pixels> resize(const Pixels& src, int dst_w, int dst_h) {
  const int n = src.channels;
  Pixels small;
  small.width = dst_w;
  small.height = dst_h;
  small.channels = n;
  small.data.resize(size_t(dst_w) * size_t(dst_h) * size_t(n));
  const int alpha = n == 2 ? 1 : n == 4 ? 3 : STBIR_ALPHA_CHANNEL_NONE;
  if (!stbir_resize_uint8_generic(src.data.data(), src.width, src.height, 0, small.data.data(), dst_w, dst_h, 0, n, alpha, 0,
                                  STBIR_EDGE_CLAMP, STBIR_FILTER_BOX, STBIR_COLORSPACE_LINEAR, nullptr))
    return internal_error("image resize failed");
  return small;
}

Result<Pixels> decode(const Image& source, const PreviewOptions& options, bool* too_small) {
  const std::string mime = sniff_image_mime(source.bytes, source.mime_type);
  if (mime != "image/png" && mime != "image/jpeg")
    return Status(StatusCode::kUnsupportedFormat,
                  "cannot decode " + (mime.empty() ? std::string("an unknown format") : mime) + " (PNG and JPEG only)");
  if (options.max_side < 1) return invalid_input("the image side asked for must be at least one pixel");
  return mime == "image/png" ? decode_png(source.bytes, options, too_small) : decode_jpeg(source.bytes, options, too_small);
}

}  // namespace

Result<DecodedImage> decode_rgba(const Image& source, int max_side, uint64_t max_source_pixels) {
  PreviewOptions o;
  o.max_side = max_side;
  o.max_source_pixels = max_source_pixels;
  auto decoded = decode(source, o, nullptr);
  if (!decoded.is_ok()) return decoded.status();
  Pixels* p = &*decoded;
  Pixels small;
  if (std::max(p->width, p->height) > max_side) {
    const double scale = double(max_side) / double(std::max(p->width, p->height));
    auto r = resize(*p, std::max(1, int(std::lround(p->width * scale))), std::max(1, int(std::lround(p->height * scale))));
    if (!r.is_ok()) return r.status();
    small = std::move(*r);
    p = &small;
  }
  DecodedImage out;
  out.width = p->width;
  out.height = p->height;
  out.rgba.resize(size_t(p->width) * size_t(p->height) * 4);
  const int n = p->channels;
  for (size_t i = 0, count = size_t(p->width) * size_t(p->height); i < count; ++i) {
    const uint8_t* s = &p->data[i * size_t(n)];
    uint8_t* d = &out.rgba[i * 4];
    d[0] = s[0];
    d[1] = n >= 3 ? s[1] : s[0];
    d[2] = n >= 3 ? s[2] : s[0];
    d[3] = n == 4 ? s[3] : n == 2 ? s[1] : 255;
  }
  return out;
}

Result<Preview> make_preview(const Image& source, const PreviewOptions& options) {
  bool too_small = false;
  auto decoded = decode(source, options, &too_small);
  if (!decoded.is_ok()) return decoded.status();
  if (too_small) return Status(StatusCode::kUnsupportedFormat, "image is no larger than its preview would be");
  Pixels& src = *decoded;

  const int w = src.width, h = src.height, n = src.channels;
  const double scale = double(options.max_side) / double(std::max(w, h));
  Preview out;
  out.source_width = w;
  out.source_height = h;
  out.width = std::max(1, int(std::lround(w * scale)));
  out.height = std::max(1, int(std::lround(h * scale)));
  auto resized = resize(src, out.width, out.height);
  if (!resized.is_ok()) return resized.status();
  Pixels& small = *resized;
  src.data = {};
  const int alpha = n == 2 ? 1 : n == 4 ? 3 : STBIR_ALPHA_CHANNEL_NONE;

  bool opaque = true;
  if (alpha != STBIR_ALPHA_CHANNEL_NONE)
    for (size_t i = size_t(alpha); i < small.data.size() && opaque; i += size_t(n)) opaque = small.data[i] == 255;
  out.image.name = source.name;
  if (opaque) {
    if (alpha != STBIR_ALPHA_CHANNEL_NONE) {  // drop the alpha channel a JPEG cannot carry
      size_t k = 0;
      for (size_t i = 0; i < small.data.size(); i += size_t(n))
        for (int c = 0; c < n - 1; ++c) small.data[k++] = small.data[i + size_t(c)];
      small.data.resize(k);
      small.channels = n - 1;
    }
    out.image.mime_type = "image/jpeg";
    VENEER_RETURN_IF_ERROR(encode_jpeg(small, options.jpeg_quality, &out.image.bytes));
  } else {
    out.image.mime_type = "image/png";
    VENEER_RETURN_IF_ERROR(encode_png(small, &out.image.bytes));
  }
  return out;
}

}  // namespace veneer::core
