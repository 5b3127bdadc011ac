// bench_refine: split apply rate of the reference client (core/refine.h) and the memory of the
// progressive record, one line per model. Not a test.
//   usage: bench_refine [MODEL...]   (default: the largest shared models)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "core/io/import.h"
#include "core/progressive.h"
#include "core/refine.h"

using namespace veneer;

int main(int argc, char** argv) {
  std::vector<std::string> models;
  for (int i = 1; i < argc; ++i) models.push_back(argv[i]);
  if (models.empty())
    for (const char* m : {"ToyCar/glTF/ToyCar.gltf", "SheenCloth/glTF/SheenCloth.gltf", "SheenChair/glTF/SheenChair.gltf",
                          "WickerChair/glTF-Binary/WickerChair.glb"})
      models.push_back(std::string(VENEER_SHARED_MODELS_DIR) + "/" + m);
  std::printf("%-28s %9s %9s %14s %14s %14s %14s %14s %12s\n", "model", "faces", "splits", "record B/split",
              "refine spl/s", "cold spl/s", "first spl/s", "coarsen spl/s", "build s");
  for (const std::string& path : models) {
    auto a = core::import_file(path);
    if (!a.is_ok()) {
      std::printf("%-28s skipped: %s\n", path.substr(path.find_last_of('/') + 1).c_str(), a.status().message().c_str());
      continue;
    }
    auto t0 = std::chrono::steady_clock::now();
    core::ProgressiveOptions po;
    auto pm = core::build_progressive(*a, po);
    double build = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!pm.is_ok()) continue;
    const size_t n = pm->splits.size();
    // cold: the first refine into fresh buffers (with the undo log written as it goes); warm:
    // refine again after coarsening, as a client zooming in and out does. One cold pass, then
    // one warm pass and its coarsen, per repetition: each rate is the best of the same number of
    // passes, taken at the same moments of the machine. "first": the process's first pass, into
    // pages the kernel has not mapped yet
    double best_cold = 1e30, best_refine = 1e30, best_coarsen = 1e30, first = 0;
    for (int rep = 0; rep < 16; ++rep) {
      core::RenderMesh m = core::render_base(*pm);
      auto c0 = std::chrono::steady_clock::now();
      Status st = core::refine(m, *pm, n);
      auto c1 = std::chrono::steady_clock::now();
      core::coarsen(m, *pm, n);
      if (!st.is_ok()) return 1;
      best_cold = std::min(best_cold, std::chrono::duration<double>(c1 - c0).count());
      if (rep == 0) first = std::chrono::duration<double>(c1 - c0).count();
      auto r0 = std::chrono::steady_clock::now();
      st = core::refine(m, *pm, n);
      auto r1 = std::chrono::steady_clock::now();
      core::coarsen(m, *pm, n);
      auto r2 = std::chrono::steady_clock::now();
      if (!st.is_ok()) return 1;
      best_refine = std::min(best_refine, std::chrono::duration<double>(r1 - r0).count());
      best_coarsen = std::min(best_coarsen, std::chrono::duration<double>(r2 - r1).count());
    }
    std::string name = path.substr(path.find_last_of('/') + 1);
    std::printf("%-28s %9zu %9zu %14.1f %13.3gM %13.3gM %13.3gM %13.3gM %12.2f\n", name.c_str(), a->mesh.triangle_count(), n,
                n ? double(pm->record_bytes()) / double(n) : 0.0, n / best_refine / 1e6, n / best_cold / 1e6, n / first / 1e6,
                n / best_coarsen / 1e6, build);
    // where the record's bytes go, per split (rows per split, bytes per split)
    auto row = [&](const char* what, size_t rows, size_t bytes) {
      std::printf("%s %.2f x %zu B = %.1f B", what, n ? double(rows) / double(n) : 0.0, bytes,
                  n ? double(rows * bytes) / double(n) : 0.0);
    };
    std::printf("  record per split: ");
    row("split", n, sizeof(core::VertexSplit));
    row(", triangles", pm->new_triangles.size(), sizeof(core::NewTriangle));
    row(", wedges", pm->new_wedges.size(), sizeof(core::NewWedge));
    row(", moved corners", pm->moved_corners.size(), sizeof(core::MovedCorner));
    row(", updates", pm->wedge_updates.size(), sizeof(core::WedgeUpdate));
    row(", wedge moves", pm->wedge_moves.size(), sizeof(uint32_t));
    row(", attribute rows", pm->attributes.size() / std::max<size_t>(1, pm->attribute_stride),
        pm->attribute_stride * sizeof(float));
    std::printf("\n");
  }
  return 0;
}
