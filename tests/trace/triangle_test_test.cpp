// triangle_test_test.cpp: the watertight ray/triangle test on its own.
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "trace/triangle_test.h"

namespace subcull {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

struct Result {
  bool hit = false;
  float t = 0.0f, u = 0.0f, v = 0.0f;
};

Result shoot(const glm::vec3& o, const glm::vec3& d, const glm::vec3& a, const glm::vec3& b,
             const glm::vec3& c, float tmin = 0.0f, float tmax = kInf) {
  Result r;
  r.hit = intersect_triangle(WatertightRay(o, d), a, b, c, tmin, tmax, r.t, r.u, r.v);
  return r;
}

const glm::vec3 kA{0, 0, 0}, kB{4, 0, 0}, kC{0, 4, 0};

TEST(TriangleTest, HitsWithDistanceAndBarycentrics) {
  // Through (1, 2, 0): u (weight of b) = 1/4, v (weight of c) = 1/2.
  const Result r = shoot({1, 2, 5}, {0, 0, -1}, kA, kB, kC);
  ASSERT_TRUE(r.hit);
  EXPECT_FLOAT_EQ(r.t, 5.0f);
  EXPECT_FLOAT_EQ(r.u, 0.25f);
  EXPECT_FLOAT_EQ(r.v, 0.5f);
  // Unnormalized oblique direction: t is in units of |d|; through (1.5, 1, 0).
  const Result s = shoot({1, 2, 5}, {0.25f, -0.5f, -2.5f}, kA, kB, kC);
  ASSERT_TRUE(s.hit);
  EXPECT_FLOAT_EQ(s.t, 2.0f);
  EXPECT_FLOAT_EQ(s.u, 0.375f);
  EXPECT_FLOAT_EQ(s.v, 0.25f);
}

TEST(TriangleTest, HitsBothFaces) {
  const Result front = shoot({1, 2, 5}, {0, 0, -1}, kA, kB, kC);
  const Result back = shoot({1, 2, -5}, {0, 0, 1}, kA, kB, kC);
  const Result flipped = shoot({1, 2, 5}, {0, 0, -1}, kA, kC, kB);
  ASSERT_TRUE(front.hit && back.hit && flipped.hit);
  EXPECT_EQ(back.t, front.t);
  EXPECT_EQ(flipped.t, front.t);
  EXPECT_EQ(flipped.u, front.v);  // the roles of b and c swap
  EXPECT_EQ(flipped.v, front.u);
}

TEST(TriangleTest, SegmentIsHalfOpen) {
  const glm::vec3 o{1, 1, 3}, d{0.1f, 0.2f, -1.3f};
  const Result r = shoot(o, d, kA, kB, kC);
  ASSERT_TRUE(r.hit);
  EXPECT_FALSE(shoot(o, d, kA, kB, kC, 0.0f, r.t).hit);  // t < tmax strictly
  EXPECT_TRUE(shoot(o, d, kA, kB, kC, 0.0f, std::nextafter(r.t, kInf)).hit);
  EXPECT_TRUE(shoot(o, d, kA, kB, kC, r.t, kInf).hit);  // tmin <= t
  EXPECT_FALSE(shoot(o, d, kA, kB, kC, std::nextafter(r.t, kInf), kInf).hit);
  // Behind the origin: only with a negative tmin.
  EXPECT_FALSE(shoot(o, -d, kA, kB, kC).hit);
  const Result behind = shoot(o, -d, kA, kB, kC, -kInf, kInf);
  ASSERT_TRUE(behind.hit);
  EXPECT_EQ(behind.t, -r.t);
}

TEST(TriangleTest, Misses) {
  EXPECT_FALSE(shoot({3, 3, 5}, {0, 0, -1}, kA, kB, kC).hit);                // outside the hypotenuse
  EXPECT_FALSE(shoot({-0.5f, 1, 5}, {0, 0, -1}, kA, kB, kC).hit);            // outside an edge
  EXPECT_FALSE(shoot({-1, 1, 0}, {1, 0.1f, 0}, kA, kB, kC).hit);             // in the plane
  EXPECT_FALSE(shoot({1, 1, 5}, {0, 0, -1}, kA, kB, {8, 0, 0}).hit);         // degenerate
  EXPECT_FALSE(shoot({1, 1, 5}, {0, 0, 0}, kA, kB, kC).hit);                 // no direction
  EXPECT_FALSE(shoot({1, 1, 5}, {0, 0, std::nanf("")}, kA, kB, kC).hit);     // NaN direction
  EXPECT_FALSE(shoot({1, 1, 5}, {0, 0, -1}, kA, kB, kC, 0.0f, 4.0f).hit);    // beyond tmax
}

// The float edge function rounds to 0 here although the origin is 2^-46 off the edge
// b-c (exactly): the double-precision fallback decides the side, so exactly one of
// the two triangles on either side of the edge is hit. Without the fallback both are.
TEST(TriangleTest, DoubleFallbackDecidesTheSideOfAnEdge) {
  const float e23 = std::ldexp(1.0f, -23), e22 = std::ldexp(1.0f, -22);
  const glm::vec3 b{-1.0f, -(1.0f + e23), 1.0f}, c{1.0f + e23, 1.0f + e22, 1.0f};
  ASSERT_EQ(c.x * b.y - c.y * b.x, 0.0f);  // the float edge function vanishes
  const glm::vec3 inside{-1.0f, 1.0f, 1.0f}, outside{1.0f, -1.0f, 1.0f};
  const glm::vec3 o{0, 0, 0}, d{0, 0, 1};
  EXPECT_TRUE(shoot(o, d, inside, b, c).hit);
  EXPECT_FALSE(shoot(o, d, outside, b, c).hit);
  EXPECT_TRUE(shoot(o, d, inside, c, b).hit);  // either winding
  EXPECT_FALSE(shoot(o, d, outside, c, b).hit);
}

// Rays through exact points of a shared edge, and through a shared vertex, of planar
// triangles never pass between them.
TEST(TriangleTest, SharedEdgesAndVerticesDoNotLeak) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> coord(-8.0f, 8.0f), height(0.5f, 20.0f), side(0.1f, 8.0f);
  std::uniform_int_distribution<int> sixteenth(-128, 128), step(1, 15);
  int rays = 0;
  for (int pair = 0; pair < 200; ++pair) {
    // Edge a-b with coordinates in 1/16, so a + k/16 (b - a) is exact.
    const glm::vec3 a(static_cast<float>(sixteenth(rng)) / 16.0f, static_cast<float>(sixteenth(rng)) / 16.0f, 0.0f);
    glm::vec3 b(static_cast<float>(sixteenth(rng)) / 16.0f, static_cast<float>(sixteenth(rng)) / 16.0f, 0.0f);
    if (b == a) b.x += 1.0f;
    const glm::vec3 mid = 0.5f * (a + b);
    const glm::vec3 normal(-(b - a).y, (b - a).x, 0.0f);  // in the plane, across the edge
    // The third vertices lie on opposite sides of the edge, shifted along it.
    const glm::vec3 c = mid + side(rng) * normal + coord(rng) / 8.0f * (b - a);
    const glm::vec3 e = mid - side(rng) * normal + coord(rng) / 8.0f * (b - a);
    for (int k = 0; k < 20; ++k) {
      const float s = static_cast<float>(step(rng)) / 16.0f;
      const glm::vec3 p = a + s * (b - a);
      const glm::vec3 o(coord(rng), coord(rng), (k % 2 ? 1.0f : -1.0f) * height(rng));
      const glm::vec3 d = p - o;
      ++rays;
      EXPECT_TRUE(shoot(o, d, a, b, c).hit || shoot(o, d, b, a, e).hit)
          << "edge leak: pair " << pair << " ray " << k;
      // Through the vertex a, shared by a fan around it.
      const glm::vec3 dv = a - o;
      glm::vec3 rim[6];
      for (int f = 0; f < 6; ++f) {
        const float angle = static_cast<float>(f) * 1.0471976f;
        rim[f] = a + glm::vec3(std::cos(angle), std::sin(angle), 0.0f);
      }
      bool any = false;
      for (int f = 0; f < 6; ++f) any = any || shoot(o, dv, a, rim[f], rim[(f + 1) % 6]).hit;
      EXPECT_TRUE(any) << "vertex leak: pair " << pair << " ray " << k;
    }
  }
  EXPECT_EQ(rays, 4000);
}

}  // namespace
}  // namespace subcull
