// The reference client: refines and coarsens a render-ready mesh by vertex splits
// (core/progressive.h), the way a GPU client holds it.
//
// RenderMesh is one interleaved vertex buffer (one vertex per wedge: x y z, then the attribute
// row) and one index buffer (3 per triangle). refine() appends new wedges and triangles at the
// end and rewrites existing entries in place; coarsen() undoes the last splits it applied and
// truncates. Each costs time proportional to what changes: no OpenMesh, no adjacency rebuilt.
// The client keeps, per position, the list of its wedges (so a moving position updates every
// vertex that carries it) and an undo log of what each split overwrote.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "core/progressive.h"
#include "core/status.h"

namespace veneer::core {

// std::allocator, except that growing a vector leaves new elements of trivial types
// uninitialized: refine() sizes its buffers for a whole run and writes every element, so zeroing
// them first would double the memory traffic of a refine.
template <class T>
struct GrowAllocator : std::allocator<T> {
  using value_type = T;
  template <class U>
  struct rebind {
    using other = GrowAllocator<U>;
  };
  GrowAllocator() noexcept = default;
  template <class U>
  GrowAllocator(const GrowAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
template <class T, class U>
bool operator==(const GrowAllocator<T>&, const GrowAllocator<U>&) { return true; }
template <class T, class U>
bool operator!=(const GrowAllocator<T>&, const GrowAllocator<U>&) { return false; }

template <class T>
using Buffer = std::vector<T, GrowAllocator<T>>;

struct RenderMesh {
  size_t stride = 0;                       // floats per vertex: 3 + attribute_stride
  Buffer<float> vertices;                  // wedges, interleaved
  Buffer<uint32_t> indices;                // triangles
  Buffer<uint32_t> triangle_material, triangle_part;
  size_t positions = 0;                    // positions known so far
  size_t splits_applied = 0;

  // client bookkeeping
  Buffer<uint32_t> wedge_position;
  Buffer<uint32_t> first_wedge;            // per position, head of its wedge list
  Buffer<uint32_t> next_wedge;             // per wedge, next wedge at the same position
  Buffer<Vec3> position_values;

  // undo log: per split applied, where its overwritten values start. coarsen() keeps the entries
  // of the splits it undoes: refining again to the same state overwrites the same values, so
  // those splits are replayed without writing the log (undo.size() >= splits_applied)
  struct Undo {
    Vec3 vertex_position;
    uint32_t corners_begin, updates_begin;
  };
  Buffer<Undo> undo;
  Buffer<uint32_t> undo_corners;        // old wedge of each moved corner
  Buffer<float> undo_attributes;        // old rows of updated wedges

  // the record this mesh follows and how many of its leading splits refine() has checked
  const ProgressiveMesh* checked_record = nullptr;
  size_t checked_splits = 0;
};

// The base mesh of `pm` as a render mesh (0 splits applied).
RenderMesh render_base(const ProgressiveMesh& pm);

// Applies splits [mesh.splits_applied, mesh.splits_applied + count) of `pm`.
// Errors: kInvalidInput when a split names an index past the current counts (a corrupt record;
// nothing of that split is applied), kNotFound when count runs past the end.
// Each split past pm.verified_splits is checked the first time this mesh applies it; a mesh that
// coarsens and refines again (a client zooming out and in) replays those splits without the
// checks, and splits the record vouches for (verify_splits()) are never checked here. So the
// record a mesh follows may grow (more splits appended, as proto::decode_batch does) but must not
// change in place; to follow another record, start from its render_base().
Status refine(RenderMesh& mesh, const ProgressiveMesh& pm, size_t count);

// Checks the splits of `pm` past pm.verified_splits once, by refine's rule (every index inside the
// counts the split sees, rows following each other from the first split on), and advances
// pm.verified_splits past them, so that no render mesh checks them again. progressive_from() and
// proto::decode_batch() call it on what they produce. Errors: kInvalidInput at the first bad
// split (verified_splits then stops before it).
Status verify_splits(ProgressiveMesh& pm);

// Undoes the last `count` splits applied (at most splits_applied).
void coarsen(RenderMesh& mesh, const ProgressiveMesh& pm, size_t count);

// The render mesh as a plain Mesh (wedges = vertices), for export and comparison.
Mesh to_mesh(const RenderMesh& mesh, const ProgressiveMesh& pm);

}  // namespace veneer::core
