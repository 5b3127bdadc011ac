// Texture-preserving decimation (Pan, Xian et al., "Texture-preserving decimation of furniture
// models", JCST 34(6), 2019), and where it admits limits, beyond it.
//
// An edge collapse u -> v removes position u and the one or two triangles on edge (u, v); v
// moves to the collapse's placement. Every collapse is scored
//
//     E_edge = lambda * E_shape + (1 - lambda) * E_seam + delta            (lowest first)
//
//   E_shape  area-weighted (w(S) = S, or 1 with Weight::kUniform) mean squared point-to-plane
//            distance of the placement to the planes around u and v, divided by the squared
//            bounding-box diagonal so lambda means the same on every model.
//   E_seam   0 for a general edge (no endpoint on a seam); 1 + cos(angle between the two seam
//            edges at the removed vertex) for an edge along a seam or border, which collapses
//            onto an endpoint; infinite for an edge with exactly one endpoint on a seam (paper
//            mode; default mode allows it in its last stage, see below).
//   delta    infinite when the collapse would create a triangle whose corners share a texture
//            coordinate (mirrored UVs), else 0.
//
// Which collapses exist is a table over (kind of u, kind of v, edge on a seam?) in
// decimate.cpp; kinds are interior, seam (UV/normal/colour discontinuity, material border or
// mesh border) and locked (non-manifold). Every collapse also keeps the mesh valid: link
// condition (no change of topology), no face normal turning by more than max_normal_angle, no
// flipped or degenerate UV triangle, no identical-UV triangle, non-manifold vertices untouched,
// mesh borders move only along themselves (as seams), and no part shrinks below a fan of its
// own (tiny parts are not deleted unless asked: drop_parts_below).
//
// Deleting tiny parts (drop_parts_below > 0, default mode): each connected part (positions
// joined by triangles) whose bounding-box diagonal d is below that fraction of the model's
// competes in the shared queue as one change, priced like E_shape as if every point of it moved
// by d: its area times d^2, in the same units. It is taken when it is the cheapest change left,
// and only when the faces it still has do not take the count below the target. Hardware that
// sits at its topological floor (chain links, bolts) then gives its faces to the parts a viewer
// sees: WickerChair (60-odd chain links and bolts) with 0.02, unlit / lit RMS at 20% 9.35 / 10.86
// -> 7.70 / 8.84, and at 10% the target is met (1,831 faces, 10.5 / 12.1, where 1,978 faces at
// 19.2 / 22.7 were the floor); the other furniture models, which have no such parts, are
// unchanged.
//
// Paper mode (Options::paper): E_shape is recomputed from the current faces around u and v
// after every collapse, the new vertex takes the UV of the closer endpoint, and only collapses
// with E_shape <= alpha * max E_shape (over the input's edges) and E_seam <= epsilon happen. The
// target may not be reached; the result says why.
//
// Default mode: E_shape measures the distance to the original planes (accumulated quadrics, so
// errors cannot creep) as an area-weighted total rather than a mean, collapses are ranked by
// distance (E_shape plus, along a seam or border, the squared distance the seam line moves)
// with E_seam kept as the legality threshold, the new vertex's attributes (every UV set,
// normal, colour) are interpolated at its projection onto the old faces, and the paper's rules
// are relaxed so the target is met. Each collapse is classed by the least relaxed stage that allows it:
//   stage 0  the paper's thresholds (alpha, epsilon)
//   stage 1  no alpha threshold
//   stage 2  epsilon 1.0 (seams bent up to 90 degrees may shorten)
//   stage 3  an interior vertex may collapse onto a seam vertex (keeping the seam's wedges)
//            when that neither flips nor stretches the texture by more than 4x
//   stage 4  any vertex but a non-manifold one may collapse onto a neighbour that stays in
//            place; wedges no edge face carries over move with their corners (the seam changes
//            shape, still without flipped or identical-UV triangles) and face normals may turn
//            by up to 135 degrees (boxes and other low-poly parts can then lose corners); this
//            includes a seam edge that can slide neither way (both ends are seam junctions, or
//            the seam bends too much), which no earlier stage can collapse: hardware in a
//            chopped UV atlas (WickerChair's chain links) otherwise keeps its faces far above
//            what its topology needs, and the budget goes from the parts that matter
// The ranking adds to the distance two attribute terms, measured for each wedge of the removed
// vertex (and of the kept one when its attributes change) at that vertex's old place, through
// the closest new face of its chart: the texture slide (the UV of the first set there minus the
// wedge's own, times the face's object-space length per UV unit: how far a texture feature
// moves) and the normal turn (the interpolated normal minus the wedge's own, times the face's
// size), squared, area-weighted like E_shape and scaled by texture_weight and normal_weight. The
// same search gives a third term, distance_weight times the squared distance from that old place
// to the new faces: the quadrics measure how far the new vertex lies from the old planes, not how
// far the old surface lies from the new one, so cutting a board's corner off along its edge (the
// kept vertex is in the top's and the front's planes; only the thin side's plane is missed) was
// cheap; with it, painted_wooden_stool at 68 faces keeps its seat (unlit RMS 9.77 -> 8.86) and the
// furniture set's geometric mean falls by 2.4% unlit and 2.8% lit (docs/bench/peers.md).
// Flat regions, which cost nothing geometrically, then keep the triangles their texture and
// their soft normals need. The texture slide of a face is weighed by its material's texture
// contrast as well (core/texture_contrast.h): the mean squared luminance gradient of its base
// colour as seen (alpha-blended materials over mid-grey), per thousandth of the diagonal,
// against one luma level, clamped to [0.1, 4]. decimate() measures it unless texture_contrast
// is false or material_texture_weight is given. A see-through weave then keeps its faces and a
// plain frame from the same atlas gives them up (WickerChair at 4,701 faces: 7.29 -> 6.75
// unlit RMS). texture_weight 0.2 and normal_weight 0.003 measured best by the geometric mean
// of veneer eval's RMS over the furniture set at 50/20/10%: 2.049 / 2.490 (unlit / lit) with
// every material weighing the same and texture_weight 0.3 (the best then), 2.013 / 2.443 now;
// reference gradients of 0.5 and 2, texture weights of 0.1-0.4 and clamps at 6 and 10 did
// worse on it or on the other shared models (docs/bench/peers.md).
// On a see-through material (alphaMode BLEND or MASK) the same contrast weighs the faces in
// E_shape too (texture_shape_exponent): where a busy layer lies over what is behind it, moving
// the surface moves its texture against the background and against the other layers, however
// well its vertices' UVs are kept. Each such face's plane (and an open border's constraint
// plane) weighs max(1, c)^2 times its area, c its material's contrast weight, against 1 for
// the other faces (all over the least weight in use: a model whose materials weigh alike
// decimates as without it). WickerChair's two wicker shells (a weave over see-through texels,
// contrast weight 4, clamped from 14) then keep their faces where the plain frame gives up its
// own: at 3,664 faces (20%) 8.54 / 9.90 -> 7.80 / 9.15 unlit / lit RMS, at 4,691 faces
// 6.81 / 7.90 -> 5.25 / 6.26; sofa_03 (a blended fringe) 1.358 -> 1.320 unlit at 50%, 4.74 ->
// 5.02 at 10%; the furniture set's geometric mean unlit RMS at the targets 1.854 -> 1.845.
// Measured and not used: the weight on opaque materials too (ToyCar at 10%: 2.70 -> 2.97),
// and, with it there, powers 1, 1.5 and 3 (the furniture set's geometric mean 1.845, 1.846 and
// 1.857, against 1.844 with 2).
// Stages 0-4 share one queue ranked by distance, so a relaxed collapse is taken exactly when it
// is the cheapest change left. A stage 4 collapse (seam re-shaping) is priced at its distance
// plus 0.001 times the removed vertex's share of the surface (in units of an average vertex's):
// cheap enough to come before costlier collapses of the other rules, dear enough to come after
// their cheap ones. When that queue is empty, a last queue takes the remaining stage 4
// collapses at a price above any shape-keeping distance. Where stage 4 waited for the shared
// queue to run out, seam-dense parts (a toy car's body, a chair's feet and hardware) kept their
// triangles while flat sheets beside them lost theirs at any cost: ToyCar's ground cloth went
// from 17,605 triangles to 31 at 10% (23.4 unlit RMS; now 3.4), and WickerChair at 20% is
// 13.1 -> 10.1 (peers.md). Parts where fewer than one vertex in ten lies on a seam keep stage 4
// for the last queue: on a smooth chart re-shaping early trades texture for little (Duck at 20%:
// 2.85 unlit RMS with this rule, 3.95 without; the furniture set's results are the same either
// way). `early_reshape = false` keeps stage 4 for when nothing else is left, on every part.
// A stage 4 collapse of a vertex on a seam or border is also priced by how far that vertex lies
// from the seam lines that now end at the kept vertex, like a stage 2 collapse's chord.
// Open borders carry constraint planes (Garland and Heckbert's): through each border edge, the
// plane perpendicular to its face, weighted by 10 times the edge's squared length, added to the
// quadrics of both ends. A border retracting along itself then costs how far it moves from where
// the border was, also after many collapses; the face planes alone say nothing on a flat or
// gently curved sheet (a rug, a tablecloth, a curtain).
// (Exhausting each stage before the next, the literal reading of "relax in steps", spends large
// collapses of an early stage before small ones of a later stage: on WickerChair at 20% it
// folded tubes into fins, and it cost 30-70% more RMS on GlamVelvetSofa, sofa_03 and
// WickerChair.)
// Each collapse records its stage (Collapse::stage) and the result reports the highest.
// The result's positions and normals are the decimator's; core::fit_positions and
// core::refit_normals (core/surface_refit.h), which `veneer simplify` runs after this in default
// mode, fit them to the input's surface again.
// Collapsing onto a non-manifold vertex, which does not move, is allowed from stage 3 (interior)
// or along a seam.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/asset.h"
#include "core/status.h"

