// A decimated mesh fitted again to the original surface: its positions (fit_positions), then
// its normals (refit_normals). `veneer simplify` runs both after core::decimate in default mode,
// in that order (docs/bench/peers.md has what they do to the quality table).
//
// fit_positions(). The decimator places each vertex where its accumulated quadrics say, one
// collapse at a time; the faces between the vertices then cut chords through the original's
// curves and bevels, and a board's corner sits a little inside the board. The fit samples every
// face at four points (a quarter of the way from each corner to the centroid, and the centroid),
// finds the original's closest point to each (among faces of the same material facing the same
// side, as below) and moves every vertex by `step` times the move that best puts its faces'
// samples onto the original along each face's normal (a 3x3 least-squares system per vertex,
// with a small pull towards staying put); `iterations` times. A move that would turn one of its
// faces by more than 60 degrees, or flatten it, is taken back. Only positions change (in the
// mesh's own units): UVs, normals, wedges and triangles stay, so texture coordinates keep their
// corners. Run refit_normals() afterwards: the faces' normals changed.
//
// refit_normals(). A collapse interpolates the new vertex's normal from the faces around it, and
// every later collapse interpolates from those: after many collapses the normals have drifted from what the
// original showed, and where a rounded edge (a bevel) was collapsed into a sharp one, the corner
// keeps the bevel's average normal and spreads it over the large faces beside it (a dark or
// bright wedge across a board or a seat). refit_normals() asks the original instead:
//
//   - for every triangle corner, the original's normal at a point a quarter of the way from the
//     corner to the triangle's centroid (the closest point of an original face of the same
//     material facing the same side, its wedge normals interpolated there);
//   - when every corner of a wedge is within crease_deg of the original's normal at the vertex
//     itself, the surface is smooth there and the wedge takes that normal (a region decimation
//     left alone gets its own normals back, a coarse smooth original stays smooth);
//   - otherwise (a fold) its corners are grouped by their normals, each group seeded by its
//     largest face and holding the corners within crease_deg of the seed: the first group keeps
//     the wedge (with the vertex's normal if that agrees with the group's mean, else the mean),
//     each further group is a new wedge, a hard edge, with the area-weighted mean of its corners.
//
// Both functions look for the original only within a tenth of its bounding-box diagonal of each
// sample (a sample with nothing there leaves its face as it is). The queries go through a
// bounding volume hierarchy of the original, on up to `threads` cores;
// ties between equally close faces go to the same one whatever the order, so the result does not
// depend on the thread count (for both functions). The server runs refit_normals() alone for
// lod.glb?normals=refit (a streamed level's positions are the client's).
//
// refit_normals() keeps positions, UVs, colours, triangles' materials and parts as they are;
// wedges are only appended. A mesh or reference without normals is left alone.
#pragma once

#include <cstddef>
#include <memory>

#include "core/asset.h"
#include "core/status.h"

namespace veneer::core {

struct NormalRefitOptions {
  double crease_deg = 10;  // corners whose original normals differ by more than this split a wedge
  unsigned threads = 0;    // 0: the machine's cores (at most 8); the result is the same for any count
};

struct NormalRefitStats {
  size_t wedges_in = 0;
  size_t wedges_added = 0;   // hard edges made where the decimated surface folds
  size_t corners_sampled = 0;
  size_t samples_missed = 0;  // no original face of the material facing that way: normal kept
};

// `reference` is the mesh `mesh` was decimated from (the same model space). Errors:
// kInvalidInput when either fails check_mesh() (core/asset.h: an array that does not match its
// count, an index out of range), with "mesh: " or "reference: " in front of the message; `mesh`
// is then unchanged.
Status refit_normals(Mesh& mesh, const Mesh& reference, const NormalRefitOptions& options = {},
                     NormalRefitStats* stats = nullptr);

struct PositionFitOptions {
  int iterations = 2;   // 0: positions stay
  double step = 0.5;    // the fraction of each least-squares move taken per iteration, in (0, 1]
  unsigned threads = 0;  // 0: the machine's cores (at most 8); the result is the same for any count
};

struct PositionFitStats {
  size_t samples = 0;        // samples that found the original, over all iterations
  size_t moves = 0;          // vertex moves kept, over all iterations
  size_t moves_undone = 0;   // moves taken back because a face would turn or flatten
  double residual_before = 0;  // sum of face area x sample offset^2 (units^4) before the first pass
};

// `reference` is the mesh `mesh` was decimated from (the same model space; it needs no normals).
// Errors as refit_normals(), and kInvalidInput for a step outside (0, 1] or negative iterations;
// `mesh` is then unchanged.
Status fit_positions(Mesh& mesh, const Mesh& reference, const PositionFitOptions& options = {},
                     PositionFitStats* stats = nullptr);

// The reference indexed once, for several meshes fitted against it (the levels of one model, or
// a mesh's positions and then its normals): fit_positions(mesh, prepared, ...) and
// refit_normals(mesh, prepared, ...) give what they give with the plain reference, without
// building the index again. It keeps a reference to `reference`, which must outlive it;
// a reference that fails check_mesh() makes every refit against it return that error.
class SurfaceReference {
 public:
  explicit SurfaceReference(const Mesh& reference);
  ~SurfaceReference();
  SurfaceReference(const SurfaceReference&) = delete;
  SurfaceReference& operator=(const SurfaceReference&) = delete;

 private:
  friend Status refit_normals(Mesh&, const SurfaceReference&, const NormalRefitOptions&, NormalRefitStats*);
  friend Status fit_positions(Mesh&, const SurfaceReference&, const PositionFitOptions&, PositionFitStats*);
  struct Impl;
  std::unique_ptr<const Impl> impl_;
};

Status refit_normals(Mesh& mesh, const SurfaceReference& reference, const NormalRefitOptions& options = {},
                     NormalRefitStats* stats = nullptr);
Status fit_positions(Mesh& mesh, const SurfaceReference& reference, const PositionFitOptions& options = {},
                     PositionFitStats* stats = nullptr);

}  // namespace veneer::core
