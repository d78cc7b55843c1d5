// masks_command.cpp: `subcull masks SCENE -o FILE.obj`: the object masks of one BVH
// level as voxel cubes (host/cull/mask_scene.h), to look at in any 3D tool or to render
// with `subcull render FILE.obj`.
#include <cstdio>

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

Writes the object masks of the child boxes at one level of SCENE's BVH as geometry:
a cube per voxel that culling treats as occupied, blue (material m0) where the child's
own mask is set (its subtree's triangles touch the voxel), orange (m1) where only the
stored pattern is (what the 1-byte code's codebook pattern adds), with --triangles the
subtrees' triangles in grey (m2). FILE.mtl is written beside it. Render it with
`subcull render FILE.obj --camera ...` or open it in any 3D tool.)";

}  // namespace

int run_masks(const std::vector<std::string>& argv) {
  const auto specs = with_common({
      {"output", "FILE", "the OBJ to write (and its .mtl beside it)", "o"},
      {"level", "L", "the child boxes of the nodes L steps below the root (0: the root's children; default 2)", ""},
      kCullOptionSpecs[1],  // --res
      kCullOptionSpecs[2],  // --codebook
      kCullOptionSpecs[3],  // --masks
      {"gap", "F", "shrink each cube by this share of its voxel on every side, 0..0.45 (default 0.1)", ""},
      {"triangles", "", "also the triangles of each shown child's subtree", ""},
  });
  Args args(argv, specs);
  if (print_help(args, kUsage, specs)) return 0;
  if (!args.has("output")) throw UsageError("needs -o FILE.obj");
  check_output_folders(args, {"output"});
  MaskSceneOptions options;
  options.level = args.get_uint("level", options.level, 0, kMaxTreeDepth);
  options.gap = args.get_float("gap", options.gap);
  if (!(options.gap >= 0.0f && options.gap <= kMaxMaskSceneGap)) throw UsageError("--gap must be in 0..0.45");
  options.triangles = args.has("triangles");
  const CullConfig config = parse_cull_options(args).config;
  const Scene scene = load_scene(scene_argument(args, false));
  const BvhBuildOptions bo = bvh_options(args);
  const WideBvh bvh = build_wide_bvh(scene, bo);
  const CullData cull = build_cull_data(bvh, config, bo.threads);
  MaskSceneSummary s;
  const Scene masks = mask_scene(bvh, cull, options, &s);
  write_obj(masks, args.get("output"));
  std::printf("masks: %s, %s, level %u of 0..%u: %llu child boxes (%llu with a mask grid), %llu voxels set in "
              "their masks, %llu in the stored patterns (%.1f%% more)%s; %zu triangles written to %s\n",
              scene.source.c_str(), config.name().c_str(), options.level, s.depth - 1,
              (unsigned long long)s.children, (unsigned long long)s.maskable, (unsigned long long)s.voxels,
              (unsigned long long)s.stored_voxels,
              s.voxels ? 100.0 * double(s.stored_voxels - s.voxels) / double(s.voxels) : 0.0,
              options.triangles ? (", " + std::to_string(s.triangles) + " subtree triangles").c_str() : "",
              masks.triangle_count(), args.get("output").c_str());
  // An OBJ holds no camera: the scene's own (render's default 640x360) comes along.
  std::printf("render it with: subcull render %s --camera %s\n", args.get("output").c_str(),
              format_camera(scene_camera(scene, 640.0f / 360.0f)).c_str());
  return 0;
}

}  // namespace subcull::app
