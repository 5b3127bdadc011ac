#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include "core/io/image_info.h"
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
  out.push_back({"bumpy", test::make_bumpy_grid(16)});  // a second material on every other strip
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
      EXPECT_EQ(st->pm.verified_splits, st->pm.splits.size()) << "decoded splits are verified once, for every render mesh";
      size_t n = st->pm.splits.size() - client.splits_applied;
      ASSERT_TRUE(core::refine(client, st->pm, n).is_ok());
      ASSERT_TRUE(core::refine(reference, qpm, n).is_ok());
      ASSERT_TRUE(same_buffers(reference, client)) << "after batch " << k;
      EXPECT_EQ(client.indices.size() / 3, size_t(enc->manifest["batches"][k]["faces"]));
    }
    EXPECT_EQ(st->pm.splits.size(), qpm.splits.size());
    {  // the manifest's bounds hold the full level
      core::Bounds want = core::bounding_box(core::to_mesh(client, st->pm));
      float extent = 0;
      for (int d = 0; d < 3; ++d) {
        EXPECT_LE(float(enc->manifest["bounds"]["min"][d]), want.min[size_t(d)]);
        EXPECT_GE(float(enc->manifest["bounds"]["max"][d]), want.max[size_t(d)]);
        extent = std::max(extent, float(enc->manifest["bounds"]["max"][d]) - float(enc->manifest["bounds"]["min"][d]));
      }
      EXPECT_GT(extent, 0.0f) << "empty bounds";
    }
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

// Version 3 carries a new wedge's or an updated wedge's row through the affine map of a
// triangle at s (FORMAT.md 4.3, "Chart prediction"), and codes a new triangle by where s sits,
// its winding and one wedge from each list by position ("New triangle"). The grid's UVs and
// normals are affine in its positions, so there the attributes cost a fraction of what 2.0
// spends; on every model the attribute and the connectivity bits go down.
TEST(Proto, Version3CodesAttributesAndNewTrianglesInFewerBitsThanVersion2) {
  for (auto& [name, a] : inputs(true)) {
    SCOPED_TRACE(name);
    core::ProgressiveMesh pm = build(a);
    proto::EncodeOptions eo;
    auto enc = proto::encode(pm, eo);
    ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
    proto::BatchStats v2 = proto::measure_batches(enc->quantized, enc->quantization, 2);
    proto::BatchStats v3 = proto::measure_batches(enc->quantized, enc->quantization, 3);
    ASSERT_GT(v3.splits, 0u);
    std::printf("%-60s bits per split, attributes: 2.0 %.1f, 3.0 %.1f; connectivity: 2.0 %.1f, 3.0 %.1f\n", name.c_str(),
                v2.bits_attributes / double(v2.splits), v3.bits_attributes / double(v3.splits),
                v2.bits_connectivity / double(v2.splits), v3.bits_connectivity / double(v3.splits));
    EXPECT_LT(v3.bits_attributes, v2.bits_attributes);
    EXPECT_LT(v3.bits_connectivity, v2.bits_connectivity);
    EXPECT_LT(v3.bits_total, v2.bits_total);
    if (name == "grid") {
      EXPECT_LT(v3.bits_attributes, 0.5 * v2.bits_attributes);
    }
  }
}

// 4.0: the encoder regroups the splits (core::group_splits) and codes each split vertex as a
// step up from the previous one. On the regrouped record the vertex field costs less than 3.0's
// uniform ids, and the served stream is smaller than that of the decimator's order.
// The stream of `e` decoded and refined to the end gives the buffers of core's refine of the
// quantized record.
::testing::AssertionResult rebuilds_quantized_record(const proto::Encoded& e) {
  auto st = proto::decode_base(e.base.data(), e.base.size());
  if (!st.is_ok()) return ::testing::AssertionFailure() << "base: " << st.status().to_string();
  for (const auto& b : e.batches)
    if (Status s = proto::decode_batch(b.data(), b.size(), *st); !s.is_ok())
      return ::testing::AssertionFailure() << "batch: " << s.to_string();
  core::RenderMesh reference = core::render_base(e.quantized), client = core::render_base(st->pm);
  if (!core::refine(reference, e.quantized, e.quantized.splits.size()).is_ok() ||
      !core::refine(client, st->pm, st->pm.splits.size()).is_ok())
    return ::testing::AssertionFailure() << "refine failed";
  if (!same_buffers(reference, client)) return ::testing::AssertionFailure() << "the buffers differ";
  return ::testing::AssertionSuccess();
}

TEST(Proto, Version4CodesTheRegroupedVerticesInFewerBits) {
  for (auto& [name, a] : inputs(true)) {
    SCOPED_TRACE(name);
    core::ProgressiveMesh pm = build(a);
    proto::EncodeOptions grouped, kept;
    kept.group_splits = 0;
    auto g = proto::encode(pm, grouped), k = proto::encode(pm, kept);
    ASSERT_TRUE(g.is_ok() && k.is_ok());
    proto::BatchStats v3 = proto::measure_batches(g->quantized, g->quantization, 3);
    proto::BatchStats v4 = proto::measure_batches(g->quantized, g->quantization, 4);
    ASSERT_GT(v4.splits, 0u);
    auto bytes = [](const proto::Encoded& e) {
      size_t n = 0;
      for (const auto& b : e.batches) n += b.size();
      return n;
    };
    std::printf("%-60s vertex bits per split: 3.0 %.1f, 4.0 %.1f; batch bytes: decimator's order %zu, regrouped %zu\n",
                name.c_str(), v3.bits_vertex / double(v3.splits), v4.bits_vertex / double(v4.splits), bytes(*k), bytes(*g));
    EXPECT_LT(v4.bits_vertex, 0.8 * v3.bits_vertex);
    EXPECT_LT(bytes(*g), bytes(*k));
    EXPECT_EQ(g->quantized.splits.size(), k->quantized.splits.size());
    for (size_t i = 0; i < g->quantized.levels.size(); ++i) EXPECT_EQ(g->quantized.levels[i].faces, k->quantized.levels[i].faces);
  }
}

