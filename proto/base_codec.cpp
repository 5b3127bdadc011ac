// base.vnb: header, Draco bytes (sequential method: points and faces decode in encoder order),
// wedge->position links and per-triangle material/part runs. Layout: proto/FORMAT.md "Base".
#include <cmath>
#include <cstring>
#include <memory>

#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/mesh/mesh.h>

#include "core/io/draco_header.h"
#include "proto/byte_io.h"
#include "proto/codec_internal.h"

namespace veneer::proto {

std::string content_hash(const void* data, size_t size) {
  uint64_t h = 1469598103934665603ull;
  const uint8_t* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  static const char* hex = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4) s[size_t(i)] = hex[h & 15];
  return s;
}

bool valid_content_hash(const std::string& h) {
  return h.size() == 16 && h.find_first_not_of("0123456789abcdef") == std::string::npos;
}

namespace internal {

int32_t error_code(double e) {
  if (!(e > 0)) return kErrorCodeZero;
  if (e >= 1) return 0;
  double c = std::floor(-16.0 * std::log2(e));
  return c >= kErrorCodeZero - 1 ? kErrorCodeZero - 1 : int32_t(c);
}

float error_value(int32_t code) {
  if (code >= kErrorCodeZero) return 0.0f;
  return float(std::exp2(-double(code) / 16.0));
}

std::string hash_hex(const std::vector<uint8_t>& bytes) { return content_hash(bytes.data(), bytes.size()); }

namespace {

void write_grid(ByteWriter& w, const Grid& g) {
  w.u8(uint32_t(g.bits));
  for (int d = 0; d < g.dims; ++d) w.f32(g.origin[size_t(d)]);
  w.f32(g.range);
}

bool read_grid(ByteReader& r, Grid& g, int dims) {
  g.dims = dims;
  g.bits = int(r.u8());
  for (int d = 0; d < dims; ++d) g.origin[size_t(d)] = r.f32();
  g.range = r.f32();
  if (!r.ok()) return false;
  return g.bits >= 1 && g.bits <= 30 && std::isfinite(g.range) && g.range > 0 && std::isfinite(g.origin[0]) &&
         std::isfinite(g.origin[1]) && std::isfinite(g.origin[2]) && std::isfinite(g.origin[3]);
}

void write_runs(ByteWriter& w, const std::vector<uint32_t>& values) {
  size_t i = 0;
  while (i < values.size()) {
    size_t j = i;
    while (j < values.size() && values[j] == values[i]) ++j;
    w.varint(j - i);
    w.varint(values[i] == core::kNoMaterial ? 0 : uint64_t(values[i]) + 1);
    i = j;
  }
}

bool read_runs(ByteReader& r, size_t n, size_t limit, std::vector<uint32_t>& out) {
  out.clear();
  out.reserve(n);
  while (out.size() < n) {
    uint64_t run = r.varint(), v = r.varint();
    if (!r.ok() || run == 0 || run > n - out.size() || v > limit) return false;
    out.insert(out.end(), size_t(run), v == 0 ? core::kNoMaterial : uint32_t(v - 1));
  }
  return true;
}

int32_t add_attribute(draco::Mesh& dm, draco::GeometryAttribute::Type type, int dims, size_t n) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, uint8_t(dims), draco::DT_FLOAT32, false, int64_t(sizeof(float)) * dims, 0);
  return dm.AddAttribute(ga, true, uint32_t(n));
}

}  // namespace

