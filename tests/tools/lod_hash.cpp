// lod_hash DIR [K|full ...]
// Decodes a model's base and batches with the reference decoder (proto::decode_base,
// proto::decode_batch), rebuilds the render mesh (core::render_base, core::refine) and prints,
// for each split count K (default: 0 and full), one JSON line
//   {"splits": K, "faces": F, "wedges": W, "hash": "xxxxxxxx", "index": "..", "vertex": ".."}
// where hash is 32-bit FNV-1a over the bytes of the index buffer (u32 little-endian, 3 per
// triangle) followed by the vertex buffer (f32, core::RenderMesh's layout: per wedge x y z then
// the attribute row); index and vertex are the same hash over each buffer alone. The browser
// client's VeneerModel.hash() computes the same (web/veneer-client.mjs).
//
// DIR is a store model directory (base.vnb, batch-00000.vns, ...) or a copy of the model's URL
// files (base, batches/0, ...).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "core/refine.h"
#include "proto/proto.h"

using namespace veneer;

namespace {

bool read_file(const std::string& path, std::vector<uint8_t>& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  out.assign(std::istreambuf_iterator<char>(f), {});
  return true;
}

uint32_t fnv1a32(const void* data, size_t n, uint32_t h = 0x811c9dc5u) {
  const uint8_t* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 16777619u;
  }
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: lod_hash DIR [K|full ...]\n");
    return 2;
  }
  const std::string dir = argv[1];
  std::vector<uint8_t> bytes;
  if (!read_file(dir + "/base.vnb", bytes) && !read_file(dir + "/base", bytes)) {
    std::fprintf(stderr, "lod_hash: no base.vnb or base in %s\n", dir.c_str());
    return 1;
  }
  auto state = proto::decode_base(bytes.data(), bytes.size());
  if (!state.is_ok()) {
    std::fprintf(stderr, "lod_hash: base: %s\n", state.status().message().c_str());
    return 1;
  }
  for (size_t k = 0;; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "/batch-%05zu.vns", k);
    if (!read_file(dir + name, bytes) && !read_file(dir + "/batches/" + std::to_string(k), bytes)) break;
    Status st = proto::decode_batch(bytes.data(), bytes.size(), *state);
    if (!st.is_ok()) {
      std::fprintf(stderr, "lod_hash: batch %zu: %s\n", k, st.message().c_str());
      return 1;
    }
  }
  const core::ProgressiveMesh& pm = state->pm;
  std::vector<size_t> ks;
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    ks.push_back(a == "full" ? pm.splits.size() : size_t(std::strtoull(a.c_str(), nullptr, 10)));
  }
  if (ks.empty()) ks = {0, pm.splits.size()};
  core::RenderMesh mesh = core::render_base(pm);
  for (size_t k : ks) {
    if (k > pm.splits.size()) {
      std::fprintf(stderr, "lod_hash: %zu splits asked, the model has %zu\n", k, pm.splits.size());
      return 1;
    }
    if (k > mesh.splits_applied) {
      Status st = core::refine(mesh, pm, k - mesh.splits_applied);
      if (!st.is_ok()) {
        std::fprintf(stderr, "lod_hash: refine: %s\n", st.message().c_str());
        return 1;
      }
    } else {
      core::coarsen(mesh, pm, mesh.splits_applied - k);
    }
    const size_t ib = mesh.indices.size() * 4, vb = mesh.vertices.size() * 4;
    uint32_t hi = fnv1a32(mesh.indices.data(), ib);
    uint32_t h = fnv1a32(mesh.vertices.data(), vb, hi);
    uint32_t hv = fnv1a32(mesh.vertices.data(), vb);
    std::printf("{\"splits\": %zu, \"faces\": %zu, \"wedges\": %zu, \"hash\": \"%08x\", \"index\": \"%08x\", \"vertex\": \"%08x\"}\n",
                k, mesh.indices.size() / 3, mesh.wedge_position.size(), h, hi, hv);
  }
  return 0;
}
