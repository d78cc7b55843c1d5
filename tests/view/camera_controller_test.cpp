// camera_controller_test.cpp: synthetic mouse and key events move the viewer's camera
// as the controls say (orbit keeps the distance, pan keeps the view direction and
// follows the cursor, zoom, look keeps the eye, fly only with the right button), and
// without events the camera stays bit for bit.
#include <cmath>

#include <gtest/gtest.h>

#include "scene/scene.h"
#include "view/camera_controller.h"

namespace subcull::view {
namespace {

Aabb unit_bounds() {
  Aabb b;
  b.grow(glm::vec3(-1.0f));
  b.grow(glm::vec3(1.0f));
  return b;
}

Camera start_camera() {
  Camera c;
  c.position = {0.0f, 1.0f, 6.0f};
  c.target = {0.0f, 0.5f, 0.0f};
  c.up = {0.0f, 1.0f, 0.0f};
  c.yfov = 0.7f;
  return c;
}

glm::vec3 forward(const Camera& c) { return glm::normalize(c.target - c.position); }

void drag(CameraController& cam, MouseButton b, bool shift, double dx, double dy) {
  cam.cursor(100.0, 100.0);
  cam.button(b, true, shift);
  cam.cursor(100.0 + dx, 100.0 + dy);
  cam.button(b, false, shift);
}

TEST(CameraController, WithoutEventsTheCameraStaysBitForBit) {
  CameraController cam(start_camera(), unit_bounds());
  cam.set_viewport(64, 48);
  cam.cursor(10, 10);
  cam.cursor(50, 20);  // no button held
  cam.advance(0.5);    // no key held
  cam.fly_key(FlyKey::forward, true);
  cam.advance(0.5);    // a key, but not the right button
  EXPECT_TRUE(same_camera(cam.camera(), start_camera()));
}

TEST(CameraController, LeftDragOrbitsAboutTheTarget) {
  const Camera c0 = start_camera();
  CameraController cam(c0, unit_bounds());
  drag(cam, MouseButton::left, false, 40.0, 0.0);
  const Camera c1 = cam.camera();
  EXPECT_EQ(c1.target, c0.target);
  EXPECT_NEAR(glm::length(c1.position - c1.target), glm::length(c0.position - c0.target), 1e-4f);
  EXPECT_NEAR(c1.position.y, c0.position.y, 1e-4f) << "a horizontal drag keeps the height";
  // 40 pixels at 0.005 rad each: the camera turned 0.2 rad about the up axis.
  const glm::vec2 h0(c0.position.x - c0.target.x, c0.position.z - c0.target.z);
  const glm::vec2 h1(c1.position.x - c1.target.x, c1.position.z - c1.target.z);
  EXPECT_NEAR(std::acos(glm::dot(h0, h1) / (glm::length(h0) * glm::length(h1))), 0.2f, 1e-4f);
  EXPECT_LT(c1.position.x, 0.0f) << "dragging right moves the camera to the left";

  // A long vertical drag stops short of the pole instead of flipping over it.
  drag(cam, MouseButton::left, false, 0.0, 5000.0);
  const Camera c2 = cam.camera();
  const float to_up = std::acos(glm::dot(glm::normalize(c2.position - c2.target), c2.up));
  EXPECT_GT(to_up, 0.005f);
  EXPECT_LT(to_up, 0.05f) << "dragging down looks from above";
  EXPECT_TRUE(std::isfinite(c2.position.x) && std::isfinite(c2.position.z));
  EXPECT_NEAR(glm::length(c2.position - c2.target), glm::length(c0.position - c0.target), 1e-3f);
}

TEST(CameraController, MiddleAndShiftLeftDragPanWithTheCursor) {
  const Camera c0 = start_camera();
  for (bool middle : {true, false}) {
    CameraController cam(c0, unit_bounds());
    cam.set_viewport(200, 100);
    drag(cam, middle ? MouseButton::middle : MouseButton::left, !middle, 10.0, -20.0);
    const Camera c1 = cam.camera();
    const glm::vec3 moved = c1.target - c0.target;
    EXPECT_NEAR(glm::length((c1.position - c0.position) - moved), 0.0f, 1e-5f);
    EXPECT_NEAR(glm::length(forward(c1) - forward(c0)), 0.0f, 1e-5f);
    // A pixel at the target's distance: the view's height there over 100 pixels.
    const float pixel = 2.0f * glm::length(c0.position - c0.target) * std::tan(0.35f) / 100.0f;
    EXPECT_NEAR(glm::length(moved), pixel * std::sqrt(10.0f * 10.0f + 20.0f * 20.0f), 1e-4f);
    const glm::vec3 right = glm::normalize(glm::cross(forward(c0), c0.up));
    EXPECT_LT(glm::dot(moved, right), 0.0f) << "the scene follows the cursor to the right";
    EXPECT_LT(moved.y, 0.0f) << "and up";
  }
}

TEST(CameraController, WheelZoomsTowardsTheTarget) {
  const Camera c0 = start_camera();
  CameraController cam(c0, unit_bounds());
  cam.scroll(2.0);
  const Camera c1 = cam.camera();
  const float d0 = glm::length(c0.position - c0.target), d1 = glm::length(c1.position - c1.target);
  EXPECT_NEAR(d1, d0 * 0.85f * 0.85f, 1e-4f);
  EXPECT_NEAR(glm::length(forward(c1) - forward(c0)), 0.0f, 1e-5f);
  cam.scroll(-2.0);
  EXPECT_NEAR(glm::length(cam.camera().position - c0.position), 0.0f, 1e-4f);
  cam.scroll(-1000.0);  // far out, and back in as far as it goes: never through the target
  cam.scroll(1e6);
  EXPECT_GT(glm::length(cam.camera().position - cam.camera().target), 0.0f);
}

TEST(CameraController, RightDragLooksAroundAndFliesWithTheKeys) {
  const Camera c0 = start_camera();
  CameraController cam(c0, unit_bounds());
  drag(cam, MouseButton::right, false, 30.0, 0.0);
  const Camera c1 = cam.camera();
  EXPECT_EQ(c1.position, c0.position);
  EXPECT_NE(c1.target, c0.target);
  EXPECT_GT(glm::dot(forward(c1), glm::normalize(glm::cross(forward(c0), c0.up))), 0.1f) << "turned right";

  cam.set_camera(c0);
  cam.cursor(0, 0);
  cam.button(MouseButton::right, true, false);
  cam.fly_key(FlyKey::forward, true);
  cam.advance(0.5);
  const Camera c2 = cam.camera();
  const float step = 0.5f * cam.fly_speed();
  EXPECT_GT(step, 0.0f);
  EXPECT_NEAR(glm::length(c2.position - (c0.position + step * forward(c0))), 0.0f, 1e-4f);
  EXPECT_NEAR(glm::length(c2.target - (c0.target + step * forward(c0))), 0.0f, 1e-4f);
  cam.fly_key(FlyKey::forward, false);
  cam.fly_key(FlyKey::up, true);
  cam.fly_key(FlyKey::left, true);
  cam.advance(0.25);
  const glm::vec3 moved = cam.camera().position - c2.position;
  EXPECT_GT(moved.y, 0.0f);
  EXPECT_LT(moved.x, 0.0f);
  cam.button(MouseButton::right, false, false);
  const Camera c3 = cam.camera();
  cam.advance(1.0);  // keys still held, the button released: no flight
  EXPECT_TRUE(same_camera(cam.camera(), c3));
}

TEST(CameraController, FFramesTheSceneBounds) {
  CameraController cam(start_camera(), unit_bounds());
  cam.set_viewport(160, 90);
  cam.frame_scene();
  const Camera fit = fit_camera(unit_bounds(), 160.0f / 90.0f);
  EXPECT_TRUE(same_camera(cam.camera(), fit));
}

}  // namespace
}  // namespace subcull::view
