// shared_scenes_test.cpp: the real scenes of ../shared/scenes (skipped when absent) load
// with the triangle counts and bounds of its manifest.json.
#include <fstream>

#include "scene_test_util.h"

namespace subcull::test {
namespace {

// expected_dropped: zero-area triangles the file really has (counted outside this project,
// from the file's own positions and indices, with exact arithmetic).
void check_against_manifest(const std::string& relative, const fs::path& file,
                            std::size_t expected_dropped = 0) {
  std::ifstream in(fs::path(SUBCULL_SHARED_SCENES) / "manifest.json");
  ASSERT_TRUE(in) << "manifest.json missing";
  const json manifest = json::parse(in);
  ASSERT_TRUE(manifest.contains(relative));
  const json& entry = manifest[relative];

  WarningLog log;
  const Scene scene = load_scene(file, log.options());
  // Triangles dropped as degenerate still count in the file's own total.
  EXPECT_EQ(scene.triangle_count() + scene.dropped_triangles,
            entry["triangles"].get<std::size_t>());
  EXPECT_EQ(scene.dropped_triangles, expected_dropped);

  // The manifest rounds to 4 decimals, so compare relative to the box size.
  const Aabb box = scene.bounds();
  const glm::vec3 lo(entry["bbox_min"][0].get<float>(), entry["bbox_min"][1].get<float>(),
                     entry["bbox_min"][2].get<float>());
  const glm::vec3 hi(entry["bbox_max"][0].get<float>(), entry["bbox_max"][1].get<float>(),
                     entry["bbox_max"][2].get<float>());
  const glm::vec3 e = hi - lo;
  const float tolerance = 1e-3f * std::max(e.x, std::max(e.y, e.z));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(box.lo[k], lo[k], tolerance) << "axis " << k;
    EXPECT_NEAR(box.hi[k], hi[k], tolerance) << "axis " << k;
  }
  for (const std::string& line : log.lines) {
    EXPECT_EQ(line.rfind(file.string() + ": ", 0), 0u) << line;
  }
}

TEST(SharedScenes, StanfordBunnyObj) {
  SUBCULL_REQUIRE_SHARED_SCENE(file, "scan_stanford_bunny/stanford-bunny.obj");
  check_against_manifest("scan_stanford_bunny/stanford-bunny.obj", file);
}

TEST(SharedScenes, OpenArenaCryptGlb) {
  SUBCULL_REQUIRE_SHARED_SCENE(file, "arch_openarena_oacmpdm1_crypt/oacmpdm1.glb");
  // The map has 661 zero-area triangles (544 with two equal corners, 117 collinear).
  check_against_manifest("arch_openarena_oacmpdm1_crypt/oacmpdm1.glb", file, 661);
}

TEST(SharedScenes, TressFxTestHairGlb) {
  SUBCULL_REQUIRE_SHARED_SCENE(file, "hair_tressfx_testhair1/testhair1_ribbons.glb");
  check_against_manifest("hair_tressfx_testhair1/testhair1_ribbons.glb", file);
}

TEST(SharedScenes, SmallPineGltfWithMissingTextures) {
  SUBCULL_REQUIRE_SHARED_SCENE(file, "tree_sketchfab_smallpine/scene.gltf");
  check_against_manifest("tree_sketchfab_smallpine/scene.gltf", file);
  WarningLog log;
  load_scene(file, log.options());
  // The tree names 5 texture images and ships none of them, on purpose.
  EXPECT_EQ(log.count("5 of 5 texture image files missing"), 1u);
  EXPECT_EQ(log.lines.size(), 1u);
}

}  // namespace
}  // namespace subcull::test
