// Shared by the importers; not part of the public API.
#pragma once

#include <vector>

#include "core/io/import.h"

namespace veneer::core {

// One primitive (glTF) or one material group (OBJ) before welding, in world space.
struct SourcePrimitive {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;          // empty or one per vertex
  std::vector<std::vector<Vec2>> uv;  // per set, one per vertex
  std::vector<Vec4> colors;           // empty or one per vertex
  std::vector<uint32_t> indices;      // triangle list, validated against positions.size()
  uint32_t material = kNoMaterial;
  uint32_t part = 0xffffffffu;        // defaults to the primitive's own index
};

// Concatenates the primitives into asset->mesh (triangle_part = primitive index), fills
// missing attributes (flat normals, zero UVs, white colours), welds, and refuses an empty result.
Status assemble_mesh(std::vector<SourcePrimitive>& primitives, const ImportOptions& options, Asset* asset);

Result<Asset> import_gltf(const std::vector<uint8_t>& bytes, bool binary, const ImportOptions& options);
Result<Asset> import_obj(const std::vector<uint8_t>& bytes, const ImportOptions& options);
Result<Asset> import_zip(const std::vector<uint8_t>& bytes, const ImportOptions& options);

// The file of the in-memory set that `ref` (relative to base_dir) names, or null.
const std::vector<uint8_t>* find_zip_file(const ZipFiles& files, const std::string& base_dir, const std::string& ref);

}  // namespace veneer::core
