#include "server/lod.h"

#include <cmath>
#include <cstdlib>
#include <map>

#include "core/io/export.h"
#include "core/surface_refit.h"
#include "core/refine.h"
#include "proto/proto.h"

namespace veneer::server {

namespace {

// The level row named `name` ("50pct" also matches "50%"), or nullptr.
const nlohmann::json* find_level(const nlohmann::json& info, const std::string& name) {
  if (!info.contains("levels") || !info["levels"].is_array()) return nullptr;
  for (const auto& l : info["levels"]) {
    std::string n = l.value("name", "");
    std::string alt = n;
    if (!alt.empty() && alt.back() == '%') alt = alt.substr(0, alt.size() - 1) + "pct";
    if (name == n || name == alt) return &l;
  }
  return nullptr;
}

size_t info_size(const nlohmann::json& info, const char* key) {
  return info.contains(key) && info[key].is_number_unsigned() ? info[key].get<size_t>() : 0;
}

}  // namespace

Result<LodRequest> parse_lod_request(const std::multimap<std::string, std::string>& params, const nlohmann::json& info) {
  LodRequest r;
  int given = 0;
  for (const auto& [k, v] : params) {
    if (k == "draco") {
      if (v != "1" && v != "0" && v != "true" && v != "false") return invalid_input("draco is 0 or 1");
      r.draco = v == "1" || v == "true";
    } else if (k == "textures") {
      if (v != "full" && v != "preview") return invalid_input("textures is full or preview");
      r.preview_textures = v == "preview";
    } else if (k == "normals") {
      if (v != "record" && v != "refit") return invalid_input("normals is record or refit");
      r.refit_normals = v == "refit";
    } else if (k == "positions") {
      if (v != "record" && v != "fit") return invalid_input("positions is record or fit");
      r.fit_positions = v == "fit";
    } else if (k == "faces") {
      ++given;
      if (v.empty() || v.size() > 12 || v.find_first_not_of("0123456789") != std::string::npos)
        return invalid_input("faces must be a non-negative integer");
      r.faces = size_t(std::strtoull(v.c_str(), nullptr, 10));
    } else if (k == "ratio") {
      ++given;
      char* end = nullptr;
      // a decimal number only (strtod would also take " 0.5", hex floats and "inf")
      const bool decimal = !v.empty() && v.size() <= 32 && v.find_first_not_of("0123456789.eE+-") == std::string::npos;
      double d = decimal ? std::strtod(v.c_str(), &end) : -1;
      if (!decimal || !end || *end != '\0' || !(d >= 0 && d <= 1)) return invalid_input("ratio must be a decimal number in [0, 1]");
      r.faces = size_t(std::llround(d * double(info_size(info, "faces"))));
    } else if (k == "level") {
      ++given;
      if (!find_level(info, v)) return not_found("no level '" + v.substr(0, 40) + "' (see the manifest's level table)");
      r.by_level = true;
      r.level = v;
    } else {
      return invalid_input("unknown parameter '" + k.substr(0, 40) + "' (faces, level, ratio, draco, textures, normals, positions)");
    }
  }
  if (given != 1) return invalid_input("give exactly one of faces=N, level=NAME, ratio=R");
  return r;
}

std::string lod_cache_name(const LodRequest& r, const nlohmann::json& info) {
  std::string key;
  if (r.by_level) {
    key = "L" + std::to_string(find_level(info, r.level)->value("splits", size_t(0)));
  } else if (r.faces >= info_size(info, "faces")) {
    key = "L" + std::to_string(info_size(info, "splits"));
  } else if (r.faces <= info_size(info, "base_faces")) {
    key = "L0";
  } else {
    key = "f" + std::to_string(r.faces);
  }
  return "lod-" + key + (r.draco ? "-draco" : "") + (r.preview_textures ? "-preview" : "") + (r.refit_normals ? "-refit" : "") +
         (r.fit_positions ? "-fit" : "") + ".glb";
}

Result<std::vector<uint8_t>> materialize_lod(const Store& store, const std::string& id, const LodRequest& r) {
  auto info = store.read_json(id, "info.json");
  if (!info.is_ok()) return info.status();
  auto manifest = store.read_json(id, "manifest.json");
  if (!manifest.is_ok()) return manifest.status();
  auto base = store.read_file(id, "base.vnb");
  if (!base.is_ok()) return base.status();
  auto state = proto::decode_base(base->data(), base->size());
  if (!state.is_ok()) return state.status().with_context("base.vnb");

  size_t want_splits = SIZE_MAX;
  if (r.by_level) {
    const nlohmann::json* l = find_level(*info, r.level);
    if (!l) return not_found("no level '" + r.level + "'");
    want_splits = l->value("splits", size_t(0));
  }
  const nlohmann::json& batches = (*info)["batches"];
  if (!batches.is_array()) return corrupt("info.json has no batch list");
  for (const auto& b : batches) {
    const size_t have = state->pm.splits.size();
    // a fit reads the positions or normals off the full mesh: every batch
    if (!r.refit_normals && !r.fit_positions && (r.by_level ? have >= want_splits : state->pm.faces_at(have) > r.faces)) break;
    std::string file = b.value("file", "");
    if (!valid_relative_path(file)) return corrupt("bad batch name in info.json");
    auto bytes = store.read_file(id, file);
    if (!bytes.is_ok()) return bytes.status();
    Status st = proto::decode_batch(bytes->data(), bytes->size(), *state);
    if (!st.is_ok()) return st.with_context(file);
  }
  const core::ProgressiveMesh& pm = state->pm;
  size_t k = r.by_level ? std::min(want_splits, pm.splits.size()) : pm.splits_for_target(r.faces);

  core::RenderMesh rm = core::render_base(pm);
  VENEER_RETURN_IF_ERROR(core::refine(rm, pm, k));
  auto asset = proto::asset_shell(*manifest);
  if (!asset.is_ok()) return asset.status().with_context("manifest.json");
  std::map<size_t, const nlohmann::json*> previews;  // validated with the manifest (asset_shell)
  if (r.preview_textures && manifest->contains("previews"))
    for (const nlohmann::json& p : (*manifest)["previews"]) previews[p["image"].get<size_t>()] = &p;
  for (size_t i = 0; i < asset->images.size(); ++i) {
    core::Image& im = asset->images[i];
    auto pv = previews.find(i);
    if (pv != previews.end()) {
      im.uri = (*pv->second)["uri"].get<std::string>();
      im.mime_type = (*pv->second)["mimeType"].get<std::string>();
    }
    if (!valid_relative_path(im.uri)) return corrupt("manifest names texture '" + im.uri + "'");
    auto bytes = store.read_file(id, im.uri);
    if (!bytes.is_ok()) return bytes.status();
    im.bytes = std::move(*bytes);
  }
  asset->mesh = core::to_mesh(rm, pm);
  if ((r.refit_normals || r.fit_positions) && k < pm.splits.size()) {
    core::RenderMesh full = core::render_base(pm);
    VENEER_RETURN_IF_ERROR(core::refine(full, pm, pm.splits.size()));
    const core::Mesh full_mesh = core::to_mesh(full, pm);
    const core::SurfaceReference reference(full_mesh);
    if (r.fit_positions) VENEER_RETURN_IF_ERROR(core::fit_positions(asset->mesh, reference));
    if (r.refit_normals) VENEER_RETURN_IF_ERROR(core::refit_normals(asset->mesh, reference));
  }
  core::ExportOptions eo;
  eo.draco = r.draco;
  return core::export_glb(*asset, eo);
}

}  // namespace veneer::server
