// path_shading_test.cpp: the integrator's own math, which replaces the builtins whose
// rounding a driver chooses (shaders/shared/path_shading.h): it must still be the math
// it replaces. (That it rounds alike on both renderers is render.RenderGpuTest's.)
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "path_shading.h"

namespace subcull {
namespace {

namespace sh = gpu::shading;

// Every 2^-24 step of [0, 1) that path_random() can return, in strides, and the
// quarter turns and their neighbours, where the reduction changes quadrant.
TEST(PathShading, CosSinTurnsIsCosAndSinOfTwoPiU) {
  double worst = 0.0;
  auto check = [&](float u) {
    const glm::vec2 cs = sh::cos_sin_turns(u);
    const double phi = 2.0 * std::numbers::pi * double(u);
    const double err = std::max(std::abs(double(cs.x) - std::cos(phi)), std::abs(double(cs.y) - std::sin(phi)));
    worst = std::max(worst, err);
    ASSERT_LT(err, 2.5e-7) << "u = " << u;
  };
  for (std::uint32_t i = 0; i < (1u << 24); i += 97) check(float(i) * (1.0f / 16777216.0f));
  for (float quarter : {0.0f, 0.125f, 0.25f, 0.375f, 0.5f, 0.625f, 0.75f, 0.875f, 1.0f}) {
    check(quarter);
    if (quarter > 0.0f) check(std::nextafter(quarter, 0.0f));
    if (quarter < 1.0f) check(std::nextafter(quarter, 1.0f));
  }
  std::printf("  largest error %.3g\n", worst);
}

TEST(PathShading, Dot3Normalize3AndReflect3AreDotNormalizeAndReflect) {
  const glm::vec3 a(0.3f, -2.0f, 7.5f), b(-1.25f, 0.5f, 4.0f);
  EXPECT_FLOAT_EQ(sh::dot3(a, b), glm::dot(a, b));
  const glm::vec3 n = sh::normalize3(a);
  EXPECT_NEAR(glm::length(n), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(n, glm::normalize(a)), 1.0f, 1e-6f);
  const glm::vec3 i = glm::normalize(glm::vec3(0.2f, 0.1f, -1.0f)), h = glm::normalize(glm::vec3(-0.3f, 0.2f, 1.0f));
  const glm::vec3 expected = glm::reflect(i, h), got = sh::reflect3(i, h);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], expected[k], 1e-6f);
}

}  // namespace
}  // namespace subcull
