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

// Projects the eight corners with the camera's own pinhole model and returns the
// largest |x| / tan_h and |y| / tan_v: 1 means a corner touches the frame border.
float frame_fill(const Camera& cam, const Aabb& box, float aspect) {
  const glm::vec3 f = glm::normalize(cam.target - cam.position);
  const glm::vec3 r = glm::normalize(glm::cross(f, cam.up));
  const glm::vec3 u = glm::cross(r, f);
  const float tan_v = std::tan(0.5f * cam.yfov), tan_h = tan_v * aspect;
  float fill = 0.0f;
  for (int c = 0; c < 8; ++c) {
    const glm::vec3 p((c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y,
                      (c & 4) ? box.hi.z : box.lo.z);
    const glm::vec3 d = p - cam.position;
    const float z = glm::dot(d, f);
    EXPECT_GT(z, 0.0f) << "corner behind the camera";
    fill = std::max({fill, std::abs(glm::dot(d, r)) / z / tan_h, std::abs(glm::dot(d, u)) / z / tan_v});
  }
  return fill;
}

TEST(FitCamera, FramesAllCornersTightlyFromFrontAbove) {
  Aabb box;
  box.grow(glm::vec3(1, 2, 3));
  box.grow(glm::vec3(3, 8, 5));
  for (float aspect : {16.0f / 9.0f, 1.0f, 0.5f}) {
    const Camera cam = fit_camera(box, aspect);
    EXPECT_EQ(cam.target, box.center());
    EXPECT_GT(cam.position.z, box.hi.z);  // front (+Z), outside the box
    EXPECT_GT(cam.position.y, box.center().y);  // above
    EXPECT_FLOAT_EQ(cam.yfov, 0.8f);
    const float fill = frame_fill(cam, box, aspect);
    EXPECT_LE(fill, 1.0f) << "aspect " << aspect;  // every corner in the frame
    EXPECT_GT(fill, 0.9f) << "aspect " << aspect;  // and not much room left
  }
}

}  // namespace
}  // namespace subcull::test
