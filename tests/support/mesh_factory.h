// Procedural assets for unit tests, built in code (no files needed).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/asset.h"

namespace veneer::test {

// A w x h RGBA PNG with a checker pattern, as encoded bytes.
std::vector<uint8_t> checker_png(int w, int h, int cells);

// A w x h RGBA PNG, pixel (x, y) from rgba(x, y) (4 bytes written).
std::vector<uint8_t> rgba_png(int w, int h, const std::function<void(int x, int y, uint8_t* rgba)>& rgba);

// Unit cube (24 wedges, 12 triangles) with a UV seam on every edge, two materials (top and
// bottom use material 1, the sides material 0), material 0 textured with a checker PNG.
core::Asset make_cube();

// An n x n quad grid in the z = 0 plane, 2 n^2 triangles, UVs = (x, y) / n, one material,
// normals +z.
core::Asset make_grid(int n);

// A regular tetrahedron, one material, no UVs.
core::Asset make_tetrahedron();

// Standard base64 (with padding), for data URIs in hand-built glTF files.
std::string base64(const std::vector<uint8_t>& bytes);

// Every triangle as its three corners' attribute bits (position, all UVs, normal, colour) plus
// material, rotated so the smallest corner comes first, then sorted: equal for two meshes that
// hold the same triangles whatever their numbering.
std::vector<std::vector<uint32_t>> canonical_triangles(const core::Mesh& mesh);

}  // namespace veneer::test

namespace veneer::test {
// make_grid(n) bent into a bumpy surface, with a second material on every other strip.
core::Asset make_bumpy_grid(int n);

// A flat textured disk: n rim vertices fanned around one centre, with one extra vertex a hair
// from the centre inside the first fan triangle. The decimator's first collapse is that tiny
// edge, so the record's last split is at a vertex of valence about n (the wire format's long
// lists).
core::Asset make_fan_disk(int n);

// A zip archive of (name, bytes) entries, deflated (or stored when deflate is false); for the
// zip upload tests. `claimed_size`, when non-zero, overrides the uncompressed size written in
// the headers (a lying archive).
std::vector<uint8_t> make_zip(const std::vector<std::pair<std::string, std::vector<uint8_t>>>& entries, bool deflate = true,
                              uint32_t claimed_size = 0, uint32_t padding = 0);
}  // namespace veneer::test
