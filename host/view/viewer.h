// viewer.h: `subcull view`: a GLFW window with a Vulkan surface, the progressive
// ViewSession shown in it frame by frame through the Presenter, GLFW's mouse and key
// callbacks mapped onto the CameraController and the session's switches, and the
// title bar showing samples, ms per frame, rays per second and the share of box hits
// culled.
//
// Keys: C culling mode, R mask resolution 4 / 6, H traversal-cost heatmap, P
// screenshot (EXR and PNG), F frame the scene, Esc quit; the mouse as in
// camera_controller.h. Scriptable: `frames` frames, then `screenshot`, then exit.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "bvh/bvh.h"
#include "gpu/vulkan_context.h"
#include "scene/scene.h"
#include "view/view_session.h"

struct GLFWwindow;

namespace subcull::view {

struct ViewerOptions {
  SessionSettings session;    // width, height: the window's size at the start
  std::string title = "subcull view";
  int device_index = -1;
  bool validation = false;
  std::uint32_t frames = 0;   // 0: until the window is closed
  std::string screenshot;     // after the last frame: FILE.exr and FILE.png (FILE without the extension)
  float orbit_degrees = 0.0f;  // a scripted camera path: orbit this much after each frame
};

// What the run did, for the summary line and the benchmark.
struct ViewerReport {
  std::uint64_t frames = 0;    // presented
  std::uint32_t samples = 0;   // in the last accumulation
  std::uint64_t restarts = 0;
  std::uint32_t width = 0, height = 0;  // rendered, at the end
  std::uint32_t downscale = 1;          // at the end: the window is this many times larger
  Camera camera;               // at the end
  std::string culling;         // at the end
  // Over the frames after the first (the first compiles shaders), or the first alone.
  double seconds_per_frame = 0.0;
  double render_seconds_per_frame = 0.0;  // of it in GpuRenderer::render (the rest: accumulate, tone map, present)
  double rays_per_second = 0.0;
  double culled_share = 0.0;   // children culled / box hits
  std::uint32_t validation_errors = 0, validation_warnings = 0;
};

class Viewer {
 public:
  // Opens the window and the Vulkan context on it. RuntimeError (one line) when
  // there is no display (with how to use Xvfb), no Vulkan, or no device that can
  // present to the window.
  explicit Viewer(const ViewerOptions& options);
  ~Viewer();
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  gpu::VulkanContext& context() { return *ctx_; }
  // Runs until the window closes, Esc, or `frames` frames.
  ViewerReport run(const Scene& scene, const WideBvh& bvh);

 private:
  struct Input;
  void save_screenshot(const std::string& stem, const Image& image, const std::vector<std::uint8_t>& rgba,
                       std::uint32_t width, std::uint32_t height);
  // X: writes subcull-view-ray-N.obj, the culling of the ray under the cursor (N the
  // first free number after `number`, which it advances), and says so on stderr; or why not.
  void write_ray_culling(ViewSession& session, std::uint32_t& number);
  void install_callbacks();

  ViewerOptions options_;
  bool glfw_ = false;
  GLFWwindow* window_ = nullptr;
  std::unique_ptr<gpu::VulkanContext> ctx_;
};

}  // namespace subcull::view
