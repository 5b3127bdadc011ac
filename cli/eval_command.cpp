// veneer eval REFERENCE CANDIDATE [--size WxH] [--views N] [--mode unlit|lit|both] [--png DIR] [--json]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "core/json_text.h"
#include "core/io/import.h"
#include "core/render/eval.h"

namespace veneer::cli {

namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: veneer eval REFERENCE CANDIDATE [--size 800x600] [--views 10] [--mode both]\n"
               "                   [--png DIR] [--json] [--texture IMAGE]\n"
               "  renders both models from the same cameras (framed on REFERENCE) and prints the RMS of\n"
               "  luminance per view (Rec. 601 luma of 8-bit sRGB, 0..255) and the fraction of pixels\n"
               "  whose coverage differs\n"
               "  --size     image size WIDTHxHEIGHT (default 800x600)\n"
               "  --views    number of cameras (default 10: 8 around at 15 deg, 2 from 55 deg)\n"
               "  --mode     unlit (base colour only), lit (one directional light) or both (default)\n"
               "  --png      write view<N>-<mode>-{ref,cand,diff}.png into DIR\n"
               "  --json     print one JSON object instead of the table\n"
               "  --texture  base colour image for an OBJ without MTL (used for both files)\n");
}

bool parse_size(const std::string& s, int* w, int* h) {
  size_t x = s.find_first_of("xX");
  if (x == std::string::npos || x == 0 || x + 1 >= s.size()) return false;
  char* end = nullptr;
  std::string a = s.substr(0, x), b = s.substr(x + 1);
  long lw = std::strtol(a.c_str(), &end, 10);
  if (*end != '\0') return false;
  long lh = std::strtol(b.c_str(), &end, 10);
  if (*end != '\0') return false;
  if (lw < 1 || lh < 1 || lw > core::kMaxRenderSize || lh > core::kMaxRenderSize) return false;
  *w = int(lw);
  *h = int(lh);
  return true;
}

void print_table(const core::EvalReport& r, const std::string& ref, const std::string& cand) {
  std::printf("reference  %s (%zu triangles)\n", ref.c_str(), r.reference_triangles);
  std::printf("candidate  %s (%zu triangles)\n", cand.c_str(), r.candidate_triangles);
  std::printf("%dx%d, %zu renders per model, prepare %.0f ms\n\n", r.width, r.height, r.views.size(), r.prepare_ms);
  std::printf("view  azimuth  elev  mode     RMS luma  coverage diff  ref ms  cand ms\n");
  for (const core::ViewScore& v : r.views)
    std::printf("%4d  %7.1f  %4.0f  %-6s %10.4f  %12.3f%%  %6.1f  %7.1f\n", v.view, v.camera.azimuth_deg,
                v.camera.elevation_deg, core::render_mode_name(v.mode), v.rms, 100.0 * v.coverage_difference,
                v.reference_ms, v.candidate_ms);
  std::printf("\n");
  for (const core::ModeSummary& s : r.summary)
    std::printf("mean  %-6s RMS %.4f  (pooled %.4f, max %.4f)  coverage diff %.3f%%  %.1f / %.1f ms per view\n",
                core::render_mode_name(s.mode), s.mean_rms, s.pooled_rms, s.max_rms,
                100.0 * s.mean_coverage_difference, s.mean_reference_ms, s.mean_candidate_ms);
  for (const std::string& w : r.warnings) std::printf("warning: %s\n", w.c_str());
}

}  // namespace

int run_eval(int argc, char** argv) {
  Args args(argc, argv, {"json", "help"});
  if (args.has("help")) {
    usage(stdout);
    return 0;
  }
  if (args.positional().size() != 2) {
    usage(stderr);
    return 2;
  }
  for (const auto& u : args.unknown({"json", "help", "size", "views", "mode", "png", "texture"})) {
    std::fprintf(stderr, "veneer eval: unknown option --%s\n", u.c_str());
    return 2;
  }
  core::EvalOptions opt;
  if (auto size = args.get("size")) {
    if (!parse_size(*size, &opt.width, &opt.height)) {
      std::fprintf(stderr, "veneer eval: --size expects WIDTHxHEIGHT within 1..%d, got '%s'\n",
                   core::kMaxRenderSize, size->c_str());
      return 2;
    }
  }
  auto views = args.number("views", 10);
  if (!views) return 2;
  if (*views < 1 || *views > 1000 || std::floor(*views) != *views) {
    std::fprintf(stderr, "veneer eval: --views expects a whole number in 1..1000\n");
    return 2;
  }
  opt.views = int(*views);
  std::string mode = args.get_or("mode", "both");
  if (mode == "unlit") opt.modes = {core::RenderMode::kUnlit};
  else if (mode == "lit") opt.modes = {core::RenderMode::kLit};
  else if (mode == "both") opt.modes = {core::RenderMode::kUnlit, core::RenderMode::kLit};
  else {
    std::fprintf(stderr, "veneer eval: --mode expects unlit, lit or both, got '%s'\n", mode.c_str());
    return 2;
  }
  opt.png_dir = args.get_or("png", "");

  core::ImportOptions io;
  io.obj_texture = args.get_or("texture", "");
  const std::string& ref_path = args.positional()[0];
  const std::string& cand_path = args.positional()[1];
  auto reference = core::import_file(ref_path, io);
  if (!reference.is_ok()) {
    std::fprintf(stderr, "veneer eval: %s\n", reference.status().message().c_str());
    return 1;
  }
  auto candidate = core::import_file(cand_path, io);
  if (!candidate.is_ok()) {
    std::fprintf(stderr, "veneer eval: %s\n", candidate.status().message().c_str());
    return 1;
  }

  ProgressBar bar("eval");
  opt.progress = [&bar](double f) { bar.update(f); };
  auto report = core::evaluate(*reference, *candidate, opt);
  bar.done();
  if (!report.is_ok()) {
    std::fprintf(stderr, "veneer eval: %s vs %s: %s\n", ref_path.c_str(), cand_path.c_str(),
                 report.status().message().c_str());
    return 1;
  }
  if (args.has("json")) {
    nlohmann::json j = core::to_json(*report);
    j["reference"] = ref_path;
    j["candidate"] = cand_path;
    std::printf("%s\n", core::json_text(j, 2).c_str());
  } else {
    print_table(*report, ref_path, cand_path);
  }
  return 0;
}

}  // namespace veneer::cli
