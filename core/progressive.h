// The progressive mesh: a base mesh plus an ordered list of Hoppe-style vertex splits, finest
// last. One decimation run down to a small base yields every level of detail; base + the first k
// splits is exactly the mesh the decimator had with k collapses left to undo.
//
// The collapse and its inverse, the split (see core/decimate.h for the collapse rules):
//
//            vl                                    vl
//           /  \                                  /  \     .
//          /    \          collapse u -> s       /    \    .
//        u ------ s       ----------------->      s'       (u's corners now name s)
//          \    /          <-----------------     |        .
//           \  /              split s             |        .
//            vr                                  vr
//
// (the triangles u-s-vl and u-s-vr disappear in the collapse and come back in the split)
//
// A split names the existing position s ("vertex") and creates position t = n_base_positions + i
// (the collapse's removed vertex u), then:
//   - moves s to vertex_position and puts t at new_position (the optimal placement moved s);
//   - appends 1 or 2 triangles (the ones on edge s-t; their ids are implicit too:
//     n_base_triangles + the running count) with their wedges, material and part;
//   - appends new wedges (ids implicit: n_base_wedges + running count), each with its position
//     (usually t) and all attributes;
//   - rewrites moved corners: (triangle * 3 + k) -> wedge, for the corners of s's fan that go to
//     t (and any corner whose wedge the collapse had replaced);
//   - rewrites the attributes of existing wedges whose values the collapse had interpolated;
//   - moves existing wedges to t (only after the decimator's last-resort stage).
//
// Design choice: moved corners are listed explicitly instead of as vl/vr fan delimiters. A
// client then needs no vertex-to-triangle adjacency and no fan walk: a split is a handful of
// index writes, the same in C++ and JavaScript. The cost is about half the valence in corner
// ids per split, which the wire format predicts and entropy-codes (proto/FORMAT.md).
//
// Invariants (tested): errors are non-increasing along the splits; base + all splits equals the
// input mesh (same triangle set, bit-equal positions and attributes); base + first k splits
// equals the decimator's mesh at that point.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/asset.h"
#include "core/decimate.h"
#include "core/status.h"

namespace veneer::core {

struct VertexSplit {
  uint32_t vertex;           // s: the existing position that splits
  Vec3 vertex_position;      // s after the split
  Vec3 new_position;         // t after the split (t = n_base_positions + split index)
  float error;               // geometric error (of the bounding-box diagonal) that makes this split
                             // necessary; non-increasing along the list
  uint32_t triangles_begin, triangles_end;  // rows of ProgressiveMesh::new_triangles
  uint32_t wedges_begin, wedges_end;        // rows of ProgressiveMesh::new_wedges
  uint32_t corners_begin, corners_end;      // rows of ProgressiveMesh::moved_corners
  uint32_t updates_begin, updates_end;      // rows of ProgressiveMesh::wedge_updates
  uint32_t moves_begin, moves_end;          // rows of ProgressiveMesh::wedge_moves
};

struct NewTriangle {
  uint32_t wedge[3];
  uint32_t material, part;
};

struct NewWedge {
  uint32_t position;
  uint32_t attributes;  // row of ProgressiveMesh::attributes
};

struct MovedCorner {
  uint32_t corner;  // triangle * 3 + k
  uint32_t wedge;   // the wedge it names after the split
};

struct WedgeUpdate {
  uint32_t wedge;
  uint32_t attributes;  // row of ProgressiveMesh::attributes: the values after the split
};

struct Level {
  std::string name;         // "full", "50%", "base", or what the caller asked for
  size_t splits = 0;        // base + this many splits
  size_t faces = 0, positions = 0, wedges = 0;
  double error = 0;         // of the bounding-box diagonal
};

struct ProgressiveMesh {
  Asset base;                           // the coarsest mesh, with the input's materials etc.
  std::vector<VertexSplit> splits;
  std::vector<NewTriangle> new_triangles;
  std::vector<NewWedge> new_wedges;
  std::vector<MovedCorner> moved_corners;
  std::vector<WedgeUpdate> wedge_updates;
  std::vector<uint32_t> wedge_moves;    // wedges that move to the split's new vertex
  std::vector<float> attributes;        // rows of attribute_stride floats
  size_t attribute_stride = 0;          // 2 per UV set, + 3 with normals, + 4 with colours
  double diagonal = 0;                  // of the input's bounding box
  double base_error = 0;                // error of the base mesh (first split's error)
  std::vector<Level> levels;
  // The leading splits checked once by verify_splits() (core/refine.h): every index inside the
  // counts the split sees. progressive_from() and proto::decode_batch() verify what they produce;
  // refine() checks the splits past it itself. Code that edits the rows of a record in place must
  // lower it to the first split it touched (0 when in doubt).
  size_t verified_splits = 0;

