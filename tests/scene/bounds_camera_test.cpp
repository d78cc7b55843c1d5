// bounds_camera_test.cpp: Scene::bounds() and fit_camera().
#include <cmath>

#include "scene_test_util.h"

namespace subcull::test {
namespace {

TEST(SceneBounds, CoversOnlyVerticesUsedByTriangles) {
  Scene scene;
  scene.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, -2}, {100, 100, 100}};
  scene.triangles = {{0, 1, 2}};
  const Aabb box = scene.bounds();
  EXPECT_EQ(box.lo, glm::vec3(0, 0, -2));
  EXPECT_EQ(box.hi, glm::vec3(1, 1, 0));
  EXPECT_TRUE(Scene{}.bounds().empty());
}

TEST(FitCamera, FramesTheBoundingSphereFromFrontAbove) {
  Aabb box;
  box.grow(glm::vec3(1, 2, 3));
  box.grow(glm::vec3(3, 4, 5));  // center (2,3,4), radius sqrt(3)
  const float radius = std::sqrt(3.0f);
  const Camera wide = fit_camera(box, 16.0f / 9.0f);
  EXPECT_EQ(wide.target, glm::vec3(2, 3, 4));
  EXPECT_GT(wide.position.z, 4.0f);  // front (+Z)
  EXPECT_GT(wide.position.y, 3.0f);  // above
  EXPECT_FLOAT_EQ(wide.yfov, 0.8f);
  // Wide image: the vertical fov limits, the sphere just fits it.
  EXPECT_NEAR(glm::length(wide.position - wide.target), radius / std::sin(0.4f), 1e-4f);
  // Tall image: the horizontal fov is narrower, so the camera backs off.
  const Camera tall = fit_camera(box, 0.5f);
  const float half_h = std::atan(std::tan(0.4f) * 0.5f);
  EXPECT_NEAR(glm::length(tall.position - tall.target), radius / std::sin(half_h), 1e-4f);
}

}  // namespace
}  // namespace subcull::test
