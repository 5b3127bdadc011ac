// Pieces shared by the base codec, the batch codec and the encoder (not a public API).
#pragma once

#include <string>
#include <vector>

#include "proto/proto.h"
#include "proto/range_coder.h"

namespace veneer::proto::internal {

inline constexpr uint8_t kBaseMagic[4] = {'V', 'N', 'B', 'M'};
inline constexpr uint8_t kBatchMagic[4] = {'V', 'N', 'S', 'B'};
inline constexpr int kErrorCodeZero = 2047;  // the error code that means "exactly 0"

// Quantized relative error: floor(-16 log2 e), 0 for e >= 1, kErrorCodeZero for e == 0.
int32_t error_code(double error);
float error_value(int32_t code);

// Bytes of base.vnb for a quantized record.
Result<std::vector<uint8_t>> encode_base(const core::ProgressiveMesh& quantized, const Quantization& q,
                                         int draco_speed);

// The decoder's starting state for a base mesh already on the grid.
Topology topology_from_base(const core::Mesh& base, const Quantization& q, size_t materials, size_t parts);

// Per-field bit counters, filled when the encoder is asked to measure.
struct FieldBits {
  double vertex = 0, connectivity = 0, geometry = 0, attributes = 0, error = 0;
  double normals = 0;  // the rows' normal components, counted apart from `attributes` (BatchStats adds them back)
};

// Encodes splits [first, last) of `quantized` into one batch, advancing `topology` (which must be
// the state after split `first`). When `max_bytes` > 0 the batch stops early once it reaches about
// that size; returns the split it stopped at in `end`. `major` is the batch format version
// written (an older one only to measure what a version gained: readers take every version from
// kOldestReadMajor on, so `major` must be one of those). From version 3 on, `models` (when given)
// carries the adaptive models from one batch to the next: empty before the first batch of a
// record, where this batch left them after it; only this function fills it, for one record.
std::vector<uint8_t> encode_batch(const core::ProgressiveMesh& quantized, const Quantization& q, Topology& topology,
                                  size_t first, size_t last, size_t max_bytes, size_t& end, FieldBits* bits = nullptr,
                                  int major = kFormatMajor, std::vector<uint16_t>* models = nullptr);

// 64-bit FNV-1a of `bytes` as 16 hex digits (the manifest's content hashes and the ETags).
std::string hash_hex(const std::vector<uint8_t>& bytes);

}  // namespace veneer::proto::internal
