// triangle_test.h: the watertight ray/triangle intersection (Woop, Benthin, Wald 2013).
//
// Shared by the BVH traversal and the brute-force oracle in the tests, so both
// decide every hit identically.
#pragma once
#include <cmath>

#include <glm/glm.hpp>

namespace subcull {

// Per-ray constants of the watertight test: the permuted axes and the shear.
struct WatertightRay {
  glm::vec3 origin;
  int kx, ky, kz;
  float sx, sy, sz;

  WatertightRay(const glm::vec3& o, const glm::vec3& d);
};

// Returns true and sets t, u, v (barycentrics of v1, v2) for a hit with
// tmin <= t < tmax. Back faces hit too.
bool intersect_triangle(const WatertightRay& ray, const glm::vec3& v0, const glm::vec3& v1,
                        const glm::vec3& v2, float tmin, float tmax, float& t, float& u,
                        float& v);

}  // namespace subcull
