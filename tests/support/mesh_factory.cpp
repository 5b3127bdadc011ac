#include "tests/support/mesh_factory.h"

#include <algorithm>
#include <cstring>

#include <stb_image_write.h>

namespace veneer::test {

using nlohmann::json;

std::vector<uint8_t> checker_png(int w, int h, int cells) {
  return rgba_png(w, h, [&](int x, int y, uint8_t* p) {
    bool on = ((x * cells / w) + (y * cells / h)) % 2;
    p[0] = on ? 230 : 40;
    p[1] = on ? 200 : 60;
    p[2] = on ? 60 : 180;
    p[3] = 255;
  });
}

std::vector<uint8_t> rgba_png(int w, int h, const std::function<void(int x, int y, uint8_t* rgba)>& rgba) {
  std::vector<uint8_t> px(size_t(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) rgba(x, y, &px[(size_t(y) * w + x) * 4]);
  std::vector<uint8_t> out;
  stbi_write_png_to_func(
      [](void* ctx, void* data, int size) {
        auto* o = static_cast<std::vector<uint8_t>*>(ctx);
        o->insert(o->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
      },
      &out, w, h, 4, px.data(), w * 4);
  return out;
}

namespace {

void add_textured_material(core::Asset& a) {
  core::Image im;
  im.name = "checker";
  im.mime_type = "image/png";
  im.bytes = checker_png(16, 16, 4);
  a.images.push_back(im);
  a.textures = json::array({{{"source", 0}}});
  a.materials.push_back(json{{"name", "checker"},
                             {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0.0}}}});
}

}  // namespace

core::Asset make_cube() {
  core::Asset a;
  add_textured_material(a);
  a.materials.push_back(json{{"name", "plain"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.2, 0.2, 1.0}}}}});
  a.parts.push_back(core::Part{"cube", 0, 0, 0, nullptr});
  core::Mesh& m = a.mesh;
  for (int i = 0; i < 8; ++i) m.positions.push_back({float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1)});
  // faces as position quads, counter-clockwise from outside, with their normal
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  const float normals[6][3] = {{0, 0, -1}, {0, 0, 1}, {0, -1, 0}, {0, 1, 0}, {-1, 0, 0}, {1, 0, 0}};
  const core::Vec2 uvs[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.uv.resize(1);
  for (int f = 0; f < 6; ++f) {
    uint32_t base = uint32_t(m.wedge_position.size());
    for (int k = 0; k < 4; ++k) {
      m.wedge_position.push_back(uint32_t(quads[f][k]));
      m.uv[0].push_back({uvs[k][0] * 0.5f + 0.5f * (f % 2), uvs[k][1] * 0.5f});
      m.normal.push_back({normals[f][0], normals[f][1], normals[f][2]});
    }
    uint32_t mat = (f < 2) ? 1 : 0;
    m.triangles.push_back({base, base + 1, base + 2});
    m.triangles.push_back({base, base + 2, base + 3});
    for (int t = 0; t < 2; ++t) {
      m.triangle_material.push_back(mat);
      m.triangle_part.push_back(0);
    }
  }
  return a;
}

namespace {
// The start of a flat textured procedural mesh: the checker material, one part, one UV set.
core::Asset textured_sheet(const char* part) {
  core::Asset a;
  add_textured_material(a);
  a.parts.push_back(core::Part{part, 0, 0, 0, nullptr});
  a.mesh.uv.resize(1);
  return a;
}
}  // namespace

core::Asset make_grid(int n) {
  core::Asset a = textured_sheet("grid");
  core::Mesh& m = a.mesh;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      m.positions.push_back({float(x) / n, float(y) / n, 0.f});
      m.wedge_position.push_back(uint32_t(m.positions.size() - 1));
      m.uv[0].push_back({float(x) / n, 1.0f - float(y) / n});
      m.normal.push_back({0, 0, 1});
    }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      uint32_t i = uint32_t(y * (n + 1) + x);
      m.triangles.push_back({i, i + 1, i + uint32_t(n) + 2});
      m.triangles.push_back({i, i + uint32_t(n) + 2, i + uint32_t(n) + 1});
      m.triangle_material.insert(m.triangle_material.end(), {0, 0});
      m.triangle_part.insert(m.triangle_part.end(), {0, 0});
    }
  return a;
}

core::Asset make_tetrahedron() {
  core::Asset a;
  a.materials.push_back(json{{"name", "grey"}});
  a.parts.push_back(core::Part{"tetra", 0, 0, 0, nullptr});
  core::Mesh& m = a.mesh;
  m.positions = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  m.wedge_position = {0, 1, 2, 3};
  m.triangles = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
  m.triangle_material = {0, 0, 0, 0};
  m.triangle_part = {0, 0, 0, 0};
  return a;
}

std::string base64(const std::vector<uint8_t>& bin) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string enc;
  for (size_t i = 0; i < bin.size(); i += 3) {
    uint32_t v = uint32_t(bin[i]) << 16 | (i + 1 < bin.size() ? uint32_t(bin[i + 1]) << 8 : 0) |
                 (i + 2 < bin.size() ? bin[i + 2] : 0);
    enc += t[(v >> 18) & 63];
    enc += t[(v >> 12) & 63];
    enc += i + 1 < bin.size() ? t[(v >> 6) & 63] : '=';
    enc += i + 2 < bin.size() ? t[v & 63] : '=';
  }
  return enc;
}

