#include "core/asset.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace veneer::core {

bool Mesh::same_attributes(uint32_t a, uint32_t b) const {
  // bitwise comparison: seams are where the stored numbers differ, nothing looser
  for (const auto& set : uv)
    if (std::memcmp(&set[a], &set[b], sizeof(Vec2)) != 0) return false;
  if (!normal.empty() && std::memcmp(&normal[a], &normal[b], sizeof(Vec3)) != 0) return false;
  if (!color.empty() && std::memcmp(&color[a], &color[b], sizeof(Vec4)) != 0) return false;
  return true;
}

double Bounds::diagonal() const {
  double dx = double(max[0]) - min[0], dy = double(max[1]) - min[1], dz = double(max[2]) - min[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

Vec3 Bounds::center() const {
  return {0.5f * (min[0] + max[0]), 0.5f * (min[1] + max[1]), 0.5f * (min[2] + max[2])};
}

Asset without_mesh(const Asset& a) {
  Asset out;
  out.parts = a.parts;
  out.materials = a.materials;
  out.textures = a.textures;
  out.samplers = a.samplers;
  out.images = a.images;
  out.root_extensions = a.root_extensions;
  out.extensions_used = a.extensions_used;
  out.extensions_required = a.extensions_required;
  out.source = a.source;
  out.warnings = a.warnings;
  return out;
}

Bounds point_bounds(const std::vector<Vec3>& points) {
  Bounds b;
  if (points.empty()) return b;
  b.min = b.max = points[0];
  for (const Vec3& p : points)
    for (int k = 0; k < 3; ++k) {
      b.min[k] = std::min(b.min[k], p[k]);
      b.max[k] = std::max(b.max[k], p[k]);
    }
  return b;
}

Bounds bounding_box(const Mesh& mesh) {
  Bounds b;
  if (mesh.positions.empty()) return b;
  const float inf = std::numeric_limits<float>::infinity();
  b.min = {inf, inf, inf};
  b.max = {-inf, -inf, -inf};
  // only positions that a triangle uses count: unused ones do not show
  std::vector<char> used(mesh.positions.size(), 0);
  for (const Tri& t : mesh.triangles)
    for (uint32_t w : t) used[mesh.wedge_position[w]] = 1;
  bool any = false;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    if (!used[i]) continue;
    any = true;
    for (int k = 0; k < 3; ++k) {
      b.min[k] = std::min(b.min[k], mesh.positions[i][k]);
      b.max[k] = std::max(b.max[k], mesh.positions[i][k]);
    }
  }
  if (!any) return Bounds{};
  return b;
}

Status check_mesh(const Mesh& m) {
  if (m.triangle_material.size() != m.triangles.size() || m.triangle_part.size() != m.triangles.size())
    return invalid_input("per-triangle arrays do not match the triangle count");
  for (const auto& set : m.uv)
    if (set.size() != m.wedge_count()) return invalid_input("a UV set does not match the wedge count");
  if ((!m.normal.empty() && m.normal.size() != m.wedge_count()) || (!m.color.empty() && m.color.size() != m.wedge_count()))
    return invalid_input("wedge attributes do not match the wedge count");
  for (uint32_t p : m.wedge_position)
    if (p >= m.positions.size()) return invalid_input("a wedge names a position out of range");
  for (const Tri& t : m.triangles)
    for (uint32_t w : t)
      if (w >= m.wedge_count()) return invalid_input("a triangle names a wedge out of range");
  return Status::ok();
}

}  // namespace veneer::core
