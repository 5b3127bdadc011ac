// veneer report IN --out DIR: the level table of the progressive record as a page a person can
// look at: a table (faces, wedges, bytes as GLB and Draco GLB, the bytes a streaming client
// fetches to reach the level, error, eval RMS), a contact sheet
// (the original and every level from the same two views) and an RMS-vs-faces plot.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "core/io/export.h"
#include "core/io/import.h"
#include "core/progressive.h"
#include "core/render/eval.h"
#include "core/render/raster.h"
#include "proto/proto.h"

namespace veneer::cli {
namespace {

struct Row {
  core::Level level;
  size_t glb = 0, draco = 0;
  size_t stream = 0;  // base + the batches the level needs, as served (0 when the record does not encode)
  double rms_unlit = 0, rms_lit = 0;
};

std::string svg_plot(const std::vector<Row>& rows, size_t full_faces) {
  const double W = 640, H = 400, L = 70, R = 20, T = 30, B = 50;
  double max_rms = 1;
  for (const Row& r : rows) max_rms = std::max({max_rms, r.rms_unlit, r.rms_lit});
  max_rms = std::ceil(max_rms);
  auto x = [&](double faces) {
    // log scale: levels halve
    double lo = std::log2(std::max<size_t>(1, rows.back().level.faces)), hi = std::log2(double(std::max<size_t>(2, full_faces)));
    double f = hi > lo ? (std::log2(std::max(1.0, faces)) - lo) / (hi - lo) : 0;
    return L + f * (W - L - R);
  };
  auto y = [&](double rms) { return H - B - rms / max_rms * (H - T - B); };
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='12'>\n";
  s << "<rect width='100%' height='100%' fill='white'/>\n";
  s << "<line x1='" << L << "' y1='" << H - B << "' x2='" << W - R << "' y2='" << H - B << "' stroke='black'/>\n";
  s << "<line x1='" << L << "' y1='" << T << "' x2='" << L << "' y2='" << H - B << "' stroke='black'/>\n";
  for (int i = 0; i <= 4; ++i) {
    double v = max_rms * i / 4;
    s << "<text x='" << L - 8 << "' y='" << y(v) + 4 << "' text-anchor='end'>" << v << "</text>\n";
    s << "<line x1='" << L << "' y1='" << y(v) << "' x2='" << W - R << "' y2='" << y(v) << "' stroke='#ddd'/>\n";
  }
  for (const Row& r : rows)
    s << "<text x='" << x(double(r.level.faces)) << "' y='" << H - B + 16 << "' text-anchor='middle'>" << r.level.faces << "</text>\n";
  s << "<text x='" << (L + W - R) / 2 << "' y='" << H - 10 << "' text-anchor='middle'>faces (log scale)</text>\n";
  s << "<text x='16' y='" << (T + H - B) / 2 << "' transform='rotate(-90 16 " << (T + H - B) / 2
    << ")' text-anchor='middle'>RMS luma (0..255)</text>\n";
  auto line = [&](bool lit, const char* colour, const char* label, int row) {
    s << "<polyline fill='none' stroke='" << colour << "' stroke-width='2' points='";
    for (const Row& r : rows) s << x(double(r.level.faces)) << "," << y(lit ? r.rms_lit : r.rms_unlit) << " ";
    s << "'/>\n";
    for (const Row& r : rows)
      s << "<circle cx='" << x(double(r.level.faces)) << "' cy='" << y(lit ? r.rms_lit : r.rms_unlit) << "' r='3' fill='" << colour << "'/>\n";
    s << "<text x='" << W - R - 100 << "' y='" << T + 14 * row << "' fill='" << colour << "'>" << label << "</text>\n";
  };
  line(false, "#1f77b4", "unlit", 1);
  line(true, "#d62728", "lit", 2);
  s << "</svg>\n";
  return s.str();
}

}  // namespace

int run_report(int argc, char** argv) {
  Args args(argc, argv, {"help"});
  if (args.has("help") || args.positional().size() != 1 || !args.has("out")) {
    std::fprintf(args.has("help") ? stdout : stderr,
                 "usage: veneer report IN --out DIR [--views N] [--size WxH] [--levels 5000,...] [--texture IMAGE]\n"
                 "                     [--placement optimal|endpoint]\n"
                 "  builds the progressive record of IN and writes DIR/index.html and DIR/report.md with, per level:\n"
                 "  faces, wedges, bytes (GLB, Draco GLB, and the stream a client fetches to reach the level),\n"
                 "  geometric error and veneer eval RMS (unlit and lit);\n"
                 "  DIR/contact-sheet.png (the original and each level from two views) and DIR/rms.svg\n"
                 "  --views, --size   eval cameras and image size (default 10 views at 800x600)\n"
                 "  --placement P     the record's placement, as `veneer build --placement` (default optimal)\n");
    return args.has("help") ? 0 : 2;
  }
  for (const auto& u : args.unknown({"help", "out", "views", "size", "levels", "texture", "placement"})) {
    std::fprintf(stderr, "veneer report: unknown option --%s\n", u.c_str());
    return 2;
  }
  core::EvalOptions eo;
  auto views = args.number("views", 10);
  if (!views || *views < 1 || *views > 1000) return 2;
  eo.views = int(*views);
  std::string size = args.get_or("size", "800x600");
  if (std::sscanf(size.c_str(), "%dx%d", &eo.width, &eo.height) != 2 || eo.width < 16 || eo.height < 16 ||
      eo.width > 4096 || eo.height > 4096) {
    std::fprintf(stderr, "veneer report: --size is WIDTHxHEIGHT (16..4096)\n");
    return 2;
  }
  const std::string placement = args.get_or("placement", "optimal");
  if (placement != "optimal" && placement != "endpoint") {
    std::fprintf(stderr, "veneer report: --placement takes optimal or endpoint, not '%s'\n", placement.c_str());
    return 2;
  }
  core::ImportOptions io;
  io.obj_texture = args.get_or("texture", "");
  const std::string in = args.positional()[0];
  auto asset = core::import_file(in, io);
  if (!asset.is_ok()) {
    std::fprintf(stderr, "veneer report: %s\n", asset.status().message().c_str());
    return 1;
  }
  core::ProgressiveOptions po;
  if (placement == "endpoint") po.decimate.placement = core::DecimateOptions::Placement::kEndpoint;
  std::string extra = args.get_or("levels", "");
  for (size_t p = 0; p < extra.size();) {
    size_t c = extra.find(',', p);
    std::string item = extra.substr(p, c == std::string::npos ? std::string::npos : c - p);
    if (!item.empty()) po.extra_levels.push_back(size_t(std::strtoull(item.c_str(), nullptr, 10)));
    p = c == std::string::npos ? extra.size() : c + 1;
  }
  ProgressBar bar("report");
  auto pm = core::build_progressive(*asset, po);
  if (!pm.is_ok()) {
    std::fprintf(stderr, "veneer report: %s: %s\n", in.c_str(), pm.status().message().c_str());
    return 1;
  }
  const std::string dir = args.get_or("out", ".");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "veneer report: cannot create %s\n", dir.c_str());
    return 1;
  }

  // what a streaming client fetches to reach each level: the base and the batches the manifest
  // says the level needs, encoded as `veneer build` does
  std::map<std::string, size_t> stream_bytes;
  if (auto enc = proto::encode(*pm, {}); enc.is_ok()) {
    for (const auto& l : enc->manifest["levels"]) {
      size_t b = enc->base.size();
      for (size_t k = 0; k < l["batches"].get<size_t>() && k < enc->batches.size(); ++k) b += enc->batches[k].size();
      stream_bytes[l["name"].get<std::string>()] = b;
    }
  }

  // table rows
  std::vector<Row> rows;
  std::vector<core::Asset> level_assets;
  for (size_t i = 0; i < pm->levels.size(); ++i) {
    bar.update(0.8 * double(i) / double(pm->levels.size()));
    Row r;
    r.level = pm->levels[i];
    core::Asset lvl = core::level(*pm, r.level.splits);
    auto glb = core::export_glb(lvl);
    core::ExportOptions dopt;
    dopt.draco = true;
    auto dglb = core::export_glb(lvl, dopt);
    r.glb = glb.is_ok() ? glb->size() : 0;
    r.draco = dglb.is_ok() ? dglb->size() : 0;
    if (auto it = stream_bytes.find(r.level.name); it != stream_bytes.end()) r.stream = it->second;
    auto e = core::evaluate(*asset, lvl, eo);
    if (e.is_ok() && e->summary.size() == 2) {
      r.rms_unlit = e->summary[0].mean_rms;
      r.rms_lit = e->summary[1].mean_rms;
    }
    rows.push_back(r);
    level_assets.push_back(std::move(lvl));
  }

  // contact sheet: one column per model (original first), two rows (views 0 and 1)
  const int tw = 320, th = 240;
  auto cams = core::make_views(core::bounding_box(asset->mesh), 10, tw, th);
  std::vector<const core::Asset*> cols = {&*asset};
  for (const auto& a : level_assets) cols.push_back(&a);
  core::RenderImage sheet;
  sheet.width = tw * int(cols.size());
  sheet.height = th * 2;
  sheet.rgba.assign(size_t(sheet.width) * sheet.height * 4, 255);
  sheet.coverage.assign(size_t(sheet.width) * sheet.height, 0);
  for (size_t c = 0; c < cols.size(); ++c) {
    bar.update(0.8 + 0.2 * double(c) / double(cols.size()));
    auto prepared = core::prepare_asset(*cols[c]);
    if (!prepared.is_ok()) continue;
    for (int row = 0; row < 2; ++row) {
      core::RenderImage img = core::render(*prepared, cams[size_t(row == 0 ? 1 : 8)], tw, th, core::RenderMode::kLit);
      for (int y = 0; y < th; ++y)
        std::copy(img.rgba.begin() + size_t(y) * tw * 4, img.rgba.begin() + size_t(y + 1) * tw * 4,
                  sheet.rgba.begin() + (size_t(row * th + y) * sheet.width + c * tw) * 4);
    }
  }
  bar.done();
  Status st = core::write_png(dir + "/contact-sheet.png", sheet);
  if (!st.is_ok()) {
    std::fprintf(stderr, "veneer report: %s\n", st.message().c_str());
    return 1;
  }
  std::ofstream(dir + "/rms.svg") << svg_plot(rows, asset->mesh.triangle_count());

  std::string name = in.substr(in.find_last_of('/') + 1);
  std::string html_name;  // a file may be called anything: text in the page, never markup
  for (char c : name) html_name += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : c == '\'' ? "&#39;" : std::string(1, c);
  std::ostringstream md, html;
  char line[512];
  md << "# " << name << ": levels of detail\n\n"
     << pm->splits.size() << " vertex splits from a base of " << pm->base.mesh.triangle_count() << " faces to the full "
     << asset->mesh.triangle_count() << ". RMS: `veneer eval` against the original, " << eo.views << " views at "
     << eo.width << "x" << eo.height << ", luma 0..255. Error: geometric, of the bounding-box diagonal.\n\n"
     << "Stream bytes: the base mesh and the refinement batches (not the textures) a streaming client fetches to reach the level.\n\n"
     << "| level | faces | wedges | splits | GLB bytes | Draco GLB bytes | stream bytes | error | RMS unlit | RMS lit |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  html << "<!doctype html><meta charset='utf-8'><title>" << html_name << " levels</title>"
       << "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{padding:4px 10px;"
       << "border-bottom:1px solid #ddd;text-align:right}th:first-child,td:first-child{text-align:left}</style>"
       << "<h1>" << html_name << ": levels of detail</h1><p>" << pm->splits.size() << " vertex splits; RMS from veneer eval ("
       << eo.views << " views, " << eo.width << "x" << eo.height << ").</p>"
       << "<p>Stream bytes: the base mesh and the refinement batches (not the textures) a streaming client fetches to reach the level.</p>"
       << "<table><tr><th>level</th><th>faces</th><th>wedges</th><th>splits</th><th>GLB bytes</th><th>Draco GLB bytes</th><th>stream bytes</th>"
       << "<th>error</th><th>RMS unlit</th><th>RMS lit</th></tr>";
  for (const Row& r : rows) {
    std::snprintf(line, sizeof line, "| %s | %zu | %zu | %zu | %zu | %zu | %zu | %.3g | %.3f | %.3f |\n", r.level.name.c_str(),
                  r.level.faces, r.level.wedges, r.level.splits, r.glb, r.draco, r.stream, r.level.error, r.rms_unlit, r.rms_lit);
    md << line;
    std::snprintf(line, sizeof line,
                  "<tr><td>%s</td><td>%zu</td><td>%zu</td><td>%zu</td><td>%zu</td><td>%zu</td><td>%zu</td><td>%.3g</td><td>%.3f</td><td>%.3f</td></tr>",
                  r.level.name.c_str(), r.level.faces, r.level.wedges, r.level.splits, r.glb, r.draco, r.stream, r.level.error,
                  r.rms_unlit, r.rms_lit);
    html << line;
  }
  md << "\nContact sheet (left to right: original, then";
  html << "</table><h2>Contact sheet</h2><p>Left to right: original";
  for (const Row& r : rows) {
    md << " " << r.level.name << " (" << r.level.faces << ")";
    html << ", " << r.level.name << " (" << r.level.faces << " faces)";
  }
  md << "):\n\n![contact sheet](contact-sheet.png)\n\n![RMS vs faces](rms.svg)\n";
  html << ".</p><img src='contact-sheet.png' style='max-width:100%'><h2>RMS vs faces</h2><img src='rms.svg'>";
  std::ofstream(dir + "/report.md") << md.str();
  std::ofstream(dir + "/index.html") << html.str();
  std::printf("%s", md.str().c_str());
  std::printf("\nwrote %s/index.html, report.md, contact-sheet.png, rms.svg\n", dir.c_str());
  return 0;
}

}  // namespace veneer::cli