namespace veneer::core {

struct DecimateOptions {
  size_t target_faces = 0;        // stop at or below this many triangles
  bool paper = false;             // the paper's method exactly (see above)
  double lambda = 0.05;
  double alpha = 0.9;
  double epsilon = 0.1;
  enum class Weight { kArea, kUniform } weight = Weight::kArea;  // w(S) = S or w(S) = 1
  double max_normal_angle_deg = 80;  // largest turn of a face normal a collapse may cause
  // Default mode: weights of the texture-slide and normal-turn terms in the ranking (see
  // above); 0 and 0 rank by geometry alone. Ignored in paper mode.
  double texture_weight = 0.2;
  double normal_weight = 0.003;
  // Default mode: weight of the removed vertex's distance to the faces the collapse leaves (see
  // above), squared and area-weighted like E_shape; 0 leaves it out. Ignored in paper mode.
  double distance_weight = 3;
  // Default mode: a factor on texture_weight per material (an index into Asset::materials; a
  // material past the end, or an empty list, has 1). When it is empty and texture_contrast is
  // true, decimate() fills it with texture_contrast(input) (core/texture_contrast.h): how much a
  // slide of each material's base colour texture shows.
  std::vector<double> material_texture_weight;
  bool texture_contrast = true;
  // Default mode: the power of a see-through material's texture weight factor (above) that
  // weighs its faces in E_shape (see above); 0 weighs every face by its area alone. Ignored in
  // paper mode.
  double texture_shape_exponent = 2;
  // Default mode: seam re-shaping (stage 4) competes in the shared queue (see above); false
  // keeps it for when no other collapse is left. Ignored in paper mode.
  bool early_reshape = true;
  // Default mode, when asked (> 0): a connected part whose bounding-box diagonal is below this
  // fraction of the model's may be deleted whole (see above). 0 keeps every part. Not with
  // keep_log (a progressive record rebuilds every part) nor in paper mode: decimate() refuses.
  double drop_parts_below = 0;
  // Keep the collapse log (DecimateResult::collapses .. final_mesh), which progressive_from()
  // needs; build_progressive() sets it. Without it decimate() holds no undo log: about a third
  // less peak heap (473 -> 315 bytes per input vertex on the bench's 293K-face input).
  bool keep_log = false;
  // A vertex with more triangles than this finds its seam edges through a slot per position,
  // and keeps the answer until the mesh changes (a search per corner costs valence^2 per
  // lookup, and re-scoring a vertex's edges asks once per edge: a flat fan of 10,000 triangles
  // took nine minutes); an edge's faces are then read from its end with fewer triangles. The
  // result does not depend on it: a test sets it to 0 and to SIZE_MAX, in both modes, and
  // compares.
  size_t high_valence = 32;
  // Default mode: where a collapse of two interior vertices puts the merged vertex. kOptimal:
  // the quadric optimum (E_shape's minimum, as the paper does). kEndpoint: while the mesh has
  // more than endpoint_down_to times the input's faces, the end with the smaller quadric error
  // stays where it is and keeps its attributes (a half-edge collapse; every other rule already
  // keeps an end); below that, the optimum (the queue is filled afresh there). Each split of
  // the fine part of a progressive record then moves no vertex: the stream codes one position
  // instead of two and no attribute update for the vertex that stays. On the furniture set
  // (docs/bench/proto.md), down to 0.25: 87.9 instead of 102.6 bits per split (stream /
  // single-rate Draco 1.43 instead of 1.64), with the levels at 20% and 10% about as good (veneer
  // eval's geometric mean RMS 3.342 / 3.970 unlit / lit, against 3.298 / 4.028; SheenChair at
  // 20%, just past the switch, 0.90 -> 1.04 unlit) and the 50% level a little coarser (0.808 /
  // 0.937 against 0.695 / 0.871); down to 0 (every collapse): 85.0 bits per split and 1.38, and
  // every level coarser (SheenChair at 10%: 1.35 -> 1.92 unlit). The full level is the exact
  // original either way; per byte on the way there the optimum does as well or better, so this
  // pays for clients that fetch the whole model. Ignored in paper mode.
  enum class Placement { kOptimal, kEndpoint } placement = Placement::kOptimal;
  double endpoint_down_to = 0.25;  // kEndpoint: a fraction of the input's faces, 0..1
  // Called now and then with the fraction done (0..1); return false to cancel.
  std::function<bool(double)> progress;
};

// Why decimation stopped.
enum class StopReason { kTargetReached, kThresholds, kNoLegalCollapse, kCancelled };
const char* stop_reason_name(StopReason r);

// The undo record of one collapse, enough to restore the mesh before it exactly.
// Triangle ids and wedge ids are those of the input mesh (never renumbered during decimation).
struct Collapse {
  uint32_t removed;            // position u, gone after the collapse
  uint32_t kept;               // position v
  Vec3 kept_before;            // v's position before (u's is the input's)
  Vec3 kept_after;
  uint32_t removed_triangles[2];  // 0xffffffff when only one
  uint32_t corners_begin, corners_end;  // range in DecimateResult::corner_changes
  uint32_t wedges_begin, wedges_end;    // range in DecimateResult::wedge_changes
  uint32_t moves_begin, moves_end;      // range in DecimateResult::wedge_moves
  float error;                 // RMS distance of the placement to the planes it was scored
                               // against, of the bounding-box diagonal
  uint8_t stage;               // relaxation stage that allowed it (0 in paper mode)
};

struct CornerChange {
  uint32_t corner;      // triangle * 3 + k
  uint32_t old_wedge;   // the wedge it named before (the new one is in the final mesh)
};

struct WedgeChange {
  uint32_t wedge;       // a wedge of v whose attributes the collapse replaced
  uint32_t old_slot;    // index into DecimateResult::old_attributes (one row per change)
};

struct WedgeMove {
  uint32_t wedge;        // a wedge of u that now sits at v (stage 4 only)
  uint32_t old_position;
};

struct DecimateResult {
  Asset asset;                  // the decimated asset, compacted (materials etc. unchanged)
  size_t faces_in = 0, faces_out = 0, target = 0;
  StopReason stop = StopReason::kNoLegalCollapse;
  int stage_reached = 0;        // highest relaxation stage used
  size_t collapse_count = 0;   // collapses taken (with or without the log)
  double max_error = 0, mean_error = 0;  // over collapses, relative to the bounding-box diagonal
  size_t seam_edges_in = 0, seam_edges_out = 0;
  size_t parts_dropped = 0, faces_dropped = 0;  // options.drop_parts_below: parts deleted whole, and the faces they still had
  // When default mode stopped above the target with drop_parts_below 0: the smallest connected
  // parts that together hold at least faces_out - target triangles, when each is below a tenth
  // of the diagonal, and a drop_parts_below that takes them in (their largest bounding-box
  // diagonal, as a fraction of the model's, times 1.25 for what decimation shrank, rounded up to
  // two significant digits). below is 0 when no such parts exist (or the target was met).
  struct DropHint {
    double below = 0;
    size_t parts = 0, faces = 0;
  } drop_hint;

