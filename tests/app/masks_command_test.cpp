// masks_command_test.cpp: `subcull masks SCENE -o FILE.obj`: the mask cubes of one level
// as an OBJ that load_scene() reads back and `subcull render` renders with the camera
// the command prints; bad requests are one line and exit code 2.
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "app_runner.h"
#include "bvh/bvh.h"
#include "cull/culling.h"
#include "cull/mask_scene.h"
#include "render/camera_rays.h"
#include "scene/hair.h"
#include "scene/scene.h"
#include "test_support.h"

namespace subcull {
namespace {

using test::AppRun;
using test::run_app;

TEST(AppMasks, WritesTheLevelsCubesAsAnObjThatRendersWithThePrintedCamera) {
  const auto dir = test::temp_dir("app_masks");
  const std::string obj = (dir / "m.obj").string();
  const AppRun run = run_app({"masks", "hair-curly", "--level", "2", "--codebook", "freq", "--threads", "2", "-o", obj}, dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // The counts are those of mask_scene() on the same BVH and masks.
  const Scene hair = load_scene("hair-curly");
  const WideBvh bvh = build_wide_bvh(hair);
  CullConfig config;
  config.codebook = CodebookKind::frequency;
  MaskSceneSummary s;
  const Scene expected = mask_scene(bvh, build_cull_data(bvh, config, 2), {.level = 2}, &s);
  const std::string summary = "masks: hair-curly, R4 exact cb-freq lut, level 2 of 0.." + std::to_string(s.depth - 1) +
                              ": " + std::to_string(s.children) + " child boxes (" + std::to_string(s.maskable) +
                              " with a mask grid), " + std::to_string(s.voxels) + " voxels set in their masks, " +
                              std::to_string(s.stored_voxels) + " in the stored patterns";
  EXPECT_NE(run.out.find(summary), std::string::npos) << run.out;
  EXPECT_NE(run.out.find(std::to_string(expected.triangle_count()) + " triangles written to " + obj), std::string::npos)
      << run.out;
  const Scene back = load_scene(obj);
  EXPECT_EQ(back.triangle_count(), expected.triangle_count());
  EXPECT_EQ(back.positions, expected.positions);

  std::smatch camera;
  ASSERT_TRUE(std::regex_search(run.out, camera, std::regex("render it with: subcull render \\S+ --camera (\\S+)")))
      << run.out;
  const AppRun render = run_app({"render", obj, "--cpu", "--threads", "2", "--size", "32x18", "--spp", "1", "--camera",
                                 camera[1].str(), "-o", (dir / "m.exr").string()},
                                dir);
  EXPECT_EQ(render.exit_code, 0) << render.err;
}

// --ray: the boxes that culled the camera ray through a pixel, counted as
// ray_cull_scene() counts them for the same ray.
TEST(AppMasks, ARayShowsTheBoxesThatCulledIt) {
  const auto dir = test::temp_dir("app_masks_ray");
  const std::string obj = (dir / "ray.obj").string();
  const Scene hair = load_scene("hair-curly");
  const WideBvh bvh = build_wide_bvh(hair);
  const CullData cull = build_cull_data(bvh, CullConfig{}, 2);
  const CameraFrame frame(scene_camera(hair, 64.0f / 36.0f), 64, 36);
  // The first pixel of the middle row whose ray gets culled somewhere.
  std::uint32_t px = 0;
  RayCullSummary s;
  for (; px < 64; ++px) {
    ray_cull_scene(bvh, cull, frame.ray(float(px) + 0.5f, 18.5f, 64, 36), {}, &s);
    if (s.culled > 0) break;
  }
  ASSERT_LT(px, 64u) << "no ray of the row is culled";
  const AppRun run = run_app({"masks", "hair-curly", "--ray", std::to_string(px) + ",18", "--size", "64x36",
                              "--threads", "2", "-o", obj},
                             dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string summary = "the ray through pixel " + std::to_string(px) + ",18 of 64x36: " +
                              std::to_string(s.offered) + " child boxes at the culling point, " +
                              std::to_string(s.culled) + " culled (" + std::to_string(s.voxels) + " mask and " +
                              std::to_string(s.ray_voxels) + " ray voxels, none shared)";
  EXPECT_NE(run.out.find(summary), std::string::npos) << run.out;
  EXPECT_EQ(load_scene(obj).triangle_count(), 12 * (s.voxels + s.ray_voxels) + 12);  // the cubes and the ray
}

// --levels: a Markdown table with a row per level, each as mask_levels() counts it.
TEST(AppMasks, LevelsPrintsEveryLevelsCounts) {
  const auto dir = test::temp_dir("app_masks_levels");
  const AppRun run = run_app({"masks", "hair-curly", "--levels", "--threads", "2"}, dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Scene hair = load_scene("hair-curly");
  const WideBvh bvh = build_wide_bvh(hair);
  const std::vector<MaskSceneSummary> levels = mask_levels(bvh, build_cull_data(bvh, CullConfig{}, 2));
  for (std::size_t l = 0; l < levels.size(); ++l) {
    const std::string row = "| " + std::to_string(l) + " | " + std::to_string(levels[l].children) + " | " +
                            std::to_string(levels[l].leaves) + " | " + std::to_string(levels[l].voxels) + " (";
    EXPECT_NE(run.out.find(row), std::string::npos) << row << "\n" << run.out;
    EXPECT_NE(run.out.find(") | " + std::to_string(levels[l].stored_voxels) + " | +"), std::string::npos) << l;
  }
  const std::regex row("(^|\n)\\| \\d+ \\|");
  EXPECT_EQ(std::size_t(std::distance(std::sregex_iterator(run.out.begin(), run.out.end(), row), std::sregex_iterator())),
            levels.size())
      << run.out;
}

TEST(AppMasks, BadRequestsAreOneLineAndExitCode2) {
  const auto dir = test::temp_dir("app_masks_bad");
  const std::string obj = (dir / "m.obj").string();
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const Case cases[] = {
      {{"masks"}, "needs -o FILE.obj (or --levels)"},
      {{"masks", "--levels", "-o", obj}, "--levels writes no file and takes no --ray or --level"},
      {{"masks", "--levels", "--level", "2"}, "--levels writes no file"},
      {{"masks", "--level", "40", "-o", obj}, "default: no child boxes at level 40 (the tree has levels 0.."},
      {{"masks", "--level", "99", "-o", obj}, "--level wants an integer in [0, 67]"},
      {{"masks", "--gap", "0.6", "-o", obj}, "--gap must be in 0..0.45"},
      {{"masks", "--res", "9", "-o", obj}, "9"},
      {{"masks", "-o", (dir / "missing" / "m.obj").string()}, "does not exist"},
      {{"masks", "--ray", "1,1", "--level", "2", "-o", obj}, "--ray and --level exclude each other"},
      {{"masks", "--ray", "640,1", "-o", obj}, "--ray wants a pixel PX,PY of the 640x360 image, got '640,1'"},
      {{"masks", "--ray", "1;2", "-o", obj}, "--ray wants a pixel"},
      {{"masks", "--size", "64x36", "-o", obj}, "--size and --camera go with --ray"},
  };
  for (const Case& c : cases) {
    const AppRun run = run_app(c.args, dir);
    EXPECT_EQ(run.exit_code, 2) << c.args.back() << ": " << run.err;
    ASSERT_EQ(run.err_lines().size(), 1u) << run.err;
    EXPECT_NE(run.err.find(c.says), std::string::npos) << run.err;
  }
  EXPECT_FALSE(std::filesystem::exists(obj));
}

}  // namespace
}  // namespace subcull
