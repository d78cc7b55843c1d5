// camera_rays.h: pinhole camera rays, shared by the renderers and the stats ray set.
#pragma once
#include <cstdint>
#include <string>

#include "scene/scene.h"
#include "subcull_layout.h"

namespace subcull {

struct CameraFrame {
  glm::vec3 origin, forward, right, up;  // right/up scaled by tan(fov/2) (and aspect)

  CameraFrame(const Camera& camera, std::uint32_t width, std::uint32_t height);
  // The ray through image position (px, py) in pixels, (0,0) the top-left corner.
  gpu::Ray ray(float px, float py, std::uint32_t width, std::uint32_t height) const;
};

// The scene's camera, or one fitted to its bounds.
Camera scene_camera(const Scene& scene, float aspect);

// "px,py,pz,tx,ty,tz,fov_degrees", as --camera takes it (9 significant digits).
std::string format_camera(const Camera& camera);

}  // namespace subcull