// DecimateOptions::Placement::kEndpoint: every split of the record's fine part (where the mesh
// it refines has more than endpoint_down_to of the input's faces) leaves its vertex where it was,
// so the stream codes one position for it and no update of that vertex's attributes; the coarse
// part keeps the optimum. Fewer bytes either way, and every level is still rebuilt exactly.
TEST(Proto, EndpointPlacementSplitsMoveNoVertexAndCodeInFewerBytes) {
  for (auto& [name, a] : inputs(false)) {
    SCOPED_TRACE(name);
    core::ProgressiveOptions optimal, fine, all;
    fine.decimate.placement = all.decimate.placement = core::DecimateOptions::Placement::kEndpoint;
    all.decimate.endpoint_down_to = 0;
    auto po = core::build_progressive(a, optimal), pf = core::build_progressive(a, fine), pa = core::build_progressive(a, all);
    ASSERT_TRUE(po.is_ok() && pf.is_ok() && pa.is_ok());
    const size_t floor = size_t(0.25 * double(a.mesh.triangle_count()));
    // walk the record: which splits move their vertex, in the fine part and in the coarse part
    auto moved = [&](const core::ProgressiveMesh& pm, size_t* coarse) {
      std::vector<core::Vec3> at = pm.base.mesh.positions;
      size_t n = 0;
      *coarse = 0;
      for (size_t i = 0; i < pm.splits.size(); ++i) {
        const core::VertexSplit& s = pm.splits[i];
        if (at[s.vertex] != s.vertex_position) ++(pm.faces_at(i + 1) > floor ? n : *coarse);
        at[s.vertex] = s.vertex_position;
        at.push_back(s.new_position);
      }
      return n;
    };
    ASSERT_GT(pf->splits.size(), 0u);
    size_t coarse_o, coarse_f, coarse_a;
    const size_t fine_o = moved(*po, &coarse_o), fine_f = moved(*pf, &coarse_f), fine_a = moved(*pa, &coarse_a);
    EXPECT_EQ(fine_f, 0u);
    EXPECT_EQ(fine_a + coarse_a, 0u);
    EXPECT_GT(fine_o, 0u);  // the quadric optimum moves them
    if (name == "models/spot/spot_triangulated.obj") {
      EXPECT_GT(coarse_f, 0u);  // and does below the floor
    }
    auto bits = [](const core::ProgressiveMesh& pm) {
      auto e = proto::encode(pm, {});
      EXPECT_TRUE(e.is_ok());
      size_t n = 0;
      for (const auto& b : e->batches) n += b.size();
      return 8.0 * double(n) / double(pm.splits.size());
    };
    const double b_o = bits(*po), b_f = bits(*pf), b_a = bits(*pa);
    std::printf("%-60s bits per split: optimal placement %.1f, endpoint down to 1/4 %.1f, all the way %.1f\n", name.c_str(),
                b_o, b_f, b_a);
    EXPECT_LT(b_f, 0.95 * b_o);
    EXPECT_LT(b_a, 0.92 * b_o);
    // and the decoded stream rebuilds the quantized record's full mesh exactly
    auto ee = proto::encode(*pf, {});
    ASSERT_TRUE(ee.is_ok());
    EXPECT_TRUE(rebuilds_quantized_record(*ee));
  }
}

// encode() refuses a record whose splits name indices past what they see, before coding it.
TEST(Proto, AnInconsistentRecordIsRefusedNotEncoded) {
  core::ProgressiveMesh pm = build(test::make_grid(12));
  ASSERT_GT(pm.splits.size(), 10u);
  pm.splits[5].vertex = uint32_t(pm.base.mesh.position_count() + 100);
  pm.verified_splits = 0;
  auto enc = proto::encode(pm, {});
  ASSERT_FALSE(enc.is_ok());
  EXPECT_EQ(enc.status().code(), StatusCode::kInvalidInput) << enc.status().to_string();
  EXPECT_NE(enc.status().message().find("split 5"), std::string::npos) << enc.status().message();
}

// A split at a vertex of valence ~100: the corner list C, the third-corner list and the chart's
// loop run long (past the short-list paths of the coder), and still decode to core's buffers.
TEST(Proto, ASplitAtAVertexOfHighValenceDecodesExactly) {
  core::ProgressiveMesh pm = build(test::make_fan_disk(100));
  auto enc = proto::encode(pm, {});
  ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
  const core::ProgressiveMesh& qpm = enc->quantized;
  ASSERT_GT(qpm.splits.size(), 0u);
  {  // the record does split a vertex with more than 64 corners (else this test tests nothing)
    core::RenderMesh m = core::render_base(qpm);
    size_t most = 0;
    for (size_t k = 0; k < qpm.splits.size(); ++k) {
      size_t corners = 0;
      for (uint32_t w : m.indices) corners += m.wedge_position[w] == qpm.splits[k].vertex;
      most = std::max(most, corners);
      ASSERT_TRUE(core::refine(m, qpm, 1).is_ok());
    }
    EXPECT_GT(most, 64u);
  }
  auto st = proto::decode_base(enc->base.data(), enc->base.size());
  ASSERT_TRUE(st.is_ok()) << st.status().to_string();
  for (const auto& b : enc->batches) ASSERT_TRUE(proto::decode_batch(b.data(), b.size(), *st).is_ok());
  core::RenderMesh reference = core::render_base(qpm), client = core::render_base(st->pm);
  ASSERT_TRUE(core::refine(reference, qpm, qpm.splits.size()).is_ok());
  ASSERT_TRUE(core::refine(client, st->pm, st->pm.splits.size()).is_ok());
  EXPECT_TRUE(same_buffers(reference, client));
  EXPECT_EQ(client.indices.size() / 3, test::make_fan_disk(100).mesh.triangle_count());
}