  // Faces, positions and wedges with the first k splits applied.
  size_t faces_at(size_t k) const;
  size_t wedges_at(size_t k) const;
  // The smallest k whose level has at least `faces` triangles (splits.size() if none).
  size_t splits_for_faces(size_t faces) const;
  // The level a decimation to `faces` stops at: the largest k with at most `faces` triangles
  // (0 when even the base has more).
  size_t splits_for_target(size_t faces) const;
  // Memory held by the record (splits and their rows), in bytes.
  size_t record_bytes() const;
};

struct ProgressiveOptions {
  size_t base_faces = 0;            // decimate down to this many triangles (0: as far as legal)
  std::vector<size_t> extra_levels; // face counts to add to the level table
  DecimateOptions decimate;         // target_faces is set from base_faces
};

// Decimates `input` to the base and records every collapse as a split.
// Errors: those of decimate().
Result<ProgressiveMesh> build_progressive(const Asset& input, const ProgressiveOptions& options);

// Same, from a decimation result already computed with DecimateOptions::keep_log (whose
// collapses the record inverts); a result without the log gives its mesh alone, with no splits.
ProgressiveMesh progressive_from(const Asset& input, const DecimateResult& result);

// Replaces pm.levels with the default level table (face counts halving from the full mesh down
// to the base) plus `extra` face counts (each at the largest split count with at most that many
// faces), sorted from the finest. One level per split count; "full" and "base" are always there
// and keep their names when another level lands on their split count (a record with no splits
// has both, on the same mesh).
void make_levels(ProgressiveMesh& pm, const std::vector<size_t>& extra);

// Puts the splits of every run of consecutive splits in ascending order of their vertex s, as
// far as the splits' dependencies allow, so that the wire format can code each vertex as a
// short step from the previous one (proto/FORMAT.md 4.3). Runs never cross a level of
// pm.levels, and a run that starts at split k is at most max(16, k / 8) and at most `group`
// long, so that a prefix inside a run lacks little of the detail it holds (a run of 512 near a
// coarse base would double it). A split stays after every split of its run that created an
// element it names (a position, wedge or triangle) or that wrote a value it writes too (a
// position, a corner, a wedge's attributes or place); writes are absolute, so splits that share
// neither commute. New elements are renumbered in the new order. Also, every new triangle with one
// corner at s and one at t is turned to start at s (the same triangle: its winding is kept),
// and of a split's two such triangles the one where t follows s comes first, so that the wire
// format's slot and winding symbols (FORMAT.md 4.3, "New triangle") are nearly always the same.
// The mesh at every run's end is the same as before (the same triangles up to where their
// corners start, the same positions, wedges and values; new ones under other ids), so every
// level keeps its mesh; inside a run, a prefix may hold some of the run's finer splits before
// coarser ones. Every split of a run takes the run's first (largest) error, so errors stay
// non-increasing. Returns the runs' ends (ascending, the last is pm.splits.size()); `group`
// < 2, or a record that verify_splits() (core/refine.h) refuses, leaves pm as it is and returns
// nothing. O(rows log group) time, O(rows) memory.
std::vector<size_t> group_splits(ProgressiveMesh& pm, size_t group);

// The mesh with the first k splits applied, as an asset the exporter writes (materials etc. of
// the base). k is clamped to splits.size().
Asset level(const ProgressiveMesh& pm, size_t k);

}  // namespace veneer::core
