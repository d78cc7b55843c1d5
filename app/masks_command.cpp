// masks_command.cpp: `subcull masks SCENE -o FILE.obj`: the object masks of one BVH
// level, or of the boxes that culled one ray, as voxel cubes (host/cull/mask_scene.h),
// to look at in any 3D tool or to render with `subcull render FILE.obj`; or with
// --levels, every level's voxel counts as a table.
#include <cmath>
#include <cstdio>
#include <optional>

#include "bvh/bvh.h"
#include "cli.h"
#include "commands.h"
#include "common/error.h"
#include "cull/culling.h"
#include "cull/mask_scene.h"
#include "io/obj_writer.h"
#include "render/camera_rays.h"
#include "render_options.h"
#include "scene/scene.h"

namespace subcull::app {

namespace {

constexpr const char* kUsage = R"(usage: subcull masks [SCENE] -o FILE.obj [options]
       subcull masks [SCENE] --levels [options]

Writes the object masks of the child boxes at one level of SCENE's BVH as geometry:
a cube per voxel that culling treats as occupied, blue (material m0) where the child's
own mask is set (its subtree's triangles touch the voxel), orange (m1) where only the
stored pattern is (what the 1-byte code's codebook pattern adds), with --triangles the
subtrees' triangles in grey (m2). FILE.mtl is written beside it. Render it with
`subcull render FILE.obj --camera ...` or open it in any 3D tool.

With --ray PX,PY instead: the culling of the camera ray through that pixel (of an image
of --size, seen by --camera). Every child box the ray's mask test culled, with its
stored mask in blue (m0) and the ray's mask in green (m3), the voxels the table's row
sets for the ray's segment through the box: the two share no voxel, which is why the
box was skipped. The ray itself is a thin yellow prism (m4) to its hit.

With --levels instead: no file, a table of every level's voxel counts (own masks and
stored patterns), what the codebook adds level by level.)";

// "PX,PY": a pixel of a WxH image.
std::pair<std::uint32_t, std::uint32_t> parse_pixel(const std::string& text, std::uint32_t w, std::uint32_t h) {
  unsigned x = 0, y = 0;
  char end = 0;
  if (std::sscanf(text.c_str(), "%u,%u%c", &x, &y, &end) != 2 || x >= w || y >= h)
    throw UsageError("--ray wants a pixel PX,PY of the " + std::to_string(w) + "x" + std::to_string(h) +
                     " image, got '" + text + "'");
  return {x, y};
}

// From the camera the ray is a point: the camera that looks at the culled boxes (or at
// the camera's target, when none) from 30 degrees aside, about the camera's up axis.
Camera camera_aside(const Camera& camera, const gpu::Ray& ray, const RayCullSummary& r) {
  Camera aside = camera;
  glm::vec3 arm = camera.position - camera.target;
  if (r.culled > 0) {
    aside.target = r.culled_bounds.center();
    const float fit = glm::length(r.culled_bounds.hi - r.culled_bounds.lo) / std::tan(0.5f * camera.yfov);
    arm = -glm::normalize(ray.dir) * fit;
  }
  const glm::vec3 up = glm::normalize(camera.up);
  const float c = std::cos(0.5236f), sn = std::sin(0.5236f);  // Rodrigues' rotation by 30 degrees
  aside.position = aside.target + arm * c + glm::cross(up, arm) * sn + up * glm::dot(up, arm) * (1.0f - c);
  return aside;
}

void write_level(const Scene& scene, const WideBvh& bvh, const CullData& cull, const MaskSceneOptions& options,
                 const std::string& output) {
  MaskSceneSummary s;
  const Scene masks = mask_scene(bvh, cull, options, &s);
  write_obj(masks, output);
  std::printf("masks: %s, %s, level %u of 0..%u: %llu child boxes (%llu with a mask grid), %llu voxels set in "
              "their masks, %llu in the stored patterns (%.1f%% more)%s; %zu triangles written to %s\n",
              scene.source.c_str(), cull.config.name().c_str(), options.level, s.depth - 1,
              (unsigned long long)s.children, (unsigned long long)s.maskable, (unsigned long long)s.voxels,
              (unsigned long long)s.stored_voxels,
              s.voxels ? 100.0 * double(s.stored_voxels - s.voxels) / double(s.voxels) : 0.0,
              options.triangles ? (", " + std::to_string(s.triangles) + " subtree triangles").c_str() : "",
              masks.triangle_count(), output.c_str());
  // An OBJ holds no camera: the scene's own (render's default 640x360) comes along.
  std::printf("render it with: subcull render %s --camera %s\n", output.c_str(),
              format_camera(scene_camera(scene, 640.0f / 360.0f)).c_str());
}

void print_levels(const Scene& scene, const WideBvh& bvh, const CullData& cull) {
  const int bits = cull.config.res * cull.config.res * cull.config.res;
  std::printf("masks: %s, %s, by level below the root (voxels set, summed over the level's child boxes):\n\n"
              "| level | child boxes | leaves | own masks: voxels (fill) | stored patterns | added |\n"
              "|---|---|---|---|---|---|\n",
              scene.source.c_str(), cull.config.name().c_str());
  const std::vector<MaskSceneSummary> levels = mask_levels(bvh, cull);
  for (std::size_t l = 0; l < levels.size(); ++l) {
    const MaskSceneSummary& s = levels[l];
    const double fill = s.maskable ? 100.0 * double(s.voxels) / double(s.maskable * std::uint64_t(bits)) : 0.0;
    const double added = s.voxels ? 100.0 * double(s.stored_voxels - s.voxels) / double(s.voxels) : 0.0;
    std::printf("| %zu | %llu | %llu | %llu (%.0f%%) | %llu | +%.1f%% |\n", l, (unsigned long long)s.children,
                (unsigned long long)s.leaves, (unsigned long long)s.voxels, fill,
                (unsigned long long)s.stored_voxels, added);
  }
}

void write_ray(const Scene& scene, const WideBvh& bvh, const CullData& cull, const MaskSceneOptions& options,
               const Camera& camera, std::uint32_t width, std::uint32_t height, std::uint32_t px, std::uint32_t py,
               const std::string& output) {
  const gpu::Ray ray = CameraFrame(camera, width, height).ray(float(px) + 0.5f, float(py) + 0.5f, width, height);
  RayCullSummary r;
  const Scene cubes = ray_cull_scene(bvh, cull, ray, options, &r);
  write_obj(cubes, output);
  std::printf("masks: %s, %s, the ray through pixel %u,%u of %ux%u: %llu child boxes at the culling point, "
              "%llu culled (%llu mask and %llu ray voxels, none shared); %s; %zu triangles written to %s\n",
              scene.source.c_str(), cull.config.name().c_str(), px, py, width, height,
              (unsigned long long)r.offered, (unsigned long long)r.culled, (unsigned long long)r.voxels,
              (unsigned long long)r.ray_voxels,
              r.hit.prim == gpu::SC_NO_HIT ? "no hit" : ("hit at t = " + std::to_string(r.hit.t)).c_str(),
              cubes.triangle_count(), output.c_str());
  std::printf("render it with: subcull render %s --camera %s\n", output.c_str(),
              format_camera(camera_aside(camera, ray, r)).c_str());
}

}  // namespace

int run_masks(const std::vector<std::string>& argv) {
  const auto specs = with_common({
      {"output", "FILE", "the OBJ to write (and its .mtl beside it)", "o"},
      {"level", "L", "the child boxes of the nodes L steps below the root (0: the root's children; default 2)", ""},
      {"res", "R", "mask resolution R: 2..6 (default 4; the paper measures 4 and 6)", ""},
      kCullOptionSpecs[2],  // --codebook
      kCullOptionSpecs[3],  // --masks
      {"gap", "F", "shrink each cube by this share of its voxel on every side, 0..0.45 (default 0.1)", ""},
      {"triangles", "", "also the triangles of each shown child's subtree", ""},
      {"ray", "PX,PY", "instead of a level: the boxes that culled the camera ray through this pixel", ""},
      {"size", "WxH", "with --ray: the image the pixel is of (default 640x360)", ""},
      {"camera", "P,T,FOV", "with --ray: the camera (default: the scene's)", ""},
      {"levels", "", "instead of a file: every level's voxel counts as a table", ""},
  });
  Args args(argv, specs);
  if (print_help(args, kUsage, specs)) return 0;
  const bool levels = args.has("levels");
  if (levels && (args.has("output") || args.has("ray") || args.has("level")))
    throw UsageError("--levels writes no file and takes no --ray or --level");
  if (!levels && !args.has("output")) throw UsageError("needs -o FILE.obj (or --levels)");
  check_output_folders(args, {"output"});
  MaskSceneOptions options;
  options.level = args.get_uint("level", options.level, 0, kMaxTreeDepth);
  options.gap = args.get_float("gap", options.gap);
  if (!(options.gap >= 0.0f && options.gap <= kMaxMaskSceneGap)) throw UsageError("--gap must be in 0..0.45");
  options.triangles = args.has("triangles");
  const CullConfig config = parse_cull_options(args).config;
  const bool one_ray = args.has("ray");
  if (one_ray && args.has("level")) throw UsageError("--ray and --level exclude each other");
  if (!one_ray && (args.has("size") || args.has("camera"))) throw UsageError("--size and --camera go with --ray");
  const auto [width, height] = args.get_size("size", 640, 360);
  const std::pair<std::uint32_t, std::uint32_t> pixel =
      one_ray ? parse_pixel(args.get("ray"), width, height) : std::pair<std::uint32_t, std::uint32_t>{};
  const std::optional<Camera> chosen =
      args.has("camera") ? std::optional<Camera>(parse_camera(args.get("camera"))) : std::nullopt;
  const Scene scene = load_scene(scene_argument(args, false));
  const BvhBuildOptions bo = bvh_options(args);
  const WideBvh bvh = build_wide_bvh(scene, bo);
  const CullData cull = build_cull_data(bvh, config, bo.threads);
  if (levels) {
    print_levels(scene, bvh, cull);
  } else if (one_ray) {
    const Camera camera = chosen ? *chosen : scene_camera(scene, float(width) / float(height));
    write_ray(scene, bvh, cull, options, camera, width, height, pixel.first, pixel.second, args.get("output"));
  } else {
    write_level(scene, bvh, cull, options, args.get("output"));
  }
  return 0;
}

}  // namespace subcull::app
