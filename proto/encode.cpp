// encode(): quantize, write the base, cut the splits into batches, describe it all in the
// manifest; and the manifest's reader side (validate_manifest, asset_shell).
#include <algorithm>
#include <cmath>
#include <regex>

#include "core/io/image_preview.h"
#include "core/refine.h"
#include "proto/codec_internal.h"

namespace veneer::proto {

using nlohmann::json;
using namespace internal;

std::string texture_file_name(const core::Image& image, size_t index) {
  const std::string& m = image.mime_type;
  const char* ext = m == "image/png" ? ".png" : m == "image/jpeg" ? ".jpg" : m == "image/webp" ? ".webp" : m == "image/ktx2" ? ".ktx2" : ".bin";
  return "textures/" + std::to_string(index) + ext;
}

std::string preview_file_name(size_t index, const std::string& mime_type) {
  return "textures/" + std::to_string(index) + (mime_type == "image/png" ? ".preview.png" : ".preview.jpg");
}

namespace {

json grid_json(const Grid& g) {
  json o = json::array();
  for (int d = 0; d < g.dims; ++d) o.push_back(g.origin[size_t(d)]);
  return {{"bits", g.bits}, {"origin", o}, {"range", g.range}};
}

float decoded_error(double e) { return error_value(error_code(e)); }

bool same_base(const core::Mesh& a, const core::Mesh& b) {
  return a.positions == b.positions && a.wedge_position == b.wedge_position && a.triangles == b.triangles &&
         a.uv == b.uv && a.normal == b.normal && a.color == b.color && a.triangle_material == b.triangle_material &&
         a.triangle_part == b.triangle_part;
}

}  // namespace

Result<Encoded> encode(const core::ProgressiveMesh& pm, const EncodeOptions& o) {
  const core::Mesh& b = pm.base.mesh;
  if (b.triangle_count() == 0) return invalid_input("the progressive mesh has an empty base");
  if (o.position_bits < 1 || o.position_bits > 30 || o.uv_bits < 1 || o.uv_bits > 30 || o.normal_bits < 1 ||
      o.normal_bits > 30 || o.color_bits < 1 || o.color_bits > 30)
    return invalid_input("quantization bits must be within 1..30");
  Encoded enc;
  enc.quantization = choose_quantization(pm, o);
  const Quantization& q = enc.quantization;
  if (Status s = check_quantization(pm, q); !s.is_ok()) return s;
  enc.quantized = quantize(pm, q);
  core::ProgressiveMesh& qpm = enc.quantized;
  if (Status v = core::verify_splits(qpm); !v.is_ok()) return invalid_input("the progressive mesh is inconsistent: " + v.message());
  core::group_splits(qpm, o.group_splits);
  auto base = encode_base(qpm, q, o.draco_speed);
  if (!base) return base.status();
  enc.base = std::move(base).value();
  {  // the decoder must see the base exactly as the splits name it
    auto check = decode_base(enc.base.data(), enc.base.size());
    if (!check) return internal_error("the encoded base does not decode: " + check.status().message());
    if (!same_base(check->pm.base.mesh, qpm.base.mesh))
      return internal_error("Draco changed the base mesh's point or face order");
  }

  Topology t = topology_from_base(qpm.base.mesh, q, qpm.base.materials.size(), qpm.base.parts.size());
  const size_t n = qpm.splits.size();
  std::vector<size_t> cuts;
  if (o.cut_at_levels)
    for (const core::Level& l : qpm.levels)
      if (l.splits > 0 && l.splits < n) cuts.push_back(l.splits);
  cuts.push_back(n);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());

  json batches = json::array();
  std::vector<uint16_t> models;  // version 3: each batch continues the models of the one before
  size_t first = 0, cut = 0;
  while (first < n) {
    while (cuts[cut] <= first) ++cut;
    size_t end = first;
    std::vector<uint8_t> bytes = encode_batch(qpm, q, t, first, cuts[cut], o.batch_bytes, end, nullptr, kFormatMajor, &models);
    const size_t k = enc.batches.size();
    batches.push_back({{"index", k},
                       {"url", "batches/" + std::to_string(k)},
                       {"first_split", first},
                       {"splits", end - first},
                       {"faces", qpm.faces_at(end)},
                       {"positions", b.position_count() + end},
                       {"wedges", qpm.wedges_at(end)},
                       {"error", end < n ? decoded_error(qpm.splits[end].error) : 0.0f},
                       {"bytes", bytes.size()},
                       {"hash", hash_hex(bytes)}});
    enc.batches.push_back(std::move(bytes));
    first = end;
  }

