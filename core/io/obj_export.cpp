// OBJ + MTL writer: v per position, vt/vn per wedge (first UV set, v flipped back to OBJ's
// bottom-up convention), one `g` per part and `usemtl` per material.
#include <cstdio>
#include <string>

#include "core/io/export_internal.h"

namespace veneer::core {
namespace {

using nlohmann::json;

std::string material_name(const Asset& asset, uint32_t m) {
  if (m == kNoMaterial) return "none";
  const json& mat = asset.materials[m];
  std::string name = mat.contains("name") && mat["name"].is_string() ? mat["name"].get<std::string>() : "";
  std::string safe;
  for (char c : name) safe += (c == ' ' || c == '\t' || c == '\n' || c == '\r') ? '_' : c;
  return safe.empty() ? "material_" + std::to_string(m) : safe;
}

int texture_image(const Asset& asset, const json& info) {
  if (!info.is_object() || !info.contains("index") || !info["index"].is_number_integer()) return -1;
  int t = info["index"].get<int>();
  if (t < 0 || size_t(t) >= asset.textures.size()) return -1;
  const json& tex = asset.textures[size_t(t)];
  if (!tex.contains("source") || !tex["source"].is_number_integer()) return -1;
  int s = tex["source"].get<int>();
  return s >= 0 && size_t(s) < asset.images.size() ? s : -1;
}

}  // namespace

Status export_obj(const Asset& asset, const std::string& path) {
  const Mesh& m = asset.mesh;
  std::string dir, stem;
  split_path(path, &dir, &stem);
  std::vector<std::string> names = image_file_names(asset);
  std::string obj, mtl;
  char buf[160];
  obj += "# written by Veneer\nmtllib " + stem + ".mtl\n";
  for (const Vec3& p : m.positions) {
    std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g\n", p[0], p[1], p[2]);
    obj += buf;
  }
  bool uv = !m.uv.empty(), nrm = m.has_normals();
  if (uv)
    for (const Vec2& t : m.uv[0]) {
      std::snprintf(buf, sizeof buf, "vt %.9g %.9g\n", t[0], 1.0f - t[1]);
      obj += buf;
    }
  if (nrm)
    for (const Vec3& n : m.normal) {
      std::snprintf(buf, sizeof buf, "vn %.9g %.9g %.9g\n", n[0], n[1], n[2]);
      obj += buf;
    }
  uint32_t cur_part = 0xfffffffeu, cur_mat = 0xfffffffeu;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    if (m.triangle_part[t] != cur_part) {
      cur_part = m.triangle_part[t];
      std::string name = cur_part < asset.parts.size() && !asset.parts[cur_part].name.empty() ? asset.parts[cur_part].name
                                                                                          : "part_" + std::to_string(cur_part);
      obj += "g " + name + "\n";
      cur_mat = 0xfffffffeu;
    }
    if (m.triangle_material[t] != cur_mat) {
      cur_mat = m.triangle_material[t];
      obj += "usemtl " + material_name(asset, cur_mat) + "\n";
    }
    obj += "f";
    for (uint32_t w : m.triangles[t]) {
      uint32_t p = m.wedge_position[w] + 1;
      if (uv && nrm) std::snprintf(buf, sizeof buf, " %u/%u/%u", p, w + 1, w + 1);
      else if (uv) std::snprintf(buf, sizeof buf, " %u/%u", p, w + 1);
      else if (nrm) std::snprintf(buf, sizeof buf, " %u//%u", p, w + 1);
      else std::snprintf(buf, sizeof buf, " %u", p);
      obj += buf;
    }
    obj += "\n";
  }
  std::vector<bool> image_used(asset.images.size(), false);
  for (uint32_t i = 0; i < asset.materials.size(); ++i) {
    const json& mat = asset.materials[i];
    mtl += "newmtl " + material_name(asset, i) + "\n";
    json pbr = mat.contains("pbrMetallicRoughness") ? mat["pbrMetallicRoughness"] : json::object();
    double c[4] = {1, 1, 1, 1};
    if (pbr.contains("baseColorFactor") && pbr["baseColorFactor"].is_array() && pbr["baseColorFactor"].size() == 4)
      for (int k = 0; k < 4; ++k) c[k] = pbr["baseColorFactor"][k].is_number() ? pbr["baseColorFactor"][k].get<double>() : 1.0;
    std::snprintf(buf, sizeof buf, "Kd %.6g %.6g %.6g\nd %.6g\n", c[0], c[1], c[2], c[3]);
    mtl += buf;
    int img = pbr.contains("baseColorTexture") ? texture_image(asset, pbr["baseColorTexture"]) : -1;
    if (img >= 0) {
      mtl += "map_Kd " + names[size_t(img)] + "\n";
      image_used[size_t(img)] = true;
    }
    int nimg = mat.contains("normalTexture") ? texture_image(asset, mat["normalTexture"]) : -1;
    if (nimg >= 0) {
      mtl += "map_Bump " + names[size_t(nimg)] + "\n";
      image_used[size_t(nimg)] = true;
    }
    mtl += "\n";
  }
  VENEER_RETURN_IF_ERROR(write_bytes(path, obj.data(), obj.size()));
  VENEER_RETURN_IF_ERROR(write_bytes(dir + stem + ".mtl", mtl.data(), mtl.size()));
  for (size_t i = 0; i < asset.images.size(); ++i)
    if (image_used[i]) VENEER_RETURN_IF_ERROR(write_bytes(dir + names[i], asset.images[i].bytes.data(), asset.images[i].bytes.size()));
  return Status::ok();
}

}  // namespace veneer::core
