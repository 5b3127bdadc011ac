// glTF 2.0 / GLB import on tinygltf, with Draco primitives decoded by draco's core decoder.
//
// note: libdraco exports its own older tinygltf; this file links against libtinygltf first and
// uses only draco's Decoder (DEPS.md). tinygltf 2.7 refuses Draco primitives whose indices
// accessor has no bufferView, so the JSON is patched before tinygltf sees it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <set>

#include <draco/compression/decode.h>
#include <tiny_gltf.h>

#include "core/io/draco_header.h"
#include "core/io/image_info.h"
#include "core/io/import_internal.h"

namespace veneer::core {
namespace {

constexpr size_t kMaxJsonDepth = 256;

// The deepest nesting of arrays and objects in a JSON text (strings skipped), without parsing it.
size_t json_nesting_depth(const std::string& text) {
  size_t depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char ch : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (ch == '\\') escaped = true;
      else if (ch == '"') in_string = false;
    } else if (ch == '"') {
      in_string = true;
    } else if (ch == '[' || ch == '{') {
      deepest = std::max(deepest, ++depth);
    } else if ((ch == ']' || ch == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

using nlohmann::json;

size_t array_size(const json& doc, const char* key) {
  return doc.contains(key) && doc[key].is_array() ? doc[key].size() : 0;
}

bool index_below(const json& j, size_t n) { return j.is_number_unsigned() && j.get<uint64_t>() < n; }

// tinygltf keeps a sparse accessor's count and byte offsets as int: larger values (2^40, 2^63)
// came out as 0 and were read silently as "no sparse values". They are refused instead.
Status check_sparse_fields(const json& doc) {
  if (!doc.contains("accessors") || !doc["accessors"].is_array()) return Status::ok();
  auto fits = [](const json& o, const char* key) {
    return !o.contains(key) || (o[key].is_number_unsigned() && o[key].get<uint64_t>() <= uint64_t(INT32_MAX));
  };
  for (size_t a = 0; a < doc["accessors"].size(); ++a) {
    const json& acc = doc["accessors"][a];
    if (!acc.is_object() || !acc.contains("sparse") || !acc["sparse"].is_object()) continue;
    const json& sp = acc["sparse"];
    bool ok = fits(sp, "count") && (!sp.contains("count") || sp["count"].get<uint64_t>() >= 1);
    for (const char* part : {"indices", "values"})
      if (sp.contains(part)) ok = ok && sp[part].is_object() && fits(sp[part], "byteOffset");
    if (!ok) return corrupt("accessor " + std::to_string(a) + ": sparse count or byte offset out of range");
  }
  return Status::ok();
}

// Materials name textures, textures name images and samplers, by index: an index past its
// array is refused (passed through, it made every served GLB invalid glTF). Texture infos are
// the objects a material holds under a key ending in "Texture", at any depth (its extensions'
// too); an image source may also sit in a texture's extensions (EXT_texture_webp, KHR_texture_basisu).
Status check_texture_references(const json& doc) {
  const size_t textures = array_size(doc, "textures"), images = array_size(doc, "images"), samplers = array_size(doc, "samplers");
  if (doc.contains("textures") && doc["textures"].is_array()) {
    for (size_t t = 0; t < textures; ++t) {
      const json& tex = doc["textures"][t];
      if (!tex.is_object()) return corrupt("texture " + std::to_string(t) + " is not an object");
      if (tex.contains("source") && !index_below(tex["source"], images))
        return corrupt("texture " + std::to_string(t) + " names an image that does not exist");
      if (tex.contains("sampler") && !index_below(tex["sampler"], samplers))
        return corrupt("texture " + std::to_string(t) + " names a sampler that does not exist");
      if (tex.contains("extensions") && tex["extensions"].is_object())
        for (const auto& [name, ext] : tex["extensions"].items())
          if (ext.is_object() && ext.contains("source") && !index_below(ext["source"], images))
            return corrupt("texture " + std::to_string(t) + " (" + name.substr(0, 40) + ") names an image that does not exist");
    }
  }
  if (!doc.contains("materials") || !doc["materials"].is_array()) return Status::ok();
  std::string bad;
  std::function<void(const json&)> walk = [&](const json& j) {
    if (!bad.empty() || !j.is_object()) return;
    for (const auto& [key, value] : j.items()) {
      if (!value.is_object()) continue;
      if (key.size() >= 7 && key.compare(key.size() - 7, 7, "Texture") == 0 && value.contains("index") &&
          !index_below(value["index"], textures)) {
        bad = key.substr(0, 40);
        return;
      }
      walk(value);
    }
  };
  for (size_t m = 0; m < doc["materials"].size(); ++m) {
    walk(doc["materials"][m]);
    if (!bad.empty()) return corrupt("material " + std::to_string(m) + "'s " + bad + " names a texture that does not exist");
  }
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// small matrix helpers (column-major 4x4, double)

struct Mat4 {
  double m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  bool is_identity() const {
    static const double id[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    return std::equal(m, m + 16, id);
  }
};

Mat4 mul(const Mat4& a, const Mat4& b) {
  Mat4 r;
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a.m[k * 4 + row] * b.m[c * 4 + k];
      r.m[c * 4 + row] = s;
    }
  return r;
}

Mat4 node_matrix(const tinygltf::Node& node) {
  Mat4 r;
  if (node.matrix.size() == 16) {
    std::copy(node.matrix.begin(), node.matrix.end(), r.m);
    return r;
  }
  double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
  if (node.translation.size() == 3) std::copy(node.translation.begin(), node.translation.end(), t);
  if (node.rotation.size() == 4) std::copy(node.rotation.begin(), node.rotation.end(), q);
  if (node.scale.size() == 3) std::copy(node.scale.begin(), node.scale.end(), s);
  double x = q[0], y = q[1], z = q[2], w = q[3];
  double rot[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),
                   2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
                   2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)};
  for (int c = 0; c < 3; ++c)
    for (int row = 0; row < 3; ++row) r.m[c * 4 + row] = rot[c * 3 + row] * s[c];
  r.m[12] = t[0];
  r.m[13] = t[1];
  r.m[14] = t[2];
  return r;
}

// inverse transpose of the upper 3x3, for normals; returns the determinant
double normal_matrix(const Mat4& a, double n[9]) {
  const double* m = a.m;
  double a00 = m[0], a01 = m[4], a02 = m[8], a10 = m[1], a11 = m[5], a12 = m[9], a20 = m[2],
         a21 = m[6], a22 = m[10];
  double det = a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20);
  double inv = det != 0 ? 1.0 / det : 0.0;
  // the inverse transpose is the cofactor matrix over det; stored column-major, n[col * 3 + row]
  n[0] = (a11 * a22 - a12 * a21) * inv;
  n[3] = -(a10 * a22 - a12 * a20) * inv;
  n[6] = (a10 * a21 - a11 * a20) * inv;
  n[1] = -(a01 * a22 - a02 * a21) * inv;
  n[4] = (a00 * a22 - a02 * a20) * inv;
  n[7] = -(a00 * a21 - a01 * a20) * inv;
  n[2] = (a01 * a12 - a02 * a11) * inv;
  n[5] = -(a00 * a12 - a02 * a10) * inv;
  n[8] = (a00 * a11 - a01 * a10) * inv;
  return det;
}

// ---------------------------------------------------------------------------------------------
// accessors

int component_count(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT2: return 4;
    case TINYGLTF_TYPE_MAT3: return 9;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

int component_size(int ct) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

double read_component(const uint8_t* p, int ct, bool normalized) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return normalized ? v / 4294967295.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

// A checked view of `count` elements laid out in a buffer view.
struct Strided {
  const uint8_t* data = nullptr;
  size_t stride = 0;
};

Status view_of(const tinygltf::Model& model, int buffer_view, size_t byte_offset, size_t count,
               size_t element_size, size_t default_stride, const std::string& what, Strided* out) {
  if (buffer_view < 0 || size_t(buffer_view) >= model.bufferViews.size())
    return corrupt(what + " names bufferView " + std::to_string(buffer_view) + ", which does not exist");
  const tinygltf::BufferView& bv = model.bufferViews[buffer_view];
  if (bv.buffer < 0 || size_t(bv.buffer) >= model.buffers.size())
    return corrupt("bufferView " + std::to_string(buffer_view) + " names a missing buffer");
  const tinygltf::Buffer& buf = model.buffers[bv.buffer];
  if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset)
    return corrupt("bufferView " + std::to_string(buffer_view) + " runs past the end of its buffer (" +
                   std::to_string(buf.data.size()) + " bytes)");
  size_t stride = bv.byteStride ? bv.byteStride : default_stride;
  if (stride < element_size) return corrupt(what + ": byteStride is smaller than an element");
  if (count > 0) {
    if (byte_offset > bv.byteLength) return corrupt(what + ": byteOffset past the end of its bufferView");
    size_t room = bv.byteLength - byte_offset;
    if ((count - 1) > (room - std::min(room, element_size)) / stride || room < element_size)
      return corrupt(what + " needs more bytes than its bufferView has (" + std::to_string(count) +
                     " elements)");
  }
  out->data = buf.data.data() + bv.byteOffset + byte_offset;
  out->stride = stride;
  return Status::ok();
}

// Reads an accessor as doubles, `components` per element (sparse substitution applied).
Status read_accessor(const tinygltf::Model& model, int index, const std::vector<int>& allowed_components,
                     uint64_t max_bytes, std::vector<double>* out, int* components_out,
                     const std::string& what) {
  if (index < 0 || size_t(index) >= model.accessors.size())
    return corrupt(what + " names accessor " + std::to_string(index) + ", which does not exist");
  const tinygltf::Accessor& acc = model.accessors[index];
  std::string name = what + " (accessor " + std::to_string(index) + ")";
  int comps = component_count(acc.type);
  if (std::find(allowed_components.begin(), allowed_components.end(), comps) == allowed_components.end())
    return corrupt(name + " has the wrong type");
  int csize = component_size(acc.componentType);
  if (csize == 0) return corrupt(name + " has an unknown componentType");
  if (double(acc.count) * comps * 8 > double(max_bytes))
    return too_large(name + " has " + std::to_string(acc.count) + " elements, over the size limit");
  out->assign(acc.count * comps, 0.0);
  *components_out = comps;
  size_t esize = size_t(csize) * comps;
  if (acc.bufferView >= 0) {
    Strided v;
    VENEER_RETURN_IF_ERROR(view_of(model, acc.bufferView, acc.byteOffset, acc.count, esize, esize, name, &v));
    for (size_t i = 0; i < acc.count; ++i) {
      const uint8_t* e = v.data + i * v.stride;
      for (int c = 0; c < comps; ++c) (*out)[i * comps + c] = read_component(e + c * csize, acc.componentType, acc.normalized);
    }
  }
  if (acc.sparse.isSparse) {
    size_t n = size_t(std::max(acc.sparse.count, 0));
    if (n > acc.count) return corrupt(name + ": more sparse values than elements");
    int ict = acc.sparse.indices.componentType;
    int isize = component_size(ict);
    if (isize == 0 || ict == TINYGLTF_COMPONENT_TYPE_FLOAT || ict == TINYGLTF_COMPONENT_TYPE_BYTE ||
        ict == TINYGLTF_COMPONENT_TYPE_SHORT)
      return corrupt(name + ": sparse indices have an invalid componentType");
    Strided iv, vv;
    VENEER_RETURN_IF_ERROR(view_of(model, acc.sparse.indices.bufferView, size_t(std::max(0, acc.sparse.indices.byteOffset)),
                                   n, isize, isize, name + " sparse indices", &iv));
    VENEER_RETURN_IF_ERROR(view_of(model, acc.sparse.values.bufferView, size_t(std::max(0, acc.sparse.values.byteOffset)),
                                   n, esize, esize, name + " sparse values", &vv));
    for (size_t s = 0; s < n; ++s) {
      double di = read_component(iv.data + s * isize, ict, false);
      if (di < 0 || di >= double(acc.count)) return corrupt(name + ": sparse index out of range");
      size_t i = size_t(di);
      for (int c = 0; c < comps; ++c)
        (*out)[i * comps + c] = read_component(vv.data + s * esize + c * csize, acc.componentType, acc.normalized);
    }
  }
  return Status::ok();
}

Status read_indices(const tinygltf::Model& model, int index, uint64_t max_bytes, std::vector<uint32_t>* out) {
  if (index < 0 || size_t(index) >= model.accessors.size())
    return corrupt("indices name accessor " + std::to_string(index) + ", which does not exist");
  int ct = model.accessors[index].componentType;
  if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
    return corrupt("indices accessor " + std::to_string(index) + " is not an unsigned integer type");
  std::vector<double> v;
  int comps;
  VENEER_RETURN_IF_ERROR(read_accessor(model, index, {1}, max_bytes, &v, &comps, "indices"));
  out->resize(v.size());
  for (size_t i = 0; i < v.size(); ++i) (*out)[i] = uint32_t(v[i]);
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// one primitive's vertices, before welding

struct PrimitiveData {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;                  // empty when the primitive has none
  std::vector<std::vector<Vec2>> uv;          // per set present
  std::vector<Vec4> colors;                   // empty when none
  std::vector<uint32_t> indices;              // triangle list
  uint32_t material = kNoMaterial;
};

Status decode_draco(const tinygltf::Model& model, const json& ext, uint64_t max_bytes,
                    const std::string& where, PrimitiveData* pd, std::vector<double>* pos,
                    std::vector<double>* nrm, std::vector<std::vector<double>>* uvs,
                    std::vector<double>* col, int* col_comps) {
  if (!ext.is_object() || !ext.contains("bufferView") || !ext["bufferView"].is_number_integer() ||
      !ext.contains("attributes") || !ext["attributes"].is_object())
    return corrupt(where + ": KHR_draco_mesh_compression without bufferView or attributes");
  int bvi = ext["bufferView"].get<int>();
  Strided v;
  if (bvi < 0 || size_t(bvi) >= model.bufferViews.size()) return corrupt(where + ": Draco bufferView does not exist");
  size_t len = model.bufferViews[bvi].byteLength;
  VENEER_RETURN_IF_ERROR(view_of(model, bvi, 0, 1, len, len, where + " Draco data", &v));
  {  // Draco sizes its buffers by the counts a block claims: bound them before it decodes
    auto header = read_draco_header(v.data, len);
    Status st = header.is_ok() ? check_draco_counts(*header, len, max_bytes) : header.status();
    if (!st.is_ok()) return Status(st.code(), where + ": " + st.message());
  }
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(v.data), len);
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) return corrupt(where + ": Draco data does not decode: " + decoded.status().error_msg_string());
  std::unique_ptr<draco::Mesh> dm = std::move(decoded).value();
  size_t n = dm->num_points();
  if (double(n) * 64 > double(max_bytes)) return too_large(where + ": Draco mesh too large");
  auto read = [&](const char* name, int comps, std::vector<double>* out, bool required) -> Status {
    if (!ext["attributes"].contains(name)) {
      if (required) return corrupt(where + ": Draco primitive without " + std::string(name));
      return Status::ok();
    }
    const json& id = ext["attributes"][name];
    if (!id.is_number_integer()) return corrupt(where + ": Draco attribute id is not an integer");
    const draco::PointAttribute* a = dm->GetAttributeByUniqueId(id.get<int>());
    if (!a) return corrupt(where + ": Draco attribute " + std::string(name) + " is missing from the data");
    int c = comps ? comps : a->num_components();
    if (c < 1 || c > 4) return corrupt(where + ": Draco attribute has an unusable component count");
    // no glTF accessor is bool (nor an unknown type); a bool attribute's bytes need not be 0 or 1,
    // and Draco's conversion reads them as bool
    if (a->data_type() == draco::DT_BOOL || a->data_type() == draco::DT_INVALID || a->data_type() >= draco::DT_TYPES_COUNT)
      return corrupt(where + ": Draco attribute has a data type no glTF accessor has");
    out->assign(n * c, 0.0);
    float tmp[4] = {0, 0, 0, 1};
    for (size_t i = 0; i < n; ++i) {
      if (!a->ConvertValue<float>(a->mapped_index(draco::PointIndex(uint32_t(i))), int8_t(c), tmp))
        return corrupt(where + ": Draco attribute value does not convert");
      for (int k = 0; k < c; ++k) (*out)[i * c + k] = tmp[k];
    }
    if (!comps && col_comps) *col_comps = c;
    return Status::ok();
  };
  VENEER_RETURN_IF_ERROR(read("POSITION", 3, pos, true));
  VENEER_RETURN_IF_ERROR(read("NORMAL", 3, nrm, false));
  for (int s = 0; s < kMaxUvSets; ++s) {
    std::string name = "TEXCOORD_" + std::to_string(s);
    if (!ext["attributes"].contains(name)) break;
    uvs->emplace_back();
    VENEER_RETURN_IF_ERROR(read(name.c_str(), 2, &uvs->back(), true));
  }
  VENEER_RETURN_IF_ERROR(read("COLOR_0", 0, col, false));
  pd->indices.resize(size_t(dm->num_faces()) * 3);
  for (draco::FaceIndex f(0); f < dm->num_faces(); ++f)
    for (int k = 0; k < 3; ++k) pd->indices[f.value() * 3 + k] = dm->face(f)[k].value();
  return Status::ok();
}

bool finite_all(const std::vector<double>& v) {
  for (double d : v)
    if (!std::isfinite(d)) return false;
  return true;
}

struct FsContext {
  bool allow = true;
  const ZipFiles* files = nullptr;  // resolve in memory (zip upload) instead of the filesystem
  std::string base_dir;
  uint64_t max_bytes = 0;
  std::string refused;  // first refused reference
  std::string missing;  // first missing file
};

// tinygltf joins base_dir and the URI; take base_dir back off for the archive lookup
const std::vector<uint8_t>* zip_entry(const FsContext& ctx, const std::string& path) {
  std::string rel = path;
  if (!ctx.base_dir.empty() && rel.rfind(ctx.base_dir + "/", 0) == 0) rel = rel.substr(ctx.base_dir.size() + 1);
  return find_zip_file(*ctx.files, ctx.base_dir == "." ? "" : ctx.base_dir, rel);
}

bool fs_exists(const std::string& path, void* user) {
  auto* ctx = static_cast<FsContext*>(user);
  if (ctx->files) {
    bool found = zip_entry(*ctx, path) != nullptr;
    if (!found && ctx->missing.empty()) ctx->missing = path;
    return found;
  }
  if (!ctx->allow) {
    if (ctx->refused.empty()) ctx->refused = path;
    return false;
  }
  std::ifstream f(path, std::ios::binary);
  if (!f && ctx->missing.empty()) ctx->missing = path;
  return bool(f);
}

std::string fs_expand(const std::string& path, void*) { return path; }

bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  auto* ctx = static_cast<FsContext*>(user);
  if (ctx->files) {
    const std::vector<uint8_t>* f = zip_entry(*ctx, path);
    if (!f) {
      if (ctx->missing.empty()) ctx->missing = path;
      if (err) *err += "not in the archive: " + path;
      return false;
    }
    out->assign(f->begin(), f->end());
    return true;
  }
  if (!ctx->allow) {
    if (ctx->refused.empty()) ctx->refused = path;
    if (err) *err += "external file reference refused: " + path;
    return false;
  }
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) {
    if (ctx->missing.empty()) ctx->missing = path;
    if (err) *err += "cannot open " + path;
    return false;
  }
  std::streamoff size = f.tellg();
  if (size < 0 || uint64_t(size) > ctx->max_bytes) {
    if (err) *err += "file too large: " + path;
    return false;
  }
  out->resize(size_t(size));
  f.seekg(0);
  f.read(reinterpret_cast<char*>(out->data()), size);
  return bool(f);
}

bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "writing is not allowed";
  return false;
}

bool image_as_is(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                 const unsigned char* bytes, int size, void*) {
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->as_is = true;
  return true;
}

const std::set<std::string>& supported_required() {
  static const std::set<std::string> s = {
      "KHR_draco_mesh_compression", "KHR_mesh_quantization", "KHR_texture_transform",
      "KHR_materials_variants", "KHR_lights_punctual", "KHR_materials_emissive_strength",
      "KHR_materials_unlit", "KHR_materials_sheen", "KHR_materials_specular",
      "KHR_materials_clearcoat", "KHR_materials_transmission", "KHR_materials_volume",
      "KHR_materials_ior", "KHR_materials_iridescence", "KHR_materials_anisotropy",
      "KHR_materials_pbrSpecularGlossiness"};
  return s;
}

// extensions whose meaning we consume on import and do not write back
bool dropped_on_import(const std::string& e) {
  return e == "KHR_draco_mesh_compression" || e == "KHR_mesh_quantization" || e == "KHR_lights_punctual" ||
         e == "EXT_meshopt_compression";
}

}  // namespace

Result<Asset> import_gltf(const std::vector<uint8_t>& bytes, bool binary, const ImportOptions& options) {
  // ---- 1. the JSON (and the GLB binary chunk) ----
  std::string json_text;
  const uint8_t* bin = nullptr;
  size_t bin_size = 0;
  if (binary) {
    if (bytes.size() < 20) return corrupt("truncated GLB: " + std::to_string(bytes.size()) + " bytes");
    uint32_t magic, version, length, chunk_len, chunk_type;
    std::memcpy(&magic, bytes.data(), 4);
    std::memcpy(&version, bytes.data() + 4, 4);
    std::memcpy(&length, bytes.data() + 8, 4);
    if (magic != 0x46546C67u) return unsupported("not a GLB file (bad magic)");
    if (version != 2) return {Status(StatusCode::kUnsupportedVersion, "GLB version " + std::to_string(version) + " (only 2 is read)")};
    if (length > bytes.size()) return corrupt("truncated GLB: header says " + std::to_string(length) + " bytes, file has " + std::to_string(bytes.size()));
    std::memcpy(&chunk_len, bytes.data() + 12, 4);
    std::memcpy(&chunk_type, bytes.data() + 16, 4);
    if (chunk_type != 0x4E4F534Au) return corrupt("GLB's first chunk is not JSON");
    if (chunk_len > length - 20) return corrupt("truncated GLB: JSON chunk runs past the end");
    json_text.assign(reinterpret_cast<const char*>(bytes.data() + 20), chunk_len);
    size_t off = 20 + size_t(chunk_len);
    off = (off + 3) & ~size_t(3);
    if (off + 8 <= length) {
      uint32_t blen, btype;
      std::memcpy(&blen, bytes.data() + off, 4);
      std::memcpy(&btype, bytes.data() + off + 4, 4);
      if (btype == 0x004E4942u) {
        if (blen > length - off - 8) return corrupt("truncated GLB: BIN chunk runs past the end");
        bin = bytes.data() + off + 8;
        bin_size = blen;
      }
    }
  } else {
    json_text.assign(bytes.begin(), bytes.end());
  }

  // tinygltf parses recursively: 20,000 nested arrays in "extras" overflowed the stack of the
  // thread that read an upload (a crash of veneer serve); no glTF needs a fraction of this
  if (json_nesting_depth(json_text) > kMaxJsonDepth)
    return corrupt("glTF JSON nests deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  json doc;
  try {
    doc = json::parse(json_text);
  } catch (const json::exception& e) {
    std::string what = e.what();
    return corrupt("invalid JSON: " + what.substr(0, 160));
  }
  if (!doc.is_object()) return corrupt("invalid glTF: the JSON is not an object");
  if (!doc.contains("asset") || !doc["asset"].is_object() || !doc["asset"].contains("version") ||
      !doc["asset"]["version"].is_string())
    return corrupt("invalid glTF: no asset.version");
  std::string version = doc["asset"]["version"].get<std::string>();
  if (version.rfind("2.", 0) != 0)
    return {Status(StatusCode::kUnsupportedVersion, "glTF version " + version + " (only 2.x is read)")};
  VENEER_RETURN_IF_ERROR(check_sparse_fields(doc));
  if (doc.contains("extensionsRequired") && doc["extensionsRequired"].is_array()) {
    for (const auto& e : doc["extensionsRequired"]) {
      if (!e.is_string()) continue;
      std::string name = e.get<std::string>();
      if (!supported_required().count(name) && name.rfind("KHR_materials_", 0) != 0)
        return unsupported("required extension " + name + " is not supported");
    }
  }

  // ---- 2. patch Draco primitives so tinygltf accepts them ----
  bool patched = false;
  if (doc.contains("meshes") && doc["meshes"].is_array()) {
    for (auto& mesh : doc["meshes"]) {
      if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
      for (auto& prim : mesh["primitives"]) {
        if (!prim.is_object() || !prim.contains("extensions") || !prim["extensions"].is_object()) continue;
        auto& ext = prim["extensions"];
        if (!ext.contains("KHR_draco_mesh_compression")) continue;
        const auto& dr = ext["KHR_draco_mesh_compression"];
        if (!prim.contains("indices") || !prim["indices"].is_number_integer() || !dr.is_object() ||
            !dr.contains("bufferView"))
          continue;
        int ai = prim["indices"].get<int>();
        if (!doc.contains("accessors") || !doc["accessors"].is_array() || ai < 0 ||
            size_t(ai) >= doc["accessors"].size())
          return corrupt("indices name accessor " + std::to_string(ai) + ", which does not exist");
        auto& acc = doc["accessors"][size_t(ai)];
        if (acc.is_object() && !acc.contains("bufferView")) {
          acc["bufferView"] = dr["bufferView"];
          acc["byteOffset"] = 0;
          acc["count"] = 0;  // the real indices come from Draco
          patched = true;
        }
      }
    }
  }

  // ---- 3. tinygltf ----
  FsContext ctx;
  ctx.allow = options.allow_external_files;
  ctx.max_bytes = options.max_bytes;
  ctx.files = options.files;
  tinygltf::FsCallbacks fs{&fs_exists, &fs_expand, &fs_read, &fs_write, &ctx};
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks(fs);
  loader.SetImageLoader(&image_as_is, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  std::string base_dir = options.base_dir.empty() ? "." : options.base_dir;
  ctx.base_dir = base_dir;
  bool ok;
  if (binary) {
    std::vector<uint8_t> glb;
    const uint8_t* data = bytes.data();
    size_t size = bytes.size();
    if (patched) {
      // rebuild the GLB around the patched JSON (padded with spaces to 4 bytes)
      std::string j = doc.dump();
      while (j.size() % 4) j.push_back(' ');
      uint32_t total = uint32_t(12 + 8 + j.size() + (bin ? 8 + ((bin_size + 3) & ~size_t(3)) : 0));
      glb.resize(total, 0);
      uint32_t hdr[5] = {0x46546C67u, 2, total, uint32_t(j.size()), 0x4E4F534Au};
      std::memcpy(glb.data(), hdr, 20);
      std::memcpy(glb.data() + 20, j.data(), j.size());
      if (bin) {
        size_t off = 20 + j.size();
        uint32_t bh[2] = {uint32_t((bin_size + 3) & ~size_t(3)), 0x004E4942u};
        std::memcpy(glb.data() + off, bh, 8);
        std::memcpy(glb.data() + off + 8, bin, bin_size);
      }
      data = glb.data();
      size = glb.size();
    }
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, data, unsigned(size), base_dir);
  } else {
    std::string text = patched ? doc.dump() : json_text;
    ok = loader.LoadASCIIFromString(&model, &err, &warn, text.c_str(), unsigned(text.size()), base_dir);
  }
  if (!ctx.refused.empty())
    return forbidden("external file reference refused: " + ctx.refused.substr(ctx.refused.find_last_of('/') + 1));
  if (!ok) {
    if (!ctx.missing.empty()) return not_found("missing file " + ctx.missing);
    std::string e = err;
    std::replace(e.begin(), e.end(), '\n', ' ');
    while (!e.empty() && e.back() == ' ') e.pop_back();
    if (e.find("File not found") != std::string::npos) return not_found(e);
    return corrupt(e.empty() ? "glTF does not parse" : e);
  }

  VENEER_RETURN_IF_ERROR(check_texture_references(doc));
  Asset asset;
  if (doc.contains("materials") && doc["materials"].is_array()) asset.materials = doc["materials"];
  if (doc.contains("textures") && doc["textures"].is_array()) asset.textures = doc["textures"];
  if (doc.contains("samplers") && doc["samplers"].is_array()) asset.samplers = doc["samplers"];
  if (doc.contains("extensions") && doc["extensions"].is_object()) {
    asset.root_extensions = doc["extensions"];
    asset.root_extensions.erase("KHR_lights_punctual");
  }
  if (doc.contains("extensionsUsed") && doc["extensionsUsed"].is_array())
    for (const auto& e : doc["extensionsUsed"])
      if (e.is_string() && !dropped_on_import(e.get<std::string>())) asset.extensions_used.push_back(e.get<std::string>());
  if (doc.contains("extensionsRequired") && doc["extensionsRequired"].is_array())
    for (const auto& e : doc["extensionsRequired"])
      if (e.is_string() && !dropped_on_import(e.get<std::string>())) asset.extensions_required.push_back(e.get<std::string>());
  for (size_t i = 0; i < model.images.size(); ++i) {
    const auto& im = model.images[i];
    Image out;
    out.name = im.name;
    out.uri = im.uri.rfind("data:", 0) == 0 ? "" : im.uri;
    out.bytes.assign(im.image.begin(), im.image.end());
    out.mime_type = sniff_image_mime(out.bytes, im.mimeType);
    if (out.bytes.empty())
      return not_found("image " + std::to_string(i) + (im.uri.empty() || im.uri.rfind("data:", 0) == 0 ? std::string() : " (" + im.uri + ")") + " is missing or empty");
    asset.images.push_back(std::move(out));
  }

  // ---- 4. walk the default scene ----
  struct Instance {
    int node;
    int mesh;
    Mat4 world;
  };
  std::vector<Instance> instances;
  std::vector<int> roots;
  if (!model.scenes.empty()) {
    int s = model.defaultScene >= 0 && size_t(model.defaultScene) < model.scenes.size() ? model.defaultScene : 0;
    roots = model.scenes[s].nodes;
  } else {
    std::vector<char> is_child(model.nodes.size(), 0);
    for (const auto& n : model.nodes)
      for (int c : n.children)
        if (c >= 0 && size_t(c) < model.nodes.size()) is_child[c] = 1;
    for (size_t i = 0; i < model.nodes.size(); ++i)
      if (!is_child[i]) roots.push_back(int(i));
    if (model.nodes.empty())
      for (size_t m = 0; m < model.meshes.size(); ++m) instances.push_back({-1, int(m), Mat4{}});
  }
  {
    std::vector<std::pair<int, Mat4>> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, Mat4{}});
    size_t visits = 0;
    while (!stack.empty()) {
      auto [ni, parent] = stack.back();
      stack.pop_back();
      if (ni < 0 || size_t(ni) >= model.nodes.size()) return corrupt("scene names node " + std::to_string(ni) + ", which does not exist");
      if (++visits > model.nodes.size() * 4 + 16) return corrupt("the node hierarchy has a cycle");
      const auto& node = model.nodes[ni];
      Mat4 world = mul(parent, node_matrix(node));
      if (node.mesh >= 0) {
        if (size_t(node.mesh) >= model.meshes.size()) return corrupt("node " + std::to_string(ni) + " names a missing mesh");
        instances.push_back({ni, node.mesh, world});
      }
      for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) stack.push_back({*it, world});
    }
  }

  // ---- 5. primitives ----
  std::vector<PrimitiveData> prims;
  size_t skipped_lines = 0;
  uint64_t budget = 0;
  for (const Instance& inst : instances) {
    const auto& mesh = model.meshes[inst.mesh];
    for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const auto& prim = mesh.primitives[pi];
      std::string where = "mesh " + std::to_string(inst.mesh) + " primitive " + std::to_string(pi);
      int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
      if (mode <= 3) {
        ++skipped_lines;
        continue;
      }
      if (mode > 6) return corrupt(where + ": unknown primitive mode " + std::to_string(mode));
      PrimitiveData pd;
      if (prim.material >= 0) {
        if (size_t(prim.material) >= asset.materials.size()) return corrupt(where + " names a missing material");
        pd.material = uint32_t(prim.material);
      }
      std::vector<double> pos, nrm, col;
      std::vector<std::vector<double>> uvs;
      int col_comps = 4, comps = 0;
      const json& jprim = doc["meshes"][size_t(inst.mesh)]["primitives"][pi];
      bool draco = jprim.contains("extensions") && jprim["extensions"].is_object() &&
                   jprim["extensions"].contains("KHR_draco_mesh_compression");
      if (draco) {
        VENEER_RETURN_IF_ERROR(decode_draco(model, jprim["extensions"]["KHR_draco_mesh_compression"],
                                            options.max_bytes, where, &pd, &pos, &nrm, &uvs, &col, &col_comps));
      } else {
        auto attr = [&](const std::string& name) -> int {
          auto it = prim.attributes.find(name);
          return it == prim.attributes.end() ? -1 : it->second;
        };
        if (attr("POSITION") < 0) return corrupt(where + " has no POSITION");
        VENEER_RETURN_IF_ERROR(read_accessor(model, attr("POSITION"), {3}, options.max_bytes, &pos, &comps, where + " POSITION"));
        if (attr("NORMAL") >= 0)
          VENEER_RETURN_IF_ERROR(read_accessor(model, attr("NORMAL"), {3}, options.max_bytes, &nrm, &comps, where + " NORMAL"));
        for (int s = 0; s < kMaxUvSets; ++s) {
          int a = attr("TEXCOORD_" + std::to_string(s));
          if (a < 0) break;
          uvs.emplace_back();
          VENEER_RETURN_IF_ERROR(read_accessor(model, a, {2}, options.max_bytes, &uvs.back(), &comps, where + " TEXCOORD_" + std::to_string(s)));
        }
        if (attr("COLOR_0") >= 0)
          VENEER_RETURN_IF_ERROR(read_accessor(model, attr("COLOR_0"), {3, 4}, options.max_bytes, &col, &col_comps, where + " COLOR_0"));
        size_t n = pos.size() / 3;
        if (prim.indices >= 0) {
          std::vector<uint32_t> idx;
          VENEER_RETURN_IF_ERROR(read_indices(model, prim.indices, options.max_bytes, &idx));
          pd.indices = std::move(idx);
        } else {
          pd.indices.resize(n);
          for (size_t i = 0; i < n; ++i) pd.indices[i] = uint32_t(i);
        }
      }
      size_t n = pos.size() / 3;
      budget += n * 64 + pd.indices.size() * 4;
      if (budget > options.max_bytes) return too_large("the meshes add up to more than the size limit");
      if (!nrm.empty() && nrm.size() != n * 3) return corrupt(where + ": NORMAL count differs from POSITION count");
      for (auto& u : uvs)
        if (u.size() != n * 2) return corrupt(where + ": TEXCOORD count differs from POSITION count");
      if (!col.empty() && col.size() != n * size_t(col_comps)) return corrupt(where + ": COLOR_0 count differs from POSITION count");
      if (!finite_all(pos)) return invalid_input(where + ": a POSITION is NaN or infinite");
      if (!finite_all(nrm)) return invalid_input(where + ": a NORMAL is NaN or infinite");
      for (auto& u : uvs)
        if (!finite_all(u)) return invalid_input(where + ": a TEXCOORD is NaN or infinite");
      if (!finite_all(col)) return invalid_input(where + ": a COLOR_0 is NaN or infinite");
      for (uint32_t i : pd.indices)
        if (i >= n) return corrupt(where + ": index " + std::to_string(i) + " out of range (" + std::to_string(n) + " vertices)");

      // strips and fans to lists
      if (mode == TINYGLTF_MODE_TRIANGLE_STRIP || mode == TINYGLTF_MODE_TRIANGLE_FAN) {
        std::vector<uint32_t> list;
        const auto& s = pd.indices;
        for (size_t i = 2; i < s.size(); ++i) {
          if (mode == TINYGLTF_MODE_TRIANGLE_FAN) list.insert(list.end(), {s[0], s[i - 1], s[i]});
          else if (i % 2 == 0) list.insert(list.end(), {s[i - 2], s[i - 1], s[i]});
          else list.insert(list.end(), {s[i - 1], s[i - 2], s[i]});
        }
        pd.indices = std::move(list);
      } else if (pd.indices.size() % 3) {
        return corrupt(where + ": triangle index count is not a multiple of 3");
      }

      // transform
      const Mat4& M = inst.world;
      bool identity = M.is_identity();
      double nm[9];
      double det = normal_matrix(M, nm);
      if (!identity && det == 0) return invalid_input(where + ": its node transform is singular");
      if (det < 0)
        for (size_t i = 0; i + 2 < pd.indices.size(); i += 3) std::swap(pd.indices[i + 1], pd.indices[i + 2]);
      pd.positions.resize(n);
      for (size_t i = 0; i < n; ++i) {
        const double* p = &pos[i * 3];
        if (identity) {
          pd.positions[i] = {float(p[0]), float(p[1]), float(p[2])};
        } else {
          for (int r = 0; r < 3; ++r)
            pd.positions[i][r] = float(M.m[r] * p[0] + M.m[4 + r] * p[1] + M.m[8 + r] * p[2] + M.m[12 + r]);
        }
      }
      if (!nrm.empty()) {
        pd.normals.resize(n);
        for (size_t i = 0; i < n; ++i) {
          const double* v = &nrm[i * 3];
          if (identity) {
            pd.normals[i] = {float(v[0]), float(v[1]), float(v[2])};
            continue;
          }
          double t[3];
          for (int r = 0; r < 3; ++r) t[r] = nm[r] * v[0] + nm[3 + r] * v[1] + nm[6 + r] * v[2];
          double len = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
          if (len > 0)
            for (double& x : t) x /= len;
          pd.normals[i] = {float(t[0]), float(t[1]), float(t[2])};
        }
      }
      for (auto& u : uvs) {
        pd.uv.emplace_back(n);
        for (size_t i = 0; i < n; ++i) pd.uv.back()[i] = {float(u[i * 2]), float(u[i * 2 + 1])};
      }
      if (!col.empty()) {
        pd.colors.resize(n);
        for (size_t i = 0; i < n; ++i)
          for (int c = 0; c < 4; ++c) pd.colors[i][c] = c < col_comps ? float(col[i * col_comps + c]) : 1.0f;
      }
      Part part;
      part.name = inst.node >= 0 && !model.nodes[inst.node].name.empty() ? model.nodes[inst.node].name : mesh.name;
      part.node = inst.node;
      part.mesh = inst.mesh;
      part.primitive = int(pi);
      if (jprim.contains("extensions") && jprim["extensions"].is_object()) {
        json ext = jprim["extensions"];
        ext.erase("KHR_draco_mesh_compression");
        if (!ext.empty()) part.extensions = ext;
      }
      asset.parts.push_back(part);
      prims.push_back(std::move(pd));
    }
  }
  if (skipped_lines) asset.warnings.push_back("skipped " + std::to_string(skipped_lines) + " point or line primitive(s)");

  // ---- 6. one mesh ----
  std::vector<SourcePrimitive> sources;
  for (auto& pd : prims) {
    SourcePrimitive sp;
    sp.positions = std::move(pd.positions);
    sp.normals = std::move(pd.normals);
    sp.uv = std::move(pd.uv);
    sp.colors = std::move(pd.colors);
    sp.indices = std::move(pd.indices);
    sp.material = pd.material;
    sources.push_back(std::move(sp));
  }
  VENEER_RETURN_IF_ERROR(assemble_mesh(sources, options, &asset));
  return asset;
}

}  // namespace veneer::core
