// veneer simplify IN OUT (--faces N | --ratio R) [--paper] [--lambda L --alpha A --epsilon E]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <optional>
#include <utility>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "core/decimate.h"
#include "core/io/export.h"
#include "core/io/import.h"
#include "core/json_text.h"
#include "core/surface_refit.h"
#include "core/progressive.h"
#include "core/render/eval.h"

namespace veneer::cli {

namespace {

// --levels: one decimation down to the smallest level, recorded as vertex splits; each level is
// a prefix of the splits, written as its own GLB.
int run_levels(const Args& args, const core::Asset& in, core::DecimateOptions o, const std::optional<core::NormalRefitOptions>& refit,
               const std::optional<core::PositionFitOptions>& fit) {
  const size_t n = in.mesh.triangle_count();
  struct Wanted {
    std::string label;
    size_t faces;
  };
  std::vector<Wanted> wanted;
  std::string list = args.get_or("levels", "");
  size_t start = 0;
  while (start <= list.size()) {
    size_t comma = list.find(',', start);
    std::string item = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    start = comma == std::string::npos ? list.size() + 1 : comma + 1;
    if (item.empty()) continue;
    char* end = nullptr;
    double v = std::strtod(item.c_str(), &end);
    bool pct = end && *end == '%' && end[1] == '\0';
    if (!end || end == item.c_str() || (!pct && *end != '\0') || !(v > 0) || (pct && v > 100) ||
        (!pct && (std::floor(v) != v || v > 1e15))) {
      std::fprintf(stderr, "veneer simplify: bad level '%s' (use 50%% or a face count)\n", item.c_str());
      return 2;
    }
    size_t faces = pct ? size_t(std::llround(v / 100.0 * double(n))) : size_t(v);
    std::string label = pct ? item.substr(0, item.size() - 1) + "pct" : item;
    wanted.push_back({label, faces});
  }
  if (wanted.empty()) {
    std::fprintf(stderr, "veneer simplify: --levels needs at least one level\n");
    return 2;
  }
  size_t smallest = n;
  for (const auto& w : wanted) smallest = std::min(smallest, w.faces);
  o.target_faces = smallest;
  o.keep_log = true;  // every level comes from the one run's collapse log
  ProgressBar bar("simplify");
  o.progress = [&](double f) {
    bar.update(f);
    return true;
  };
  auto t0 = std::chrono::steady_clock::now();
  auto r = core::decimate(in, o);
  bar.done();
  if (!r.is_ok()) {
    std::fprintf(stderr, "veneer simplify: %s: %s\n", args.positional()[0].c_str(), r.status().message().c_str());
    return 1;
  }
  core::ProgressiveMesh pm = core::progressive_from(in, *r);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string dir = args.positional()[1];
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "veneer simplify: cannot create directory %s\n", dir.c_str());
    return 1;
  }
  std::string stem = args.positional()[0];
  stem = stem.substr(stem.find_last_of('/') + 1);
  stem = stem.substr(0, stem.find_last_of('.'));
  core::ExportOptions eo;
  eo.draco = args.has("draco");
  nlohmann::json rows = nlohmann::json::array();
  std::printf("%s: %zu faces, one run in %.3f s, %zu splits recorded\n", args.positional()[0].c_str(), n, secs, pm.splits.size());
  std::printf("%-8s %9s %9s %11s %10s", "level", "target", "faces", "bytes", "error");
  if (args.has("eval")) std::printf(" %10s %10s", "RMS unlit", "RMS lit");
  std::printf("  file\n");
  std::optional<core::SurfaceReference> reference;  // the input indexed once for every level's fit
  if (refit || fit) reference.emplace(in.mesh);
  for (const auto& w : wanted) {
    size_t k = pm.splits_for_target(w.faces);
    core::Asset lvl = core::level(pm, k);
    core::NormalRefitStats rs;
    if (fit) {
      Status st = core::fit_positions(lvl.mesh, *reference, *fit);
      if (!st.is_ok()) {
        std::fprintf(stderr, "veneer simplify: level %s: %s\n", w.label.c_str(), st.message().c_str());
        return 1;
      }
    }
    if (refit && in.mesh.has_normals()) {
      Status st = core::refit_normals(lvl.mesh, *reference, *refit, &rs);
      if (!st.is_ok()) {
        std::fprintf(stderr, "veneer simplify: level %s: %s\n", w.label.c_str(), st.message().c_str());
        return 1;
      }
    }
    auto glb = core::export_glb(lvl, eo);
    if (!glb.is_ok()) {
      std::fprintf(stderr, "veneer simplify: level %s: %s\n", w.label.c_str(), glb.status().message().c_str());
      return 1;
    }
    std::string path = dir + "/" + stem + "-" + w.label + ".glb";
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f || std::fwrite(glb->data(), 1, glb->size(), f) != glb->size()) {
      if (f) std::fclose(f);
      std::fprintf(stderr, "veneer simplify: cannot write %s\n", path.c_str());
      return 1;
    }
    std::fclose(f);
    double err = k < pm.splits.size() ? pm.splits[k].error : 0.0;
    nlohmann::json row = {{"level", w.label}, {"target", w.faces}, {"faces", lvl.mesh.triangle_count()},
                          {"bytes", glb->size()}, {"error", err}, {"file", path},
                          {"positions_fit", bool(fit)}, {"normals_refit", bool(refit) && in.mesh.has_normals()},
                          {"wedges_added", rs.wedges_added}};
    std::printf("%-8s %9zu %9zu %11zu %10.3g", w.label.c_str(), w.faces, lvl.mesh.triangle_count(), glb->size(), err);
    if (args.has("eval")) {
      auto e = core::evaluate(in, lvl, core::EvalOptions{});
      if (e.is_ok() && e->summary.size() == 2) {
        row["rms_unlit"] = e->summary[0].mean_rms;
        row["rms_lit"] = e->summary[1].mean_rms;
        std::printf(" %10.3f %10.3f", e->summary[0].mean_rms, e->summary[1].mean_rms);
      }
    }
    std::printf("  %s\n", path.c_str());
    rows.push_back(row);
  }
  if (args.has("json")) std::printf("%s\n", core::json_text(rows, 2).c_str());
  return 0;
}

}  // namespace

