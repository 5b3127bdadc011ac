// veneer simplify IN OUT (--faces N | --ratio R) [--paper] [--lambda L --alpha A --epsilon E]
#include <chrono>
#include <cmath>
#include <cstdio>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "core/decimate.h"
#include "core/io/export.h"
#include "core/io/import.h"

namespace veneer::cli {

int run_simplify(int argc, char** argv) {
  const std::vector<std::string> flags = {"paper", "help", "json", "draco"};
  Args args(argc, argv, flags);
  if (args.has("help") || args.positional().size() != 2 || (!args.has("faces") && !args.has("ratio"))) {
    std::fprintf(args.has("help") ? stdout : stderr,
                 "usage: veneer simplify IN OUT (--faces N | --ratio R) [options]\n"
                 "  texture-preserving decimation; OUT is .glb, .gltf or .obj, materials and textures untouched\n"
                 "  --faces N       target triangle count\n"
                 "  --ratio R       target as a fraction of the input's triangles (0..1)\n"
                 "  --paper         the paper's method exactly (may stop above the target)\n"
                 "  --lambda L      shape weight in E_edge (default 0.05)\n"
                 "  --alpha A       E_shape threshold as a fraction of the input's largest (default 0.9)\n"
                 "  --epsilon E     largest seam-stretch E_seam (default 0.1)\n"
                 "  --weight W      face weight in E_shape: area (default) or uniform\n"
                 "  --max-normal-angle DEG  largest face-normal turn per collapse (default 80)\n"
                 "  --draco         write KHR_draco_mesh_compression\n"
                 "  --texture IMG   base colour image for an OBJ without MTL\n"
                 "  --json          print the summary as JSON\n");
    return args.has("help") ? 0 : 2;
  }
  for (const auto& u : args.unknown({"paper", "help", "json", "draco", "faces", "ratio", "lambda", "alpha", "epsilon",
                                     "weight", "max-normal-angle", "texture"})) {
    std::fprintf(stderr, "veneer simplify: unknown option --%s\n", u.c_str());
    return 2;
  }
  core::DecimateOptions o;
  auto lambda = args.number("lambda", o.lambda), alpha = args.number("alpha", o.alpha),
       epsilon = args.number("epsilon", o.epsilon), angle = args.number("max-normal-angle", o.max_normal_angle_deg),
       faces = args.number("faces", -1), ratio = args.number("ratio", -1);
  if (!lambda || !alpha || !epsilon || !angle || !faces || !ratio) return 2;
  if (*lambda < 0 || *lambda > 1 || *alpha <= 0 || *epsilon < 0 || (args.has("ratio") && (*ratio <= 0 || *ratio > 1))) {
    std::fprintf(stderr, "veneer simplify: --lambda must be in [0,1], --alpha > 0, --epsilon >= 0, --ratio in (0,1]\n");
    return 2;
  }
  std::string weight = args.get_or("weight", "area");
  if (weight != "area" && weight != "uniform") {
    std::fprintf(stderr, "veneer simplify: --weight is area or uniform\n");
    return 2;
  }
  o.paper = args.has("paper");
  o.lambda = *lambda;
  o.alpha = *alpha;
  o.epsilon = *epsilon;
  o.max_normal_angle_deg = *angle;
  o.weight = weight == "area" ? core::DecimateOptions::Weight::kArea : core::DecimateOptions::Weight::kUniform;

  core::ImportOptions io;
  io.obj_texture = args.get_or("texture", "");
  auto in = core::import_file(args.positional()[0], io);
  if (!in.is_ok()) {
    std::fprintf(stderr, "veneer simplify: %s\n", in.status().message().c_str());
    return 1;
  }
  size_t n = in->mesh.triangle_count();
  o.target_faces = args.has("faces") ? size_t(std::max(0.0, *faces)) : size_t(std::llround(*ratio * double(n)));
  ProgressBar bar("simplify");
  o.progress = [&](double f) {
    bar.update(f);
    return true;
  };
  auto t0 = std::chrono::steady_clock::now();
  auto r = core::decimate(*in, o);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bar.done();
  if (!r.is_ok()) {
    std::fprintf(stderr, "veneer simplify: %s: %s\n", args.positional()[0].c_str(), r.status().message().c_str());
    return 1;
  }
  core::ExportOptions eo;
  eo.draco = args.has("draco");
  Status st = core::export_file(r->asset, args.positional()[1], eo);
  if (!st.is_ok()) {
    std::fprintf(stderr, "veneer simplify: %s: %s\n", args.positional()[1].c_str(), st.message().c_str());
    return 1;
  }
  bool met = r->faces_out <= r->target;
  if (args.has("json")) {
    nlohmann::json j = {{"input", args.positional()[0]}, {"output", args.positional()[1]},
                        {"mode", o.paper ? "paper" : "default"}, {"faces_in", r->faces_in},
                        {"faces_out", r->faces_out}, {"target", r->target}, {"target_met", met},
                        {"stopped_by", core::stop_reason_name(r->stop)}, {"stage_reached", r->stage_reached},
                        {"seconds", secs}, {"seam_edges_in", r->seam_edges_in}, {"seam_edges_out", r->seam_edges_out},
                        {"max_error", r->max_error}, {"mean_error", r->mean_error}, {"collapses", r->collapses.size()}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s -> %s (%s mode)\n", args.positional()[0].c_str(), args.positional()[1].c_str(), o.paper ? "paper" : "default");
  std::printf("  faces        %zu -> %zu (target %zu: %s)\n", r->faces_in, r->faces_out, r->target,
              met ? "met" : "not met");
  std::printf("  stopped by   %s; relaxation stage reached %d\n", core::stop_reason_name(r->stop), r->stage_reached);
  std::printf("  seconds      %.3f (%.0f triangles/s)\n", secs, secs > 0 ? double(r->faces_in) / secs : 0.0);
  std::printf("  seam edges   %zu -> %zu\n", r->seam_edges_in, r->seam_edges_out);
  std::printf("  error        max %.3g, mean %.3g (of the bounding-box diagonal)\n", r->max_error, r->mean_error);
  return 0;
}

}  // namespace veneer::cli
