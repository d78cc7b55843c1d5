// sampling.h: deterministic random numbers and the sampling routines of the integrator.
//
// A counter-based hash (PCG) seeded by (seed, pixel, sample, dimension), so a pixel's
// samples do not depend on thread scheduling; the GLSL kernels use the same hash.
#pragma once
#include <cmath>
#include <cstdint>

#include <glm/glm.hpp>

namespace subcull {

inline std::uint32_t pcg_hash(std::uint32_t v) {
  std::uint32_t state = v * 747796405u + 2891336453u;
  std::uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// A stream of uniform floats in [0, 1) for one (seed, pixel, sample).
struct Rng {
  std::uint32_t state;
  Rng(std::uint32_t seed, std::uint32_t pixel, std::uint32_t sample)
      : state(pcg_hash(seed ^ pcg_hash(pixel ^ pcg_hash(sample)))) {}
  float next() {
    state = pcg_hash(state);
    return float(state >> 8) * (1.0f / 16777216.0f);
  }
};

// An orthonormal basis around a unit normal (Duff et al. 2017).
inline void orthonormal_basis(const glm::vec3& n, glm::vec3& t, glm::vec3& b) {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z);
  const float c = n.x * n.y * a;
  t = glm::vec3(1.0f + sign * n.x * n.x * a, sign * c, -sign * n.x);
  b = glm::vec3(c, sign + n.y * n.y * a, -n.y);
}

// Cosine-weighted direction on the hemisphere of unit normal n.
inline glm::vec3 sample_cosine_hemisphere(const glm::vec3& n, float u1, float u2) {
  const float r = std::sqrt(u1), phi = 6.2831853f * u2;
  glm::vec3 t, b;
  orthonormal_basis(n, t, b);
  return glm::normalize(r * std::cos(phi) * t + r * std::sin(phi) * b +
                        std::sqrt(std::max(0.0f, 1.0f - u1)) * n);
}

}  // namespace subcull
