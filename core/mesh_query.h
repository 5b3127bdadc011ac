// Topology queries over a Mesh (core/asset.h), used by inspect, the decimator and the tests.
//
// Edges are between positions (not wedges). An edge is
//   - a border edge when one triangle uses it,
//   - non-manifold when more than two triangles use it, or two use it in the same direction,
//   - a seam edge when two triangles share it (manifold) but their wedges at either endpoint
//     differ, or their materials differ,
//   - interior otherwise.
// A seam vertex is a position with more than one distinct wedge among the triangles that use
// it, or with triangles of more than one material (the paper's "more than one texture
// coordinate", extended to normals and materials).
#pragma once

#include <cstdint>
#include <vector>

#include "core/asset.h"

namespace veneer::core {

enum class EdgeKind : uint8_t { kInterior, kSeam, kBorder, kNonManifold };

struct MeshEdge {
  uint32_t a, b;  // position ids, a < b
  EdgeKind kind;
  uint32_t triangle_count;
};

// Every edge once, sorted by (a, b).
std::vector<MeshEdge> mesh_edges(const Mesh& mesh);

// One flag per position.
std::vector<bool> seam_vertices(const Mesh& mesh);

// Connected components over shared positions; returns the component of each triangle in
// `triangle_component` when non-null, and the count.
size_t connected_components(const Mesh& mesh, std::vector<uint32_t>* triangle_component = nullptr);

struct MeshCensus {
  size_t triangles = 0, positions = 0, wedges = 0, uv_sets = 0;
  size_t seam_vertices = 0;
  size_t edges = 0, seam_edges = 0, border_edges = 0, nonmanifold_edges = 0;
  size_t components = 0;
  size_t unused_positions = 0;
};

MeshCensus census(const Mesh& mesh);

}  // namespace veneer::core

namespace veneer::core {

// Where a non-manifold edge comes from parts that overlap (a two-sided card made of two
// coincident primitives, welded by the importer), gives each part its own copy of the shared
// positions (and wedges), so each part is a manifold sheet again. Positions and wedges are
// appended; existing ids stay. Returns the number of positions added.
size_t separate_parts_at_nonmanifold_edges(Mesh& mesh);

}  // namespace veneer::core
