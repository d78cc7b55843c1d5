// obj_writer_test.cpp: a scene written as OBJ + MTL reads back through load_scene() as
// the same vertices, triangles and material colours (what `subcull masks` relies on
// when its output is rendered).
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "common/error.h"
#include "io/obj_writer.h"
#include "scene/scene.h"
#include "test_support.h"

namespace subcull {
namespace {

TEST(ObjWriter, AWrittenSceneReadsBackAsTheSameTrianglesAndMaterials) {
  Scene scene;
  scene.source = "three triangles";
  // Coordinates that 6 significant digits would round: the 9 written keep every float.
  scene.positions = {{0.1f, 0.2f, 0.3f}, {1.0f / 3.0f, -2.0e-7f, 12345.678f}, {-7.7777777f, 3.0f, 1.0e6f + 0.0625f},
                     {std::nextafter(1.0f, 2.0f), 0.0f, -1.0f}};
  scene.triangles = {{0, 1, 2}, {1, 3, 2}, {0, 3, 1}};
  scene.material_ids = {1, 0, 1};  // out of order: the file groups them by material
  scene.materials = {Material{.base_color = {0.25f, 0.55f, 0.9f}},
                     Material{.base_color = {0.9f, 0.1f, 0.2f}, .emission = {2.0f, 3.0f, 4.0f}}};
  const auto dir = test::temp_dir("obj_writer");
  const auto path = dir / "scene.obj";
  write_obj(scene, path);
  EXPECT_TRUE(std::filesystem::exists(dir / "scene.mtl"));
  EXPECT_EQ(obj_material_path(path), dir / "scene.mtl");

  const Scene back = load_scene(path.string());
  ASSERT_EQ(back.positions.size(), scene.positions.size());
  for (std::size_t i = 0; i < scene.positions.size(); ++i) EXPECT_EQ(back.positions[i], scene.positions[i]) << i;
  ASSERT_EQ(back.triangle_count(), scene.triangle_count());
  // Written by material: triangles 1 (m0), then 0 and 2 (m1).
  const std::size_t order[] = {1, 0, 2};
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(back.triangles[k], scene.triangles[order[k]]) << k;
    const Material& a = back.materials[back.material_ids[k]];
    const Material& b = scene.materials[scene.material_ids[order[k]]];
    EXPECT_EQ(a.base_color, b.base_color) << k;
    EXPECT_EQ(a.emission, b.emission) << k;
  }
}

TEST(ObjWriter, AnUnwritableFolderIsOneError) {
  Scene scene;
  scene.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  scene.triangles = {{0, 1, 2}};
  scene.material_ids = {0};
  scene.materials = {Material{}};
  EXPECT_THROW(write_obj(scene, "/nonexistent-folder/x.obj"), RuntimeError);
}

}  // namespace
}  // namespace subcull
