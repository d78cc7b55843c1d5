// camera_controller.h: the viewer's camera and the mouse and keys that move it, with
// no window library in it, so tests can drive it with synthetic events.
//
// Controls (what the window's callbacks map onto):
//   left drag            orbit about the target (yaw about the camera's up, pitch kept
//                        off the poles)
//   middle / shift+left  pan: camera and target move with the cursor
//   wheel                zoom: towards / away from the target
//   right drag           look around from the eye
//   W A S D / Q E        fly forward, left, back, right / down, up while the right
//                        button is held (speed scales with the scene's size)
//   F                    frame the scene (fit_camera() to its bounds)
// Without events the camera stays bit for bit the one it was given.
#pragma once
#include <array>
#include <cstdint>

#include "common/geometry.h"
#include "scene/scene.h"

namespace subcull::view {

enum class MouseButton { left, middle, right };
enum class FlyKey { forward, back, left, right, down, up };  // W S A D Q E

bool same_camera(const Camera& a, const Camera& b);

class CameraController {
 public:
  CameraController(const Camera& start, const Aabb& scene_bounds);

  const Camera& camera() const { return camera_; }
  void set_camera(const Camera& c) { camera_ = c; }
  // The framebuffer size, for the pan speed and F's aspect.
  void set_viewport(std::uint32_t width, std::uint32_t height);

  // Events, in window pixels (y down) and wheel steps.
  void button(MouseButton b, bool pressed, bool shift);
  void cursor(double x, double y);
  void scroll(double steps);
  void fly_key(FlyKey k, bool pressed);
  // Moves by the fly keys held for `seconds` (only while the right button is down).
  void advance(double seconds);
  void frame_scene();

  // The motions the events map to.
  void orbit(float yaw, float pitch);  // radians
  void pan(float dx, float dy);        // pixels
  void zoom(float steps);              // > 0: closer
  void look(float yaw, float pitch);   // radians
  void fly(const glm::vec3& right_up_forward);  // world units along the camera axes

  float fly_speed() const { return fly_speed_; }  // world units per second

 private:
  Camera camera_;
  Aabb bounds_;
  float fly_speed_ = 1.0f;
  std::uint32_t width_ = 1, height_ = 1;
  bool left_ = false, middle_ = false, right_ = false, shift_ = false;
  bool have_cursor_ = false;
  double last_x_ = 0.0, last_y_ = 0.0;
  std::array<bool, 6> keys_{};
};

}  // namespace subcull::view
