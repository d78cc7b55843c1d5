#include "render/camera_rays.h"

#include <cmath>
#include <cstdio>
#include <limits>

namespace subcull {

CameraFrame::CameraFrame(const Camera& camera, std::uint32_t width, std::uint32_t height) {
  origin = camera.position;
  forward = glm::normalize(camera.target - camera.position);
  const glm::vec3 r = glm::normalize(glm::cross(forward, camera.up));
  const float tan_half = std::tan(0.5f * camera.yfov);
  const float aspect = float(width) / float(height);
  right = r * (tan_half * aspect);
  up = glm::cross(r, forward) * tan_half;
}

gpu::Ray CameraFrame::ray(float px, float py, std::uint32_t width, std::uint32_t height) const {
  const float sx = 2.0f * px / float(width) - 1.0f;
  const float sy = 1.0f - 2.0f * py / float(height);
  gpu::Ray r;
  r.origin = origin;
  r.tmin = 0.0f;
  r.dir = glm::normalize(forward + sx * right + sy * up);
  r.tmax = std::numeric_limits<float>::infinity();
  return r;
}

Camera scene_camera(const Scene& scene, float aspect) {
  return scene.camera ? *scene.camera : fit_camera(scene.bounds(), aspect);
}

std::string format_camera(const Camera& c) {
  char text[256];
  std::snprintf(text, sizeof text, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", double(c.position.x), double(c.position.y),
                double(c.position.z), double(c.target.x), double(c.target.y), double(c.target.z),
                double(c.yfov) * 180.0 / 3.14159265358979);
  return text;
}

}  // namespace subcull
