// libFuzzer target: proto::decode_batch on arbitrary bytes against a real decoded base (the
// golden grid), or, when the bytes claim to start where the first batch ended, against the state
// after that batch (with the models format 3 carries on), then refine by every split it
// accepts: no crash, no index past the buffers.
// Built by scripts/fuzz (clang, -DVENEER_FUZZ=ON); seeds: tests/data/golden/*.batch*.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "core/progressive.h"
#include "core/refine.h"
#include "proto/proto.h"
#include "tests/support/mesh_factory.h"

namespace {
std::unique_ptr<veneer::proto::DecodeState> g_state, g_after_first;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  auto pm = veneer::core::build_progressive(veneer::test::make_grid(12), {});
  veneer::proto::EncodeOptions eo;
  eo.batch_bytes = 512;
  auto enc = veneer::proto::encode(*pm, eo);
  auto st = veneer::proto::decode_base(enc->base.data(), enc->base.size());
  g_state = std::make_unique<veneer::proto::DecodeState>(std::move(st).value());
  g_after_first = std::make_unique<veneer::proto::DecodeState>(*g_state);
  if (!veneer::proto::decode_batch(enc->batches[0].data(), enc->batches[0].size(), *g_after_first).is_ok()) __builtin_trap();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // bytes 8..11 of a batch: the split it starts at
  const uint32_t first = size >= 12 ? uint32_t(data[8]) | uint32_t(data[9]) << 8 | uint32_t(data[10]) << 16 | uint32_t(data[11]) << 24 : 0;
  veneer::proto::DecodeState st = first != 0 && first == g_after_first->pm.splits.size() ? *g_after_first : *g_state;
  veneer::Status s = veneer::proto::decode_batch(data, size, st);
  // the decoder checks every index itself; its closing verify_splits() failing means it let one through
  if (!s.is_ok() && s.message().find("decodes to an invalid split") != std::string::npos) __builtin_trap();
  if (!s.is_ok()) return 0;
  veneer::core::RenderMesh m = veneer::core::render_base(st.pm);
  if (!veneer::core::refine(m, st.pm, st.pm.splits.size()).is_ok()) __builtin_trap();  // decoder let a bad split through
  for (uint32_t i : m.indices)
    if (i >= m.wedge_position.size()) __builtin_trap();
  return 0;
}