  json levels = json::array();
  for (const core::Level& l : qpm.levels) {
    size_t need = 0;
    while (need < enc.batches.size() && size_t(batches[need]["first_split"]) < l.splits) ++need;
    levels.push_back({{"name", l.name},
                      {"splits", l.splits},
                      {"faces", l.faces},
                      {"positions", l.positions},
                      {"wedges", l.wedges},
                      {"error", l.splits < n ? decoded_error(qpm.splits[l.splits].error) : 0.0f},
                      {"batches", need}});
  }

  json images = json::array();
  for (size_t i = 0; i < pm.base.images.size(); ++i) {
    const core::Image& im = pm.base.images[i];
    images.push_back({{"name", im.name}, {"mimeType", im.mime_type}, {"uri", texture_file_name(im, i)}, {"bytes", im.bytes.size()},
                      {"hash", hash_hex(im.bytes)}});
  }
  json previews = json::array();
  if (o.preview_max_side > 0) {
    core::PreviewOptions po;
    po.max_side = o.preview_max_side;
    for (size_t i = 0; i < pm.base.images.size(); ++i) {
      auto p = core::make_preview(pm.base.images[i], po);
      if (!p.is_ok()) continue;  // served alone (make_preview says why; none of it is an error here)
      Encoded::TexturePreview tp{i, preview_file_name(i, p->image.mime_type), std::move(p->image.bytes)};
      previews.push_back({{"image", i}, {"uri", tp.file}, {"mimeType", p->image.mime_type}, {"bytes", tp.bytes.size()},
                          {"width", p->width}, {"height", p->height}, {"hash", hash_hex(tp.bytes)}});
      enc.previews.push_back(std::move(tp));
    }
  }
  json parts = json::array();
  for (const core::Part& p : pm.base.parts)
    parts.push_back({{"name", p.name}, {"node", p.node}, {"mesh", p.mesh}, {"primitive", p.primitive},
                     {"extensions", p.extensions.is_null() ? json::object() : p.extensions}});
  std::vector<core::Vec3> points = qpm.base.mesh.positions;  // every place a position takes
  for (const auto& s : qpm.splits) points.push_back(s.vertex_position), points.push_back(s.new_position);
  const core::Bounds bb = core::point_bounds(points);
  json quant = {{"position", grid_json(q.position)}, {"uv", json::array()}};
  for (const Grid& g : q.uv) quant["uv"].push_back(grid_json(g));
  if (q.normal.bits) quant["normal"] = grid_json(q.normal);
  if (q.color.bits) quant["color"] = grid_json(q.color);

  enc.manifest = {
      {"format", {{"name", "veneer-progressive"}, {"major", kFormatMajor}, {"minor", kFormatMinor}}},
      {"id", o.model_id},
      {"bounds", {{"min", bb.min}, {"max", bb.max}}},
      {"diagonal", pm.diagonal},
      {"full", {{"faces", qpm.faces_at(n)}, {"positions", b.position_count() + n}, {"wedges", qpm.wedges_at(n)}, {"splits", n}}},
      {"attributes", {{"uv_sets", b.uv.size()}, {"normals", b.has_normals()}, {"colors", b.has_colors()}}},
      {"quantization", quant},
      {"gltf",
       {{"materials", pm.base.materials},
        {"textures", pm.base.textures},
        {"samplers", pm.base.samplers},
        {"images", images},
        {"extensions", pm.base.root_extensions},
        {"extensionsUsed", pm.base.extensions_used},
        {"extensionsRequired", pm.base.extensions_required}}},
      {"parts", parts},
      {"base",
       {{"url", "base"},
        {"bytes", enc.base.size()},
        {"faces", b.triangle_count()},
        {"positions", b.position_count()},
        {"wedges", b.wedge_count()},
        {"error", n ? decoded_error(qpm.splits[0].error) : 0.0f},
        {"hash", hash_hex(enc.base)}}},
      {"batches", batches},
      {"levels", levels},
  };
  if (!previews.empty()) enc.manifest["previews"] = previews;  // optional: absent when no image has one
  return enc;
}

