#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/io/import.h"
#include "core/progressive.h"
#include "core/refine.h"
#include "proto/proto.h"
#include "tests/core/test_paths.h"
#include "tests/support/mesh_factory.h"

namespace veneer {
namespace {

using core::Asset;

std::vector<std::pair<std::string, Asset>> inputs(bool shared) {
  std::vector<std::pair<std::string, Asset>> out;
  out.push_back({"grid", test::make_grid(12)});
  Asset bumpy = test::make_grid(16);
  bumpy.materials.push_back(bumpy.materials[0]);
  for (size_t t = 0; t < bumpy.mesh.triangle_count(); ++t)
    if (t % 32 < 16) bumpy.mesh.triangle_material[t] = 1;
  for (auto& p : bumpy.mesh.positions) p[2] = 0.05f * std::sin(9 * p[0]) * std::cos(7 * p[1]);
  out.push_back({"bumpy", bumpy});
  for (const char* rel : {"models/painted_wooden_stool/painted_wooden_stool_1k.gltf", "models/spot/spot_triangulated.obj"}) {
    auto a = core::import_file(test::data_dir() + "/" + rel);
    EXPECT_TRUE(a.is_ok()) << rel;
    if (a.is_ok()) out.push_back({rel, std::move(a).value()});
  }
  if (!shared) return out;
  // one variant of every shared model but the two largest (the bench covers those)
  for (const char* rel : {"GlamVelvetSofa/glTF-Binary/GlamVelvetSofa.glb", "SheenChair/glTF/SheenChair.gltf",
                          "WickerChair/glTF-Binary/WickerChair.glb", "sofa_03/sofa_03_1k.gltf",
                          "wooden_bookshelf_worn/wooden_bookshelf_worn_1k.gltf",
                          "painted_wooden_cabinet/painted_wooden_cabinet_1k.gltf", "Duck/glTF-Binary/Duck.glb",
                          "DamagedHelmet/glTF/DamagedHelmet.gltf"}) {
    std::string p = test::shared_dir() + "/" + rel;
    if (!test::exists(p)) continue;
    auto a = core::import_file(p);
    if (a.is_ok()) out.push_back({rel, std::move(a).value()});
  }
  return out;
}

core::ProgressiveMesh build(const Asset& a) {
  core::ProgressiveOptions o;
  auto pm = core::build_progressive(a, o);
  EXPECT_TRUE(pm.is_ok()) << pm.status().to_string();
  return std::move(pm).value();
}

bool same_buffers(const core::RenderMesh& a, const core::RenderMesh& b) {
  return a.vertices.size() == b.vertices.size() && a.indices == b.indices &&
         std::memcmp(a.vertices.data(), b.vertices.data(), a.vertices.size() * sizeof(float)) == 0 &&
         a.triangle_material == b.triangle_material && a.triangle_part == b.triangle_part;
}

TEST(Proto, DecodedBatchesRebuildEveryPrefixExactlyAsCoreDoesOnTheQuantizedRecord) {
  for (auto& [name, a] : inputs(true)) {
    SCOPED_TRACE(name);
    core::ProgressiveMesh pm = build(a);
    proto::EncodeOptions eo;
    eo.batch_bytes = 4096;  // several batches even on small models
    auto enc = proto::encode(pm, eo);
    ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
    ASSERT_TRUE(proto::validate_manifest(enc->manifest).is_ok()) << proto::validate_manifest(enc->manifest).to_string();
    auto st = proto::decode_base(enc->base.data(), enc->base.size());
    ASSERT_TRUE(st.is_ok()) << st.status().to_string();
    const core::ProgressiveMesh& qpm = enc->quantized;
    core::RenderMesh reference = core::render_base(qpm);
    core::RenderMesh client = core::render_base(st->pm);
    ASSERT_TRUE(same_buffers(reference, client));
    for (size_t k = 0; k < enc->batches.size(); ++k) {
      const auto& b = enc->batches[k];
      Status ds = proto::decode_batch(b.data(), b.size(), *st);
      ASSERT_TRUE(ds.is_ok()) << "batch " << k << ": " << ds.to_string();
      size_t n = st->pm.splits.size() - client.splits_applied;
      ASSERT_TRUE(core::refine(client, st->pm, n).is_ok());
      ASSERT_TRUE(core::refine(reference, qpm, n).is_ok());
      ASSERT_TRUE(same_buffers(reference, client)) << "after batch " << k;
      EXPECT_EQ(client.indices.size() / 3, size_t(enc->manifest["batches"][k]["faces"]));
    }
    EXPECT_EQ(st->pm.splits.size(), qpm.splits.size());
    size_t batch_bytes = 0;
    for (const auto& b : enc->batches) batch_bytes += b.size();
    std::printf("%-60s faces %7zu base %6zu B, %zu batches %8zu B, %.1f bits/split\n", name.c_str(), a.mesh.triangle_count(),
                enc->base.size(), enc->batches.size(), batch_bytes, 8.0 * double(batch_bytes) / double(std::max<size_t>(1, qpm.splits.size())));
    proto::BatchStats bs = proto::measure_batches(qpm, enc->quantization);
    double n = double(std::max<size_t>(1, bs.splits));
    std::printf("    per split: vertex %.1f connectivity %.1f geometry %.1f attributes %.1f error %.1f\n", bs.bits_vertex / n,
                bs.bits_connectivity / n, bs.bits_geometry / n, bs.bits_attributes / n, bs.bits_error / n);
    // the full level is the quantized input: as many faces as the input
    EXPECT_EQ(client.indices.size() / 3, a.mesh.triangle_count());
    // errors decode non-increasing
    for (size_t i = 1; i < st->pm.splits.size(); ++i) ASSERT_LE(st->pm.splits[i].error, st->pm.splits[i - 1].error);
  }
}

TEST(Proto, QuantizedFullLevelIsWithinHalfAStepOfTheInput) {
  Asset a = test::make_grid(12);
  core::ProgressiveMesh pm = build(a);
  auto enc = proto::encode(pm, {});
  ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
  Asset full = core::level(enc->quantized, enc->quantized.splits.size());
  const float step = enc->quantization.position.delta();
  // same position multiset up to half a step: compare sorted coordinates
  auto coords = [](const Asset& x) {
    std::vector<float> c;
    for (const auto& p : x.mesh.positions) c.insert(c.end(), p.begin(), p.end());
    std::sort(c.begin(), c.end());
    return c;
  };
  auto ca = coords(a), cf = coords(full);
  ASSERT_EQ(ca.size(), cf.size());
  for (size_t i = 0; i < ca.size(); ++i) ASSERT_LE(std::fabs(ca[i] - cf[i]), step * 0.5f + 1e-7f);
}

}  // namespace
}  // namespace veneer
