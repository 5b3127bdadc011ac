// libFuzzer target: what a build and `veneer simplify` do to an upload the importer accepted.
// The bytes describe a small OBJ (positions on a coarse grid, so that vertices coincide; UVs and
// normals from a short list, so that seams come and go; faces naming any of them, with material
// switches) or glTF (one to three primitives, with a second UV set and vertex colours), which
// goes through the importer as an upload does (welding, non-manifold edges split apart,
// degenerate faces dropped), then:
//   - core::build_progressive (default mode at either placement, or paper mode; a base size from
//     the bytes; at the endpoint placement no split of the fine part may move its vertex), proto::encode,
//     and the decoders on what encode wrote: refined to the end they must hold exactly core's
//     quantized full mesh (a record that does not decode would be refused by a build, so this
//     also finds records the server could not serve);
//   - core::decimate to a target, core::fit_positions and core::refit_normals, as `veneer
//     simplify` runs them.
// Every step may refuse its input with a Status; a crash, a hang, an unbounded allocation or a
// decoded mesh that differs from core's is a finding.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/decimate.h"
#include "core/io/import.h"
#include "core/progressive.h"
#include "core/refine.h"
#include "core/surface_refit.h"
#include "proto/proto.h"

namespace {

struct Bytes {
  const uint8_t* p;
  size_t n;
  uint8_t next() {
    if (n == 0) return 0;
    --n;
    return *p++;
  }
};

std::string make_obj(Bytes& in, bool* paper, size_t* base_faces, double* ratio, bool* endpoint) {
  const uint8_t flags = in.next();
  *paper = flags & 1;
  const bool normals = flags & 2;
  *ratio = 0.05 + 0.9 * double(in.next()) / 255.0;
  const size_t np = 3 + in.next() % 90, nt = 1 + in.next() % 24, nn = 1 + in.next() % 8;
  const uint8_t base = in.next();
  *base_faces = base % 64;
  *endpoint = base & 64;  // default mode: DecimateOptions::Placement::kEndpoint
  std::string obj;
  char line[96];
  for (size_t i = 0; i < np; ++i) {
    const uint8_t a = in.next(), b = in.next(), c = in.next();
    // a 16-step grid, with a small offset from the high bits so that near-coincident points occur
    std::snprintf(line, sizeof line, "v %g %g %g\n", (a & 15) + (a >> 4) * 1e-4, (b & 15) + (b >> 4) * 1e-4,
                  (c & 15) + (c >> 4) * 1e-4);
    obj += line;
  }
  for (size_t i = 0; i < nt; ++i) {
    const uint8_t a = in.next();
    std::snprintf(line, sizeof line, "vt %g %g\n", (a & 15) / 15.0, (a >> 4) / 15.0);
    obj += line;
  }
  if (normals)
    for (size_t i = 0; i < nn; ++i) {
      const uint8_t a = in.next(), b = in.next();
      std::snprintf(line, sizeof line, "vn %g %g %g\n", (a & 15) / 7.5 - 1, (a >> 4) / 7.5 - 1, (b & 15) / 7.5 - 1);
      obj += line;
    }
  size_t faces = 0;
  while (in.n >= 7 && faces < 600) {
    const uint8_t op = in.next();
    if (op < 8) {  // a material switch
      std::snprintf(line, sizeof line, "usemtl m%d\n", op % 3);
      obj += line;
      continue;
    }
    obj += "f";
    for (int k = 0; k < 3; ++k) {
      const uint8_t v = in.next();
      const uint8_t u = in.next();
      const size_t pi = 1 + v % np, ti = 1 + u % nt, ni = 1 + (u >> 5) % nn;
      if (normals) std::snprintf(line, sizeof line, " %zu/%zu/%zu", pi, ti, ni);
      else std::snprintf(line, sizeof line, " %zu/%zu", pi, ti);
      obj += line;
    }
    obj += "\n";
    ++faces;
  }
  return obj;
}

std::string base64(const std::vector<uint8_t>& b) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < b.size(); i += 3) {
    const uint32_t v = uint32_t(b[i]) << 16 | (i + 1 < b.size() ? uint32_t(b[i + 1]) << 8 : 0) |
                       (i + 2 < b.size() ? uint32_t(b[i + 2]) : 0);
    out += k[v >> 18 & 63];
    out += k[v >> 12 & 63];
    out += i + 1 < b.size() ? k[v >> 6 & 63] : '=';
    out += i + 2 < b.size() ? k[v & 63] : '=';
  }
  return out;
}