// A mesh with positions only (an OBJ with just v and f): its collapses still record wedge
// changes, with rows of no attributes, and every path that reads such a row (the decimator's
// undo, refine and coarsen, the encoder and the decoder) must not index an empty table; the
// sanitizer run of this test says so. The record rebuilds the grid exactly.
TEST(Proto, AMeshWithoutAttributesRoundTrips) {
  core::Asset a = test::make_grid(16);
  a.mesh.uv.clear();
  a.mesh.normal.clear();
  a.mesh.color.clear();
  a.materials = nlohmann::json::array();
  std::fill(a.mesh.triangle_material.begin(), a.mesh.triangle_material.end(), core::kNoMaterial);
  core::weld(a.mesh, 0);
  core::ProgressiveMesh pm = build(a);
  EXPECT_EQ(pm.attribute_stride, 0u);
  ASSERT_GT(pm.splits.size(), 100u);
  EXPECT_GT(pm.wedge_updates.size(), 0u);  // else this test tests less than it says
  auto enc = proto::encode(pm, {});
  ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
  auto st = proto::decode_base(enc->base.data(), enc->base.size());
  ASSERT_TRUE(st.is_ok()) << st.status().to_string();
  for (const auto& b : enc->batches) ASSERT_TRUE(proto::decode_batch(b.data(), b.size(), *st).is_ok());
  core::RenderMesh reference = core::render_base(enc->quantized), client = core::render_base(st->pm);
  ASSERT_TRUE(core::refine(reference, enc->quantized, enc->quantized.splits.size()).is_ok());
  ASSERT_TRUE(core::refine(client, st->pm, st->pm.splits.size()).is_ok());
  EXPECT_TRUE(same_buffers(reference, client));
  EXPECT_EQ(client.indices.size() / 3, a.mesh.triangle_count());
  core::coarsen(client, st->pm, st->pm.splits.size());  // all the way back, and up again
  EXPECT_EQ(client.indices.size() / 3, st->pm.faces_at(0));
  ASSERT_TRUE(core::refine(client, st->pm, st->pm.splits.size()).is_ok());
  EXPECT_TRUE(same_buffers(reference, client));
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

// ---- golden files, rejection of bad bytes ----

#include "proto/byte_io.h"
#include "proto/range_coder.h"

namespace veneer {
namespace {

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::vector<uint8_t> b;
  if (FILE* f = std::fopen(path.c_str(), "rb")) {
    int c;
    while ((c = std::fgetc(f)) != EOF) b.push_back(uint8_t(c));
    std::fclose(f);
  }
  return b;
}

void write_bytes(const std::string& path, const std::vector<uint8_t>& b) {
  FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  std::fwrite(b.data(), 1, b.size(), f);
  std::fclose(f);
}

struct Golden {
  proto::Encoded enc;
  std::vector<std::vector<uint8_t>> files;  // base, then batches
};

// "grid": the 12 x 12 grid (every version); "fan": make_fan_disk(100), a split at a vertex of
// valence ~100 (from 3.0, whose coder sorts the lists of such a split another way than short ones)
Golden golden_encoding(const std::string& set = "grid") {
  core::ProgressiveMesh pm = build(set == "fan" ? test::make_fan_disk(100) : test::make_grid(12));
  proto::EncodeOptions eo;
  eo.batch_bytes = 512;
  eo.model_id = "golden-" + set;
  auto enc = proto::encode(pm, eo);
  EXPECT_TRUE(enc.is_ok());
  Golden g{std::move(enc).value(), {}};
  g.files.push_back(g.enc.base);
  for (const auto& b : g.enc.batches) g.files.push_back(b);
  return g;
}

// The current version's files; older versions' files stay beside them and must keep decoding.
const std::string kGoldenVersion = "v" + std::to_string(proto::kFormatMajor) + "." + std::to_string(proto::kFormatMinor);

std::string golden_name(size_t i, const std::string& version = kGoldenVersion, const std::string& set = "grid") {
  return test::data_dir() + "/golden/" + set + "-" + version + "." + (i == 0 ? std::string("base") : "batch" + std::to_string(i - 1));
}

// The format is frozen per version: the same input encodes to the same bytes. After a deliberate
// change, bump the version and run with VENEER_UPDATE_GOLDEN=1 (keeping the old files). The
// input is the decimator's record of the grid, so a change of the decimator's choices changes it
// too: then the current version's files are rewritten without a bump, once the old ones still
// decode to the grid (EveryVersionsGoldenFilesDecodeToTheGrid, run before rewriting).
void check_golden(const std::string& set, size_t min_files) {
  Golden g = golden_encoding(set);
  ASSERT_GE(g.files.size(), min_files) << "expected several batches at 512 bytes";
  auto name = [&](size_t i) { return golden_name(i, kGoldenVersion, set); };
  const std::string manifest_path = test::data_dir() + "/golden/" + set + "-" + kGoldenVersion + ".manifest.json";
  const std::string manifest_text = g.enc.manifest.dump(1);
  if (std::getenv("VENEER_UPDATE_GOLDEN")) {
    for (size_t i = 0; i < g.files.size(); ++i) write_bytes(name(i), g.files[i]);
    for (size_t i = g.files.size(); test::exists(name(i)); ++i) std::remove(name(i).c_str());  // stale
    write_bytes(manifest_path, {manifest_text.begin(), manifest_text.end()});
    GTEST_SKIP() << "golden files rewritten";
  }
  for (size_t i = 0; i < g.files.size(); ++i) {
    std::vector<uint8_t> want = read_bytes(name(i));
    ASSERT_FALSE(want.empty()) << name(i) << " missing: run with VENEER_UPDATE_GOLDEN=1 after a deliberate change";
    EXPECT_TRUE(want == g.files[i]) << name(i) << " differs from this build's encoding";
  }
  EXPECT_FALSE(test::exists(name(g.files.size()))) << "more golden batches than this build writes";
  std::vector<uint8_t> manifest = read_bytes(manifest_path);
  EXPECT_EQ(std::string(manifest.begin(), manifest.end()), manifest_text) << manifest_path;
}

TEST(ProtoGolden, GridEncodesToTheCurrentVersionsGoldenBytes) { check_golden("grid", 3); }

// The browser test decodes these too: the long-list paths of both decoders agree.
TEST(ProtoGolden, FanDiskEncodesToTheCurrentVersionsGoldenBytes) { check_golden("fan", 2); }

// Every version's golden files decode to the grid with its +z normals (2.0 codes normals
// differently from 1.0, 3.0 predicts attribute rows through the chart).
TEST(ProtoGolden, EveryVersionsGoldenFilesDecodeToTheGrid) {
  for (const std::string version : {"v1.0", "v2.0", "v3.0", "v3.1", "v4.0", "v4.1"}) {
    SCOPED_TRACE(version);
    std::vector<uint8_t> base = read_bytes(golden_name(0, version));
    ASSERT_FALSE(base.empty()) << golden_name(0, version);
    auto st = proto::decode_base(base.data(), base.size());
    ASSERT_TRUE(st.is_ok()) << st.status().to_string();
    for (size_t i = 1; test::exists(golden_name(i, version)); ++i) {
      std::vector<uint8_t> b = read_bytes(golden_name(i, version));
      ASSERT_TRUE(proto::decode_batch(b.data(), b.size(), *st).is_ok()) << golden_name(i, version);
    }
    ASSERT_GT(st->pm.splits.size(), 0u);
    core::RenderMesh m = core::render_base(st->pm);
    ASSERT_TRUE(core::refine(m, st->pm, st->pm.splits.size()).is_ok());
    EXPECT_EQ(m.indices.size() / 3, test::make_grid(12).mesh.triangle_count());
    ASSERT_TRUE(st->pm.base.mesh.has_normals());
    const size_t at = 3 + 2 * st->pm.base.mesh.uv.size();
    size_t off = 0;
    for (size_t w = 0; w * m.stride < m.vertices.size(); ++w) {
      const float* n = &m.vertices[w * m.stride + at];
      off += std::abs(n[0]) > 1e-2f || std::abs(n[1]) > 1e-2f || std::abs(n[2] - 1) > 1e-2f;
    }
    EXPECT_EQ(off, 0u) << "wedges whose normal is not +z";
  }
}

Result<proto::DecodeState> decode_all(const Golden& g, size_t batches) {
  auto st = proto::decode_base(g.enc.base.data(), g.enc.base.size());
  if (!st) return st.status();
  for (size_t k = 0; k < batches; ++k) {
    Status s = proto::decode_batch(g.enc.batches[k].data(), g.enc.batches[k].size(), *st);
    if (!s) return s;
  }
  return st;
}

TEST(ProtoRejects, TruncatedBaseAndBatchGiveCorrupt) {
  Golden g = golden_encoding();
  for (size_t cut : {size_t(3), size_t(20), g.enc.base.size() / 2, g.enc.base.size() - 1}) {
    auto st = proto::decode_base(g.enc.base.data(), cut);
    ASSERT_FALSE(st.is_ok()) << cut;
    EXPECT_EQ(st.status().code(), StatusCode::kCorrupt) << st.status().to_string();
  }
  const auto& b0 = g.enc.batches[0];
  for (size_t cut : {size_t(5), size_t(31), b0.size() / 2, b0.size() - 1}) {
    auto st = decode_all(g, 0);
    ASSERT_TRUE(st.is_ok());
    Status s = proto::decode_batch(b0.data(), cut, *st);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt) << cut << " " << s.to_string();
    EXPECT_TRUE(st->pm.splits.empty()) << "a rejected batch appended splits";
  }
}

TEST(ProtoRejects, WrongMagicAndVersion) {
  Golden g = golden_encoding();
  std::vector<uint8_t> b = g.enc.base;
  b[0] = 'X';
  EXPECT_EQ(proto::decode_base(b.data(), b.size()).status().code(), StatusCode::kCorrupt);
  b = g.enc.base;
  for (uint8_t major : {uint8_t(0), uint8_t(proto::kFormatMajor + 1)}) {  // before the oldest read, after the newest
    b[4] = major;
    EXPECT_EQ(proto::decode_base(b.data(), b.size()).status().code(), StatusCode::kUnsupportedVersion) << int(major);
  }
  auto st = decode_all(g, 0);
  std::vector<uint8_t> batch = g.enc.batches[0];
  batch[4] = 9;
  EXPECT_EQ(proto::decode_batch(batch.data(), batch.size(), *st).code(), StatusCode::kUnsupportedVersion);
  batch = g.enc.batches[0];
  batch[1] = 'Z';
  EXPECT_EQ(proto::decode_batch(batch.data(), batch.size(), *st).code(), StatusCode::kCorrupt);
}

TEST(ProtoRejects, BatchOutOfOrderOrForAnotherStateIsRefused) {
  Golden g = golden_encoding();
  auto st = decode_all(g, 0);
  Status s = proto::decode_batch(g.enc.batches[1].data(), g.enc.batches[1].size(), *st);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.to_string();
  // header counts that do not match the state
  std::vector<uint8_t> b = g.enc.batches[0];
  b[16] ^= 1;  // positions before
  EXPECT_EQ(proto::decode_batch(b.data(), b.size(), *st).code(), StatusCode::kCorrupt);
}

// From 3.0 a batch continues the adaptive models of the batch before (FORMAT.md 4), so a batch
// of another version after it cannot be read with them: refused before it touches the state.
TEST(ProtoRejects, ABatchOfAnotherVersionAfterTheFirstIsRefused) {
  Golden g = golden_encoding();
  ASSERT_GE(g.enc.batches.size(), 2u);
  auto st = decode_all(g, 1);
  ASSERT_TRUE(st.is_ok()) << st.status().to_string();
  EXPECT_FALSE(st->models.empty()) << "the state keeps the models for the next batch";
  std::vector<uint8_t> b = g.enc.batches[1];
  b[4] = uint8_t(proto::kFormatMajor - 1);  // a batch of the version before after one of this version
  const size_t splits = st->pm.splits.size();
  Status s = proto::decode_batch(b.data(), b.size(), *st);
  EXPECT_EQ(s.code(), StatusCode::kCorrupt) << s.to_string();
  EXPECT_NE(s.message().find("after batches of format " + std::to_string(proto::kFormatMajor)), std::string::npos)
      << s.message();
  EXPECT_EQ(st->pm.splits.size(), splits);
  EXPECT_TRUE(st->failed.empty()) << "a refused header leaves the state usable";
  // and the real batch still decodes on that state
  EXPECT_TRUE(proto::decode_batch(g.enc.batches[1].data(), g.enc.batches[1].size(), *st).is_ok());
}

// The models carried from batch to batch are part of the decode state: a state that lost them
// (say, rebuilt from the splits alone) cannot read the next batch, and says so.
TEST(ProtoRejects, AStateWithoutTheCarriedModelsRefusesTheNextBatch) {
  Golden g = golden_encoding();
  ASSERT_GE(g.enc.batches.size(), 2u);
  auto st = decode_all(g, 1);
  ASSERT_TRUE(st.is_ok());
  st->models.clear();
  Status s = proto::decode_batch(g.enc.batches[1].data(), g.enc.batches[1].size(), *st);
  EXPECT_EQ(s.code(), StatusCode::kCorrupt) << s.to_string();
}

// A split vertex at or past the position count: in 1.x-3.x a uniform id over the next power of
// two, from 4.0 a step up from the previous vertex (0 at a batch's start) that lands past it.
TEST(ProtoRejects, SplitVertexPastThePositionCountIsCaught) {
  Golden g = golden_encoding();
  size_t k = 0;
  auto st0 = decode_all(g, 0);
  while ((st0->topology.position.size() & (st0->topology.position.size() - 1)) == 0 && k < g.enc.batches.size())
    st0 = decode_all(g, ++k);  // a state whose position count is not a power of two
  for (int major : {3, proto::kFormatMajor}) {
    SCOPED_TRACE(major);
    auto st = decode_all(g, k);
    const uint32_t P = uint32_t(st->topology.position.size());
    const size_t applied = st->pm.splits.size();
    const int bits = proto::bit_length(P - 1);
    ASSERT_GT((1u << bits) - 1, P - 1) << "need a position count that is not a power of two";
    std::vector<uint8_t> payload;
    proto::RangeEncoder e(payload);
    if (major >= 4) {
      uint16_t up = uint16_t(proto::kProbInit);
      e.bit(up, 1);
      proto::UintModel step;
      step.encode(e, P);  // s = 0 + P
    } else {
      e.direct((1u << bits) - 1, bits);  // s = 2^bits - 1 >= P
    }
    e.finish();
    proto::ByteWriter w;
    w.raw(reinterpret_cast<const uint8_t*>("VNSB"), 4);
    w.u8(uint8_t(major)), w.u8(0), w.u16(0), w.u32(uint32_t(applied)), w.u32(1), w.u32(P),
        w.u32(uint32_t(st->topology.wedge_position.size())), w.u32(uint32_t(st->topology.corner_wedge.size() / 3)),
        w.u32(uint32_t(payload.size()));
    w.raw(payload.data(), payload.size());
    st->batches_decoded = 0;  // take the batch as a first one, whatever its version
    Status s = proto::decode_batch(w.bytes.data(), w.bytes.size(), *st);
    EXPECT_EQ(s.code(), StatusCode::kCorrupt);
    EXPECT_NE(s.message().find("vertex out of range"), std::string::npos) << s.message();
    EXPECT_EQ(st->pm.splits.size(), applied);
  }
}

TEST(ProtoRejects, AbsurdCountsAllocateNothing) {
  Golden g = golden_encoding();
  std::vector<uint8_t> b = g.enc.base;
  for (int i = 0; i < 4; ++i) b[8 + size_t(i)] = 0xff;  // 4 billion positions
  EXPECT_EQ(proto::decode_base(b.data(), b.size()).status().code(), StatusCode::kTooLarge);
  auto st = decode_all(g, 0);
  std::vector<uint8_t> batch = g.enc.batches[0];
  for (int i = 0; i < 4; ++i) batch[12 + size_t(i)] = 0xff;  // 4 billion splits
  Status s = proto::decode_batch(batch.data(), batch.size(), *st);
  EXPECT_TRUE(s.code() == StatusCode::kTooLarge || s.code() == StatusCode::kCorrupt) << s.to_string();
}

// The grid's origin and range go through Draco's six-decimal option text: a model spanning a few
// millionths of a unit would come out as one cell, and one spanning more than a float holds as no
// grid at all. encode() says so instead (it used to put every position of a tiny model in one
// cell, and to fail on a huge one with "the encoded base does not decode").
TEST(ProtoRejects, AModelTheGridCannotHoldIsRefusedWithWhatToDo) {
  auto scaled = [](float f, float shift, float times = 1) {
    core::Asset a = test::make_grid(8);
    for (auto& p : a.mesh.positions)
      for (float& x : p) x = (x - shift) * f * times;
    return a;
  };
  for (float f : {1e-3f, 1e-5f, 1e30f}) {  // these the grid holds, to within its step
    SCOPED_TRACE(f);
    const core::Asset a = scaled(f, 0);
    auto enc = proto::encode(build(a), {});
    ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
    const proto::Grid& g = enc->quantization.position;
    EXPECT_LE(g.range, 2 * f);
    auto st = proto::decode_base(enc->base.data(), enc->base.size());
    ASSERT_TRUE(st.is_ok()) << st.status().to_string();
    float lo = INFINITY, hi = -INFINITY;
    for (const auto& p : st->pm.base.mesh.positions) lo = std::min(lo, p[0]), hi = std::max(hi, p[0]);
    EXPECT_NEAR(hi - lo, f, 2 * g.delta()) << "the base's corners should still span the model";
  }
  struct Case {
    float f, shift, times;
    const char* says;
  } cases[] = {{2e-6f, 0, 1, "too small"}, {1e-30f, 0, 1, "too small"}, {3e38f, 0.5f, 2, "more than a 32-bit float"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.f);
    auto enc = proto::encode(build(scaled(c.f, c.shift, c.times)), {});
    ASSERT_FALSE(enc.is_ok());
    EXPECT_EQ(enc.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(enc.status().message().find(c.says), std::string::npos) << enc.status().message();
    EXPECT_NE(enc.status().message().find("in its source"), std::string::npos) << enc.status().message();
  }
}

// The base fuzzer's find: a base whose Draco block declares its positions as bool, with a byte 2
// among them, which Draco's value conversion reads as a bool (undefined behaviour, caught by
// UBSan). The encoder writes float32, and anything else is refused before a value is read.
TEST(ProtoRejects, ABaseWhoseAttributesAreNotFloat32IsRefusedBeforeItsValuesAreRead) {
  std::vector<uint8_t> found = read_bytes(test::data_dir() + "/fuzz-regressions/base-draco-bool-attribute.vnb");
  ASSERT_FALSE(found.empty());
  auto r = proto::decode_base(found.data(), found.size());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt) << r.status().to_string();
}

// Draco sizes its buffers by the counts its block claims before reading what they count: a base
// whose Draco block is not what encode() writes (a sequential mesh of bitstream 2.2 with the
// header's face and point counts) is refused before Draco sees it. The fuzzer's find: a block
// switched to edgebreaker asked for 5.3 GB.
TEST(ProtoRejects, ADracoBlockIsCheckedBeforeDracoAllocatesForIt) {
  std::vector<uint8_t> found = read_bytes(test::data_dir() + "/fuzz-regressions/base-draco-edgebreaker-5gb.vnb");
  ASSERT_FALSE(found.empty());
  auto r = proto::decode_base(found.data(), found.size());
  EXPECT_EQ(r.status().code(), StatusCode::kCorrupt) << r.status().to_string();
  EXPECT_NE(r.status().message().find("sequentially coded mesh"), std::string::npos) << r.status().message();

  Golden g = golden_encoding();
  const std::vector<uint8_t>& base = g.enc.base;
  size_t at = 0;
  while (at + 5 <= base.size() && std::memcmp(base.data() + at, "DRACO", 5) != 0) ++at;
  ASSERT_LT(at + 13, base.size());
  ASSERT_TRUE(proto::decode_base(base.data(), base.size()).is_ok());
  auto refused = [&](const char* what, auto change, const char* message) {
    std::vector<uint8_t> b = base;
    change(b);
    auto d = proto::decode_base(b.data(), b.size());
    EXPECT_EQ(d.status().code(), StatusCode::kCorrupt) << what;
    EXPECT_NE(d.status().message().find(message), std::string::npos) << what << ": " << d.status().message();
  };
  refused("edgebreaker", [&](std::vector<uint8_t>& b) { b[at + 8] = 1; }, "sequentially coded mesh");
  refused("a point cloud", [&](std::vector<uint8_t>& b) { b[at + 7] = 0; }, "sequentially coded mesh");
  refused("metadata", [&](std::vector<uint8_t>& b) { b[at + 10] = 0x80; }, "sequentially coded mesh");
  refused("bitstream 1.x", [&](std::vector<uint8_t>& b) { b[at + 5] = 1; }, "sequentially coded mesh");
  refused("no magic", [&](std::vector<uint8_t>& b) { b[at] = 'X'; }, "no DRACO header");
  // the face count as a 5-byte varint of 2^32 - 1 in place of the grid's one byte: 48 GB for Draco
  refused("4 G faces", [&](std::vector<uint8_t>& b) {
    const uint8_t huge[] = {0xff, 0xff, 0xff, 0xff, 0x0f};
    b.erase(b.begin() + long(at + 11));
    b.insert(b.begin() + long(at + 11), std::begin(huge), std::end(huge));
  }, "counts");
  refused("one point more", [&](std::vector<uint8_t>& b) { ++b[at + 12]; }, "counts");
}

// Random bit flips: every outcome is a Status or a valid mesh, never a crash (run under ASan by
// scripts/test's sanitizer pass and the fuzzers).
TEST(ProtoRejects, BitFlippedBatchesNeverCrashAndLeaveValidMeshes) {
  Golden g = golden_encoding();
  std::mt19937 rng(7);
  int rejected = 0, accepted = 0;
  for (int round = 0; round < 300; ++round) {
    auto st = decode_all(g, 0);
    std::vector<uint8_t> b = g.enc.batches[0];
    size_t at = 32 + rng() % (b.size() - 32);  // inside the payload
    b[at] ^= uint8_t(1u << (rng() % 8));
    Status s = proto::decode_batch(b.data(), b.size(), *st);
    if (!s) {
      ++rejected;
      continue;
    }
    ++accepted;
    core::RenderMesh m = core::render_base(st->pm);
    Status r = core::refine(m, st->pm, st->pm.splits.size());
    ASSERT_TRUE(r.is_ok()) << "decoder accepted a batch that refine rejects: " << r.to_string();
    for (uint32_t i : m.indices) ASSERT_LT(i, m.wedge_position.size());
  }
  EXPECT_GT(rejected, 0);
  std::printf("bit flips: %d rejected, %d decoded to a valid (different) mesh\n", rejected, accepted);
}

}  // namespace
}  // namespace veneer

