// Normals of a decimated mesh taken again from the original surface.
//
// A collapse interpolates the new vertex's normal from the faces around it, and every later
// collapse interpolates from those: after many collapses the normals have drifted from what the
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
// The queries go through a bounding volume hierarchy of the original, on up to `threads` cores;
// ties between equally close faces go to the same one whatever the order, so the result does not
// depend on the thread count. `veneer simplify` runs this after core::decimate in default mode
// (docs/bench/peers.md has what it does to the quality table), and the server does for
// lod.glb?normals=refit.
//
// Positions, UVs, colours, triangles' materials and parts stay as they are; wedges are only
// appended. A mesh or reference without normals is left alone.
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

// The reference indexed once, for several meshes refitted against it (the levels of one model):
// refit_normals(mesh, prepared, ...) gives what refit_normals(mesh, reference, ...) gives,
// without building the index again. It keeps a reference to `reference`, which must outlive it;
// a reference that fails check_mesh() makes every refit against it return that error.
class NormalReference {
 public:
  explicit NormalReference(const Mesh& reference);
  ~NormalReference();
  NormalReference(const NormalReference&) = delete;
  NormalReference& operator=(const NormalReference&) = delete;

 private:
  friend Status refit_normals(Mesh&, const NormalReference&, const NormalRefitOptions&, NormalRefitStats*);
  struct Impl;
  std::unique_ptr<const Impl> impl_;
};

Status refit_normals(Mesh& mesh, const NormalReference& reference, const NormalRefitOptions& options = {},
                     NormalRefitStats* stats = nullptr);

}  // namespace veneer::core
