// openmesh_peer: OpenMesh's stock Decimater + ModQuadric as a peer for the comparison bench
// (tests/bench/peer_bench.sh). Not a test and not part of Veneer: it only reads and writes
// through Veneer's importer/exporter so the peers see the same input and are scored the same.
//
//   openmesh_peer IN OUT.glb --ratio R [--split-seams] [--texture IMAGE]
//
// Pipeline: import_file(IN) -> OpenMesh TriMesh -> DecimaterT + ModQuadricT (no error bound, so
// it is the priority module) -> decimate_to_faces(0, round(R * faces)) -> Asset -> export_file.
// Prints one JSON object (faces in / target / out, locked vertices, timings) on stdout.
//
// How UVs, normals and materials are carried (OpenMesh's collapse() does not keep halfedge
// texcoords right, see shared/docs/DEPS.md, so they are not stored on halfedges at all):
//   Every face keeps its three corners as (OpenMesh vertex, Veneer wedge) pairs in a face
//   property, plus its (part, material) group. A wedge is Veneer's attribute bundle (all UV sets,
//   normal, colour), so nothing is interpolated or resampled: ModQuadric does halfedge collapses
//   (v0 moves onto v1, no new positions), and the output reuses the input's wedges.
//   A small bookkeeping module (ModWedgeT, binary, never vetoes anything except the rare "slit"
//   case below) rewrites the corners of the faces around v0 to (v1, wedge of v1 in the deleted
//   face fl) after each collapse.
//
// Two ways to set up the mesh (the bench runs both):
//   default ("openmesh"): one OpenMesh vertex per welded position. A vertex whose faces use more
//     than one wedge, or more than one (part, material), is a seam vertex and is *locked* with
//     OpenMesh's own status().set_locked(), so it is never the removed vertex v0 (it may still be
//     the kept v1). With the corner bookkeeping this is exact: a non-seam v0 has one wedge, and
//     all its surviving faces lie in one UV chart, where v1 has one wedge. Seams, material
//     borders and UV-chart shapes stay as they were; the price is that the seam vertices can
//     never go, so on seam-heavy models the decimater stops above the target (the table shows
//     the faces it reached). Collapses *along* seams need per-chart bookkeeping that the stock
//     modules do not have.
//   --split-seams ("openmesh-split"): one OpenMesh vertex per (wedge, part, material), i.e. the
//     mesh as a GPU sees it. Seams and material borders become mesh borders, nothing is locked,
//     and the stock boundary rules apply (a border vertex only collapses along the border). It
//     reaches the target, but the two sides of a seam are decimated independently and cracks
//     can open along seams.
// Faces that OpenMesh refuses to add (complex edge or vertex) get their own copies of their
// vertices, as OpenMesh's own readers do.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/config.h>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModBaseT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include "core/io/export.h"
#include "core/io/import.h"

namespace {

struct Traits : OpenMesh::DefaultTraits {
  VertexAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;

struct Corners {
  std::array<int, 3> vertex{{-1, -1, -1}};  // OpenMesh vertex index (stable: no garbage collection)
  std::array<uint32_t, 3> wedge{{0, 0, 0}};  // Veneer wedge index
  uint32_t group = 0;                        // index into the (part, material) table

  int find(int v) const {
    for (int k = 0; k < 3; ++k)
      if (vertex[k] == v) return k;
    return -1;
  }
};

// Binary module: keeps the per-face corners right across collapses.
template <class MeshT>
class ModWedgeT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModWedgeT, MeshT, Wedge);

  ModWedgeT(MeshT& mesh) : Base(mesh, true), mesh_(mesh) {}

  void set_corners(OpenMesh::FPropHandleT<Corners> h) { corners_ = h; }

  // The wedge v1 gets in the faces around v0: its wedge in fl (or fr on a border). Vetoes the
  // collapse when fl and fr disagree (a UV "slit" ending at v0), where no single wedge is right.
  bool replacement(const CollapseInfo& ci, uint32_t* wedge) const {
    bool have = false;
    for (auto f : {ci.fl, ci.fr}) {
      if (!f.is_valid()) continue;
      const Corners& c = mesh_.property(corners_, f);
      int k = c.find(ci.v1.idx());
      if (k < 0) return false;
      if (have && c.wedge[k] != *wedge) return false;
      *wedge = c.wedge[k];
      have = true;
    }
    return have;
  }

  float collapse_priority(const CollapseInfo& ci) override {
    uint32_t w = 0;
    return replacement(ci, &w) ? float(Base::LEGAL_COLLAPSE) : float(Base::ILLEGAL_COLLAPSE);
  }