std::vector<std::vector<uint32_t>> canonical_triangles(const core::Mesh& m) {
  auto bits = [](float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
  };
  std::vector<std::vector<uint32_t>> out;
  out.reserve(m.triangles.size());
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    std::vector<std::vector<uint32_t>> corners;
    for (uint32_t w : m.triangles[t]) {
      std::vector<uint32_t> c;
      for (float f : m.positions[m.wedge_position[w]]) c.push_back(bits(f));
      for (const auto& set : m.uv)
        for (float f : set[w]) c.push_back(bits(f));
      if (m.has_normals())
        for (float f : m.normal[w]) c.push_back(bits(f));
      if (m.has_colors())
        for (float f : m.color[w]) c.push_back(bits(f));
      corners.push_back(c);
    }
    size_t first = std::min_element(corners.begin(), corners.end()) - corners.begin();
    std::vector<uint32_t> key = {m.triangle_material[t]};
    for (int k = 0; k < 3; ++k) {
      const auto& c = corners[(first + k) % 3];
      key.insert(key.end(), c.begin(), c.end());
    }
    out.push_back(std::move(key));
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace veneer::test

#include <zlib.h>

#include <cmath>

namespace veneer::test {

core::Asset make_bumpy_grid(int n) {
  core::Asset a = make_grid(n);
  a.materials.push_back(a.materials[0]);
  for (size_t t = 0; t < a.mesh.triangle_count(); ++t)
    if (t % 32 < 16) a.mesh.triangle_material[t] = 1;
  for (auto& p : a.mesh.positions) p[2] = 0.05f * std::sin(9 * p[0]) * std::cos(7 * p[1]);
  return a;
}

core::Asset make_fan_disk(int n) {
  core::Asset a = textured_sheet("disk");
  core::Mesh& m = a.mesh;
  auto add = [&](float x, float y) {
    m.positions.push_back({x, y, 0.f});
    m.wedge_position.push_back(uint32_t(m.positions.size() - 1));
    m.uv[0].push_back({0.5f + 0.5f * x, 0.5f - 0.5f * y});
    m.normal.push_back({0, 0, 1});
    return uint32_t(m.positions.size() - 1);
  };
  const uint32_t c = add(0, 0);
  std::vector<uint32_t> rim;
  for (int i = 0; i < n; ++i) {
    const double a_i = 2 * M_PI * i / n;
    rim.push_back(add(float(std::cos(a_i)), float(std::sin(a_i))));
  }
  // the extra vertex, inside triangle (c, rim 0, rim 1), close to c
  const double a_mid = M_PI / n;
  const uint32_t c2 = add(float(0.01 * std::cos(a_mid)), float(0.01 * std::sin(a_mid)));
  auto tri = [&](uint32_t x, uint32_t y, uint32_t z) {
    m.triangles.push_back({x, y, z});
    m.triangle_material.push_back(0);
    m.triangle_part.push_back(0);
  };
  tri(c, rim[0], c2);
  tri(c2, rim[0], rim[1]);
  tri(c, c2, rim[1]);
  for (int i = 1; i < n; ++i) tri(c, rim[size_t(i)], rim[size_t((i + 1) % n)]);
  return a;
}

std::vector<uint8_t> make_zip(const std::vector<std::pair<std::string, std::vector<uint8_t>>>& entries, bool use_deflate,
                              uint32_t claimed_size, uint32_t padding) {
  std::vector<uint8_t> out, cd;
  auto put16 = [](std::vector<uint8_t>& v, uint32_t x) {
    v.push_back(uint8_t(x));
    v.push_back(uint8_t(x >> 8));
  };
  auto put32 = [&](std::vector<uint8_t>& v, uint32_t x) {
    put16(v, x & 0xffff);
    put16(v, x >> 16);
  };
  for (const auto& [name, data] : entries) {
    std::vector<uint8_t> comp = data;
    if (use_deflate) {
      comp.resize(compressBound(uLong(data.size())) + 16);
      z_stream zs{};
      deflateInit2(&zs, 9, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY);
      zs.next_in = const_cast<Bytef*>(data.data());
      zs.avail_in = uInt(data.size());
      zs.next_out = comp.data();
      zs.avail_out = uInt(comp.size());
      deflate(&zs, Z_FINISH);
      comp.resize(zs.total_out);
      deflateEnd(&zs);
      comp.resize(comp.size() + padding, 0);  // after the stream, inside the declared size
    }
    const uint32_t crc = uint32_t(crc32(0, data.data(), uInt(data.size())));
    const uint32_t usize = claimed_size ? claimed_size : uint32_t(data.size());
    const uint32_t offset = uint32_t(out.size());
    put32(out, 0x04034b50u), put16(out, 20), put16(out, 0), put16(out, use_deflate ? 8 : 0), put16(out, 0), put16(out, 0);
    put32(out, crc), put32(out, uint32_t(comp.size())), put32(out, usize), put16(out, uint32_t(name.size())), put16(out, 0);
    out.insert(out.end(), name.begin(), name.end());
    out.insert(out.end(), comp.begin(), comp.end());
    put32(cd, 0x02014b50u), put16(cd, 20), put16(cd, 20), put16(cd, 0), put16(cd, use_deflate ? 8 : 0), put16(cd, 0), put16(cd, 0);
    put32(cd, crc), put32(cd, uint32_t(comp.size())), put32(cd, usize), put16(cd, uint32_t(name.size())), put16(cd, 0);
    put16(cd, 0), put16(cd, 0), put16(cd, 0), put32(cd, 0), put32(cd, offset);
    cd.insert(cd.end(), name.begin(), name.end());
  }
  const uint32_t cd_offset = uint32_t(out.size());
  out.insert(out.end(), cd.begin(), cd.end());
  put32(out, 0x06054b50u), put16(out, 0), put16(out, 0), put16(out, uint32_t(entries.size())),
      put16(out, uint32_t(entries.size())), put32(out, uint32_t(cd.size())), put32(out, cd_offset), put16(out, 0);
  return out;
}

}  // namespace veneer::test
