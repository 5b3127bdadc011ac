// The textured asset: Veneer's plain-data model of a furniture file.
//
// A Mesh is glTF-shaped and GPU-shaped at once. It has one array of *positions* (a geometric
// vertex after welding) and one array of *wedges*: a wedge is a position index plus that corner's
// attributes (every TEXCOORD set, the normal, the vertex colour). A vertex on a UV seam, on a
// normal crease or on a material border owns two or more wedges. Triangles index wedges.
//
//        position p (one point in space)
//          ├── wedge w0: uv (0.10, 0.50), normal n0      used by the triangles left of the seam
//          └── wedge w1: uv (0.90, 0.50), normal n0      used by the triangles right of the seam
//
// Every triangle carries a material (an index into Asset::materials, or kNoMaterial) and a part
// (an index into Asset::parts: which glTF primitive or OBJ group it came from).
//
// Everything that is not geometry (materials, textures, samplers, images, material extensions
// such as KHR_texture_transform and KHR_materials_*) is kept exactly as it was read, as glTF
// JSON plus the image bytes, so an export reproduces it. No OpenMesh or tinygltf type appears
// here: proto/ and server/ see only this header.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"

namespace veneer::core {

using Vec2 = std::array<float, 2>;
using Vec3 = std::array<float, 3>;
using Vec4 = std::array<float, 4>;
using Tri = std::array<uint32_t, 3>;

inline constexpr uint32_t kNoMaterial = 0xffffffffu;
inline constexpr int kMaxUvSets = 8;

struct Mesh {
  std::vector<Vec3> positions;

  // Wedges, one entry per wedge in each array (structure of arrays).
  std::vector<uint32_t> wedge_position;  // index into positions
  std::vector<std::vector<Vec2>> uv;     // uv[set][wedge]; uv.size() is the number of TEXCOORD sets
  std::vector<Vec3> normal;              // empty, or one per wedge
  std::vector<Vec4> color;               // empty, or one per wedge (RGBA, linear, 0..1)

  // Triangles over wedges, counter-clockwise seen from the front.
  std::vector<Tri> triangles;
  std::vector<uint32_t> triangle_material;  // one per triangle
  std::vector<uint32_t> triangle_part;      // one per triangle

  size_t position_count() const { return positions.size(); }
  size_t wedge_count() const { return wedge_position.size(); }
  size_t triangle_count() const { return triangles.size(); }
  size_t uv_set_count() const { return uv.size(); }
  bool has_normals() const { return !normal.empty(); }
  bool has_colors() const { return !color.empty(); }

  // True when wedges a and b carry bit-identical attributes (the position is not compared).
  bool same_attributes(uint32_t a, uint32_t b) const;
};

// Where a group of triangles came from.
struct Part {
  std::string name;            // node or mesh name, or OBJ group
  int node = -1;               // glTF node index, -1 for OBJ
  int mesh = -1;               // glTF mesh index
  int primitive = -1;          // glTF primitive index within the mesh
  nlohmann::json extensions;   // the primitive's extensions kept for export (KHR_materials_variants), or null
};

struct Image {
  std::string name;
  std::string mime_type;       // "image/png", "image/jpeg", ...
  std::string uri;             // the original file name when it had one (a hint for exporters)
  std::vector<uint8_t> bytes;  // the encoded file, never decoded here
};

struct Asset {
  Mesh mesh;
  std::vector<Part> parts;

  // glTF JSON arrays kept verbatim (indices between them are the glTF ones).
  nlohmann::json materials = nlohmann::json::array();
  nlohmann::json textures = nlohmann::json::array();
  nlohmann::json samplers = nlohmann::json::array();
  std::vector<Image> images;

  nlohmann::json root_extensions = nlohmann::json::object();  // e.g. KHR_materials_variants
  std::vector<std::string> extensions_used;                   // of what is kept (no mesh codecs)
  std::vector<std::string> extensions_required;               // subset of extensions_used

  std::string source;                 // the file it came from, for messages
  std::vector<std::string> warnings;  // things skipped or repaired during import
};

struct Bounds {
  Vec3 min{0, 0, 0};
  Vec3 max{0, 0, 0};
  // Length of the diagonal; 0 for an empty mesh.
  double diagonal() const;
  Vec3 center() const;
};

Bounds bounding_box(const Mesh& mesh);  // of the positions a triangle uses

// kInvalidInput unless every per-triangle array (materials, parts) matches the triangle count,
// every per-wedge array (each UV set, normals, colours) the wedge count, and every
// index is in range (a wedge's position, a triangle's wedges). For meshes handed to core's
// algorithms by a caller, which then index them without further checks.
Status check_mesh(const Mesh& mesh);
Bounds point_bounds(const std::vector<Vec3>& points);  // of every point

// A copy of everything in `asset` but its mesh (left empty): for results that carry a new mesh
// with the input's materials, textures and parts, without copying the input mesh first.
Asset without_mesh(const Asset& asset);

}  // namespace veneer::core
