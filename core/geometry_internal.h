// Double-precision vector helpers and the closest point of a triangle, shared by core's mesh
// algorithms (decimate.cpp, surface_refit.cpp). Internal to core: no other layer includes it.
#pragma once

#include <cmath>

#include "core/asset.h"

namespace veneer::core::geom {

struct V3 {
  double x, y, z;
};
inline V3 v3(const Vec3& p) { return {p[0], p[1], p[2]}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator*(V3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double length(V3 a) { return std::sqrt(dot(a, a)); }

// Scales a to unit length; false (a unchanged) when it has none.
inline bool normalize(V3& a) {
  const double l = length(a);
  if (!(l > 0) || !std::isfinite(l)) return false;  // no absolute floor: a model's unit is its own
  a = l >= 1e-300 ? a * (1.0 / l) : V3{a.x / l, a.y / l, a.z / l};  // (1 / l overflows below)
  return true;
}

// The point of triangle (a, b, cc) closest to p, as barycentric weights w (Ericson, Real-Time
// Collision Detection, 5.1.5). False when the weights are not finite (a degenerate triangle).
inline bool closest_weights(V3 p, V3 a, V3 b, V3 cc, double w[3]) {
  // each region's test needs only the products computed before it, so a point near a corner or
  // an edge (most faces of a fan, seen from a point above one of them) stops early
  const V3 ab = b - a, ac = cc - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) {
    w[0] = 1, w[1] = 0, w[2] = 0;
    return true;
  }
  const V3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) {
    w[0] = 0, w[1] = 1, w[2] = 0;
    return true;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double s = d1 / (d1 - d3);
    w[0] = 1 - s, w[1] = s, w[2] = 0;
    return std::isfinite(w[0] + w[1] + w[2]);
  }
  const V3 cp = p - cc;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) {
    w[0] = 0, w[1] = 0, w[2] = 1;
    return true;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double s = d2 / (d2 - d6);
    w[0] = 1 - s, w[1] = 0, w[2] = s;
    return std::isfinite(w[0] + w[1] + w[2]);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double s = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    w[0] = 0, w[1] = 1 - s, w[2] = s;
  } else {
    const double den = 1.0 / (va + vb + vc);
    w[1] = vb * den, w[2] = vc * den, w[0] = 1 - w[1] - w[2];
  }
  return std::isfinite(w[0] + w[1] + w[2]);
}

}  // namespace veneer::core::geom