BatchStats measure_batches(const core::ProgressiveMesh& qpm, const Quantization& q, int major) {
  Topology t = topology_from_base(qpm.base.mesh, q, qpm.base.materials.size(), qpm.base.parts.size());
  FieldBits fb;
  size_t end = 0;
  std::vector<uint8_t> bytes = encode_batch(qpm, q, t, 0, qpm.splits.size(), 0, end, &fb, major);
  BatchStats s;
  s.splits = qpm.splits.size();
  s.bits_total = double(bytes.size()) * 8;
  s.bits_vertex = fb.vertex;
  s.bits_connectivity = fb.connectivity;
  s.bits_geometry = fb.geometry;
  s.bits_attributes = fb.attributes + fb.normals;
  s.bits_normals = fb.normals;
  s.bits_error = fb.error;
  return s;
}

// ---- reading manifests ----

namespace {

// j[key] for a const json is undefined when the key is missing: read untrusted objects with this
const json& field(const json& j, const char* key) {
  static const json null_json;
  if (!j.is_object()) return null_json;
  auto it = j.find(key);
  return it == j.end() ? null_json : *it;
}
std::string string_or(const json& j, const char* key, const std::string& fallback) {
  const json& v = field(j, key);
  return v.is_string() ? v.get<std::string>() : fallback;
}
int int_or(const json& j, const char* key, int fallback) {
  const json& v = field(j, key);
  return v.is_number_integer() && v.get<int64_t>() >= -1 && v.get<int64_t>() < (int64_t(1) << 30) ? int(v.get<int64_t>()) : fallback;
}

bool is_uint(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number_integer() && (j[key].is_number_unsigned() || j[key].get<int64_t>() >= 0);
}
bool is_num(const json& j, const char* key) { return j.contains(key) && j[key].is_number() && std::isfinite(j[key].get<double>()); }
// a file's hash: required for the base and batches, optional (4.1) for images and previews
bool hash_ok(const json& j, const char* key, bool required) {
  const json& h = field(j, key);
  if (h.is_null()) return !required;
  return h.is_string() && valid_content_hash(h.get<std::string>());
}
bool safe_url(const json& j) {
  if (!j.is_string()) return false;
  static const std::regex re("^(base|batches/[0-9]+|textures/[A-Za-z0-9_-][A-Za-z0-9._-]*)$");
  const std::string s = j.get<std::string>();
  return s.size() < 256 && s.find("..") == std::string::npos && std::regex_match(s, re);
}

}  // namespace

