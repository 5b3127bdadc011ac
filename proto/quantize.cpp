#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "proto/proto.h"

namespace veneer::proto {

float Grid::delta() const { return range / static_cast<float>(max_q()); }

int32_t Grid::quantize(float v, int dim) const {
  double q = std::floor(double(v - origin[size_t(dim)]) * (double(max_q()) / double(range)) + 0.5);
  if (!(q > 0)) return 0;  // also NaN
  return q > double(max_q()) ? int32_t(max_q()) : int32_t(q);
}

float Grid::dequantize(int32_t q, int dim) const {
  // Draco's Dequantizer: float(q) * (range / max) + origin, in float
  const float d = delta();
  const float scaled = static_cast<float>(q) * d;
  return scaled + origin[size_t(dim)];
}

namespace {

// Draco keeps the explicit origin and range in its option map as std::to_string text (six
// decimals) and parses them back, so the grid's values must survive that round trip unchanged.
float through_draco_options(double v) {
  float f = float(v);
  for (int i = 0; i < 4; ++i) {
    float g = std::strtof(std::to_string(f).c_str(), nullptr);
    if (g == f) break;
    f = g;
  }
  return f;
}

struct Extent {
  std::array<float, 4> lo, hi;
  int dims;
  explicit Extent(int d) : dims(d) {
    lo.fill(std::numeric_limits<float>::max());
    hi.fill(-std::numeric_limits<float>::max());
  }
  void add(const float* v) {
    for (int i = 0; i < dims; ++i) {
      lo[size_t(i)] = std::min(lo[size_t(i)], v[i]);
      hi[size_t(i)] = std::max(hi[size_t(i)], v[i]);
    }
  }
  Grid grid(int bits) const {
    Grid g;
    g.bits = bits;
    g.dims = dims;
    float range = 0;
    for (int i = 0; i < dims; ++i) {
      if (lo[size_t(i)] > hi[size_t(i)]) {  // nothing seen
        g.origin[size_t(i)] = 0;
        continue;
      }
      g.origin[size_t(i)] = through_draco_options(std::floor(double(lo[size_t(i)]) * 1e6) / 1e6 - 1e-6);
      range = std::max(range, hi[size_t(i)] - g.origin[size_t(i)]);
    }
    g.range = range > 0 ? through_draco_options(std::ceil(double(range) * 1e6) / 1e6 + 2e-6) : 1.0f;
    return g;
  }
};

// Offsets of each grid inside an attribute row (core/progressive.h: 2 per UV set, 3 normal, 4 colour).
struct RowLayout {
  std::vector<int> uv_at;
  int normal_at = -1, color_at = -1;
};

RowLayout layout(const core::Mesh& m) {
  RowLayout l;
  int k = 0;
  for (size_t s = 0; s < m.uv.size(); ++s, k += 2) l.uv_at.push_back(k);
  if (m.has_normals()) l.normal_at = k, k += 3;
  if (m.has_colors()) l.color_at = k;
  return l;
}

float snap(const Grid& g, float v, int dim) { return g.dequantize(g.quantize(v, dim), dim); }

}  // namespace

size_t Quantization::row_stride() const {
  return 2 * uv.size() + (normal.bits ? 3 : 0) + (color.bits ? 4 : 0);
}

const Grid& Quantization::row_grid(size_t k, int* dim) const {
  if (k < 2 * uv.size()) {
    *dim = int(k % 2);
    return uv[k / 2];
  }
  k -= 2 * uv.size();
  if (normal.bits) {
    if (k < 3) {
      *dim = int(k);
      return normal;
    }
    k -= 3;
  }
  *dim = int(k);
  return color;
}

void Quantization::quantize_row(const float* row, int32_t* out) const {
  int d;
  for (size_t k = 0, n = row_stride(); k < n; ++k) out[k] = row_grid(k, &d).quantize(row[k], d);
}

void Quantization::dequantize_row(const int32_t* row, float* out) const {
  int d;
  for (size_t k = 0, n = row_stride(); k < n; ++k) out[k] = row_grid(k, &d).dequantize(row[k], d);
}

namespace {

Extent position_extent(const core::ProgressiveMesh& pm) {
  Extent pos(3);
  for (const auto& p : pm.base.mesh.positions) pos.add(p.data());
  for (const auto& s : pm.splits) {
    pos.add(s.vertex_position.data());
    pos.add(s.new_position.data());
  }
  return pos;
}

}  // namespace

Quantization choose_quantization(const core::ProgressiveMesh& pm, const EncodeOptions& o) {
  const core::Mesh& b = pm.base.mesh;
  const RowLayout l = layout(b);
  Quantization q;
  q.position = position_extent(pm).grid(o.position_bits);
  const size_t stride = pm.attribute_stride, rows = stride ? pm.attributes.size() / stride : 0;
  for (size_t s = 0; s < b.uv.size(); ++s) {
    Extent e(2);
    for (const auto& uv : b.uv[s]) e.add(uv.data());
    for (size_t r = 0; r < rows; ++r) e.add(&pm.attributes[r * stride + size_t(l.uv_at[s])]);
    q.uv.push_back(e.grid(o.uv_bits));
  }
  if (b.has_normals()) {
    q.normal.bits = o.normal_bits;
    q.normal.dims = 3;
    q.normal.origin = {-1, -1, -1, 0};
    q.normal.range = 2;
  }
  if (b.has_colors()) {
    q.color.bits = o.color_bits;
    q.color.dims = 4;
    q.color.origin = {0, 0, 0, 0};
    q.color.range = 1;
  }
  return q;
}

Status check_quantization(const core::ProgressiveMesh& pm, const Quantization& q) {
  const Extent pos = position_extent(pm);
  float extent = 0;
  for (int i = 0; i < 3; ++i) extent = std::max(extent, pos.hi[size_t(i)] - pos.lo[size_t(i)]);
  const Grid& g = q.position;
  const bool finite = std::isfinite(extent) && std::isfinite(g.range) && std::isfinite(g.origin[0]) &&
                      std::isfinite(g.origin[1]) && std::isfinite(g.origin[2]);
  if (!finite)
    return invalid_input("the positions span more than a 32-bit float holds (the grid's range would be infinite); "
                         "scale the model down in its source");
  // the origin and range are kept to six decimals (Draco's option text), which adds 3e-6 to 5e-6
  // to the range: past twice the extent, the grid's step is more than a bit coarser than asked
  if (extent > 0 && double(g.range) > 2.0 * double(extent)) {
    char msg[256];
    std::snprintf(msg, sizeof msg,
                  "the positions span %.3g units, too small for the wire format's grid (its origin and range "
                  "are kept to six decimals, so a model must span at least 5e-06 units); scale the model up "
                  "in its source",
                  double(extent));
    return invalid_input(msg);
  }
  return Status::ok();
}

core::ProgressiveMesh quantize(const core::ProgressiveMesh& pm, const Quantization& q) {
  core::ProgressiveMesh out = pm;
  core::Mesh& b = out.base.mesh;
  auto snap3 = [&](core::Vec3& p) {
    for (int d = 0; d < 3; ++d) p[size_t(d)] = snap(q.position, p[size_t(d)], d);
  };
  for (auto& p : b.positions) snap3(p);
  for (auto& s : out.splits) {
    snap3(s.vertex_position);
    snap3(s.new_position);
  }
  for (size_t s = 0; s < b.uv.size(); ++s)
    for (auto& uv : b.uv[s])
      for (int d = 0; d < 2; ++d) uv[size_t(d)] = snap(q.uv[s], uv[size_t(d)], d);
  for (auto& n : b.normal)
    for (int d = 0; d < 3; ++d) n[size_t(d)] = snap(q.normal, n[size_t(d)], d);
  for (auto& c : b.color)
    for (int d = 0; d < 4; ++d) c[size_t(d)] = snap(q.color, c[size_t(d)], d);
  const size_t stride = out.attribute_stride;
  std::vector<int32_t> qrow(stride);
  for (size_t r = 0; stride && r * stride < out.attributes.size(); ++r) {
    q.quantize_row(&out.attributes[r * stride], qrow.data());
    q.dequantize_row(qrow.data(), &out.attributes[r * stride]);
  }
  return out;
}

}  // namespace veneer::proto
