// Texture previews (core/io/image_preview.h): the size, format and colours of the small copy,
// and what has none.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include <png.h>
#include <stb_image.h>
#include <stb_image_write.h>
#include <turbojpeg.h>
#include <zlib.h>

#include "core/io/image_preview.h"

namespace veneer {
namespace {

void append(void* ctx, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(ctx);
  out->insert(out->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
}

// A w x h image with `comp` channels: red and green ramps, blue 80, alpha from `alpha(x, y)`.
template <class Alpha>
std::vector<uint8_t> pixels(int w, int h, int comp, Alpha alpha) {
  std::vector<uint8_t> p(size_t(w) * size_t(h) * size_t(comp));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* q = &p[(size_t(y) * size_t(w) + size_t(x)) * size_t(comp)];
      const uint8_t r = uint8_t(255 * x / (w - 1)), g = uint8_t(255 * y / (h - 1));
      if (comp <= 2) {
        q[0] = uint8_t((r + g) / 2);
        if (comp == 2) q[1] = alpha(x, y);
      } else {
        q[0] = r, q[1] = g, q[2] = 80;
        if (comp == 4) q[3] = alpha(x, y);
      }
    }
  return p;
}
uint8_t opaque(int, int) { return 255; }

core::Image png(int w, int h, int comp, const std::vector<uint8_t>& px) {
  core::Image im;
  im.name = "test";
  im.mime_type = "image/png";
  EXPECT_TRUE(stbi_write_png_to_func(append, &im.bytes, w, h, comp, px.data(), w * comp));
  return im;
}
core::Image jpeg(int w, int h, const std::vector<uint8_t>& px) {
  core::Image im;
  im.mime_type = "image/jpeg";
  EXPECT_TRUE(stbi_write_jpg_to_func(append, &im.bytes, w, h, 3, px.data(), 95));
  return im;
}

struct Decoded {
  int w = 0, h = 0, comp = 0;
  std::vector<uint8_t> px;
};
Decoded decode(const std::vector<uint8_t>& bytes) {
  Decoded d;
  stbi_uc* p = stbi_load_from_memory(bytes.data(), int(bytes.size()), &d.w, &d.h, &d.comp, 0);
  if (p) d.px.assign(p, p + size_t(d.w) * size_t(d.h) * size_t(d.comp)), stbi_image_free(p);
  return d;
}
// `p` is a preview in `mime` with `comp` channels.
void expect_format(const Result<core::Preview>& p, const char* mime, int comp) {
  ASSERT_TRUE(p.is_ok()) << p.status().to_string();
  EXPECT_EQ(p->image.mime_type, mime);
  EXPECT_EQ(decode(p->image.bytes).comp, comp);
}
double mean(const Decoded& d, int channel) {
  double s = 0;
  for (size_t i = size_t(channel); i < d.px.size(); i += size_t(d.comp)) s += d.px[i];
  return s / double(d.w * d.h);
}

TEST(Preview, AnOpaqueImageBecomesASmallJpegWithItsAspectAndColours) {
  for (bool from_png : {true, false}) {
    SCOPED_TRACE(from_png ? "png" : "jpeg");
    const std::vector<uint8_t> px = pixels(1000, 500, 3, opaque);
    const core::Image src = from_png ? png(1000, 500, 3, px) : jpeg(1000, 500, px);
    auto p = core::make_preview(src);
    ASSERT_TRUE(p.is_ok()) << p.status().to_string();
    EXPECT_EQ(p->image.mime_type, "image/jpeg");
    EXPECT_EQ(p->image.name, src.name);
    EXPECT_EQ(p->width, 256);
    EXPECT_EQ(p->height, 128);
    EXPECT_EQ(p->source_width, 1000);
    EXPECT_EQ(p->source_height, 500);
    EXPECT_LT(p->image.bytes.size(), src.bytes.size() / 4);
    const Decoded d = decode(p->image.bytes);
    ASSERT_EQ(d.w, 256);
    ASSERT_EQ(d.h, 128);
    ASSERT_EQ(d.comp, 3);
    const Decoded s = decode(src.bytes);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean(d, c), mean(s, c), 3.0) << "channel " << c;
    // the ramps survive: left dark red, right bright red
    EXPECT_LT(d.px[size_t(64 * 256) * 3], 20);
    EXPECT_GT(d.px[(size_t(64 * 256) + 255) * 3], 235);
    // the same bytes again (a build is reproducible)
    auto again = core::make_preview(src);
    ASSERT_TRUE(again.is_ok());
    EXPECT_TRUE(again->image.bytes == p->image.bytes);
  }
}

TEST(Preview, TransparencyKeepsAPngWithItsAlpha) {
  // the left half transparent: a PNG with four channels, alpha where it was
  auto half = [](int x, int) { return uint8_t(x < 300 ? 0 : 255); };
  auto p = core::make_preview(png(600, 600, 4, pixels(600, 600, 4, half)));
  ASSERT_TRUE(p.is_ok()) << p.status().to_string();
  EXPECT_EQ(p->image.mime_type, "image/png");
  const Decoded d = decode(p->image.bytes);
  ASSERT_EQ(d.w, 256);
  ASSERT_EQ(d.h, 256);
  ASSERT_EQ(d.comp, 4);
  EXPECT_EQ(d.px[size_t(100 * 256 + 10) * 4 + 3], 0);
  EXPECT_EQ(d.px[size_t(100 * 256 + 250) * 4 + 3], 255);
  // an alpha channel that is opaque everywhere is dropped: a JPEG
  expect_format(core::make_preview(png(600, 600, 4, pixels(600, 600, 4, opaque))), "image/jpeg", 3);
}

TEST(Preview, GreyStaysGrey) {
  auto p = core::make_preview(png(512, 1024, 1, pixels(512, 1024, 1, opaque)));
  expect_format(p, "image/jpeg", 1);
  ASSERT_TRUE(p.is_ok());
  EXPECT_EQ(p->width, 128);
  EXPECT_EQ(p->height, 256);
  expect_format(core::make_preview(png(512, 512, 2, pixels(512, 512, 2, [](int, int y) { return uint8_t(y < 256 ? 128 : 255); }))),
                "image/png", 2);
}

// The PNG and JPEG variants exporters write: 16-bit and palette PNGs (with transparency in
// tRNS), progressive and grey JPEGs; a CMYK JPEG (print work) has no preview.
TEST(Preview, PngAndJpegVariantsDecode) {
  const int w = 400, h = 300;
  auto write_png = [&](png_uint_32 format, const void* px, const void* colormap, int colormap_entries) {
    png_image im;
    std::memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    im.width = w;
    im.height = h;
    im.format = format;
    im.colormap_entries = png_uint_32(colormap_entries);
    png_alloc_size_t size = 0;
    EXPECT_TRUE(png_image_write_to_memory(&im, nullptr, &size, 0, px, 0, colormap));
    core::Image out;
    out.mime_type = "image/png";
    out.bytes.resize(size);
    EXPECT_TRUE(png_image_write_to_memory(&im, out.bytes.data(), &size, 0, px, 0, colormap));
    out.bytes.resize(size);
    return out;
  };
  // 16 bits per channel, linear RGB: 8-bit sRGB in the preview
  std::vector<uint16_t> deep(size_t(w) * h * 3);
  for (size_t i = 0; i < deep.size(); ++i) deep[i] = uint16_t((i * 37) & 0xffff);
  expect_format(core::make_preview(write_png(PNG_FORMAT_RGB | PNG_FORMAT_FLAG_LINEAR, deep.data(), nullptr, 0)), "image/jpeg", 3);
  // a palette of four colours, one of them transparent (tRNS): a PNG with alpha
  const uint8_t palette[4 * 4] = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 0, 0, 0, 0};
  std::vector<uint8_t> indices(size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) indices[size_t(y) * w + x] = uint8_t((x / 100) % 4);
  auto pal = core::make_preview(write_png(PNG_FORMAT_RGBA_COLORMAP, indices.data(), palette, 4));
  expect_format(pal, "image/png", 4);
  // an opaque palette: a JPEG
  const uint8_t opaque_palette[4 * 3] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 9, 9, 9};
  expect_format(core::make_preview(write_png(PNG_FORMAT_RGB_COLORMAP, indices.data(), opaque_palette, 4)), "image/jpeg", 3);
  // progressive and grey JPEGs
  std::vector<uint8_t> rgb = pixels(w, h, 3, opaque), grey = pixels(w, h, 1, opaque);
  for (const bool progressive : {false, true})
    for (const bool is_grey : {false, true}) {
      SCOPED_TRACE(std::string(progressive ? "progressive " : "baseline ") + (is_grey ? "grey" : "colour"));
      tjhandle tj = tjInitCompress();
      unsigned char* buf = nullptr;
      unsigned long size = 0;
      ASSERT_EQ(tjCompress2(tj, is_grey ? grey.data() : rgb.data(), w, 0, h, is_grey ? TJPF_GRAY : TJPF_RGB, &buf, &size,
                            is_grey ? TJSAMP_GRAY : TJSAMP_444, 90, progressive ? TJFLAG_PROGRESSIVE : 0),
                0);
      core::Image jpg;
      jpg.mime_type = "image/jpeg";
      jpg.bytes.assign(buf, buf + size);
      tjFree(buf);
      tjDestroy(tj);
      auto p = core::make_preview(jpg);
      expect_format(p, "image/jpeg", is_grey ? 1 : 3);
      ASSERT_TRUE(p.is_ok());
      EXPECT_EQ(p->width, 256);
      EXPECT_EQ(p->height, 192);
    }
  std::vector<uint8_t> cmyk = pixels(w, h, 4, opaque);
  tjhandle tj = tjInitCompress();
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  ASSERT_EQ(tjCompress2(tj, cmyk.data(), w, 0, h, TJPF_CMYK, &buf, &size, TJSAMP_444, 90, 0), 0);
  core::Image jpg;
  jpg.mime_type = "image/jpeg";
  jpg.bytes.assign(buf, buf + size);
  tjFree(buf);
  tjDestroy(tj);
  EXPECT_EQ(core::make_preview(jpg).status().code(), StatusCode::kUnsupportedFormat);
}