Status validate_manifest(const json& m) {
  if (!m.is_object()) return corrupt("manifest is not a JSON object");
  if (!m.contains("format") || !m["format"].is_object() || !is_uint(m["format"], "major") || !is_uint(m["format"], "minor"))
    return corrupt("manifest has no format version");
  if (m["format"]["major"].get<uint64_t>() < uint64_t(kOldestReadMajor) || m["format"]["major"].get<uint64_t>() > uint64_t(kFormatMajor))
    return Status(StatusCode::kUnsupportedVersion, "manifest format major " + m["format"]["major"].dump());
  if (!m.contains("id") || !m["id"].is_string()) return corrupt("manifest has no id");
  if (!is_num(m, "diagonal")) return corrupt("manifest has no diagonal");
  const json* base = m.contains("base") ? &m["base"] : nullptr;
  if (!base || !base->is_object() || !safe_url(field(*base, "url")) || !is_uint(*base, "bytes") || !is_uint(*base, "faces") ||
      !is_uint(*base, "wedges") || !is_num(*base, "error") || !hash_ok(*base, "hash", true))
    return corrupt("manifest base entry is missing fields");
  if (!m.contains("batches") || !m["batches"].is_array()) return corrupt("manifest has no batch list");
  uint64_t next = 0;
  for (size_t k = 0; k < m["batches"].size(); ++k) {
    const json& b = m["batches"][k];
    if (!b.is_object() || !safe_url(field(b, "url")) || !is_uint(b, "first_split") || !is_uint(b, "splits") || !is_uint(b, "faces") ||
        !is_uint(b, "wedges") || !is_uint(b, "bytes") || !is_num(b, "error") || !hash_ok(b, "hash", true))
      return corrupt("manifest batch " + std::to_string(k) + " is missing fields");
    if (b["first_split"].get<uint64_t>() != next) return corrupt("manifest batch " + std::to_string(k) + " does not follow the previous one");
    next += b["splits"].get<uint64_t>();
  }
  if (!m.contains("levels") || !m["levels"].is_array()) return corrupt("manifest has no level table");
  for (const json& l : m["levels"])
    if (!l.is_object() || !field(l, "name").is_string() || !is_uint(l, "splits") || !is_uint(l, "faces") ||
        l["splits"].get<uint64_t>() > next)
      return corrupt("manifest level entry is invalid");
  if (!m.contains("gltf") || !m["gltf"].is_object()) return corrupt("manifest has no materials section");
  const json& g = m["gltf"];
  for (const char* key : {"materials", "textures", "samplers", "images"})
    if (!g.contains(key) || !g[key].is_array()) return corrupt(std::string("manifest gltf.") + key + " is not an array");
  for (const json& im : g["images"])
    if (!im.is_object() || !safe_url(field(im, "uri")) || !field(im, "mimeType").is_string() || !hash_ok(im, "hash", false)) return corrupt("manifest image entry is invalid");
  if (!m.contains("parts") || !m["parts"].is_array()) return corrupt("manifest has no parts");
  if (m.contains("previews")) {
    const json& ps = m["previews"];
    if (!ps.is_array()) return corrupt("manifest previews is not an array");
    for (const json& p : ps)
      if (!p.is_object() || !is_uint(p, "image") || p["image"].get<uint64_t>() >= g["images"].size() || !safe_url(field(p, "uri")) ||
          !field(p, "mimeType").is_string() || !is_uint(p, "bytes") || !is_uint(p, "width") || !is_uint(p, "height") || !hash_ok(p, "hash", false))
        return corrupt("manifest preview entry is invalid");
  }
  return Status::ok();
}

Result<core::Asset> asset_shell(const json& m) {
  VENEER_RETURN_IF_ERROR(validate_manifest(m));
  core::Asset a;
  const json& g = m["gltf"];
  a.materials = g["materials"];
  a.textures = g["textures"];
  a.samplers = g["samplers"];
  for (const json& im : g["images"]) {
    core::Image i;
    i.name = string_or(im, "name", "");
    i.mime_type = im["mimeType"].get<std::string>();
    i.uri = im["uri"].get<std::string>();
    a.images.push_back(std::move(i));
  }
  if (g.contains("extensions") && g["extensions"].is_object()) a.root_extensions = g["extensions"];
  auto strings = [](const json& j, std::vector<std::string>& out) {
    if (j.is_array())
      for (const json& s : j)
        if (s.is_string()) out.push_back(s.get<std::string>());
  };
  if (g.contains("extensionsUsed")) strings(g["extensionsUsed"], a.extensions_used);
  if (g.contains("extensionsRequired")) strings(g["extensionsRequired"], a.extensions_required);
  for (const json& p : m["parts"]) {
    core::Part part;
    if (!p.is_object()) return corrupt("manifest part entry is invalid");
    part.name = string_or(p, "name", "");
    part.node = int_or(p, "node", -1);
    part.mesh = int_or(p, "mesh", -1);
    part.primitive = int_or(p, "primitive", -1);
    if (p.contains("extensions") && p["extensions"].is_object() && !p["extensions"].empty()) part.extensions = p["extensions"];
    a.parts.push_back(std::move(part));
  }
  return a;
}

}  // namespace veneer::proto