Result<std::vector<uint8_t>> encode_base(const core::ProgressiveMesh& pm, const Quantization& q, int speed) {
  const core::Mesh& m = pm.base.mesh;
  const size_t nw = m.wedge_count();
  draco::Mesh dm;
  dm.set_num_points(uint32_t(nw));
  dm.SetNumFaces(m.triangle_count());
  for (size_t t = 0; t < m.triangle_count(); ++t)
    dm.SetFace(draco::FaceIndex(uint32_t(t)), {draco::PointIndex(m.triangles[t][0]), draco::PointIndex(m.triangles[t][1]),
                                               draco::PointIndex(m.triangles[t][2])});
  struct Att {
    int32_t id;
    const Grid* grid;
  };
  std::vector<Att> atts;
  int32_t id = add_attribute(dm, draco::GeometryAttribute::POSITION, 3, nw);
  for (size_t w = 0; w < nw; ++w)
    dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(w)), m.positions[m.wedge_position[w]].data());
  atts.push_back({id, &q.position});
  for (size_t s = 0; s < m.uv.size(); ++s) {
    id = add_attribute(dm, draco::GeometryAttribute::TEX_COORD, 2, nw);
    for (size_t w = 0; w < nw; ++w) dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(w)), m.uv[s][w].data());
    atts.push_back({id, &q.uv[s]});
  }
  if (m.has_normals()) {  // GENERIC so Draco keeps our grid instead of its octahedral transform
    id = add_attribute(dm, draco::GeometryAttribute::GENERIC, 3, nw);
    for (size_t w = 0; w < nw; ++w) dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(w)), m.normal[w].data());
    atts.push_back({id, &q.normal});
  }
  if (m.has_colors()) {
    id = add_attribute(dm, draco::GeometryAttribute::GENERIC, 4, nw);
    for (size_t w = 0; w < nw; ++w) dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(w)), m.color[w].data());
    atts.push_back({id, &q.color});
  }
  draco::ExpertEncoder enc(dm);
  for (const Att& a : atts)
    enc.SetAttributeExplicitQuantization(a.id, a.grid->bits, a.grid->dims, a.grid->origin.data(), a.grid->range);
  enc.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  enc.SetSpeedOptions(speed, speed);
  draco::EncoderBuffer buf;
  draco::Status st = enc.EncodeToBuffer(&buf);
  if (!st.ok()) return internal_error(std::string("Draco could not encode the base: ") + st.error_msg());

  ByteWriter w;
  w.raw(kBaseMagic, 4);
  w.u8(kFormatMajor);
  w.u8(kFormatMinor);
  w.u16(0);
  w.u32(uint32_t(m.position_count()));
  w.u32(uint32_t(nw));
  w.u32(uint32_t(m.triangle_count()));
  w.u32(uint32_t(pm.base.materials.size()));
  w.u32(uint32_t(pm.base.parts.size()));
  w.u8(uint32_t(m.uv.size()));
  w.u8(m.has_normals() ? 1 : 0);
  w.u8(m.has_colors() ? 1 : 0);
  w.u8(0);
  write_grid(w, q.position);
  for (const Grid& g : q.uv) write_grid(w, g);
  if (m.has_normals()) write_grid(w, q.normal);
  if (m.has_colors()) write_grid(w, q.color);
  w.f32(float(pm.diagonal));
  w.u32(uint32_t(buf.size()));
  w.raw(reinterpret_cast<const uint8_t*>(buf.data()), buf.size());
  int64_t prev = 0;
  for (size_t i = 0; i < nw; ++i) {
    int64_t p = m.wedge_position[i];
    w.varint(zigzag(int32_t(p - prev)));
    prev = p;
  }
  write_runs(w, m.triangle_material);
  write_runs(w, m.triangle_part);
  return std::move(w.bytes);
}

namespace {

// Draco sizes its buffers by the counts at the start of its block before it reads what they
// count (a few bytes can ask for gigabytes), so the block is checked to be what encode() writes
// (FORMAT.md section 3): a Draco bitstream 2.2 triangle mesh, the sequential method, no
// metadata, with the header's triangle and wedge counts.
Status check_draco_header(const uint8_t* d, size_t n, uint32_t triangles, uint32_t wedges) {
  auto h = core::read_draco_header(d, n);
  if (!h.is_ok() || h->method != 0)
    return corrupt("base mesh Draco block is not a sequentially coded mesh of bitstream 2.2" +
                   (h.is_ok() ? std::string(" (edgebreaker)") : ": " + h.status().message()));
  if (h->faces != triangles || h->points != wedges)
    return corrupt("base mesh Draco block counts " + std::to_string(h->faces) + " faces and " + std::to_string(h->points) +
                   " points, the header " + std::to_string(triangles) + " and " + std::to_string(wedges));
  return Status::ok();
}

}  // namespace

