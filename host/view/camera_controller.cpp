#include "view/camera_controller.h"

#include <algorithm>
#include <cmath>

namespace subcull::view {

namespace {

constexpr float kRadiansPerPixel = 0.005f;
constexpr float kZoomPerStep = 0.85f;
constexpr float kMinPole = 0.01f;  // radians kept between the view and the up axis

// A unit vector perpendicular to n.
glm::vec3 any_perpendicular(const glm::vec3& n) {
  const glm::vec3 a = std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  return glm::normalize(glm::cross(n, a));
}

// `dir` turned by `yaw` about `up` and tilted by `pitch` towards `up`, its angle to
// `up` kept in [kMinPole, pi - kMinPole]; same length.
glm::vec3 turn(const glm::vec3& dir, const glm::vec3& up_axis, float yaw, float pitch) {
  const float length = glm::length(dir);
  const glm::vec3 up = glm::normalize(up_axis);
  const glm::vec3 d = dir / length;
  glm::vec3 h = d - glm::dot(d, up) * up;
  h = glm::length(h) > 1e-6f ? glm::normalize(h) : any_perpendicular(up);
  const float pole = std::acos(std::clamp(glm::dot(d, up), -1.0f, 1.0f));
  const float new_pole = std::clamp(pole - pitch, kMinPole, 3.14159265f - kMinPole);
  // Yaw: rotate h about up (Rodrigues; h is perpendicular to up).
  const glm::vec3 side = glm::cross(up, h);
  const glm::vec3 h2 = std::cos(yaw) * h + std::sin(yaw) * side;
  return length * (std::sin(new_pole) * h2 + std::cos(new_pole) * up);
}

}  // namespace

bool same_camera(const Camera& a, const Camera& b) {
  return a.position == b.position && a.target == b.target && a.up == b.up && a.yfov == b.yfov;
}

CameraController::CameraController(const Camera& start, const Aabb& scene_bounds)
    : camera_(start), bounds_(scene_bounds) {
  const glm::vec3 e = scene_bounds.empty() ? glm::vec3(1.0f) : scene_bounds.extent();
  const float size = glm::length(e);
  fly_speed_ = std::isfinite(size) && size > 0.0f ? 0.25f * size : 1.0f;
}

void CameraController::set_viewport(std::uint32_t width, std::uint32_t height) {
  width_ = std::max(width, 1u);
  height_ = std::max(height, 1u);
}

void CameraController::button(MouseButton b, bool pressed, bool shift) {
  (b == MouseButton::left ? left_ : b == MouseButton::middle ? middle_ : right_) = pressed;
  shift_ = shift;
}

void CameraController::cursor(double x, double y) {
  const float dx = float(x - last_x_), dy = float(y - last_y_);
  const bool first = !have_cursor_;
  last_x_ = x;
  last_y_ = y;
  have_cursor_ = true;
  if (first || (dx == 0.0f && dy == 0.0f)) return;
  if (middle_ || (left_ && shift_))
    pan(dx, dy);
  else if (left_)
    orbit(-dx * kRadiansPerPixel, -dy * kRadiansPerPixel);
  else if (right_)
    look(-dx * kRadiansPerPixel, -dy * kRadiansPerPixel);
}

void CameraController::scroll(double steps) { zoom(float(steps)); }

void CameraController::fly_key(FlyKey k, bool pressed) { keys_[std::size_t(k)] = pressed; }

void CameraController::advance(double seconds) {
  if (!right_ || !(seconds > 0.0)) return;
  auto held = [&](FlyKey k) { return keys_[std::size_t(k)] ? 1.0f : 0.0f; };
  const glm::vec3 axes(held(FlyKey::right) - held(FlyKey::left), held(FlyKey::up) - held(FlyKey::down),
                       held(FlyKey::forward) - held(FlyKey::back));
  if (axes == glm::vec3(0.0f)) return;
  fly(axes * (fly_speed_ * float(std::min(seconds, 1.0))));
}

void CameraController::frame_scene() { camera_ = fit_camera(bounds_, float(width_) / float(height_)); }

void CameraController::orbit(float yaw, float pitch) {
  camera_.position = camera_.target + turn(camera_.position - camera_.target, camera_.up, yaw, -pitch);
}

void CameraController::look(float yaw, float pitch) {
  camera_.target = camera_.position + turn(camera_.target - camera_.position, camera_.up, yaw, pitch);
}

void CameraController::pan(float dx, float dy) {
  const glm::vec3 offset = camera_.position - camera_.target;
  const glm::vec3 forward = -glm::normalize(offset);
  const glm::vec3 right = glm::normalize(glm::cross(forward, camera_.up));
  const glm::vec3 up = glm::cross(right, forward);
  // One pixel at the target's distance.
  const float pixel = 2.0f * glm::length(offset) * std::tan(0.5f * camera_.yfov) / float(height_);
  const glm::vec3 move = (-dx * right + dy * up) * pixel;
  camera_.position += move;
  camera_.target += move;
}

void CameraController::zoom(float steps) {
  const glm::vec3 offset = camera_.position - camera_.target;
  const float distance = glm::length(offset);
  // Never through the target, never out to infinity.
  const float farthest = std::max(distance, 1e4f * fly_speed_);
  const float new_distance = std::clamp(distance * std::pow(kZoomPerStep, steps), 1e-4f * fly_speed_, farthest);
  camera_.position = camera_.target + offset * (new_distance / distance);
}

void CameraController::fly(const glm::vec3& v) {
  const glm::vec3 forward = glm::normalize(camera_.target - camera_.position);
  const glm::vec3 right = glm::normalize(glm::cross(forward, camera_.up));
  const glm::vec3 up = glm::cross(right, forward);
  const glm::vec3 move = v.x * right + v.y * up + v.z * forward;
  camera_.position += move;
  camera_.target += move;
}

}  // namespace subcull::view