TEST(Preview, SmallImagesAndOtherFormatsHaveNone) {
  // no larger than the preview: nothing to gain
  auto small = core::make_preview(png(256, 100, 3, pixels(256, 100, 3, opaque)));
  ASSERT_FALSE(small.is_ok());
  EXPECT_EQ(small.status().code(), StatusCode::kUnsupportedFormat);
  core::PreviewOptions o;
  o.max_side = 64;
  auto smaller = core::make_preview(png(256, 100, 3, pixels(256, 100, 3, opaque)), o);
  ASSERT_TRUE(smaller.is_ok());
  EXPECT_EQ(smaller->width, 64);
  EXPECT_EQ(smaller->height, 25);
  // formats stb does not decode, whatever the declared type says
  core::Image webp;
  webp.mime_type = "image/png";
  webp.bytes = {'R', 'I', 'F', 'F', 0, 0, 0, 0, 'W', 'E', 'B', 'P', 'V', 'P', '8', ' '};
  EXPECT_EQ(core::make_preview(webp).status().code(), StatusCode::kUnsupportedFormat);
  core::Image ktx;
  ktx.mime_type = "image/ktx2";
  ktx.bytes = {0xAB, 'K', 'T', 'X', ' ', '2', '0', 0xBB};
  EXPECT_EQ(core::make_preview(ktx).status().code(), StatusCode::kUnsupportedFormat);
}