Topology topology_from_base(const core::Mesh& m, const Quantization& q, size_t materials, size_t parts) {
  Topology t;
  t.attribute_stride = 2 * m.uv.size() + (m.has_normals() ? 3 : 0) + (m.has_colors() ? 4 : 0);
  t.material_count = materials;
  t.part_count = parts;
  t.position.resize(m.position_count());
  for (size_t p = 0; p < m.position_count(); ++p)
    for (int d = 0; d < 3; ++d) t.position[p][size_t(d)] = q.position.quantize(m.positions[p][size_t(d)], d);
  t.wedge_position = m.wedge_position;
  t.wedge_attributes.resize(m.wedge_count() * t.attribute_stride);
  for (size_t w = 0; t.attribute_stride > 0 && w < m.wedge_count(); ++w) {  // none to copy without attributes
    int32_t* a = t.wedge_attributes.data() + w * t.attribute_stride;
    size_t k = 0;
    for (size_t s = 0; s < m.uv.size(); ++s)
      for (int d = 0; d < 2; ++d) a[k++] = q.uv[s].quantize(m.uv[s][w][size_t(d)], d);
    if (m.has_normals())
      for (int d = 0; d < 3; ++d) a[k++] = q.normal.quantize(m.normal[w][size_t(d)], d);
    if (m.has_colors())
      for (int d = 0; d < 4; ++d) a[k++] = q.color.quantize(m.color[w][size_t(d)], d);
  }
  t.corner_wedge.reserve(m.triangle_count() * 3);
  t.position_first.assign(m.position_count(), Topology::kNoCorner);
  t.corner_next.resize(m.triangle_count() * 3);
  t.corner_prev.resize(m.triangle_count() * 3);
  for (size_t tri = 0; tri < m.triangle_count(); ++tri)
    for (int k = 0; k < 3; ++k) {
      uint32_t w = m.triangles[tri][size_t(k)];
      t.corner_wedge.push_back(w);
      t.link_corner(uint32_t(tri * 3 + size_t(k)), m.wedge_position[w]);
    }
  t.triangle_material = m.triangle_material;
  t.triangle_part = m.triangle_part;
  return t;
}

}  // namespace internal

using namespace internal;

