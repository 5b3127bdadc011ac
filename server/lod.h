// GLB files at any level, materialized from a stored model's wire files.
//
// A request names a level by faces=N (the largest level with at most N triangles, as a
// decimation to N would stop), level=NAME (a row of the level table: "full", "50%" or
// "50pct", "base", ...) or ratio=R (faces = R * the full face count), optionally draco=1 and
// textures=preview (each image that has a preview, FORMAT.md "previews", is replaced by it: a
// GLB of a few tens of KB for catalogue cards and listings) and normals=refit (the normals taken
// again from the full mesh with core::refit_normals, as `veneer simplify` does: hard edges where
// decimation made a rounded edge sharp; the default, normals=record, is the record's own) and
// positions=fit (the positions fitted to the full mesh's surface with core::fit_positions first,
// as `veneer simplify` does; the default, positions=record, is the record's own).
// Materializing decodes base.vnb and the batches it needs with proto::decode_base/decode_batch,
// rebuilds the mesh with core::render_base + core::refine, puts it in proto::asset_shell(manifest)
// with the stored texture bytes and writes it with core::export_glb: exactly what a client
// holding those batches renders (with normals=refit or positions=fit: that mesh fitted against
// the full level, which decodes every batch). The result is cached in the model directory as
// lod-<key>.glb (written atomically; at most kMaxCachedLods per model).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/status.h"
#include "server/store.h"

namespace veneer::server {

inline constexpr size_t kMaxCachedLods = 64;

struct LodRequest {
  bool by_level = false;
  std::string level;  // with by_level
  size_t faces = 0;   // otherwise
  bool draco = false;
  bool preview_textures = false;  // textures=preview
  bool refit_normals = false;     // normals=refit
  bool fit_positions = false;     // positions=fit
};

// From the query parameters (exactly one of faces, level, ratio; draco and textures optional) and the
// model's info.json. kInvalidInput for bad parameters, kNotFound for an unknown level name.
Result<LodRequest> parse_lod_request(const std::multimap<std::string, std::string>& params, const nlohmann::json& info);

// "lod-L<splits>[-draco][-preview][-refit][-fit].glb" for a level or a face count at/above full
// or at/below base, "lod-f<faces>[-draco][-preview][-refit][-fit].glb" otherwise.
std::string lod_cache_name(const LodRequest& r, const nlohmann::json& info);

// Decodes and exports the GLB (no caching).
Result<std::vector<uint8_t>> materialize_lod(const Store& store, const std::string& id, const LodRequest& r);

}  // namespace veneer::server
