// triangle_test.cpp: the watertight ray/triangle test of Woop, Benthin and Wald,
// "Watertight Ray/Triangle Intersection", JCGT 2(1), 2013, without back-face culling.
//
// The GLSL twin copies this arithmetic operation for operation: every expression is
// a single float operation in the order written, and only the edge-function fallback
// uses double precision. No FMA contraction: the default x86-64 target has no FMA
// instructions (a build for one needs -ffp-contract=off), and in GLSL the shear, the
// edge functions and the distance must be `precise`: a fused a*b - c*d loses the
// antisymmetry that makes shared edges watertight.
#include "trace/triangle_test.h"

#include <utility>

namespace subcull {

WatertightRay::WatertightRay(const glm::vec3& o, const glm::vec3& d) : origin(o) {
  // kz: the axis of largest |d| (the first one on ties). kx, ky follow it cyclically
  // and swap when d[kz] < 0 to keep the triangles' winding.
  kz = 0;
  if (std::abs(d.y) > std::abs(d[kz])) kz = 1;
  if (std::abs(d.z) > std::abs(d[kz])) kz = 2;
  kx = kz + 1 == 3 ? 0 : kz + 1;
  ky = kx + 1 == 3 ? 0 : kx + 1;
  if (d[kz] < 0.0f) std::swap(kx, ky);
  sx = d[kx] / d[kz];
  sy = d[ky] / d[kz];
  sz = 1.0f / d[kz];
}

bool intersect_triangle(const WatertightRay& ray, const glm::vec3& v0, const glm::vec3& v1,
                        const glm::vec3& v2, float tmin, float tmax, float& t, float& u, float& v) {
  // Vertices relative to the origin, sheared so the ray runs along +z.
  const glm::vec3 a = v0 - ray.origin;
  const glm::vec3 b = v1 - ray.origin;
  const glm::vec3 c = v2 - ray.origin;
  const float ax = a[ray.kx] - ray.sx * a[ray.kz];
  const float ay = a[ray.ky] - ray.sy * a[ray.kz];
  const float bx = b[ray.kx] - ray.sx * b[ray.kz];
  const float by = b[ray.ky] - ray.sy * b[ray.kz];
  const float cx = c[ray.kx] - ray.sx * c[ray.kz];
  const float cy = c[ray.ky] - ray.sy * c[ray.kz];

  // Scaled barycentrics: the 2D edge functions of the edges opposite v0, v1, v2.
  float e0 = cx * by - cy * bx;
  float e1 = ax * cy - ay * cx;
  float e2 = bx * ay - by * ax;
  // On an edge in float: decide it exactly (products of floats are exact in double).
  if (e0 == 0.0f || e1 == 0.0f || e2 == 0.0f) {
    e0 = static_cast<float>(static_cast<double>(cx) * static_cast<double>(by) -
                            static_cast<double>(cy) * static_cast<double>(bx));
    e1 = static_cast<float>(static_cast<double>(ax) * static_cast<double>(cy) -
                            static_cast<double>(ay) * static_cast<double>(cx));
    e2 = static_cast<float>(static_cast<double>(bx) * static_cast<double>(ay) -
                            static_cast<double>(by) * static_cast<double>(ax));
  }
  // Inside when no edge function has a sign opposite to another (both faces hit).
  if ((e0 < 0.0f || e1 < 0.0f || e2 < 0.0f) && (e0 > 0.0f || e1 > 0.0f || e2 > 0.0f)) return false;
  const float det = e0 + e1 + e2;
  if (det == 0.0f) return false;  // parallel to the ray or degenerate

  // Distance: the barycentric blend of the scaled z of the vertices, then divided by
  // det (one reciprocal, as in the paper). NaN compares false and misses.
  const float az = ray.sz * a[ray.kz];
  const float bz = ray.sz * b[ray.kz];
  const float cz = ray.sz * c[ray.kz];
  const float scaled_t = e0 * az + e1 * bz + e2 * cz;
  const float inv_det = 1.0f / det;
  const float hit_t = scaled_t * inv_det;
  if (!(hit_t >= tmin && hit_t < tmax)) return false;
  t = hit_t;
  u = e1 * inv_det;
  v = e2 * inv_det;
  return true;
}

}  // namespace subcull
