// libFuzzer target: the upload importer (GLB, glTF, OBJ, zip) on arbitrary bytes, as the server
// reads uploads (no external files), then writes what it accepted as a GLB, as a build does (names
// from an OBJ are raw bytes: the JSON must still come out), and weighs its textures as the
// decimator does. Seeds: tests/data/models and the bad-input corpus.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/io/export.h"
#include "core/io/import.h"
#include "core/texture_contrast.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  veneer::core::ImportOptions o;
  o.allow_external_files = false;
  o.max_bytes = 64u << 20;
  auto a = veneer::core::import_memory(bytes, veneer::core::FileFormat::kUnknown, o);
  if (!a.is_ok()) return 0;
  const auto& m = a->mesh;
  for (const auto& t : m.triangles)
    for (uint32_t w : t)
      if (w >= m.wedge_count()) __builtin_trap();  // an accepted asset must be consistent
  for (uint32_t p : m.wedge_position)
    if (p >= m.position_count()) __builtin_trap();
  if (m.triangle_count() <= 4096) {  // an uncaught exception here is a crash the fuzzer reports
    auto glb = veneer::core::export_glb(*a);
    (void)glb;
    // the decimator's texture weights read the asset's materials and images
    const std::vector<double> w = veneer::core::texture_contrast(*a);
    if (!w.empty() && w.size() != a->materials.size()) __builtin_trap();
    for (double x : w)
      if (!(x >= 0.1 && x <= 4.0)) __builtin_trap();
  }
  return 0;
}
