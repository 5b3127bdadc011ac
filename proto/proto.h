// proto: the wire format between the server and every client (spec: proto/FORMAT.md).
//
// A model on the wire is
//   manifest.json   what the model is (bounding box, materials, textures, levels, batches);
//   base.vnb        the coarsest mesh: a small header, Draco bytes (sequential method, so the
//                   decoder's point and face order is the encoder's), wedge->position links and
//                   per-triangle material/part;
//   batch-K.vns     consecutive vertex splits, range-coded, each batch decodable on arrival given
//                   the state the previous ones left;
//   textures/N.ext  the image files, unchanged.
//
// Positions and attributes live on one quantization grid (Draco's explicit quantization, the
// same origin and step in the base and in the batches), so a client that decodes everything holds
// exactly quantize(original): encode() quantizes the progressive mesh first and every level a
// client rebuilds equals core::level() of that quantized record.
//
// Decoding never trusts its input: every count is bounded, every index checked against the
// counts of the state it applies to, and errors are a Status (kCorrupt, kUnsupportedVersion,
// kTooLarge), never a crash.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/asset.h"
#include "core/progressive.h"
#include "core/status.h"

namespace veneer::proto {

// The version this build writes, and the oldest major it still reads (FORMAT.md "Versions").
inline constexpr int kFormatMajor = 4;
inline constexpr int kFormatMinor = 1;
inline constexpr int kOldestReadMajor = 1;
inline constexpr const char* kReadsVersions = "1.x, 2.x, 3.x and 4.x";

// One quantization grid: value = float(q) * (range / float(2^bits - 1)) + origin[i], in float
// arithmetic, exactly as Draco dequantizes.
struct Grid {
  int bits = 0;                // 0: not present
  int dims = 0;
  std::array<float, 4> origin{0, 0, 0, 0};
  float range = 1;

  float delta() const;
  uint32_t max_q() const { return bits >= 32 ? 0xffffffffu : (uint32_t(1) << bits) - 1; }
  int32_t quantize(float v, int dim) const;  // clamped to [0, max_q]
  float dequantize(int32_t q, int dim) const;
};

struct Quantization {
  Grid position;
  std::vector<Grid> uv;  // one per TEXCOORD set
  Grid normal;           // bits 0 when the mesh has no normals
  Grid color;            // bits 0 when the mesh has no colours

  // An attribute row (core/progressive.h) is every UV set's u, v, then the normal's x, y, z,
  // then the colour's r, g, b, a, for the parts present. These read and write whole rows.
  size_t row_stride() const;
  // The grid of row component k, and that component's dimension in it. k < row_stride().
  const Grid& row_grid(size_t k, int* dim) const;
  void quantize_row(const float* row, int32_t* out) const;      // row_stride() values each
  void dequantize_row(const int32_t* row, float* out) const;
};

struct EncodeOptions {
  int position_bits = 14;
  int uv_bits = 12;
  int normal_bits = 10;
  int color_bits = 8;
  size_t batch_bytes = 32 * 1024;  // cut a batch once it reaches about this size...
  bool cut_at_levels = true;       // ...and at every level of the level table
  // Reorder the splits in runs of at most this many (core::group_splits, which also keeps runs
  // short near the base), so that their vertices come in ascending order and cost a short step
  // each (version 4); 0 or 1 keeps the record's order.
  size_t group_splits = 512;
  int draco_speed = 5;
  std::string model_id;            // written into the manifest
  // Texture previews (FORMAT.md "previews"): a small copy of every PNG or JPEG image whose
  // longer side exceeds this, listed in the manifest so a client can texture its first frames
  // with a few KB; 0 makes none.
  int preview_max_side = 256;
};

struct Encoded {
  nlohmann::json manifest;                   // FORMAT.md "Manifest"
  std::vector<uint8_t> base;                 // base.vnb
  std::vector<std::vector<uint8_t>> batches;  // batch-K.vns, in order
  core::ProgressiveMesh quantized;            // what a client rebuilds: the record on the grid
  Quantization quantization;
  // One per image that has a preview (manifest "previews", in the same order): the caller
  // stores `bytes` under `file` (preview_file_name() of the image and the preview's type).
  struct TexturePreview {
    size_t image = 0;
    std::string file;  // "textures/3.preview.jpg"
    std::vector<uint8_t> bytes;
  };
  std::vector<TexturePreview> previews;
};

// The grid encode() uses for `pm`.
Quantization choose_quantization(const core::ProgressiveMesh& pm, const EncodeOptions& options);
// kInvalidInput when `q` cannot hold `pm`'s positions at the resolution its bits ask for: the
// range is not finite (positions near the float limit), or the model spans so little (under
// about 5e-6 units) that the grid's six-decimal origin and range make its step more than twice
// the asked one. encode() checks this first.
Status check_quantization(const core::ProgressiveMesh& pm, const Quantization& q);
// `pm` with every position and attribute snapped to `q`.
core::ProgressiveMesh quantize(const core::ProgressiveMesh& pm, const Quantization& q);

// Encodes a progressive mesh (core/progressive.h). Textures are not copied: the manifest names
// them "textures/<i><ext>" and the caller stores pm.base.images[i].bytes under that name
// (texture_file_name()), and each of Encoded::previews under its `file`. An image without a
// preview (not PNG or JPEG, already small, too large to decode, or bytes that do not decode)
// is simply served alone. Errors: kInvalidInput for a record that breaks its invariants,
// kInternal when Draco fails.
Result<Encoded> encode(const core::ProgressiveMesh& pm, const EncodeOptions& options);

// "textures/3.png": where the manifest says image i lives, relative to the model.
std::string texture_file_name(const core::Image& image, size_t index);
// "textures/3.preview.jpg": where the manifest says image i's preview lives.
std::string preview_file_name(size_t index, const std::string& mime_type);

// Bits spent per field over all batches, for the bench.
struct BatchStats {
  size_t splits = 0;
  double bits_total = 0, bits_vertex = 0, bits_connectivity = 0, bits_geometry = 0, bits_attributes = 0,
         bits_error = 0;
  double bits_normals = 0;  // of bits_attributes, those of the normal components (the rest: UVs, colours)
};
// Re-encodes `pm` (already quantized by `q`) and measures where the bits go.
// `major`: the batch format version to measure, kOldestReadMajor..kFormatMajor (an older one
// shows what a version gained).
BatchStats measure_batches(const core::ProgressiveMesh& quantized, const Quantization& q, int major = kFormatMajor);

// ---- decoding ----

// Connectivity a decoder keeps to read splits: corner->wedge, wedge->position, the corners at
// every position, quantized values. Encoder and decoder update it with the same code.
struct Topology {
  size_t attribute_stride = 0;
  std::vector<uint32_t> corner_wedge;            // index buffer
  std::vector<uint32_t> triangle_material, triangle_part;
  std::vector<uint32_t> wedge_position;
  std::vector<int32_t> wedge_attributes;         // quantized, attribute_stride per wedge
  std::vector<std::array<int32_t, 3>> position;  // quantized
  // the corners at every position, as doubly linked lists (unordered; sorted when read)
  std::vector<uint32_t> position_first;          // per position: a corner, or kNoCorner
  std::vector<uint32_t> corner_next, corner_prev;  // per corner
  int32_t error_code = 0;                        // last split's quantized error
  size_t material_count = 0, part_count = 0;