namespace veneer {
namespace {

// Inputs the fuzzers once crashed on, kept as regressions (tests/data/fuzz-regressions).
TEST(FuzzRegressions, ManifestsWithMissingKeysAreRefusedNotReadPastTheirEnd) {
  std::vector<uint8_t> bytes = read_bytes(test::data_dir() + "/fuzz-regressions/manifest-missing-key.json");
  ASSERT_FALSE(bytes.empty());
  nlohmann::json j = nlohmann::json::parse(bytes.begin(), bytes.end(), nullptr, false);
  if (!j.is_discarded()) {
    Status s = proto::validate_manifest(j);
    if (s.is_ok()) {
      EXPECT_TRUE(proto::asset_shell(j).is_ok());
    }
  }
  // each required key removed in turn from a real manifest: refused, never undefined behaviour
  Golden g = golden_encoding();
  const std::pair<const char*, const char*> keys[] = {{"/base", "url"},      {"/base", "hash"},     {"/batches/0", "url"},
                                                      {"/batches/0", "hash"}, {"/levels/0", "name"}, {"/format", "major"}};
  for (const auto& [parent, key] : keys) {
    nlohmann::json m = g.enc.manifest;
    m[nlohmann::json::json_pointer(parent)].erase(key);
    const std::string path = std::string(parent) + "/" + key;
    EXPECT_FALSE(proto::validate_manifest(m).is_ok()) << path;
  }
  nlohmann::json m = g.enc.manifest;
  m["parts"][0]["node"] = "not a number";  // wrong types fall back instead of throwing
  EXPECT_TRUE(proto::asset_shell(m).is_ok());
}

// measure_batches counts the bits of each field apart (the bench's table): the fields add up to
// the batch's bytes, and the normal components' share is part of the attributes, zero for a
// mesh without normals.
TEST(Proto, MeasuredFieldsAddUpAndCountTheNormalsApart) {
  auto with = inputs(false);
  Asset bare = test::make_grid(12);
  bare.mesh.normal.clear();
  with.push_back({"grid without normals", std::move(bare)});
  for (auto& [name, a] : with) {
    SCOPED_TRACE(name);
    core::ProgressiveMesh pm = build(a);
    auto enc = proto::encode(pm, proto::EncodeOptions{});
    ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
    proto::BatchStats bs = proto::measure_batches(enc->quantized, enc->quantization);
    ASSERT_GT(bs.splits, 0u);
    const double fields = bs.bits_vertex + bs.bits_connectivity + bs.bits_geometry + bs.bits_attributes + bs.bits_error;
    // the fields are the models' estimate of each coded bit; the total is the bytes written,
    // the batch header's 32 among them
    EXPECT_NEAR(fields + 8 * 32, bs.bits_total, 0.01 * bs.bits_total + 64);
    EXPECT_LE(bs.bits_normals, bs.bits_attributes);
    if (a.mesh.has_normals())
      EXPECT_GT(bs.bits_normals, 0);
    else
      EXPECT_EQ(bs.bits_normals, 0);
  }
}

}  // namespace
}  // namespace veneer