// The same kind of mesh as a glTF of one to three primitives (a material each), with what an OBJ
// cannot carry: a second UV set and vertex colours, besides normals.
std::string make_gltf(Bytes& in, bool* paper, size_t* base_faces, double* ratio, bool* endpoint) {
  const uint8_t flags = in.next();
  *paper = flags & 1;
  const bool normals = flags & 2, uv1 = flags & 8, colors = flags & 16;
  const int primitives = 1 + (flags >> 5) % 3;
  *ratio = 0.05 + 0.9 * double(in.next()) / 255.0;
  const uint8_t base = in.next();
  *base_faces = base % 64;
  *endpoint = base & 64;  // default mode: DecimateOptions::Placement::kEndpoint
  std::vector<uint8_t> buf;
  auto put = [&](const void* p, size_t n) {
    while (buf.size() % 4) buf.push_back(0);
    const size_t at = buf.size();
    buf.insert(buf.end(), static_cast<const uint8_t*>(p), static_cast<const uint8_t*>(p) + n);
    return at;
  };
  std::string views, accessors, prims;
  int view = 0;
  auto add = [&](const void* p, size_t bytes, size_t count, int component, const char* type, const std::string& extra) {
    const size_t at = put(p, bytes);
    if (view) views += ",", accessors += ",";
    views += "{\"buffer\":0,\"byteOffset\":" + std::to_string(at) + ",\"byteLength\":" + std::to_string(bytes) + "}";
    accessors += "{\"bufferView\":" + std::to_string(view) + ",\"componentType\":" + std::to_string(component) +
                 ",\"count\":" + std::to_string(count) + ",\"type\":\"" + type + "\"" + extra + "}";
    return view++;
  };
  for (int prim = 0; prim < primitives; ++prim) {
    const size_t nv = 3 + in.next() % 40;
    std::vector<float> pos, uv0, uv1v, col, nrm;
    float lo[3] = {1e9f, 1e9f, 1e9f}, hi[3] = {-1e9f, -1e9f, -1e9f};
    for (size_t i = 0; i < nv; ++i) {
      for (int k = 0; k < 3; ++k) {
        const uint8_t a = in.next();
        const float x = float((a & 15) + (a >> 4) * 1e-4);
        pos.push_back(x);
        lo[k] = std::min(lo[k], x), hi[k] = std::max(hi[k], x);
      }
      const uint8_t t = in.next();
      uv0.push_back((t & 15) / 15.0f), uv0.push_back((t >> 4) / 15.0f);
      if (uv1) {
        const uint8_t u = in.next();
        uv1v.push_back((u & 15) / 7.0f - 1), uv1v.push_back((u >> 4) / 7.0f - 1);
      }
      if (colors) {
        const uint8_t c = in.next();
        for (int k = 0; k < 4; ++k) col.push_back(float((c >> (2 * k)) & 3) / 3.0f);
      }
      if (normals) {
        const uint8_t a = in.next(), b = in.next();
        float n[3] = {(a & 15) / 7.5f - 1, (a >> 4) / 7.5f - 1, (b & 15) / 7.5f - 1};
        const float l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (float& c : n) c = l > 0 ? c / l : 0;
        if (!(l > 0)) n[2] = 1;
        nrm.insert(nrm.end(), n, n + 3);
      }
    }
    std::vector<uint16_t> idx;
    const size_t tris = 1 + in.next() % 120;
    for (size_t t = 0; t < tris && in.n >= 3; ++t)
      for (int k = 0; k < 3; ++k) idx.push_back(uint16_t(in.next() % nv));
    if (idx.empty()) break;
    char mm[160];
    std::snprintf(mm, sizeof mm, ",\"min\":[%.9g,%.9g,%.9g],\"max\":[%.9g,%.9g,%.9g]", lo[0], lo[1], lo[2], hi[0],
                  hi[1], hi[2]);
    std::string attrs = "\"POSITION\":" + std::to_string(add(pos.data(), pos.size() * 4, nv, 5126, "VEC3", mm));
    attrs += ",\"TEXCOORD_0\":" + std::to_string(add(uv0.data(), uv0.size() * 4, nv, 5126, "VEC2", ""));
    if (uv1) attrs += ",\"TEXCOORD_1\":" + std::to_string(add(uv1v.data(), uv1v.size() * 4, nv, 5126, "VEC2", ""));
    if (colors) attrs += ",\"COLOR_0\":" + std::to_string(add(col.data(), col.size() * 4, nv, 5126, "VEC4", ""));
    if (normals) attrs += ",\"NORMAL\":" + std::to_string(add(nrm.data(), nrm.size() * 4, nv, 5126, "VEC3", ""));
    const int ind = add(idx.data(), idx.size() * 2, idx.size(), 5123, "SCALAR", "");
    if (prim) prims += ",";
    prims += "{\"attributes\":{" + attrs + "},\"indices\":" + std::to_string(ind) + ",\"material\":" +
             std::to_string(prim) + "}";
  }
  if (prims.empty()) return {};
  return "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
         "\"materials\":[{\"name\":\"a\"},{\"name\":\"b\"},{\"name\":\"c\"}],"
         "\"meshes\":[{\"primitives\":[" + prims + "]}],\"buffers\":[{\"byteLength\":" + std::to_string(buf.size()) +
         ",\"uri\":\"data:application/octet-stream;base64," + base64(buf) + "\"}],\"bufferViews\":[" + views +
         "],\"accessors\":[" + accessors + "]}";
}

