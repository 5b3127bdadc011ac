// veneer inspect FILE [--json]
#include <cstdio>
#include <map>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "core/io/image_info.h"
#include "core/io/import.h"
#include "core/json_text.h"
#include "core/mesh_query.h"
#include "core/texture_contrast.h"

namespace veneer::cli {

using nlohmann::json;

namespace {

json describe(const core::Asset& a) {
  const core::Mesh& m = a.mesh;
  core::MeshCensus c = core::census(m);
  core::Bounds b = core::bounding_box(m);
  json j;
  j["file"] = a.source;
  j["triangles"] = c.triangles;
  j["positions"] = c.positions;
  j["wedges"] = c.wedges;
  j["uv_sets"] = c.uv_sets;
  j["normals"] = m.has_normals();
  j["colors"] = m.has_colors();
  j["seam_vertices"] = c.seam_vertices;
  j["edges"] = c.edges;
  j["seam_edges"] = c.seam_edges;
  j["border_edges"] = c.border_edges;
  j["nonmanifold_edges"] = c.nonmanifold_edges;
  j["components"] = c.components;
  j["bounds"] = {{"min", b.min}, {"max", b.max}, {"diagonal", b.diagonal()}};
  std::vector<size_t> per_material(a.materials.size() + 1, 0), per_part(a.parts.size(), 0);
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    uint32_t mat = m.triangle_material[t];
    ++per_material[mat == core::kNoMaterial ? a.materials.size() : mat];
    if (m.triangle_part[t] < per_part.size()) ++per_part[m.triangle_part[t]];
  }
  j["materials"] = json::array();
  // what the decimator weighs each material's texture slides by (core/texture_contrast.h)
  const std::vector<double> contrast = core::texture_contrast(a);
  for (size_t i = 0; i < a.materials.size(); ++i) {
    const json& mat = a.materials[i];
    json e = {{"index", i}, {"triangles", per_material[i]}};
    e["texture_contrast"] = i < contrast.size() ? contrast[i] : 1.0;
    e["name"] = mat.value("name", "");
    e["alpha_mode"] = mat.value("alphaMode", "OPAQUE");
    e["double_sided"] = mat.value("doubleSided", false);
    json ext = json::array();
    if (mat.contains("extensions") && mat["extensions"].is_object())
      for (auto it = mat["extensions"].begin(); it != mat["extensions"].end(); ++it) ext.push_back(it.key());
    e["extensions"] = ext;
    j["materials"].push_back(e);
  }
  if (per_material.back()) j["untextured_triangles_without_material"] = per_material.back();
  j["textures"] = json::array();
  for (size_t i = 0; i < a.textures.size(); ++i) {
    const json& t = a.textures[i];
    json e = {{"index", i}};
    if (t.contains("source") && t["source"].is_number_integer()) {
      int s = t["source"].get<int>();
      e["image"] = s;
      if (s >= 0 && size_t(s) < a.images.size()) {
        const core::Image& im = a.images[size_t(s)];
        int w = 0, h = 0, ch = 0;
        if (core::image_dimensions(im.bytes, &w, &h, &ch)) {
          e["width"] = w;
          e["height"] = h;
        }
        e["mime_type"] = im.mime_type;
        e["bytes"] = im.bytes.size();
        e["name"] = im.uri.empty() ? im.name : im.uri;
      }
    }
    j["textures"].push_back(e);
  }
  j["images"] = a.images.size();
  j["parts"] = json::array();
  for (size_t i = 0; i < a.parts.size(); ++i)
    j["parts"].push_back({{"index", i}, {"name", a.parts[i].name}, {"triangles", per_part[i]}});
  j["extensions_used"] = a.extensions_used;
  j["warnings"] = a.warnings;
  return j;
}

void print_text(const json& j) {
  std::printf("%s\n", j["file"].get<std::string>().c_str());
  std::printf("  triangles          %zu\n", j["triangles"].get<size_t>());
  std::printf("  positions          %zu\n", j["positions"].get<size_t>());
  std::printf("  wedges             %zu  (uv sets %zu, normals %s, colours %s)\n", j["wedges"].get<size_t>(),
              j["uv_sets"].get<size_t>(), j["normals"].get<bool>() ? "yes" : "no", j["colors"].get<bool>() ? "yes" : "no");
  std::printf("  seam vertices      %zu\n", j["seam_vertices"].get<size_t>());
  std::printf("  edges              %zu  (seam %zu, border %zu, non-manifold %zu)\n", j["edges"].get<size_t>(),
              j["seam_edges"].get<size_t>(), j["border_edges"].get<size_t>(), j["nonmanifold_edges"].get<size_t>());
  std::printf("  components         %zu\n", j["components"].get<size_t>());
  const auto& b = j["bounds"];
  std::printf("  bounds             [%g %g %g] .. [%g %g %g]  diagonal %g\n", b["min"][0].get<double>(),
              b["min"][1].get<double>(), b["min"][2].get<double>(), b["max"][0].get<double>(), b["max"][1].get<double>(),
              b["max"][2].get<double>(), b["diagonal"].get<double>());
  std::printf("  materials          %zu\n", j["materials"].size());
  for (const auto& m : j["materials"]) {
    std::string ext;
    for (const auto& e : m["extensions"]) ext += " " + e.get<std::string>();
    std::printf("    #%-3zu %-28s %-6s%s %7zu triangles  texture contrast %.2f%s\n", m["index"].get<size_t>(),
                m["name"].get<std::string>().c_str(), m["alpha_mode"].get<std::string>().c_str(),
                m["double_sided"].get<bool>() ? " 2-sided" : "", m["triangles"].get<size_t>(),
                m["texture_contrast"].get<double>(), ext.c_str());
  }
  std::printf("  textures           %zu (images %zu)\n", j["textures"].size(), j["images"].get<size_t>());
  for (const auto& t : j["textures"]) {
    if (!t.contains("mime_type")) continue;
    std::printf("    #%-3zu %-40s %s %dx%d %zu bytes\n", t["index"].get<size_t>(), t["name"].get<std::string>().c_str(),
                t["mime_type"].get<std::string>().c_str(), t.value("width", 0), t.value("height", 0), t["bytes"].get<size_t>());
  }
  std::printf("  parts              %zu\n", j["parts"].size());
  for (const auto& p : j["parts"])
    std::printf("    #%-3zu %-40s %7zu triangles\n", p["index"].get<size_t>(), p["name"].get<std::string>().c_str(),
                p["triangles"].get<size_t>());
  if (!j["extensions_used"].empty()) {
    std::printf("  extensions        ");
    for (const auto& e : j["extensions_used"]) std::printf(" %s", e.get<std::string>().c_str());
    std::printf("\n");
  }
  for (const auto& w : j["warnings"]) std::printf("  warning: %s\n", w.get<std::string>().c_str());
}

}  // namespace

