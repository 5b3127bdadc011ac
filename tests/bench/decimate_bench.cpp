// bench_decimate: speed and peak memory of Veneer's core::decimate next to meshoptimizer's
// meshopt_simplify and OpenMesh's DecimaterT + ModQuadricT, on the shared furniture models and
// two larger inputs made by 1-to-4 midpoint subdivision. A bench, not a test: ctest never runs it.
//
//   bench_decimate [--out FILE] [--models-dir DIR] [--ratios LIST] [--only NAMES] [--tools LIST]
//                  [--no-large] [--runs N]
//
//   --out FILE       Markdown table (default docs/bench/decimate.md in the source tree)
//   --models-dir D   the shared models (default ../shared/data/models beside the repository)
//   --ratios LIST    face ratios for the shared models (default 0.2,0.5,0.1); the subdivided
//                    inputs always use their own single ratio (0.2114 and 0.2)
//   --only NAMES     comma-separated input names to run (e.g. "SheenChair,WickerChair x16")
//   --tools LIST     comma-separated subset of veneer,meshopt,openmesh (default all; for profiling)
//   --no-large       skip the subdivided inputs
//   --runs N         runs per case (default: best of 3 below 500K triangles, 1 above)
//
// What is measured, per input and target = round(ratio * faces in):
//   veneer    core::decimate(std::move(asset), {target}) in default mode, the whole call
//             (adjacency, quadrics, queue, the compacted result; the input's own mesh is the
//             working mesh, as when `veneer simplify` hands its input over; no collapse log,
//             which only build_progressive asks for: DecimateOptions::keep_log), and once more
//             through decimate(const Asset&), which copies the mesh first, for its memory. The
//             input's image bytes are dropped before the bench (the result carries them, which
//             would swamp the per-vertex figure).
//   meshopt   meshopt_simplify (0.18) on the wedge vertex buffer: one float3 per wedge (its
//             position) and the wedge index buffer, i.e. meshopt's "welded index buffer", so
//             it sees seams as coincident vertices; target_error 1.0 (no error bound), options 0.
//             Positions only: no attribute error. Building the two buffers is not timed.
//   openmesh  TriMesh (Vec3f points, status flags) from the welded positions and triangles,
//             DecimaterT + ModQuadricT (no error bound), initialize() + decimate_to_faces(0,
//             target). Only initialize + decimate are timed; the mesh build is timed separately
//             ("build") and garbage_collection() afterwards is not timed. Positions only.
//             Faces OpenMesh refuses (complex edge/vertex) get their own vertex copies.
// Seconds: best of 3 runs for inputs below 500K triangles, 1 run above. Triangles/s = faces in /
// seconds. Memory: a global operator new/delete override counts the bytes live on the heap
// (malloc_usable_size); before each call the peak is reset to the current count and the figure
// reported is (peak - start) / positions of the input ("B/vert"). For OpenMesh it covers the
// mesh build + initialize + decimate + garbage collection (the TriMesh is its working copy, as
// Veneer's call builds its own); for meshopt the output index buffer + meshopt's scratch
// (its allocator is routed through the same counter).
#include <malloc.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdarg>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <memory>
#include <new>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include <meshoptimizer.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/config.h>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include "core/asset.h"
#include "core/decimate.h"
#include "core/io/import.h"
#include "core/surface_refit.h"

#ifndef VENEER_SOURCE_DIR
#define VENEER_SOURCE_DIR "."
#endif
#ifndef VENEER_SHARED_MODELS_DIR
#define VENEER_SHARED_MODELS_DIR "../shared/data/models"
#endif
#ifndef VENEER_CORE_LIB
#define VENEER_CORE_LIB ""
#endif
#ifndef VENEER_VERSION
#define VENEER_VERSION "?"
#endif

// ---- heap accounting ---------------------------------------------------------------------------