void check_progressive(const veneer::core::Asset& a, bool paper, size_t base_faces, bool endpoint) {
  namespace core = veneer::core;
  namespace proto = veneer::proto;
  core::ProgressiveOptions po;
  po.base_faces = base_faces;
  po.decimate.paper = paper;
  if (endpoint) po.decimate.placement = core::DecimateOptions::Placement::kEndpoint;
  if (base_faces % 2) po.decimate.endpoint_down_to = 0;  // every collapse, or down to a quarter of the faces
  auto pm = core::build_progressive(a, po);
  if (!pm.is_ok()) return;
  if (pm->faces_at(pm->splits.size()) != a.mesh.triangle_count()) __builtin_trap();  // the full level is the input
  if (endpoint && !paper) {  // every split of the fine part leaves its vertex where it was
    const size_t floor = size_t(po.decimate.endpoint_down_to * double(a.mesh.triangle_count()));
    std::vector<core::Vec3> at = pm->base.mesh.positions;
    for (size_t i = 0; i < pm->splits.size(); ++i) {
      const core::VertexSplit& s = pm->splits[i];
      if (s.vertex >= at.size()) __builtin_trap();
      if (pm->faces_at(i + 1) > floor && at[s.vertex] != s.vertex_position) __builtin_trap();
      at[s.vertex] = s.vertex_position;
      at.push_back(s.new_position);
    }
  }
  proto::EncodeOptions eo;
  eo.batch_bytes = 512;  // several batches, and cuts inside runs
  auto enc = proto::encode(*pm, eo);
  if (!enc.is_ok()) return;
  auto st = proto::decode_base(enc->base.data(), enc->base.size());
  if (!st.is_ok()) __builtin_trap();  // encode() wrote a base its own decoder refuses
  for (const auto& b : enc->batches)
    if (!proto::decode_batch(b.data(), b.size(), *st).is_ok()) __builtin_trap();
  const core::ProgressiveMesh& q = enc->quantized;
  if (st->pm.splits.size() != q.splits.size()) __builtin_trap();
  core::RenderMesh client = core::render_base(st->pm), reference = core::render_base(q);
  if (!core::refine(client, st->pm, st->pm.splits.size()).is_ok()) __builtin_trap();
  if (!core::refine(reference, q, q.splits.size()).is_ok()) __builtin_trap();
  if (client.indices != reference.indices || client.vertices.size() != reference.vertices.size() ||
      std::memcmp(client.vertices.data(), reference.vertices.data(), client.vertices.size() * sizeof(float)) != 0 ||
      client.triangle_material != reference.triangle_material || client.triangle_part != reference.triangle_part)
    __builtin_trap();
}

void check_simplify(const veneer::core::Asset& a, bool paper, double ratio) {
  namespace core = veneer::core;
  core::DecimateOptions o;
  o.paper = paper;
  o.target_faces = size_t(double(a.mesh.triangle_count()) * ratio);
  auto r = core::decimate(a, o);
  if (!r.is_ok()) return;
  if (r->faces_out > a.mesh.triangle_count() || r->asset.mesh.triangle_count() != r->faces_out) __builtin_trap();
  if (paper) return;  // `veneer simplify` fits the default mode's results only
  core::Mesh m = r->asset.mesh;
  if (!core::fit_positions(m, a.mesh).is_ok()) return;
  if (m.triangles != r->asset.mesh.triangles) __builtin_trap();  // the fit moves positions only
  (void)core::refit_normals(m, a.mesh);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Bytes in{data, size};
  bool paper = false, endpoint = false;
  size_t base_faces = 0;
  double ratio = 0.5;
  // the first byte's bit 2 picks the file type; the rest of it is the generator's flags
  const bool gltf = size > 0 && (data[0] & 4);
  const std::string text = gltf ? make_gltf(in, &paper, &base_faces, &ratio, &endpoint)
                                : make_obj(in, &paper, &base_faces, &ratio, &endpoint);
  veneer::core::ImportOptions io;
  io.allow_external_files = false;  // a data: URI is not external
  auto a = veneer::core::import_memory(std::vector<uint8_t>(text.begin(), text.end()),
                                       gltf ? veneer::core::FileFormat::kGltf : veneer::core::FileFormat::kObj, io);
  if (!a.is_ok() || a->mesh.triangle_count() == 0) return 0;
  check_progressive(*a, paper, base_faces, endpoint);
  check_simplify(*a, paper, ratio);
  return 0;
}