  static constexpr uint32_t kNoCorner = 0xffffffffu;
  // Puts corner c (in no list) at the head of position p's list. O(1).
  void link_corner(uint32_t c, uint32_t p) {
    const uint32_t f = position_first[p];
    corner_next[c] = f;
    corner_prev[c] = kNoCorner;
    if (f != kNoCorner) corner_prev[f] = c;
    position_first[p] = c;
  }
  // Takes corner c out of position p's list (c must be in it). O(1).
  void unlink_corner(uint32_t c, uint32_t p) {
    const uint32_t n = corner_next[c], pr = corner_prev[c];
    if (pr == kNoCorner) position_first[p] = n;
    else corner_next[pr] = n;
    if (n != kNoCorner) corner_prev[n] = pr;
  }
};

struct DecodeState {
  core::ProgressiveMesh pm;  // base + the splits decoded so far (materials etc. left empty)
  Quantization quantization;
  Topology topology;
  size_t batches_decoded = 0;
  int batch_major = 0;           // the format version of the batches decoded so far
  std::vector<uint16_t> models;  // from version 3: the batch models' probabilities where the last batch left them
  std::string failed;  // set when a batch failed half way: the state cannot take more batches
};

struct DecodeLimits {
  size_t max_positions = size_t(1) << 26;
  size_t max_triangles = size_t(1) << 27;
};

// Decodes base.vnb. Errors: kCorrupt, kUnsupportedVersion, kTooLarge.
Result<DecodeState> decode_base(const uint8_t* data, size_t size, const DecodeLimits& limits = {});
// Decodes one batch and appends its splits to state.pm. The batch must start at the split the
// state has reached (else kInvalidInput), and carry the same major as the batches before it
// (else kCorrupt: from 3.0 a batch continues their adaptive models, kept in state.models). Header
// errors leave the state as it was; an error inside the splits (kCorrupt, kTooLarge) leaves
// state.pm as it was and marks the state failed (decode again from the base).
Status decode_batch(const uint8_t* data, size_t size, DecodeState& state, const DecodeLimits& limits = {});

// Checks a manifest's shape and values (types, counts, ranges, relative URLs without "..").
Status validate_manifest(const nlohmann::json& manifest);

// The content hash the manifest gives each file (`hash`: 64-bit FNV-1a from the offset basis
// 1469598103934665603, 16 lower-case hex characters; the basis every stored manifest used, one
// digit short of FNV's published one, so it stays). A client fetches `url?h=hash`; the server
// answers that URL as immutable only while the file it names has that hash (FORMAT.md section
// 5, "Fetching"). valid_content_hash: the form (16 lower-case hex characters).
std::string content_hash(const void* data, size_t size);
bool valid_content_hash(const std::string& h);

// The materials, textures, samplers, parts and extensions a manifest carries, as an Asset with
// an empty mesh; images get their name, mime type and uri ("textures/..."), bytes left empty
// for the caller to fill.
Result<core::Asset> asset_shell(const nlohmann::json& manifest);

}  // namespace veneer::proto