namespace veneer {
namespace {

// Texture previews (FORMAT.md "previews"): one per image larger than the preview size, listed
// in the manifest with what a client needs before fetching it; the geometry is the same bytes
// with or without them; a reader refuses entries that point anywhere else. Every file the
// manifest names has its content hash (4.1: the images and previews too).
TEST(Proto, ManifestListsATexturePreviewPerLargeImage) {
  auto a = core::import_file(test::data_dir() + "/models/painted_wooden_stool/painted_wooden_stool_1k.gltf");
  ASSERT_TRUE(a.is_ok()) << a.status().to_string();
  ASSERT_FALSE(a->images.empty());
  core::ProgressiveMesh pm = build(*a);
  proto::EncodeOptions o;
  auto enc = proto::encode(pm, o);
  ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
  ASSERT_TRUE(proto::validate_manifest(enc->manifest).is_ok());
  const nlohmann::json& previews = enc->manifest["previews"];
  ASSERT_EQ(previews.size(), a->images.size());  // every image is a 1024 px JPEG or PNG
  ASSERT_EQ(enc->previews.size(), previews.size());
  for (size_t k = 0; k < previews.size(); ++k) {
    SCOPED_TRACE(k);
    const nlohmann::json& p = previews[k];
    const proto::Encoded::TexturePreview& tp = enc->previews[k];
    EXPECT_EQ(p["image"].get<size_t>(), tp.image);
    EXPECT_EQ(p["uri"].get<std::string>(), tp.file);
    EXPECT_EQ(tp.file, proto::preview_file_name(tp.image, p["mimeType"].get<std::string>()));
    EXPECT_EQ(p["bytes"].get<size_t>(), tp.bytes.size());
    int w = 0, h = 0, c = 0;
    ASSERT_TRUE(core::image_dimensions(tp.bytes, &w, &h, &c));
    EXPECT_EQ(p["width"].get<int>(), w);
    EXPECT_EQ(p["height"].get<int>(), h);
    EXPECT_EQ(std::max(w, h), 256);
    EXPECT_LT(tp.bytes.size(), a->images[tp.image].bytes.size() / 8);
  }
  // without previews: the same geometry bytes, no "previews" key
  o.preview_max_side = 0;
  auto plain = proto::encode(pm, o);
  ASSERT_TRUE(plain.is_ok());
  EXPECT_FALSE(plain->manifest.contains("previews"));
  EXPECT_TRUE(plain->previews.empty());
  EXPECT_TRUE(plain->base == enc->base);
  EXPECT_TRUE(plain->batches == enc->batches);
  // entries that name another image, leave the model's folder or lack a field are refused
  auto refused = [&](const char* what, auto change) {
    nlohmann::json m = enc->manifest;
    change(m["previews"]);
    EXPECT_EQ(proto::validate_manifest(m).code(), StatusCode::kCorrupt) << what;
  };
  refused("image out of range", [&](nlohmann::json& p) { p[0]["image"] = a->images.size(); });
  refused("uri outside", [](nlohmann::json& p) { p[0]["uri"] = "textures/../manifest.json"; });
  refused("absolute uri", [](nlohmann::json& p) { p[0]["uri"] = "/etc/passwd"; });
  refused("no width", [](nlohmann::json& p) { p[0].erase("width"); });
  refused("negative bytes", [](nlohmann::json& p) { p[0]["bytes"] = -1; });
  refused("not an array", [](nlohmann::json& p) { p = nlohmann::json::object(); });
  refused("not an object", [](nlohmann::json& p) { p[0] = 3; });
  refused("a hash a URL cannot carry", [](nlohmann::json& p) { p[0]["hash"] = "0123456789abcde&"; });
  // 4.1: every file the manifest names carries its content hash, which clients put into its URL
  auto hash_of = [](const std::vector<uint8_t>& b) { return proto::content_hash(b.data(), b.size()); };
  EXPECT_EQ(enc->manifest["base"]["hash"].get<std::string>(), hash_of(enc->base));
  for (size_t k = 0; k < enc->batches.size(); ++k)
    EXPECT_EQ(enc->manifest["batches"][k]["hash"].get<std::string>(), hash_of(enc->batches[k])) << k;
  for (size_t k = 0; k < a->images.size(); ++k)
    EXPECT_EQ(enc->manifest["gltf"]["images"][k]["hash"].get<std::string>(), hash_of(a->images[k].bytes)) << k;
  for (size_t k = 0; k < previews.size(); ++k) EXPECT_EQ(previews[k]["hash"].get<std::string>(), hash_of(enc->previews[k].bytes)) << k;
  // FNV-1a 64 from the basis 1469598103934665603 (FORMAT.md section 5), computed apart
  EXPECT_EQ(proto::content_hash("a", 1), "44bd8ad473cd9906");
  for (const char* bad : {"", "0123456789ABCDEF", "0123456789abcde", "0123456789abcdef0", "../../etc/passwd"}) {
    nlohmann::json m = enc->manifest;
    m["batches"][0]["hash"] = bad;
    EXPECT_EQ(proto::validate_manifest(m).code(), StatusCode::kCorrupt) << bad;
    m = enc->manifest;
    m["gltf"]["images"][0]["hash"] = bad;
    EXPECT_EQ(proto::validate_manifest(m).code(), StatusCode::kCorrupt) << bad;
  }
  nlohmann::json older = enc->manifest;  // 4.0 manifests name no image hashes: still read
  for (auto& im : older["gltf"]["images"]) im.erase("hash");
  for (auto& p : older["previews"]) p.erase("hash");
  EXPECT_TRUE(proto::validate_manifest(older).is_ok());
}

}  // namespace
}  // namespace veneer