  // With options.keep_log (else empty): the collapse log, in order, against the input mesh's
  // numbering; `final_mesh` is the input mesh after all collapses, uncompacted (dead triangles
  // have corners 0xffffffff). Where parts overlapped at non-manifold edges they were separated
  // first (separate_parts_at_nonmanifold_edges): then positions and wedges past the input's
  // counts exist, and some corners name those copies.
  std::vector<Collapse> collapses;
  std::vector<CornerChange> corner_changes;
  std::vector<WedgeChange> wedge_changes;
  std::vector<WedgeMove> wedge_moves;
  std::vector<float> old_attributes;  // rows of (2 * uv sets + 3 if normals + 4 if colours)
  Mesh final_mesh;
};

// Decimates `input` to options.target_faces (or as close as the rules allow).
// Preconditions: none on the mesh (locked regions are detected); wedge arrays consistent.
// Errors: kInvalidInput for inconsistent arrays (check_mesh() in core/asset.h, and degenerate
// triangles) or options it refuses (drop_parts_below negative, NaN, or with keep_log or paper;
// distance_weight negative or not finite; texture_shape_exponent outside [0, 8] or NaN;
// endpoint_down_to outside [0, 1] or NaN);
// kCancelled when progress returns false.
Result<DecimateResult> decimate(const Asset& input, const DecimateOptions& options);

// The same, decimating the input's own mesh instead of a copy of it: the peak memory is lower by
// that copy (314 -> 233 bytes per input vertex on the bench's 293K-face input), for callers done
// with the input (`veneer simplify` to one file). An input the checks refuse (kInvalidInput) is
// left as it was; once the run starts, `input` is left without its mesh, also when progress
// cancels it (kCancelled).
Result<DecimateResult> decimate(Asset&& input, const DecimateOptions& options);

// Undoes one collapse of `result` on `mesh`, which must be the mesh right after it (the final
// mesh with every later collapse already undone).
void undo_collapse(Mesh& mesh, const DecimateResult& result, const Collapse& collapse);

// Restores the mesh before the last `count` collapses of `result` (for tests and tools):
// applies the undo log backwards to a copy of result.final_mesh.
Mesh undo_collapses(const DecimateResult& result, size_t count);

// Drops dead triangles and unused wedges/positions (the order of what is kept is preserved).
// With `maps`, also says where each input position, wedge and triangle went (0xffffffff: dropped).
struct CompactMaps {
  std::vector<uint32_t> positions, wedges, triangles;
};
Mesh compact(const Mesh& mesh, CompactMaps* maps = nullptr);

}  // namespace veneer::core