TEST(Preview, CorruptAndOversizedImagesAreRefusedWithoutDecoding) {
  core::Image good = png(800, 800, 3, pixels(800, 800, 3, opaque));
  core::Image cut = good;
  cut.bytes.resize(cut.bytes.size() / 2);  // the header is whole, the pixels are not
  EXPECT_EQ(core::make_preview(cut).status().code(), StatusCode::kCorrupt);
  core::Image header_only = good;
  header_only.bytes.resize(12);
  EXPECT_EQ(core::make_preview(header_only).status().code(), StatusCode::kCorrupt);
  // headers that claim 20000 x 15000 and 100000 x 100000 pixels (with a right CRC): refused
  // before any pixel is decoded
  for (uint32_t side : {20000u, 100000u}) {
    core::Image bomb = good;
    const uint32_t other = side == 20000u ? 15000u : side;
    const uint8_t wb[4] = {uint8_t(side >> 24), uint8_t(side >> 16), uint8_t(side >> 8), uint8_t(side)};
    const uint8_t hb[4] = {uint8_t(other >> 24), uint8_t(other >> 16), uint8_t(other >> 8), uint8_t(other)};
    std::memcpy(&bomb.bytes[16], wb, 4);  // IHDR width and height, big-endian
    std::memcpy(&bomb.bytes[20], hb, 4);
    const uint32_t crc = uint32_t(crc32(0, &bomb.bytes[12], 17));  // chunk type + IHDR data
    const uint8_t cb[4] = {uint8_t(crc >> 24), uint8_t(crc >> 16), uint8_t(crc >> 8), uint8_t(crc)};
    std::memcpy(&bomb.bytes[29], cb, 4);
    auto b = core::make_preview(bomb);
    EXPECT_EQ(b.status().code(), StatusCode::kTooLarge) << side << ": " << b.status().to_string();
  }
  core::PreviewOptions tight;
  tight.max_source_pixels = 800 * 800 - 1;
  EXPECT_EQ(core::make_preview(good, tight).status().code(), StatusCode::kTooLarge);
  tight.max_source_pixels = 800 * 800;
  EXPECT_TRUE(core::make_preview(good, tight).is_ok());
}

// A JPEG that made the stb_image in Debian's libraries read out of bounds (found by
// tests/fuzz/preview_fuzzer.cpp): refused as corrupt, read within its bytes (the ASan run of
// this test would say otherwise).
TEST(Preview, AJpegThatBrokeStbImageIsRefusedCleanly) {
  std::FILE* f = std::fopen((std::string(VENEER_TEST_DATA_DIR) + "/fuzz-regressions/preview-stb-jpeg-segv.jpg").c_str(), "rb");
  ASSERT_NE(f, nullptr);
  core::Image im;
  im.mime_type = "image/jpeg";
  for (int c; (c = std::fgetc(f)) != EOF;) im.bytes.push_back(uint8_t(c));
  std::fclose(f);
  ASSERT_GT(im.bytes.size(), 100u);
  core::PreviewOptions o;
  o.max_side = 16;  // as the fuzzer ran it: the image is 40 x 24
  auto p = core::make_preview(im, o);
  ASSERT_FALSE(p.is_ok());
  EXPECT_EQ(p.status().code(), StatusCode::kCorrupt) << p.status().to_string();
}

}  // namespace
}  // namespace veneer
