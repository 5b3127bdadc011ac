// Writing an Asset as GLB, .gltf (with a .bin and image files beside it) or OBJ + MTL.
//
// glTF: one node, one mesh, one primitive per (part, material), each with its own vertex
// arrays (POSITION, NORMAL, TEXCOORD_n, COLOR_0) and indices; the materials, textures,
// samplers, images and extensions of the input written back as they were read. GLB stores the
// images in its binary chunk. With ExportOptions::draco every primitive is compressed with
// KHR_draco_mesh_compression (listed as required).
// OBJ: v/vt/vn from the wedges (first UV set), usemtl per material, an MTL beside it whose
// map_Kd/map_Bump/... name the image files written beside it.
//
// Errors: kIoError when a file cannot be written; kInvalidInput for a mesh that breaks its own
// invariants (index out of range).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/asset.h"
#include "core/status.h"

namespace veneer::core {

struct ExportOptions {
  bool draco = false;
  int draco_position_bits = 14;
  int draco_uv_bits = 12;
  int draco_normal_bits = 10;
  int draco_speed = 5;  // Draco's encode/decode speed; 5..7 compresses best on furniture
};

Result<std::vector<uint8_t>> export_glb(const Asset& asset, const ExportOptions& options = {});
// Format from the extension of `path`: .glb, .gltf or .obj.
Status export_file(const Asset& asset, const std::string& path, const ExportOptions& options = {});

}  // namespace veneer::core
