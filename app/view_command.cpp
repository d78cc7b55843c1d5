// view_command.cpp: `subcull view SCENE`: the interactive viewer (host/view/viewer.h)
// on the renderer of `subcull render`, with the same scene, camera and culling options.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "bvh/bvh.h"
#include "cli.h"
#include "commands.h"
#include "common/error.h"
#include "cull/culling.h"
#include "render/camera_rays.h"
#include "render_options.h"
#include "scene/scene.h"
#include "view/viewer.h"
#include "wavefront_layout.h"

namespace subcull::app {

namespace {

constexpr const char* kUsage = R"(usage: subcull view [SCENE] [options]

Opens a window and path traces SCENE progressively with the renderer of `subcull
render`: one sample per pixel each frame, added up until the camera, the window size or
the culling changes. The title bar shows the samples, ms per frame, rays per second and
the share of box hits culled. Needs a display: under Xvfb, `xvfb-run -a subcull view`.

controls:
  left drag                  orbit about the target
  middle drag, shift + left  pan
  wheel                      zoom
  right drag                 look around; with W A S D / Q E held: fly
  F                          frame the scene
  C                          culling: off -> LUT (optimized codebook) -> LUT (frequency codebook) -> LUT (raw masks)
  R                          mask resolution 4 <-> 6
  M                          object masks: exact -> approx1 -> approx2 -> approx3 (the paper's hierarchical build)
  H                          traversal-cost heatmap (box + triangle tests per pixel)
  T                          triangle masks (the extension) on <-> off, used while culling is on
  - =                        larger / smaller pixels: render at 1/2, 1/3, ... of the window's size, or back
  P                          screenshot: subcull-view-N.exr and .png in the current folder
  X                          the boxes that culled the ray under the cursor: subcull-view-ray-N.obj (subcull masks --ray)
  Esc                        quit

With --frames N the viewer renders N frames, saves --screenshot (what the window shows:
FILE.exr linear, FILE.png as shown) and exits, printing one summary line on stdout.)";

}  // namespace

int run_view(const std::vector<std::string>& argv) {
  const auto specs = with_common({
      {"size", "WxH", "window size at the start (default 640x480)", ""},
      {"max-depth", "N", "bounces after the camera ray, 0..64 (default 4)", ""},
      {"seed", "S", "random seed (default 1)", ""},
      {"camera", "P,T,FOV", "start camera \"px,py,pz,tx,ty,tz,fov_degrees\" (default: the scene's)", ""},
      kCullOptionSpecs[0],
      kCullOptionSpecs[1],
      kCullOptionSpecs[2],
      kCullOptionSpecs[3],
      kTriangleMasksOptionSpec,
      kDeviceOptionSpec,
      {"validation", "", "enable the Vulkan validation layers (errors fail the run)", ""},
      kPathsOptionSpec,
      {"frames", "N", "render N frames, then exit (default: until the window closes)", ""},
      {"screenshot", "FILE", "with --frames: save the last frame as FILE.exr and FILE.png", ""},
      {"orbit", "DEG", "a scripted camera path: orbit DEG degrees about the target after each frame", ""},
      {"downscale", "N", "render at 1/N of the window's width and height, each pixel shown N x N, 1..8 (default 1; "
                         "keys - and =)", ""},
  });
  Args args(argv, specs);
  if (print_help(args, kUsage, specs)) return 0;
  view::ViewerOptions o;
  std::tie(o.session.width, o.session.height) = args.get_size("size", 640, 480);
  o.session.max_depth = args.get_uint("max-depth", 4, 0, gpu::SC_WF_MAX_DEPTH);
  o.session.seed = args.get_uint("seed", 1, 0, 0xFFFFFFFFu);
  o.session.max_paths = args.get_uint("paths", 1u << 20, 1, 1u << 22);
  o.session.downscale = args.get_uint("downscale", 1, 1, view::kMaxDownscale);
  const BvhBuildOptions bo = bvh_options(args);
  o.session.threads = bo.threads;
  if (args.has("camera")) o.session.camera = parse_camera(args.get("camera"));
  o.session.cull = with_triangle_masks(args, parse_cull_options(args).config);
  o.session.background_builds = true;  // C, R and T never freeze the window on a large scene
  o.device_index = args.has("device") ? int(args.get_uint("device", 0, 0, 64)) : -1;
  o.validation = args.has("validation");
  o.frames = args.get_uint("frames", 0, 1, 0xFFFFFFFFu);
  o.orbit_degrees = args.get_float("orbit", 0.0f);
  if (args.has("screenshot")) {
    if (!args.has("frames")) throw UsageError("--screenshot needs --frames N (press P in the window instead)");
    std::filesystem::path file = args.get("screenshot");
    const std::string ext = file.extension().string();
    if (ext == ".exr" || ext == ".png") file.replace_extension();
    if (file.filename().empty()) throw UsageError("--screenshot wants a file name, got '" + args.get("screenshot") + "'");
    check_output_folders(args, {"screenshot"}, /*stems=*/true);
    o.screenshot = file.string();
  }
  const std::string scene_path = scene_argument(args, false);
  o.title = "subcull view: " + std::filesystem::path(scene_path).filename().string();

  view::Viewer viewer(o);  // the display and the device first: their errors come before any loading
  const Scene scene = load_scene(scene_path);
  const WideBvh bvh = build_wide_bvh(scene, bo);
  const view::ViewerReport r = viewer.run(scene, bvh);
  std::printf("view: frames %llu, samples %u, restarts %llu, size %ux%u%s, culling %s, ms/frame %.1f, render ms/frame "
              "%.1f, fps %.3f, M rays/s %.3f, culled %.2f%%, validation errors %u, warnings %u, camera %s\n",
              (unsigned long long)r.frames, r.samples, (unsigned long long)r.restarts, r.width, r.height,
              r.downscale > 1 ? (" (1/" + std::to_string(r.downscale) + " of the window)").c_str() : "",
              r.culling.c_str(), r.seconds_per_frame * 1e3, r.render_seconds_per_frame * 1e3,
              r.seconds_per_frame > 0.0 ? 1.0 / r.seconds_per_frame : 0.0,
              r.rays_per_second * 1e-6, 100.0 * r.culled_share, r.validation_errors, r.validation_warnings,
              format_camera(r.camera).c_str());
  if (r.validation_errors > 0)
    throw RuntimeError(std::to_string(r.validation_errors) + " Vulkan validation errors in the viewer");
  return 0;
}

}  // namespace subcull::app
