// libFuzzer target: proto::decode_batch on arbitrary bytes against a real decoded base (the
// golden grid), then refine by every split it accepts: no crash, no index past the buffers.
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
std::unique_ptr<veneer::proto::DecodeState> g_state;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  auto pm = veneer::core::build_progressive(veneer::test::make_grid(12), {});
  veneer::proto::EncodeOptions eo;
  eo.batch_bytes = 512;
  auto enc = veneer::proto::encode(*pm, eo);
  auto st = veneer::proto::decode_base(enc->base.data(), enc->base.size());
  g_state = std::make_unique<veneer::proto::DecodeState>(std::move(st).value());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  veneer::proto::DecodeState st = *g_state;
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