Result<DecodeState> decode_base(const uint8_t* data, size_t size, const DecodeLimits& limits) {
  ByteReader r(data, size);
  if (size < 8 || std::memcmp(data, kBaseMagic, 4) != 0) return corrupt("not a Veneer base mesh (bad magic)");
  r.skip(4);
  uint32_t major = r.u8(), minor = r.u8();
  r.u16();
  if (major < uint32_t(kOldestReadMajor) || major > uint32_t(kFormatMajor))  // the base is the same in 1, 2 and 3
    return Status(StatusCode::kUnsupportedVersion, "base mesh format " + std::to_string(major) + "." +
                                                        std::to_string(minor) + " (this build reads " + kReadsVersions + ")");
  uint32_t np = r.u32(), nw = r.u32(), nt = r.u32(), nmat = r.u32(), nparts = r.u32();
  uint32_t uv_sets = r.u8(), has_normals = r.u8(), has_colors = r.u8();
  r.u8();
  if (!r.ok()) return corrupt("base mesh header is truncated");
  if (np > limits.max_positions || nw > limits.max_positions * 4 || nt > limits.max_triangles || nmat > (1u << 20) ||
      nparts > (1u << 20))
    return too_large("base mesh counts exceed the decoder's limits");
  if (uv_sets > uint32_t(core::kMaxUvSets) || has_normals > 1 || has_colors > 1) return corrupt("base mesh header has invalid flags");
  if (np == 0 || nw < np || nt == 0) return corrupt("base mesh header has inconsistent counts");
  DecodeState st;
  Quantization& q = st.quantization;
  bool ok = read_grid(r, q.position, 3);
  q.uv.resize(uv_sets);
  for (auto& g : q.uv) ok = ok && read_grid(r, g, 2);
  if (has_normals) ok = ok && read_grid(r, q.normal, 3);
  if (has_colors) ok = ok && read_grid(r, q.color, 4);
  float diagonal = r.f32();
  uint32_t draco_bytes = r.u32();
  if (!ok || !r.ok()) return corrupt("base mesh quantization header is invalid or truncated");
  if (draco_bytes > r.remaining()) return corrupt("base mesh Draco block is truncated");
  const uint8_t* draco_data = r.here();
  r.skip(draco_bytes);

  VENEER_RETURN_IF_ERROR(check_draco_header(draco_data, draco_bytes, nt, nw));
  draco::DecoderBuffer db;
  db.Init(reinterpret_cast<const char*>(draco_data), draco_bytes);
  draco::Decoder dec;
  auto decoded = dec.DecodeMeshFromBuffer(&db);
  if (!decoded.ok()) return corrupt(std::string("base mesh Draco block does not decode: ") + decoded.status().error_msg());
  std::unique_ptr<draco::Mesh> dm = std::move(decoded).value();
  const size_t expected_atts = 1 + uv_sets + has_normals + has_colors;
  if (dm->num_points() != nw || dm->num_faces() != nt || size_t(dm->num_attributes()) != expected_atts)
    return corrupt("base mesh Draco block does not match its header (points, faces or attributes)");

  core::Mesh& m = st.pm.base.mesh;
  // links and runs after the Draco block
  m.wedge_position.resize(nw);
  int64_t prev = 0;
  for (uint32_t i = 0; i < nw; ++i) {
    int64_t p = prev + unzigzag(uint32_t(r.varint()));
    if (!r.ok() || p < 0 || p >= int64_t(np)) return corrupt("base mesh wedge " + std::to_string(i) + " names a position out of range");
    m.wedge_position[i] = uint32_t(p);
    prev = p;
  }
  if (!read_runs(r, nt, nmat, m.triangle_material)) return corrupt("base mesh material runs are invalid");
  if (!read_runs(r, nt, nparts, m.triangle_part)) return corrupt("base mesh part runs are invalid");
  for (uint32_t p : m.triangle_part)
    if (p == core::kNoMaterial) return corrupt("base mesh triangle without a part");

  m.triangles.resize(nt);
  for (uint32_t f = 0; f < nt; ++f) {
    const auto& face = dm->face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) {
      uint32_t v = face[k].value();
      if (v >= nw) return corrupt("base mesh face names a point out of range");
      m.triangles[f][size_t(k)] = v;
    }
  }
  // attributes per point, checked to lie on the grid
  auto read_att = [&](int index, const Grid& g, float* out, size_t stride) -> bool {
    const draco::PointAttribute* a = dm->attribute(index);
    // the encoder writes float32 (a bool attribute's bytes need not be 0 or 1, and reading them
    // as bool is undefined)
    if (!a || a->num_components() != g.dims || a->data_type() != draco::DT_FLOAT32) return false;
    float v[4];
    for (uint32_t p = 0; p < nw; ++p) {
      if (!a->ConvertValue<float>(a->mapped_index(draco::PointIndex(p)), uint8_t(g.dims), v)) return false;
      for (int d = 0; d < g.dims; ++d) {
        if (g.dequantize(g.quantize(v[d], d), d) != v[d]) return false;
        out[size_t(p) * stride + size_t(d)] = v[d];
      }
    }
    return true;
  };
  std::vector<float> wpos(size_t(nw) * 3);
  if (!read_att(0, q.position, wpos.data(), 3)) return corrupt("base mesh positions are not on the header's grid");
  m.positions.assign(np, core::Vec3{0, 0, 0});
  std::vector<uint8_t> seen(np, 0);
  for (uint32_t w = 0; w < nw; ++w) {
    core::Vec3 p{wpos[w * 3], wpos[w * 3 + 1], wpos[w * 3 + 2]};
    uint32_t pi = m.wedge_position[w];
    if (seen[pi] && std::memcmp(&m.positions[pi], &p, 12) != 0) return corrupt("base mesh wedges of one position disagree");
    m.positions[pi] = p;
    seen[pi] = 1;
  }
  int att = 1;
  m.uv.assign(uv_sets, std::vector<core::Vec2>(nw));
  for (uint32_t s = 0; s < uv_sets; ++s)
    if (!read_att(att++, q.uv[s], m.uv[s][0].data(), 2)) return corrupt("base mesh UVs are not on the header's grid");
  if (has_normals) {
    m.normal.resize(nw);
    if (!read_att(att++, q.normal, m.normal[0].data(), 3)) return corrupt("base mesh normals are not on the header's grid");
  }
  if (has_colors) {
    m.color.resize(nw);
    if (!read_att(att++, q.color, m.color[0].data(), 4)) return corrupt("base mesh colours are not on the header's grid");
  }
  st.pm.attribute_stride = 2 * uv_sets + (has_normals ? 3 : 0) + (has_colors ? 4 : 0);
  st.pm.diagonal = diagonal;
  st.topology = topology_from_base(m, q, nmat, nparts);
  return st;
}

}  // namespace veneer::proto