namespace memtrack {
std::atomic<size_t> g_current{0};
std::atomic<size_t> g_peak{0};

inline void on_alloc(void* p) {
  if (!p) return;
  size_t n = malloc_usable_size(p);
  size_t now = g_current.fetch_add(n, std::memory_order_relaxed) + n;
  size_t peak = g_peak.load(std::memory_order_relaxed);
  while (now > peak && !g_peak.compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
  }
}
inline void on_free(void* p) {
  if (p) g_current.fetch_sub(malloc_usable_size(p), std::memory_order_relaxed);
}
__attribute__((noinline)) void* alloc(size_t n) {
  void* p = std::malloc(n ? n : 1);
  on_alloc(p);
  return p;
}
__attribute__((noinline)) void* alloc_aligned(size_t n, size_t align) {
  void* p = nullptr;
  if (align < sizeof(void*)) align = sizeof(void*);
  if (posix_memalign(&p, align, n ? n : 1) != 0) return nullptr;
  on_alloc(p);
  return p;
}
// Out of line so GCC does not see free() meet operator new at inlined call sites
// (-Wmismatched-new-delete false positives).
__attribute__((noinline)) void release(void* p) {
  on_free(p);
  std::free(p);
}
// Starts a measurement: the peak becomes the current count, which is returned.
inline size_t reset() {
  size_t now = g_current.load(std::memory_order_relaxed);
  g_peak.store(now, std::memory_order_relaxed);
  return now;
}
inline size_t peak_since(size_t start) {
  size_t p = g_peak.load(std::memory_order_relaxed);
  return p > start ? p - start : 0;
}
void* MESHOPTIMIZER_ALLOC_CALLCONV meshopt_alloc(size_t n) {
  void* p = alloc(n);
  if (!p) throw std::bad_alloc();
  return p;
}
void MESHOPTIMIZER_ALLOC_CALLCONV meshopt_free(void* p) { release(p); }
}  // namespace memtrack

