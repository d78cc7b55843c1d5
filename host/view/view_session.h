// view_session.h: what the viewer does between two presented frames, without a
// window: the camera, the culling options the keys switch, one GpuRenderer per
// culling configuration (the same renderer as `subcull render`), and the progressive
// accumulation, which restarts whenever the camera, the image size or the culling
// changes.
//
// Each frame traces one sample per pixel with the next sample index, so after N frames
// of an unchanged view the image is bit for bit a render of N samples. The heatmap
// (H) shows the accumulated traversal cost and changes nothing else.
//
// Masks for a culling configuration not seen before are built on the first frame that
// needs them. With background_builds (the viewer), a build after the first frame runs
// on a worker thread while the frames go on with the configuration shown so far; the
// first frame after it is done switches (and restarts the accumulation). A build the
// keys have moved away from meanwhile is cancelled, and so is one still running when
// the session ends. Without background_builds (tests, and the first frame) the frame
// waits for the build. T (triangle masks) needs no full build when the other side of
// the toggle is kept: its triangle masks are added to it (add_triangle_masks()) or,
// switching them off, dropped at once.
#pragma once
#include <atomic>
#include <cstdint>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "bvh/bvh.h"
#include "cull/culling.h"
#include "cull/mask_scene.h"
#include "gpu/vulkan_context.h"
#include "render/gpu_render.h"
#include "scene/scene.h"
#include "view/accumulator.h"
#include "view/camera_controller.h"

namespace subcull::view {

struct SessionSettings {
  std::uint32_t width = 640, height = 480;
  std::uint32_t max_depth = 4, seed = 1;
  std::uint32_t max_paths = 1u << 20;
  // Rendered at 1/downscale of the window's width and height (rounded up), each pixel
  // shown as downscale x downscale window pixels: 1..kMaxDownscale (keys - and =).
  std::uint32_t downscale = 1;
  std::uint32_t threads = 0;       // mask builds
  std::optional<Camera> camera;    // else the scene's, or a fit
  CullConfig cull;                 // the culling at the start (ray_mask none: off)
  // Samples per pixel at which an unchanged view stops tracing (render --spp's limit).
  std::uint32_t max_samples = kMaxSamplesPerPixel;
  bool background_builds = false;  // build masks on a worker thread after the first frame
  // For tests: a background build waits for this before it starts (default: ready).
  std::shared_future<void> build_gate;
};

inline constexpr std::uint32_t kMaxDownscale = 8;

// The window's image from a rendered one: each pixel repeated factor x factor times,
// cut to width x height (the last row and column of blocks may be partial).
Image upscale_nearest(const Image& image, std::uint32_t factor, std::uint32_t width, std::uint32_t height);

struct FrameStats {
  bool restarted = false;          // this frame began a new accumulation
  bool converged = false;          // the view holds max_samples already: nothing traced
  std::string culling;             // the configuration this frame shows ("off" or CullConfig::name())
  std::string building;            // the configuration asked for whose masks are not built yet, if any
  std::uint32_t samples = 0;       // accumulated, this frame's included
  double render_seconds = 0.0;     // the render call
  TraceCounters counters;          // all ray kinds of this frame
  double culled_share() const {
    return counters.box_hits ? double(counters.children_culled) / double(counters.box_hits) : 0.0;
  }
};

class ViewSession {
 public:
  // The scene and BVH must outlive the session.
  ViewSession(gpu::VulkanContext& ctx, const Scene& scene, const WideBvh& bvh, const SessionSettings& settings);
  ~ViewSession();  // cancels a background build and waits for it to stop
  ViewSession(const ViewSession&) = delete;
  ViewSession& operator=(const ViewSession&) = delete;

  CameraController& controller() { return controller_; }
  const Camera& camera() const { return controller_.camera(); }
  void resize(std::uint32_t width, std::uint32_t height);  // the window's size
  // The rendered image's size: the window's divided by downscale(), rounded up.
  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }
  std::uint32_t downscale() const { return downscale_; }
  void coarser();  // -: one step larger pixels (up to kMaxDownscale); a restart
  void finer();    // =: one step smaller pixels (down to 1); a restart

