// bench_proto: what the wire format costs, one line per model. Not a test.
//   base bytes; bits per split overall and per field (vertex id, connectivity, geometry, UVs and
//   other attributes, error); the whole progressive stream (base + batches) against Draco
//   single-rate (edgebreaker, speed 5) of the full mesh at the same quantization; and the
//   client's work timed apart: the base, the batches' decode, refine, and all of it.
//   usage: bench_proto [--reps N] [--group N] [--placement optimal|endpoint] [MODEL...]
//   (default: 5 timed passes of the shared furniture set; --group: EncodeOptions::group_splits,
//   0 keeps the decimator's order; --placement: DecimateOptions::placement of the record)
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <string>
#include <vector>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include "core/io/import.h"
#include "core/progressive.h"
#include "core/refine.h"
#include "proto/proto.h"

using namespace veneer;

namespace {

size_t draco_single_rate(const core::Mesh& m, const proto::EncodeOptions& o) {
  draco::Mesh dm;
  const size_t nw = m.wedge_count();
  dm.set_num_points(uint32_t(nw));
  dm.SetNumFaces(m.triangle_count());
  for (size_t t = 0; t < m.triangle_count(); ++t)
    dm.SetFace(draco::FaceIndex(uint32_t(t)), {draco::PointIndex(m.triangles[t][0]), draco::PointIndex(m.triangles[t][1]),
                                               draco::PointIndex(m.triangles[t][2])});
  auto add = [&](draco::GeometryAttribute::Type type, int dims, auto get) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, uint8_t(dims), draco::DT_FLOAT32, false, int64_t(sizeof(float)) * dims, 0);
    int id = dm.AddAttribute(ga, true, uint32_t(nw));
    for (size_t w = 0; w < nw; ++w) dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(uint32_t(w)), get(w));
  };
  add(draco::GeometryAttribute::POSITION, 3, [&](size_t w) { return m.positions[m.wedge_position[w]].data(); });
  for (const auto& set : m.uv) add(draco::GeometryAttribute::TEX_COORD, 2, [&](size_t w) { return set[w].data(); });
  if (m.has_normals()) add(draco::GeometryAttribute::NORMAL, 3, [&](size_t w) { return m.normal[w].data(); });
  if (m.has_colors()) add(draco::GeometryAttribute::COLOR, 4, [&](size_t w) { return m.color[w].data(); });
  dm.DeduplicateAttributeValues();
  dm.DeduplicatePointIds();
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, o.position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, o.uv_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, o.normal_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::COLOR, o.color_bits);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  enc.SetSpeedOptions(5, 5);
  draco::EncoderBuffer buf;
  if (!enc.EncodeMeshToBuffer(dm, &buf).ok()) return 0;
  return buf.size();
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> models;
  int reps = 5;
  bool endpoint = false;
  proto::EncodeOptions eo;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--reps" && i + 1 < argc)
      reps = std::max(1, std::atoi(argv[++i]));
    else if (std::string(argv[i]) == "--placement" && i + 1 < argc) {
      const std::string p = argv[++i];
      if (p != "optimal" && p != "endpoint") {
        std::fprintf(stderr, "bench_proto: --placement takes optimal or endpoint\n");
        return 2;
      }
      endpoint = p == "endpoint";
    }
    else if (std::string(argv[i]) == "--group" && i + 1 < argc)
      eo.group_splits = size_t(std::max(0, std::atoi(argv[++i])));
    else
      models.push_back(argv[i]);
  }
  if (models.empty())
    for (const char* m : {"GlamVelvetSofa/glTF-Binary/GlamVelvetSofa.glb", "SheenChair/glTF/SheenChair.gltf",
                          "WickerChair/glTF-Binary/WickerChair.glb", "sofa_03/sofa_03_1k.gltf",
                          "wooden_bookshelf_worn/wooden_bookshelf_worn_1k.gltf",
                          "painted_wooden_cabinet/painted_wooden_cabinet_1k.gltf",
                          "painted_wooden_stool/painted_wooden_stool_1k.gltf"})
      models.push_back(std::string(VENEER_SHARED_MODELS_DIR) + "/" + m);
  // "2.0 attr", "2.0 uncut" and "uncut": the same record coded as one batch by format 2.0
  // and by this version (what the versions since 2.0 save, before the cuts)
  // "nrm": the part of "attr" that codes normals; "w/o nrm": bits/s less that part (the
  // connectivity, geometry and UVs a mesh without normals would cost)
  std::printf("%-26s %7s %7s %7s %8s %6s %7s %6s %6s %6s %6s %6s %6s %8s %9s %9s %9s %9s %6s %8s %12s %12s %12s\n", "model", "faces",
              "splits", "base B", "batch B", "bits/s", "w/o nrm", "vert", "conn", "geom", "attr", "nrm", "err", "2.0 attr",
              "2.0 uncut", "uncut",
              "stream B", "draco B", "ratio", "base ms", "batch spl/s", "refine spl/s", "all spl/s");
  double sum_bits = 0, sum_ratio = 0, sum_v2 = 0, sum_now = 0, sum_no_normals = 0;
  int n_models = 0;
  for (const std::string& path : models) {
    std::string name = path.substr(path.find_last_of('/') + 1);
    auto a = core::import_file(path);
    if (!a.is_ok()) {
      std::printf("%-26s skipped: %s\n", name.c_str(), a.status().message().c_str());
      continue;
    }
    core::ProgressiveOptions po;
    if (endpoint) po.decimate.placement = core::DecimateOptions::Placement::kEndpoint;
    auto pm = core::build_progressive(*a, po);
    if (!pm.is_ok()) continue;
    auto enc = proto::encode(*pm, eo);
    if (!enc.is_ok()) {
      std::printf("%-26s encode failed: %s\n", name.c_str(), enc.status().message().c_str());
      continue;
    }
    size_t batch_bytes = 0;
    for (const auto& b : enc->batches) batch_bytes += b.size();
    const size_t n = enc->quantized.splits.size();
    proto::BatchStats bs = proto::measure_batches(enc->quantized, enc->quantization);
    proto::BatchStats v2 = proto::measure_batches(enc->quantized, enc->quantization, 2);
    const double per = double(std::max<size_t>(n, 1));
    core::Asset full = core::level(enc->quantized, n);
    size_t single = draco_single_rate(full.mesh, eo);
    const size_t stream = enc->base.size() + batch_bytes;
    // the client's work, timed apart: the Draco base (and its render mesh), the batches' decode,
    // and refine over what they added; each the best of `reps` passes
    double best_base = 1e30, best_decode = 1e30, best_refine = 1e30, best_total = 1e30;
    for (int rep = 0; rep < reps; ++rep) {
      auto t0 = std::chrono::steady_clock::now();
      auto st = proto::decode_base(enc->base.data(), enc->base.size());
      core::RenderMesh m = core::render_base(st->pm);
      const double base_s = seconds_since(t0);
      double decode_s = 0, refine_s = 0;
      for (const auto& b : enc->batches) {
        auto t1 = std::chrono::steady_clock::now();
        if (!proto::decode_batch(b.data(), b.size(), *st).is_ok()) return 1;
        auto t2 = std::chrono::steady_clock::now();
        if (!core::refine(m, st->pm, st->pm.splits.size() - m.splits_applied).is_ok()) return 1;
        decode_s += std::chrono::duration<double>(t2 - t1).count();
        refine_s += seconds_since(t2);
      }
      best_total = std::min(best_total, seconds_since(t0));
      best_base = std::min(best_base, base_s);
      best_decode = std::min(best_decode, decode_s);
      best_refine = std::min(best_refine, refine_s);
    }
    double bits = 8.0 * double(batch_bytes) / per;
    double ratio = single ? double(stream) / double(single) : 0;
    const double no_normals = bits - bs.bits_normals / per;
    std::printf("%-26s %7zu %7zu %7zu %8zu %6.1f %7.1f %6.1f %6.1f %6.1f %6.1f %6.1f %6.1f %8.1f %9.1f %9.1f %9zu %9zu %6.2f %8.2f %12.0f %12.0f %12.0f\n",
                name.c_str(), a->mesh.triangle_count(), n, enc->base.size(), batch_bytes, bits, no_normals, bs.bits_vertex / per,
                bs.bits_connectivity / per, bs.bits_geometry / per, bs.bits_attributes / per, bs.bits_normals / per,
                bs.bits_error / per,
                v2.bits_attributes / per, v2.bits_total / per, bs.bits_total / per, stream, single, ratio, 1e3 * best_base,
                double(n) / best_decode, double(n) / best_refine, double(n) / best_total);
    sum_v2 += v2.bits_total / per;
    sum_now += bs.bits_total / per;
    sum_bits += bits;
    sum_no_normals += no_normals;
    sum_ratio += ratio;
    ++n_models;
  }
  if (n_models)
    std::printf("mean over %d models: %.1f bits/split (target <= 48; %.1f without the normals), stream / single-rate Draco "
                "%.2f (target <= 1.3); uncut, format 2.0 %.1f and this version %.1f bits/split\n",
                n_models, sum_bits / n_models, sum_no_normals / n_models, sum_ratio / n_models, sum_v2 / n_models,
                sum_now / n_models);
  return 0;
}