int run_simplify(int argc, char** argv) {
  const std::vector<std::string> flags = {"paper", "help", "json", "draco", "eval", "late-reshape", "flat-textures", "keep-normals", "keep-positions"};
  Args args(argc, argv, flags);
  if (args.has("help") || args.positional().size() != 2 ||
      (!args.has("faces") && !args.has("ratio") && !args.has("levels"))) {
    std::fprintf(args.has("help") ? stdout : stderr,
                 "usage: veneer simplify IN OUT (--faces N | --ratio R) [options]\n"
                 "       veneer simplify IN OUTDIR --levels 50%%,20%%,10%%,5000 [--eval] [options]\n"
                 "  texture-preserving decimation; OUT is .glb, .gltf or .obj, materials and textures untouched\n"
                 "  --faces N       target triangle count\n"
                 "  --ratio R       target as a fraction of the input's triangles (0..1)\n"
                 "  --paper         the paper's method exactly (may stop above the target)\n"
                 "  --lambda L      shape weight in E_edge (default 0.05)\n"
                 "  --alpha A       E_shape threshold as a fraction of the input's largest (default 0.9)\n"
                 "  --epsilon E     largest seam-stretch E_seam (default 0.1)\n"
                 "  --weight W      face weight in E_shape: area (default) or uniform\n"
                 "  --max-normal-angle DEG  largest face-normal turn per collapse (default 80)\n"
                 "  --texture-weight W  default mode: weight of the texture-slide term in the ranking\n"
                 "                  (default 0.2; 0 ranks by geometry alone)\n"
                 "  --flat-textures default mode: every material's texture slides weigh the same, instead\n"
                 "                  of by the contrast of its base colour texture\n"
                 "  --texture-shape-exponent X  default mode: a see-through material's faces weigh in\n"
                 "                  E_shape by its texture contrast weight to this power (default 2; 0 weighs\n"
                 "                  by area alone)\n"
                 "  --normal-weight W   default mode: weight of the normal-turn term (default 0.003)\n"
                 "  --distance-weight W default mode: weight of the removed vertex's distance to the new\n"
                 "                  faces (default 3; 0 ranks by the quadrics' distance alone)\n"
                 "  --late-reshape  default mode: re-shape seams (stage 4) only when no other collapse\n"
                 "                  is left, instead of in the shared queue at its price\n"
                 "  --drop-parts-below F  default mode: a connected part smaller than F of the bounding-box\n"
                 "                  diagonal (e.g. 0.02) may be deleted whole when that is the cheapest change\n"
                 "                  left (default 0: every part is kept; not with --levels)\n"
                 "  --keep-normals  default mode: keep the normals decimation interpolated, instead of taking\n"
                 "                  them again from the input's surface (with hard edges where a rounded\n"
                 "                  edge became a sharp one); with --keep-positions uses less memory\n"
                 "  --keep-positions default mode: keep the positions decimation placed, instead of fitting\n"
                 "                  them to the input's surface (chords across curves and bevels)\n"
                 "  --placement P   default mode: where a collapse of two interior vertices puts the merged\n"
                 "                  vertex: optimal (default, the quadric optimum) or endpoint (the end with\n"
                 "                  the smaller error stays) down to a quarter of the input's faces, the\n"
                 "                  optimum below\n"
                 "  --crease DEG    default mode: corners of one vertex whose input normals differ by more\n"
                 "                  than this get a normal each (default 10)\n"
                 "  --draco         write KHR_draco_mesh_compression\n"
                 "  --texture IMG   base colour image for an OBJ without MTL\n"
                 "  --levels L,...  one GLB per level from a single decimation run (percentages or face counts)\n"
                 "  --eval          with --levels: score each level with veneer eval's RMS (10 views, 800x600)\n"
                 "  --json          print the summary as JSON\n");
    return args.has("help") ? 0 : 2;
  }
  for (const auto& u : args.unknown({"paper", "help", "json", "draco", "faces", "ratio", "lambda", "alpha", "epsilon",
                                     "weight", "max-normal-angle", "texture-weight", "normal-weight", "distance-weight", "texture-shape-exponent", "late-reshape", "flat-textures", "texture", "levels", "eval",
                                     "drop-parts-below", "keep-normals", "keep-positions", "crease", "placement"})) {
    std::fprintf(stderr, "veneer simplify: unknown option --%s\n", u.c_str());
    return 2;
  }
  core::DecimateOptions o;
  auto lambda = args.number("lambda", o.lambda), alpha = args.number("alpha", o.alpha),
       epsilon = args.number("epsilon", o.epsilon), angle = args.number("max-normal-angle", o.max_normal_angle_deg),
       faces = args.has("faces") ? args.whole("faces", 0, 1, 1e15) : std::optional<double>(-1),
       ratio = args.number("ratio", -1),
       texture_weight = args.number("texture-weight", o.texture_weight),
       normal_weight = args.number("normal-weight", o.normal_weight),
       distance_weight = args.number("distance-weight", o.distance_weight),
       shape_exponent = args.number("texture-shape-exponent", o.texture_shape_exponent),
       drop_below = args.number("drop-parts-below", o.drop_parts_below),
       crease = args.number("crease", core::NormalRefitOptions{}.crease_deg);
  if (!lambda || !alpha || !epsilon || !angle || !faces || !ratio || !texture_weight || !normal_weight || !distance_weight || !drop_below ||
      !crease || !shape_exponent)
    return 2;
  if (!(*crease >= 0 && *crease <= 180)) {
    std::fprintf(stderr, "veneer simplify: --crease is an angle in degrees, in [0,180]\n");
    return 2;
  }
  const std::string placement = args.get_or("placement", "optimal");
  if (placement != "optimal" && placement != "endpoint") {
    std::fprintf(stderr, "veneer simplify: --placement takes optimal or endpoint, not '%s'\n", placement.c_str());
    return 2;
  }
  if (args.has("paper") && (args.has("crease") || args.has("keep-normals") || args.has("keep-positions") || args.has("placement"))) {
    std::fprintf(stderr, "veneer simplify: --crease, --keep-normals, --keep-positions and --placement are default-mode options "
                         "(--paper keeps the positions and normals its collapses give)\n");
    return 2;
  }
  // default mode fits the positions, then the normals, to the input after decimating
  // (core/surface_refit.h)
  std::optional<core::NormalRefitOptions> refit;
  if (!args.has("paper") && !args.has("keep-normals")) {
    refit.emplace();
    refit->crease_deg = *crease;
  }
  std::optional<core::PositionFitOptions> fit;
  if (!args.has("paper") && !args.has("keep-positions")) fit.emplace();
  if (!(*drop_below >= 0 && *drop_below <= 1)) {
    std::fprintf(stderr, "veneer simplify: --drop-parts-below is a fraction of the bounding-box diagonal, in [0,1]\n");
    return 2;
  }
  if (*drop_below > 0 && args.has("levels")) {
    std::fprintf(stderr, "veneer simplify: --drop-parts-below does not go with --levels (the levels come from one "
                         "collapse log, which deletes no parts)\n");
    return 2;
  }
  if (*drop_below > 0 && args.has("paper")) {
    std::fprintf(stderr, "veneer simplify: --drop-parts-below does not go with --paper (the paper's method deletes no parts)\n");
    return 2;
  }
  if (!(*texture_weight >= 0) || !(*normal_weight >= 0) || !(*distance_weight >= 0)) {
    std::fprintf(stderr, "veneer simplify: --texture-weight, --normal-weight and --distance-weight must be >= 0\n");
    return 2;
  }
  if (!(*shape_exponent >= 0 && *shape_exponent <= 8)) {
    std::fprintf(stderr, "veneer simplify: --texture-shape-exponent must be in [0,8]\n");
    return 2;
  }
  if (!(*lambda >= 0 && *lambda <= 1) || !(*alpha > 0) || !(*epsilon >= 0) || !(*angle > 0 && *angle <= 180) ||
      (args.has("ratio") && !(*ratio > 0 && *ratio <= 1))) {
    std::fprintf(stderr, "veneer simplify: --lambda must be in [0,1], --alpha > 0, --epsilon >= 0, "
                         "--max-normal-angle in (0,180], --ratio in (0,1]\n");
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
  o.texture_weight = *texture_weight;
  o.normal_weight = *normal_weight;
  o.distance_weight = *distance_weight;
  o.texture_shape_exponent = *shape_exponent;
  o.early_reshape = !args.has("late-reshape");
  o.texture_contrast = !args.has("flat-textures");
  o.drop_parts_below = *drop_below;
  if (placement == "endpoint") o.placement = core::DecimateOptions::Placement::kEndpoint;
  o.weight = weight == "area" ? core::DecimateOptions::Weight::kArea : core::DecimateOptions::Weight::kUniform;

  if (!args.has("levels") && same_file(args.positional()[0], args.positional()[1])) {
    std::fprintf(stderr, "veneer simplify: %s is the input; writing it would lose the original (choose another output)\n",
                 args.positional()[1].c_str());
    return 2;
  }
  core::ImportOptions io;
  io.obj_texture = args.get_or("texture", "");
  auto in = core::import_file(args.positional()[0], io);
  if (!in.is_ok()) {
    std::fprintf(stderr, "veneer simplify: %s\n", in.status().message().c_str());
    return 1;
  }
  size_t n = in->mesh.triangle_count();
  if (args.has("levels")) return run_levels(args, *in, o, refit, fit);
  if (refit && !in->mesh.has_normals()) refit.reset();  // nothing to take
  o.target_faces = args.has("faces") ? size_t(*faces) : size_t(std::llround(*ratio * double(n)));
  ProgressBar bar("simplify");
  o.progress = [&](double f) {
    bar.update(f);
    return true;
  };
  auto t0 = std::chrono::steady_clock::now();
  // without a fit the input is not needed after decimating: it is moved in (no copy)
  auto r = refit || fit ? core::decimate(*in, o) : core::decimate(std::move(*in), o);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bar.done();
  if (!r.is_ok()) {
    std::fprintf(stderr, "veneer simplify: %s: %s\n", args.positional()[0].c_str(), r.status().message().c_str());
    return 1;
  }
  core::NormalRefitStats rs;
  core::PositionFitStats fs;
  double refit_secs = 0, fit_secs = 0;
  // the input indexed once for both fits (its time counts as the first fit's)
  std::optional<core::SurfaceReference> reference;
  auto t_index = std::chrono::steady_clock::now();
  if (fit || refit) reference.emplace(in->mesh);
  if (fit) {
    Status st = core::fit_positions(r->asset.mesh, *reference, *fit, &fs);
    fit_secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_index).count();
    if (!st.is_ok()) {
      std::fprintf(stderr, "veneer simplify: %s: %s\n", args.positional()[0].c_str(), st.message().c_str());
      return 1;
    }
    secs += fit_secs;
  }
  if (refit) {
    const auto t1 = fit ? std::chrono::steady_clock::now() : t_index;
    Status st = core::refit_normals(r->asset.mesh, *reference, *refit, &rs);
    refit_secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (!st.is_ok()) {
      std::fprintf(stderr, "veneer simplify: %s: %s\n", args.positional()[0].c_str(), st.message().c_str());
      return 1;
    }
    secs += refit_secs;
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
                        {"max_error", r->max_error}, {"mean_error", r->mean_error}, {"collapses", r->collapse_count},
                        {"parts_dropped", r->parts_dropped}, {"faces_dropped", r->faces_dropped},
                        {"positions_fit", bool(fit)}, {"fit_seconds", fit_secs}, {"fit_moves", fs.moves},
                        {"fit_moves_undone", fs.moves_undone},
                        {"normals_refit", bool(refit)}, {"refit_seconds", refit_secs},
                        {"wedges_added", rs.wedges_added}, {"wedges_out", r->asset.mesh.wedge_count()}};
    const auto& h = r->drop_hint;
    j["drop_parts_hint"] = h.below > 0 ? nlohmann::json{{"below", h.below}, {"parts", h.parts}, {"faces", h.faces}}
                                       : nlohmann::json(nullptr);
    std::printf("%s\n", core::json_text(j, 2).c_str());
    return 0;
  }
  std::printf("%s -> %s (%s mode)\n", args.positional()[0].c_str(), args.positional()[1].c_str(), o.paper ? "paper" : "default");
  std::printf("  faces        %zu -> %zu (target %zu: %s)\n", r->faces_in, r->faces_out, r->target,
              met ? "met" : "not met");
  std::printf("  stopped by   %s; relaxation stage reached %d\n", core::stop_reason_name(r->stop), r->stage_reached);
  if (const auto& h = r->drop_hint; h.below > 0)
    std::printf("  hint         %zu small part%s (under %g of the diagonal) hold%s %zu faces at %s simplest shape;\n"
                "               --drop-parts-below %g lets decimation delete %s whole to reach the target\n",
                h.parts, h.parts == 1 ? "" : "s", h.below, h.parts == 1 ? "s" : "", h.faces, h.parts == 1 ? "its" : "their",
                h.below, h.parts == 1 ? "it" : "them");
  std::printf("  seconds      %.3f (%.0f triangles/s)\n", secs, secs > 0 ? double(r->faces_in) / secs : 0.0);
  std::printf("  seam edges   %zu -> %zu\n", r->seam_edges_in, r->seam_edges_out);
  if (fit)
    std::printf("  positions    fitted to the input's surface in %.3f s; %zu vertex moves, %zu taken back\n", fit_secs,
                fs.moves, fs.moves_undone);
  if (refit)
    std::printf("  normals      taken from the input in %.3f s; %zu corners sampled, %zu wedges added at creases\n",
                refit_secs, rs.corners_sampled, rs.wedges_added);
  if (o.drop_parts_below > 0)
    std::printf("  parts        %zu deleted whole (%zu faces; smaller than %g of the diagonal)\n", r->parts_dropped,
                r->faces_dropped, o.drop_parts_below);
  std::printf("  error        max %.3g, mean %.3g (of the bounding-box diagonal)\n", r->max_error, r->mean_error);
  return 0;
}

}  // namespace veneer::cli