  void cycle_culling();   // C: off -> LUT with the optimized codebook -> the frequency one -> raw masks -> off
  void toggle_res();      // R: 4 <-> 6 (applies while culling is on)
  void cycle_mask_build();  // M: exact -> approx1 -> approx2 -> approx3 -> exact (the paper's hierarchical masks)
  void toggle_heatmap();  // H
  void toggle_triangle_masks();  // T: the triangle-mask extension (applies while culling is on)
  bool heatmap() const { return heatmap_; }
  CullConfig culling() const;  // the configuration the keys ask for
  std::string culling_name() const;  // "off" or CullConfig::name()
  // The configuration the accumulation shows: culling_name() once its masks are built.
  const std::string& shown_culling_name() const { return view_culling_; }
  // Waits for a background build, if one runs (the next frame then takes it: switches
  // to it, or drops it if it was cancelled).
  void wait_for_build();

  // Traces one more sample per pixel (first restarting the accumulation if the view
  // changed since the last frame).
  // Once the view holds max_samples, a frame traces nothing and says converged.
  FrameStats render_frame();
  std::uint32_t samples() const { return accumulator_.samples(); }
  std::uint64_t restarts() const { return restarts_; }  // accumulations begun after the first
  std::uint64_t frames() const { return frames_; }

  // X: the culling of the camera ray through pixel (px, py) of the view, as geometry
  // (ray_cull_scene(), `subcull masks --ray`), with the culling shown. InputError when
  // culling is off or the pixel is outside the view.
  Scene ray_culling(std::uint32_t px, std::uint32_t py, RayCullSummary* summary = nullptr);

  Image average() const { return accumulator_.average(); }
  Image display() const;  // the average, or the cost heatmap with H
  Image window_image() const;  // display() at the window's size (upscale_nearest())

 private:
  // The configuration to render now: `wanted` when its masks are ready (built here,
  // or found done), else the one shown so far while a background build runs.
  std::string ready_culling(const std::string& wanted, const CullConfig& config);
  void collect_build();  // a finished background build into cull_data_
  // The culling data of a configuration built before, made the most recent; nullptr
  // when it is not kept.
  std::shared_ptr<const CullData> kept_cull(const std::string& name);
  void keep_cull(const std::string& name, CullData cull);
  GpuRenderer& renderer(const std::string& name);

  gpu::VulkanContext& ctx_;
  const Scene& scene_;
  const WideBvh& bvh_;
  SessionSettings settings_;
  std::uint32_t window_width_, window_height_;
  std::uint32_t downscale_;
  std::uint32_t width_, height_;  // rendered
  CameraController controller_;
  int mode_ = 0;  // C: 0 off, 1 LUT + optimized codebook, 2 LUT + frequency codebook, 3 LUT + raw masks
  CullConfig keys_;  // the rest of the culling as R, M and T set it (resolution, mask build, triangle masks)
  bool heatmap_ = false;

  // The culling data of the latest configurations, most recent first, so that
  // switching back needs no build (a few, so that memory stays bounded on large scenes).
  // Shared, so a background build can read a kept twin (triangle masks added to it)
  // that the list drops meanwhile.
  std::list<std::pair<std::string, std::shared_ptr<const CullData>>> cull_data_;
  std::string building_;                       // the background build's configuration, if any
  std::future<CullData> build_;
  std::shared_ptr<std::atomic<bool>> build_cancel_;  // the running build's cancel flag
  // The renderers of the latest configurations, most recent first (each holds its
  // own scene copy and path state on the device, so only two are kept).
  std::list<std::pair<std::string, std::unique_ptr<GpuRenderer>>> renderers_;

  Accumulator accumulator_;
  bool started_ = false;
  Camera view_camera_;  // the view the accumulation is of
  std::string view_culling_;
  std::uint64_t restarts_ = 0, frames_ = 0;
};

}  // namespace subcull::view
