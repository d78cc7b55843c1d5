// procedural_test.cpp: the built-in default scene (ball of fur) and load_scene("default").
#include <cmath>

#include "scene_test_util.h"

namespace subcull::test {
namespace {

std::size_t base_triangles() {
  ProceduralOptions none;
  none.strands = 0;
  return make_default_scene(none).triangle_count();
}

TEST(DefaultScene, IsDeterministicAndSeedDependent) {
  const Scene a = make_default_scene();
  const Scene b = make_default_scene();
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.material_ids, b.material_ids);
  ProceduralOptions other;
  other.seed = 2;
  EXPECT_NE(make_default_scene(other).positions, a.positions);

  const Scene loaded = load_scene("default");
  EXPECT_EQ(loaded.positions, a.positions);
  EXPECT_EQ(loaded.source, "default");
}

TEST(DefaultScene, TriangleCountFollowsTheOptions) {
  const std::size_t base = base_triangles();  // ball + ground + light
  EXPECT_GE(base, 1500u);
  EXPECT_LE(base, 3000u);
  EXPECT_EQ(make_default_scene().triangle_count(), base + 3000u * 12u * 2u);
  ProceduralOptions small;
  small.strands = 10;
  small.segments_per_strand = 4;
  EXPECT_EQ(make_default_scene(small).triangle_count(), base + 10u * 4u * 2u);
}

TEST(DefaultScene, AllTrianglesFiniteAndNonDegenerate) {
  const Scene scene = make_default_scene();
  EXPECT_EQ(scene.dropped_triangles, 0u);
  ASSERT_EQ(scene.source_index.size(), scene.triangle_count());
  for (std::size_t i = 0; i < scene.source_index.size(); ++i) ASSERT_EQ(scene.source_index[i], i);
  std::size_t bad = 0;
  for (const auto& c : triangle_corners(scene)) {
    const glm::vec3 n = glm::cross(c[1] - c[0], c[2] - c[0]);
    const bool finite = std::isfinite(c[0].x + c[0].y + c[0].z + c[1].x + c[1].y + c[1].z + c[2].x +
                                      c[2].y + c[2].z);
    if (!finite || !(glm::length(n) > 0.0f)) ++bad;
  }
  EXPECT_EQ(bad, 0u);
}

TEST(DefaultScene, HasLightSkyCameraAndSensibleShape) {
  const Scene scene = make_default_scene();
  ASSERT_EQ(scene.material_ids.size(), scene.triangle_count());
  std::size_t emissive_triangles = 0;
  for (std::uint32_t id : scene.material_ids) {
    ASSERT_LT(id, scene.materials.size());
    if (glm::length(scene.materials[id].emission) > 1.0f) ++emissive_triangles;
  }
  EXPECT_GE(emissive_triangles, 2u);
  EXPECT_GT(scene.environment.x + scene.environment.y + scene.environment.z, 0.0f);
  ASSERT_TRUE(scene.camera.has_value());
  EXPECT_GT(scene.camera->position.z, 2.0f);  // in front of the ball, looking at it
  EXPECT_LT(glm::length(scene.camera->target), 1.0f);

  // The ground at y = -1 is the lowest point; strands reach 0.6..1 radius beyond the ball.
  const Aabb box = scene.bounds();
  EXPECT_FLOAT_EQ(box.lo.y, -1.0f);
  float reach = 0.0f;
  for (std::size_t t = base_triangles(); t < scene.triangle_count(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 p = scene.positions[scene.triangles[t][k]];
      if (std::abs(p.y) < 3.9f && std::abs(p.x) < 19.0f) reach = std::max(reach, glm::length(p));
    }
  }
  EXPECT_GT(reach, 1.5f);
  EXPECT_LT(reach, 2.05f);
}

}  // namespace
}  // namespace subcull::test
