// Importing furniture files into an Asset (core/asset.h).
//
// Formats: glTF 2.0 (.gltf with external or data-URI buffers and images, .glb), including
// KHR_draco_mesh_compression, KHR_mesh_quantization, sparse accessors, normalized integer
// attributes, triangle strips and fans (converted; points and lines are skipped with a warning),
// node transforms (TRS or matrix, nested) of the default scene; and OBJ with or without MTL
// (polygons fan-triangulated, negative indices, map_Kd and the other maps kept as textures).
//
// After reading, coincident positions are welded across primitives and parts (exactly by
// default, or within ImportOptions::weld_epsilon) and identical wedges are merged, so a UV seam
// becomes a wedge difference instead of a mesh border. Triangles that become degenerate (two
// corners on one position) or repeat an earlier one (the same positions, wound the same way)
// are dropped with a warning.
//
// Errors (all from untrusted bytes, never a crash): kCorrupt (truncated, bad JSON, index or
// accessor out of range), kInvalidInput (NaN/Inf, no triangles), kUnsupportedFormat (unknown
// bytes, unsupported required extension), kNotFound (missing buffer or image), kForbidden
// (an external file reference when ImportOptions::allow_external_files is false), kTooLarge.
// Messages are one line; import_file() puts the file name in front.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/asset.h"
#include "core/status.h"

namespace veneer::core {

enum class FileFormat { kUnknown, kGlb, kGltf, kObj, kZip };

// Files of a zip archive by their path inside it.
using ZipFiles = std::map<std::string, std::vector<uint8_t>>;

struct ImportOptions {
  // Read buffers, images and MTL files that the input names by relative path. Off for uploads:
  // then only GLB-embedded and data-URI resources are read.
  bool allow_external_files = true;
  // Directory that relative references resolve against (import_file sets it to the file's).
  std::string base_dir;
  // 0 welds bit-identical positions only; > 0 also welds positions within this distance
  // (grid snapping at that cell size, in model units).
  double weld_epsilon = 0.0;
  // Refuse inputs whose accessors or files add up to more than this many bytes.
  uint64_t max_bytes = uint64_t(2) << 30;
  // For OBJ files without an MTL: use this image as the base colour texture, when set.
  std::string obj_texture;
  // When set, relative references resolve in this file set (a zip upload's entries) instead of
  // the filesystem; base_dir is then a path inside it.
  const ZipFiles* files = nullptr;
};

// Reads a zip archive (stored or deflated entries) into memory. Errors: kCorrupt, kForbidden (an
// entry name with ".." or an absolute path), kTooLarge (over max_bytes decompressed, a ratio
// over 200:1, more than 4096 entries), kUnsupportedFormat (encryption, zip64, other methods).
Result<ZipFiles> read_zip(const std::vector<uint8_t>& zip, uint64_t max_bytes);

// Guesses the format from the first bytes (GLB magic, zip magic, '{', OBJ keywords), then the name.
// A zip holds one model (.glb, .gltf or .obj) with the files it references.
FileFormat detect_format(const uint8_t* data, size_t size, const std::string& name_hint);

Result<Asset> import_memory(const std::vector<uint8_t>& bytes, FileFormat format,
                            const ImportOptions& options);
Result<Asset> import_file(const std::string& path, ImportOptions options = {});

// Welds positions and merges identical wedges in place (import does this already); drops
// triangles left with repeated positions, and repeats of an earlier triangle (same positions in
// the same cyclic order; the opposite winding stays), and returns how many were dropped.
size_t weld(Mesh& mesh, double epsilon);

}  // namespace veneer::core