void* operator new(size_t n) {
  void* p = memtrack::alloc(n);
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](size_t n) {
  void* p = memtrack::alloc(n);
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new(size_t n, const std::nothrow_t&) noexcept { return memtrack::alloc(n); }
void* operator new[](size_t n, const std::nothrow_t&) noexcept { return memtrack::alloc(n); }
void* operator new(size_t n, std::align_val_t a) {
  void* p = memtrack::alloc_aligned(n, size_t(a));
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](size_t n, std::align_val_t a) {
  void* p = memtrack::alloc_aligned(n, size_t(a));
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new(size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return memtrack::alloc_aligned(n, size_t(a));
}
void* operator new[](size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return memtrack::alloc_aligned(n, size_t(a));
}
void operator delete(void* p) noexcept { memtrack::release(p); }
void operator delete[](void* p) noexcept { memtrack::release(p); }
void operator delete(void* p, size_t) noexcept { memtrack::release(p); }
void operator delete[](void* p, size_t) noexcept { memtrack::release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { memtrack::release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { memtrack::release(p); }
void operator delete(void* p, std::align_val_t) noexcept { memtrack::release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { memtrack::release(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { memtrack::release(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { memtrack::release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { memtrack::release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { memtrack::release(p); }

namespace {

using namespace veneer;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// ---- 1-to-4 midpoint subdivision in wedge space -------------------------------------------------

// Splits every triangle into four at its edge midpoints. A midpoint position is made once per
// position pair (so the two triangles on an edge share it and the mesh stays welded); a midpoint
// wedge is made once per distinct pair of endpoint wedges, with every UV set, the normal
// (renormalised) and the colour interpolated. Across a seam the two triangles name different
// wedge pairs, so the midpoint gets two wedges and the seam stays a seam. Material and part are
// inherited. Deterministic: new ids follow the triangle order.
// A round tabletop: a flat disk of n triangles around one centre vertex, planar UVs (one chart,
// the rim an open border). The centre has valence n, far above any shared model's.
core::Asset tabletop(int n) {
  core::Asset a;
  core::Mesh& m = a.mesh;
  m.uv.resize(1);
  auto add = [&](double x, double y) {
    m.positions.push_back({float(x), float(y), 0.f});
    m.wedge_position.push_back(uint32_t(m.positions.size() - 1));
    m.uv[0].push_back({float(0.5 + 0.5 * x), float(0.5 - 0.5 * y)});
  };
  add(0, 0);
  for (int i = 0; i < n; ++i) add(std::cos(2 * M_PI * i / n), std::sin(2 * M_PI * i / n));
  for (int i = 0; i < n; ++i) {
    m.triangles.push_back({0, uint32_t(1 + i), uint32_t(1 + (i + 1) % n)});
    m.triangle_material.push_back(0);
    m.triangle_part.push_back(0);
  }
  a.materials = nlohmann::json::array({{{"name", "top"}}});
  a.parts.push_back(core::Part{"tabletop", 0, 0, 0, nullptr});
  return a;
}

core::Mesh subdivide(const core::Mesh& m) {
  core::Mesh out;
  out.positions = m.positions;
  out.wedge_position = m.wedge_position;
  out.uv = m.uv;
  out.normal = m.normal;
  out.color = m.color;
  const size_t nt = m.triangle_count();
  out.triangles.reserve(4 * nt);
  out.triangle_material.reserve(4 * nt);
  out.triangle_part.reserve(4 * nt);
  std::unordered_map<uint64_t, uint32_t> pos_mid, wedge_mid;
  pos_mid.reserve(2 * nt);
  wedge_mid.reserve(2 * nt);
  auto key = [](uint32_t a, uint32_t b) {
    if (a > b) std::swap(a, b);
    return (uint64_t(a) << 32) | b;
  };
  auto mid_position = [&](uint32_t a, uint32_t b) {
    auto [it, inserted] = pos_mid.emplace(key(a, b), uint32_t(out.positions.size()));
    if (inserted) {
      const core::Vec3 &pa = m.positions[a], &pb = m.positions[b];
      out.positions.push_back({0.5f * (pa[0] + pb[0]), 0.5f * (pa[1] + pb[1]), 0.5f * (pa[2] + pb[2])});
    }
    return it->second;
  };
  auto mid_wedge = [&](uint32_t a, uint32_t b) {
    auto [it, inserted] = wedge_mid.emplace(key(a, b), uint32_t(out.wedge_position.size()));
    if (!inserted) return it->second;
    const uint32_t w = it->second;
    out.wedge_position.push_back(mid_position(m.wedge_position[a], m.wedge_position[b]));
    for (size_t s = 0; s < m.uv.size(); ++s) {
      const core::Vec2 &ua = m.uv[s][a], &ub = m.uv[s][b];
      out.uv[s].push_back({0.5f * (ua[0] + ub[0]), 0.5f * (ua[1] + ub[1])});
    }
    if (m.has_normals()) {
      const core::Vec3 &na = m.normal[a], &nb = m.normal[b];
      double x = double(na[0]) + nb[0], y = double(na[1]) + nb[1], z = double(na[2]) + nb[2];
      double l = std::sqrt(x * x + y * y + z * z);
      out.normal.push_back(l > 0 ? core::Vec3{float(x / l), float(y / l), float(z / l)} : na);
    }
    if (m.has_colors()) {
      const core::Vec4 &ca = m.color[a], &cb = m.color[b];
      out.color.push_back({0.5f * (ca[0] + cb[0]), 0.5f * (ca[1] + cb[1]), 0.5f * (ca[2] + cb[2]),
                           0.5f * (ca[3] + cb[3])});
    }
    return w;
  };
  for (size_t t = 0; t < nt; ++t) {
    const core::Tri& tri = m.triangles[t];
    uint32_t w0 = tri[0], w1 = tri[1], w2 = tri[2];
    uint32_t m01 = mid_wedge(w0, w1), m12 = mid_wedge(w1, w2), m20 = mid_wedge(w2, w0);
    const core::Tri kids[4] = {{w0, m01, m20}, {m01, w1, m12}, {m20, m12, w2}, {m01, m12, m20}};
    for (const core::Tri& k : kids) {
      out.triangles.push_back(k);
      out.triangle_material.push_back(m.triangle_material[t]);
      out.triangle_part.push_back(m.triangle_part[t]);
    }
  }
  return out;
}

// ---- the three tools ---------------------------------------------------------------------------

struct Measure {
  bool ran = false;
  bool ok = false;
  std::string error;
  size_t faces_out = 0;
  double seconds = 0;        // best of the runs
  double build_seconds = 0;  // OpenMesh mesh build (best of the runs), not in `seconds`
  size_t peak_bytes = 0;     // largest over the runs
  size_t copy_peak_bytes = 0;  // Veneer: the peak of one call that copies its input instead
  double fit_seconds = -1;      // Veneer: core::fit_positions on that call's result (what `veneer simplify` adds)
  double refit_seconds = -1;    // Veneer: then core::refit_normals (what `veneer simplify` adds)
  size_t refit_peak_bytes = 0;  // the peak of the two, the reference's index included
  std::string note;          // Veneer: stage and stop reason
};

void keep_best(Measure* m, double s, double build, size_t peak, bool first) {
  if (first || s < m->seconds) m->seconds = s;
  if (first || build < m->build_seconds) m->build_seconds = build;
  m->peak_bytes = std::max(m->peak_bytes, peak);
}

Measure run_veneer(const core::Asset& asset, size_t target, int runs) {
  Measure r;
  r.ran = true;
  for (int i = 0; i < runs; ++i) {
    core::DecimateOptions opt;
    opt.target_faces = target;
    core::Asset own = asset;  // the caller's own asset, handed over as `veneer simplify` does
    size_t start = memtrack::reset();
    auto t0 = Clock::now();
    auto res = core::decimate(std::move(own), opt);
    double s = seconds_since(t0);
    size_t peak = memtrack::peak_since(start);
    if (!res.is_ok()) {
      r.error = res.status().to_string();
      return r;
    }
    r.faces_out = res->faces_out;
    char buf[160];
    std::snprintf(buf, sizeof buf, "stage %d, %s", res->stage_reached, core::stop_reason_name(res->stop));
    r.note = buf;
    keep_best(&r, s, 0, peak, i == 0);
  }
  {  // and once through the overload that copies the input (memory only)
    core::DecimateOptions opt;
    opt.target_faces = target;
    size_t start = memtrack::reset();
    auto res = core::decimate(asset, opt);
    r.copy_peak_bytes = memtrack::peak_since(start);
    if (res.is_ok()) {  // as veneer simplify: one index of the input, the positions, then the normals
      start = memtrack::reset();
      auto t0 = Clock::now();
      const core::SurfaceReference reference(asset.mesh);
      Status st = core::fit_positions(res->asset.mesh, reference);
      r.fit_seconds = st.is_ok() ? seconds_since(t0) : -1;
      if (st.is_ok() && asset.mesh.has_normals()) {
        t0 = Clock::now();
        st = core::refit_normals(res->asset.mesh, reference);
        r.refit_seconds = st.is_ok() ? seconds_since(t0) : -1;
      }
      r.refit_peak_bytes = memtrack::peak_since(start);
    }
  }
  r.ok = true;
  return r;
}

Measure run_meshopt(const core::Mesh& mesh, size_t target, int runs) {
  Measure r;
  r.ran = true;
  // The wedge vertex buffer (position per wedge) and the wedge index buffer: not timed, not counted.
  std::vector<float> vb(3 * mesh.wedge_count());
  for (size_t w = 0; w < mesh.wedge_count(); ++w)
    std::memcpy(&vb[3 * w], mesh.positions[mesh.wedge_position[w]].data(), 3 * sizeof(float));
  std::vector<unsigned int> ib(3 * mesh.triangle_count());
  for (size_t t = 0; t < mesh.triangle_count(); ++t)
    for (int k = 0; k < 3; ++k) ib[3 * t + k] = mesh.triangles[t][k];
  for (int i = 0; i < runs; ++i) {
    size_t start = memtrack::reset();
    std::unique_ptr<unsigned int[]> dst(new unsigned int[ib.size()]);
    float result_error = 0;
    auto t0 = Clock::now();
    size_t n = meshopt_simplify(dst.get(), ib.data(), ib.size(), vb.data(), mesh.wedge_count(), 3 * sizeof(float),
                                3 * target, 1.0f, 0, &result_error);
    double s = seconds_since(t0);
    size_t peak = memtrack::peak_since(start);
    r.faces_out = n / 3;
    char buf[64];
    std::snprintf(buf, sizeof buf, "error %.3g", double(result_error));
    r.note = buf;
    keep_best(&r, s, 0, peak, i == 0);
  }
  r.ok = true;
  return r;
}

struct OMTraits : OpenMesh::DefaultTraits {
  VertexAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<OMTraits>;

Measure run_openmesh(const core::Mesh& mesh, size_t target, int runs) {
  Measure r;
  r.ran = true;
  size_t duplicated = 0;
  for (int i = 0; i < runs; ++i) {
    size_t start = memtrack::reset();
    double build_s, s;
    size_t faces_out;
    {
      auto tb = Clock::now();
      OMesh om;
      om.request_vertex_status();
      om.request_edge_status();
      om.request_face_status();
      om.reserve(mesh.position_count(), 3 * mesh.triangle_count() / 2, mesh.triangle_count());
      for (const core::Vec3& p : mesh.positions) om.add_vertex(OMesh::Point(p[0], p[1], p[2]));
      duplicated = 0;
      for (const core::Tri& t : mesh.triangles) {
        OpenMesh::VertexHandle vh[3];
        for (int k = 0; k < 3; ++k) vh[k] = OpenMesh::VertexHandle(int(mesh.wedge_position[t[k]]));
        if (!om.add_face(vh[0], vh[1], vh[2]).is_valid()) {  // complex edge/vertex: own copies
          ++duplicated;
          for (int k = 0; k < 3; ++k) {
            const core::Vec3& p = mesh.positions[mesh.wedge_position[t[k]]];
            vh[k] = om.add_vertex(OMesh::Point(p[0], p[1], p[2]));
          }
          om.add_face(vh[0], vh[1], vh[2]);
        }
      }
      build_s = seconds_since(tb);
      OpenMesh::Decimater::DecimaterT<OMesh> dec(om);
      OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
      dec.add(quadric);
      dec.module(quadric).unset_max_err();
      auto t0 = Clock::now();
      if (!dec.initialize()) {
        r.error = "Decimater::initialize() failed";
        return r;
      }
      dec.decimate_to_faces(0, target);
      s = seconds_since(t0);
      om.garbage_collection();
      faces_out = om.n_faces();
    }
    size_t peak = memtrack::peak_since(start);
    r.faces_out = faces_out;
    keep_best(&r, s, build_s, peak, i == 0);
  }
  if (duplicated) r.note = std::to_string(duplicated) + " faces given own vertices";
  r.ok = true;
  return r;
}

// ---- inputs, cases, output ---------------------------------------------------------------------

struct Input {
  std::string name;
  core::Asset asset;
  std::vector<double> ratios;
  std::string origin;  // file or "subdivided ..."
};

struct Case {
  std::string input;
  size_t faces_in = 0, positions = 0, wedges = 0, target = 0;
  double ratio = 0;
  int runs = 1;
  Measure veneer, meshopt, openmesh;
};

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

std::string rate(double faces, double s) {
  if (!(s > 0)) return "-";
  double r = faces / s;
  if (r >= 1e6) return fmt("%.2fM", r / 1e6);
  return fmt("%.0fK", r / 1e3);
}

std::string secs(double s) { return s < 0.1 ? fmt("%.4f", s) : s < 10 ? fmt("%.3f", s) : fmt("%.2f", s); }

std::string per_vertex(size_t bytes, size_t positions) {
  return positions ? fmt("%.0f", double(bytes) / double(positions)) : "-";
}

std::string ratio_text(const Case& c, bool long_form) {
  std::string out;
  if (c.veneer.ok && c.meshopt.ok && c.meshopt.seconds > 0)
    out += fmt(long_form ? "veneer/meshopt %.1fx" : "%.1fx", c.veneer.seconds / c.meshopt.seconds);
  else
    out += long_form ? "" : "-";
  if (long_form && !out.empty()) out += ", ";
  if (!long_form) out += " | ";
  if (c.veneer.ok && c.openmesh.ok && c.veneer.seconds > 0)
    out += fmt(long_form ? "openmesh/veneer %.1fx" : "%.1fx", c.openmesh.seconds / c.veneer.seconds);
  else
    out += long_form ? "" : "-";
  return out;
}

std::string line_part(const char* tool, const Measure& m, const Case& c) {
  if (!m.ran) return "";
  if (!m.ok) return fmt(" | %s failed: %s", tool, m.error.c_str());
  std::string s = fmt(" | %s %zu in %s s (%s tri/s, %s B/vert", tool, m.faces_out, secs(m.seconds).c_str(),
                      rate(double(c.faces_in), m.seconds).c_str(), per_vertex(m.peak_bytes, c.positions).c_str());
  if (m.copy_peak_bytes) s += fmt(", %s B/vert copying the input", per_vertex(m.copy_peak_bytes, c.positions).c_str());
  if (m.fit_seconds >= 0)
    s += fmt(", positions fit %s s, normals refit %s s, %s B/vert", secs(m.fit_seconds).c_str(),
             m.refit_seconds >= 0 ? secs(m.refit_seconds).c_str() : "-", per_vertex(m.refit_peak_bytes, c.positions).c_str());
  if (m.build_seconds > 0) s += fmt(", +%s s build", secs(m.build_seconds).c_str());
  if (!m.note.empty()) s += ", " + m.note;
  return s + ")";
}

std::string read_cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      auto p = line.find(':');
      if (p != std::string::npos) return line.substr(p + 2);
    }
  return "unknown";
}

std::string read_loadavg() {
  std::ifstream f("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  if (!(f >> a >> b >> c)) return "unknown";
  return fmt("%.2f %.2f %.2f", a, b, c);
}

// When the library and core/decimate.cpp were last written: decimate.cpp changes often, and a
// table is only worth what the build it measured.
std::string file_time(const char* path) {
  struct stat st;
  if (stat(path, &st) != 0) return "unknown";
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&st.st_mtime));
  return buf;
}

std::string build_info() {
  std::string lib = VENEER_CORE_LIB, src = std::string(VENEER_SOURCE_DIR) + "/core/decimate.cpp";
  struct stat a, b;
  std::string s = "libveneer_core.a written " + file_time(lib.c_str()) + ", core/decimate.cpp written " + file_time(src.c_str());
  if (stat(lib.c_str(), &a) == 0 && stat(src.c_str(), &b) == 0 && b.st_mtime > a.st_mtime)
    s += " (**newer than the library: the table measures an older decimate.cpp**)";
  return s;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep))
    if (!item.empty()) out.push_back(item);
  return out;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

// with_extra: OpenMesh's build seconds, or Veneer's copying call's B/vert
std::string md_cell(const Measure& m, const Case& c, bool with_extra) {
  if (!m.ran) return with_extra ? "- | - | - | - | -" : "- | - | - | -";
  if (!m.ok) return with_extra ? "failed | | | |" : "failed | | |";
  std::string s = fmt("%zu | %s | %s | %s", m.faces_out, secs(m.seconds).c_str(), rate(double(c.faces_in), m.seconds).c_str(),
                      per_vertex(m.peak_bytes, c.positions).c_str());
  if (with_extra) s += " | " + (m.copy_peak_bytes ? per_vertex(m.copy_peak_bytes, c.positions) : secs(m.build_seconds));
  return s;
}

int usage(FILE* f) {
  std::fprintf(f,
               "usage: bench_decimate [--out FILE] [--models-dir DIR] [--ratios LIST] [--only NAMES]\n"
               "                      [--tools veneer,meshopt,openmesh] [--no-large] [--runs N]\n");
  return f == stdout ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path = std::string(VENEER_SOURCE_DIR) + "/docs/bench/decimate.md";
  std::string models_dir = VENEER_SHARED_MODELS_DIR;
  std::vector<double> ratios = {0.2, 0.5, 0.1};
  std::vector<std::string> only, tools = {"veneer", "meshopt", "openmesh"};
  bool large = true;
  int forced_runs = 0;
  std::string invocation = "bench_decimate";
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    invocation += " " + a;
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_decimate: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      invocation += std::string(" ") + argv[i + 1];
      return argv[++i];
    };
    if (a == "--help" || a == "-h") return usage(stdout);
    if (a == "--out") out_path = value();
    else if (a == "--models-dir") models_dir = value();
    else if (a == "--ratios") {
      ratios.clear();
      for (auto& r : split(value(), ',')) ratios.push_back(std::atof(r.c_str()));
    } else if (a == "--only") only = split(value(), ',');
    else if (a == "--tools") tools = split(value(), ',');
    else if (a == "--no-large") large = false;
    else if (a == "--runs") forced_runs = std::atoi(value().c_str());
    else {
      std::fprintf(stderr, "bench_decimate: unknown option %s\n", a.c_str());
      return usage(stderr);
    }
  }
  meshopt_setAllocator(memtrack::meshopt_alloc, memtrack::meshopt_free);
  omerr().disable();  // "complex edge" chatter from add_face
  omlog().disable();

  const std::string cpu = read_cpu_model();
  const long cores = sysconf(_SC_NPROCESSORS_ONLN);
  std::string versions = fmt("veneer %s; meshoptimizer %d.%02d (MESHOPTIMIZER_VERSION %d); OpenMesh %d.%d.%d (OM_VERSION 0x%x); "
                             "compiler %s",
                             VENEER_VERSION, MESHOPTIMIZER_VERSION / 1000, (MESHOPTIMIZER_VERSION / 10) % 100,
                             MESHOPTIMIZER_VERSION, OM_GET_VER, OM_GET_MAJ, OM_GET_MIN, OM_VERSION, __VERSION__);
  std::string machine = fmt("%ld cores (nproc), %s", cores, cpu.c_str());
  const std::string load_before = read_loadavg(), build = build_info();
  std::printf("bench_decimate\n  versions: %s\n  machine:  %s, load average %s\n  build:    %s\n  models:   %s\n\n",
              versions.c_str(), machine.c_str(), load_before.c_str(), build.c_str(), models_dir.c_str());
  std::fflush(stdout);

  auto wanted = [&](const std::string& name) { return only.empty() || contains(only, name); };

  struct Source {
    const char* name;
    const char* path;
  };
  const Source shared[] = {
      {"GlamVelvetSofa", "GlamVelvetSofa/glTF-Binary/GlamVelvetSofa.glb"},
      {"SheenChair", "SheenChair/glTF/SheenChair.gltf"},
      {"WickerChair", "WickerChair/glTF-Binary/WickerChair.glb"},
      {"sofa_03", "sofa_03/sofa_03_1k.gltf"},
      {"wooden_bookshelf_worn", "wooden_bookshelf_worn/wooden_bookshelf_worn_1k.gltf"},
      {"painted_wooden_cabinet", "painted_wooden_cabinet/painted_wooden_cabinet_1k.gltf"},
      {"painted_wooden_stool", "painted_wooden_stool/painted_wooden_stool_1k.gltf"},
      {"ToyCar", "ToyCar/glTF/ToyCar.gltf"},
      {"SheenCloth", "SheenCloth/glTF/SheenCloth.gltf"},
  };
  struct Large {
    const char* name;
    const char* base;
    int levels;
    double ratio;
  };
  const Large larges[] = {{"WickerChair x16", "WickerChair", 2, 0.2114}, {"sofa_03 x256", "sofa_03", 4, 0.2}};

  auto load = [&](const Source& s, core::Asset* a) -> bool {
    std::string path = models_dir + "/" + s.path;
    if (access(path.c_str(), R_OK) != 0) {
      std::printf("skip %s: %s not found (shared models absent?)\n", s.name, path.c_str());
      return false;
    }
    auto r = core::import_file(path);
    if (!r.is_ok()) {
      std::printf("skip %s: %s\n", s.name, r.status().to_string().c_str());
      return false;
    }
    *a = std::move(r).value();
    for (auto& img : a->images) std::vector<uint8_t>().swap(img.bytes);  // see the header
    return true;
  };

  std::vector<Case> cases;
  auto run_input = [&](const std::string& name, const core::Asset& asset, const std::vector<double>& rs) {
    const core::Mesh& m = asset.mesh;
    for (double ratio : rs) {
      Case c;
      c.input = name;
      c.ratio = ratio;
      c.faces_in = m.triangle_count();
      c.positions = m.position_count();
      c.wedges = m.wedge_count();
      c.target = std::max<size_t>(1, size_t(std::llround(ratio * double(c.faces_in))));
      c.runs = forced_runs > 0 ? forced_runs : c.faces_in < 500000 ? 3 : 1;
      if (contains(tools, "veneer")) c.veneer = run_veneer(asset, c.target, c.runs);
      if (contains(tools, "meshopt")) c.meshopt = run_meshopt(m, c.target, c.runs);
      if (contains(tools, "openmesh")) c.openmesh = run_openmesh(m, c.target, c.runs);
      std::string runs = c.runs > 1 ? fmt("best of %d", c.runs) : std::string("1 run");
      std::string line = fmt("%-24s ratio %-6g faces %zu -> %zu (pos %zu, wedges %zu, %s)", c.input.c_str(), c.ratio,
                             c.faces_in, c.target, c.positions, c.wedges, runs.c_str());
      line += line_part("veneer", c.veneer, c) + line_part("meshopt", c.meshopt, c) +
              line_part("openmesh", c.openmesh, c);
      std::string rt = ratio_text(c, true);
      if (!rt.empty()) line += " | " + rt;
      std::printf("%s\n", line.c_str());
      std::fflush(stdout);
      cases.push_back(std::move(c));
    }
  };

  auto t_all = Clock::now();
  std::time_t started = std::time(nullptr);
  for (const Source& s : shared) {
    if (!wanted(s.name)) continue;
    core::Asset a;
    if (load(s, &a)) run_input(s.name, a, ratios);
  }
  if (large) {
    for (const Large& l : larges) {
      if (!wanted(l.name)) continue;
      const Source* src = nullptr;
      for (const Source& s : shared)
        if (std::strcmp(s.name, l.base) == 0) src = &s;
      core::Asset a;
      if (!src || !load(*src, &a)) {
        std::printf("skip %s: its base model is absent\n", l.name);
        continue;
      }
      auto ts = Clock::now();
      for (int i = 0; i < l.levels; ++i) a.mesh = subdivide(a.mesh);
      std::printf("  (%s: %d subdivision levels of %s in %.2f s)\n", l.name, l.levels, l.base, seconds_since(ts));
      run_input(l.name, a, {l.ratio});
    }
    if (wanted("tabletop 20000")) run_input("tabletop 20000", tabletop(20000), {0.1});
  }
  double total_s = seconds_since(t_all);
  std::printf("\ntotal %.1f s\n", total_s);

  // ---- Markdown ----
  char when[64];
  std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&started));
  std::ostringstream md;
  md << "# Decimation speed and memory: Veneer vs meshoptimizer vs OpenMesh\n\n"
     << "Generated by `tests/bench/decimate_bench.cpp` (target `bench_decimate`), run " << when << " (UTC), "
     << fmt("%.0f", total_s) << " s in all.\n"
     << "Invocation: `" << invocation << "`.\n\n"
     << "- Versions: " << versions << "\n"
     << "- Machine: " << machine << "; load average (1/5/15 min) " << load_before << " at the start, "
     << read_loadavg() << " at the end (the machine is shared; a load above 1 means the timings are noisy)\n"
     << "- Build: " << build << "\n\n"
     << "Per input and target = round(ratio x faces in):\n\n"
     << "- **Veneer**: `core::decimate(std::move(asset), {target})`, default mode (texture-preserving, relaxation "
        "stages), the whole call, without the collapse log (`keep_log`, which only the progressive builder asks for). "
        "The input is moved in, as `veneer simplify --keep-positions --keep-normals` hands it over: the call "
        "decimates the input's own mesh. *B/vert (copy)* is one more call through `decimate(const Asset&, ...)`, "
        "which copies the mesh first (memory only). *fit s*, *refit s* and *fit+refit B/vert*: what `veneer simplify` "
        "adds by default on that call's result: one `core::SurfaceReference` of the input, `core::fit_positions` "
        "(the positions fitted to the input's surface; its time includes building the reference's index) and "
        "`core::refit_normals` (the normals taken again from it), their times (one run, both cores) and the peak heap "
        "of the two. Image bytes are dropped from the input first (the result carries the input's images).\n"
     << "- **meshopt**: `meshopt_simplify` (0.18) on the wedge vertex buffer (a position per wedge) with the wedge "
        "index buffer (meshopt's welded index buffer: seams are coincident vertices), target_error 1.0, options 0. "
        "Positions only, no attribute error.\n"
     << "- **OpenMesh**: `DecimaterT` + `ModQuadricT` (no error bound) on a TriMesh of the welded positions; "
        "positions only. Time is `initialize()` + `decimate_to_faces(0, target)` only; building the TriMesh is "
        "the separate *build s* column; `garbage_collection()` is not timed.\n"
     << "- **s**: best of 3 runs below 500K triangles, 1 run above. **tri/s** = faces in / s.\n"
     << "- **B/vert**: peak heap bytes allocated during the call (global operator new/delete override, "
        "malloc_usable_size; peak reset before each call) / input positions. OpenMesh: mesh build + initialize + "
        "decimate + garbage collection. meshopt: output index buffer + its scratch.\n"
     << "- **x16 / x256**: 2 / 4 levels of 1-to-4 midpoint subdivision (welded positions, a wedge per endpoint "
        "wedge pair, all attributes interpolated, seams kept) of WickerChair / sofa_03. The x16 ratio 0.2114 is "
        "the paper's bed (341,804 -> 72,253). Flat subdivision: most new vertices are coplanar with their ring.\n"
     << "- **tabletop 20000**: a flat disk of 20,000 triangles around one centre vertex (valence 20,000, planar "
        "UVs): the case of a vertex of very high valence.\n"
     << "- **v/m** = Veneer s / meshopt s; **o/v** = OpenMesh s / Veneer s.\n\n"
     << "| input | faces in | positions | ratio | target | Veneer out | Veneer s | Veneer tri/s | Veneer B/vert | Veneer B/vert (copy) "
        "| fit s | refit s | fit+refit B/vert "
        "| meshopt out | meshopt s | meshopt tri/s | meshopt B/vert | OpenMesh out | OpenMesh s | OpenMesh tri/s "
        "| OpenMesh B/vert | OpenMesh build s | v/m | o/v | Veneer stop |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
  for (const Case& c : cases) {
    md << "| " << c.input << " | " << c.faces_in << " | " << c.positions << " | " << fmt("%g", c.ratio) << " | "
       << c.target << " | " << md_cell(c.veneer, c, true) << " | "
       << (c.veneer.fit_seconds >= 0 ? secs(c.veneer.fit_seconds) : std::string("-")) << " | "
       << (c.veneer.refit_seconds >= 0 ? secs(c.veneer.refit_seconds) : std::string("-")) << " | "
       << (c.veneer.fit_seconds >= 0 ? per_vertex(c.veneer.refit_peak_bytes, c.positions) : std::string("-"))
       << " | " << md_cell(c.meshopt, c, false) << " | "
       << md_cell(c.openmesh, c, true) << " | " << ratio_text(c, false) << " | "
       << (c.veneer.ok ? c.veneer.note : c.veneer.error) << " |\n";
  }
  // the dated notes below the table (every "## " section of the existing file, written by hand
  // between full runs) are carried over, so regenerating the table never loses them
  std::string notes;
  {
    std::ifstream old(out_path);
    std::stringstream buf;
    buf << old.rdbuf();
    const std::string text = buf.str();
    const size_t at = text.find("\n## ");
    if (at != std::string::npos) notes = text.substr(at + 1);
  }
  if (!notes.empty()) md << "\n" << notes;
  std::ofstream f(out_path);
  if (!f) {
    std::fprintf(stderr, "bench_decimate: cannot write %s\n", out_path.c_str());
    return 1;
  }
  f << md.str();
  std::printf("wrote %s\n", out_path.c_str());
  return 0;
}