  void preprocess_collapse(const CollapseInfo& ci) override {
    pending_.clear();
    replacement(ci, &pending_wedge_);
    for (auto f : mesh_.vf_range(ci.v0))
      if (f != ci.fl && f != ci.fr) pending_.push_back(f);
  }

  void postprocess_collapse(const CollapseInfo& ci) override {
    for (auto f : pending_) {
      Corners& c = mesh_.property(corners_, f);
      int k = c.find(ci.v0.idx());
      if (k < 0) continue;
      c.vertex[k] = ci.v1.idx();
      c.wedge[k] = pending_wedge_;
    }
    pending_.clear();
  }

 private:
  MeshT& mesh_;
  OpenMesh::FPropHandleT<Corners> corners_;
  std::vector<OpenMesh::FaceHandle> pending_;
  uint32_t pending_wedge_ = 0;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int usage(FILE* f) {
  std::fprintf(f,
               "usage: openmesh_peer IN OUT.glb --ratio R [--split-seams] [--texture IMAGE]\n"
               "       openmesh_peer --version\n"
               "  OpenMesh DecimaterT + ModQuadricT to round(R * faces) faces; see the file header\n");
  return f == stdout ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace veneer;
  std::vector<std::string> pos;
  double ratio = -1;
  bool split = false;
  std::string texture;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") return usage(stdout);
    if (a == "--version") {
      std::printf("OpenMesh %d.%d.%d (OM_VERSION 0x%x)\n", OM_GET_VER, OM_GET_MAJ, OM_GET_MIN, OM_VERSION);
      return 0;
    }
    if (a == "--split-seams") {
      split = true;
    } else if ((a == "--ratio" || a == "--texture") && i + 1 < argc) {
      if (a == "--ratio")
        ratio = std::atof(argv[++i]);
      else
        texture = argv[++i];
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "openmesh_peer: unknown option %s\n", a.c_str());
      return 2;
    } else {
      pos.push_back(a);
    }
  }
  if (pos.size() != 2 || !(ratio > 0 && ratio <= 1)) return usage(stderr);

  auto t_all = std::chrono::steady_clock::now();
  core::ImportOptions io;
  io.obj_texture = texture;
  auto imported = core::import_file(pos[0], io);
  if (!imported.is_ok()) {
    std::fprintf(stderr, "openmesh_peer: %s\n", imported.status().message().c_str());
    return 1;
  }
  core::Asset asset = std::move(imported).value();
  core::Mesh& m = asset.mesh;
  const size_t faces_in = m.triangle_count();

  // (part, material) groups.
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> group_index;
  std::vector<std::pair<uint32_t, uint32_t>> groups;
  std::vector<uint32_t> tri_group(faces_in);
  for (size_t t = 0; t < faces_in; ++t) {
    auto key = std::make_pair(m.triangle_part[t], m.triangle_material[t]);
    auto it = group_index.find(key);
    if (it == group_index.end()) {
      it = group_index.emplace(key, uint32_t(groups.size())).first;
      groups.push_back(key);
    }
    tri_group[t] = it->second;
  }

  auto t_build = std::chrono::steady_clock::now();
  OMesh om;
  om.request_vertex_status();
  om.request_edge_status();
  om.request_face_status();
  OpenMesh::FPropHandleT<Corners> corners;
  om.add_property(corners, "veneer:corners");

  std::vector<int> vertex_of_key;                       // welded mode: position -> vertex
  std::map<std::tuple<uint32_t, uint32_t>, int> split_key;  // split mode: (wedge, group) -> vertex
  if (!split) vertex_of_key.assign(m.position_count(), -1);
  auto make_vertex = [&](uint32_t p) {
    const core::Vec3& x = m.positions[p];
    return om.add_vertex(OMesh::Point(x[0], x[1], x[2]));
  };
  size_t duplicated_faces = 0;
  for (size_t t = 0; t < faces_in; ++t) {
    std::array<OpenMesh::VertexHandle, 3> vh;
    for (int k = 0; k < 3; ++k) {
      uint32_t w = m.triangles[t][k];
      uint32_t p = m.wedge_position[w];
      if (!split) {
        if (vertex_of_key[p] < 0) vertex_of_key[p] = make_vertex(p).idx();
        vh[k] = OpenMesh::VertexHandle(vertex_of_key[p]);
      } else {
        auto key = std::make_tuple(w, tri_group[t]);
        auto it = split_key.find(key);
        if (it == split_key.end()) it = split_key.emplace(key, make_vertex(p).idx()).first;
        vh[k] = OpenMesh::VertexHandle(it->second);
      }
    }
    OpenMesh::FaceHandle f = om.add_face(vh[0], vh[1], vh[2]);
    if (!f.is_valid()) {  // complex edge/vertex: give the face its own vertices
      ++duplicated_faces;
      for (int k = 0; k < 3; ++k) vh[k] = make_vertex(m.wedge_position[m.triangles[t][k]]);
      f = om.add_face(vh[0], vh[1], vh[2]);
      if (!f.is_valid()) {
        std::fprintf(stderr, "openmesh_peer: OpenMesh refused triangle %zu\n", t);
        return 1;
      }
    }
    Corners c;
    for (int k = 0; k < 3; ++k) {
      c.vertex[k] = vh[k].idx();
      c.wedge[k] = m.triangles[t][k];
    }
    c.group = tri_group[t];
    om.property(corners, f) = c;
  }

  // Seam vertices (welded mode): more than one (wedge, group) among the vertex's corners.
  size_t locked = 0;
  if (!split) {
    std::vector<std::pair<uint32_t, uint32_t>> first(om.n_vertices(), {0xffffffffu, 0});
    std::vector<bool> seam(om.n_vertices(), false);
    for (auto f : om.faces()) {
      const Corners& c = om.property(corners, f);
      for (int k = 0; k < 3; ++k) {
        auto key = std::make_pair(c.wedge[k], c.group);
        auto& fst = first[c.vertex[k]];
        if (fst.first == 0xffffffffu)
          fst = key;
        else if (fst != key)
          seam[c.vertex[k]] = true;
      }
    }
    for (auto v : om.vertices())
      if (seam[v.idx()]) {
        om.status(v).set_locked(true);
        ++locked;
      }
  }
  double build_s = seconds_since(t_build);

  const size_t target = std::max<size_t>(1, size_t(std::lround(ratio * double(faces_in))));
  auto t_dec = std::chrono::steady_clock::now();
  size_t collapses = 0;
  {
    OpenMesh::Decimater::DecimaterT<OMesh> dec(om);
    OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
    ModWedgeT<OMesh>::Handle wedge;
    dec.add(quadric);
    dec.add(wedge);
    dec.module(quadric).unset_max_err();
    dec.module(wedge).set_corners(corners);
    if (!dec.initialize()) {
      std::fprintf(stderr, "openmesh_peer: Decimater::initialize() failed\n");
      return 1;
    }
    collapses = dec.decimate_to_faces(0, target);
  }
  double decimate_s = seconds_since(t_dec);

  // Back to an Asset: same positions and wedges, the surviving faces' corners.
  std::vector<core::Tri> tris;
  std::vector<uint32_t> tmat, tpart;
  size_t bad_corners = 0;
  for (auto f : om.faces()) {
    if (om.status(f).deleted()) continue;
    const Corners& c = om.property(corners, f);
    core::Tri tri{};
    int k = 0;
    for (auto v : om.fv_range(f)) {
      int j = c.find(v.idx());
      if (j < 0 || k >= 3) {
        ++bad_corners;
        break;
      }
      tri[k++] = c.wedge[j];
    }
    if (k != 3) continue;
    tris.push_back(tri);
    tpart.push_back(groups[c.group].first);
    tmat.push_back(groups[c.group].second);
  }
  if (bad_corners) {
    std::fprintf(stderr, "openmesh_peer: %zu faces lost track of their corners\n", bad_corners);
    return 1;
  }
  m.triangles = std::move(tris);
  m.triangle_material = std::move(tmat);
  m.triangle_part = std::move(tpart);

  Status st = core::export_file(asset, pos[1]);
  if (!st.is_ok()) {
    std::fprintf(stderr, "openmesh_peer: %s: %s\n", pos[1].c_str(), st.message().c_str());
    return 1;
  }
  std::printf(
      "{\"tool\":\"openmesh_peer\",\"openmesh\":\"%d.%d.%d\",\"mode\":\"%s\",\"faces_in\":%zu,\"target\":%zu,"
      "\"faces_out\":%zu,\"collapses\":%zu,\"vertices\":%zu,\"locked_vertices\":%zu,\"duplicated_faces\":%zu,"
      "\"build_s\":%.4f,\"decimate_s\":%.4f,\"total_s\":%.4f}\n",
      OM_GET_VER, OM_GET_MAJ, OM_GET_MIN, split ? "split-seams" : "welded-locked-seams", faces_in, target,
      m.triangle_count(), collapses, size_t(om.n_vertices()), locked, duplicated_faces, build_s, decimate_s,
      seconds_since(t_all));
  return 0;
}
