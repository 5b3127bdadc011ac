// libFuzzer target: proto::decode_base on arbitrary bytes, then refine the base it accepts.
// Built by scripts/fuzz (clang, -DVENEER_FUZZ=ON); seeds: tests/data/golden/*.base.
#include <cstddef>
#include <cstdint>

#include "core/refine.h"
#include "proto/proto.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  veneer::proto::DecodeLimits limits;
  limits.max_positions = size_t(1) << 20;  // keep single inputs fast
  limits.max_triangles = size_t(1) << 21;
  auto st = veneer::proto::decode_base(data, size, limits);
  if (!st) return 0;
  veneer::core::RenderMesh m = veneer::core::render_base(st->pm);
  for (uint32_t i : m.indices)
    if (i >= m.wedge_position.size()) __builtin_trap();  // an accepted base must be consistent
  return 0;
}