int run_inspect(int argc, char** argv) {
  Args args(argc, argv, {"json", "help"});
  if (args.has("help") || args.positional().size() != 1) {
    std::fprintf(args.has("help") ? stdout : stderr,
                 "usage: veneer inspect FILE [--json] [--weld-epsilon E] [--texture IMAGE]\n"
                 "  FILE            .glb, .gltf or .obj\n"
                 "  --json          print one JSON object instead of text\n"
                 "  --weld-epsilon  also weld positions closer than E (model units)\n"
                 "  --texture       base colour image for an OBJ without MTL\n");
    return args.has("help") ? 0 : 2;
  }
  for (const auto& u : args.unknown({"json", "help", "weld-epsilon", "texture"})) {
    std::fprintf(stderr, "veneer inspect: unknown option --%s\n", u.c_str());
    return 2;
  }
  core::ImportOptions opt;
  auto eps = args.number("weld-epsilon", 0);
  if (!eps) return 2;
  opt.weld_epsilon = *eps;
  opt.obj_texture = args.get_or("texture", "");
  auto asset = core::import_file(args.positional()[0], opt);
  if (!asset.is_ok()) {
    std::fprintf(stderr, "veneer inspect: %s\n", asset.status().message().c_str());
    return 1;
  }
  json j = describe(*asset);
  if (args.has("json")) std::printf("%s\n", core::json_text(j, 2).c_str());
  else print_text(j);
  return 0;
}

}  // namespace veneer::cli
