// gltf_loader_test.cpp: geometry, transforms, modes, index types, quantization,
// materials and cameras read from small glTF files written by the tests.
#include <cmath>

#include "scene_test_util.h"

namespace subcull::test {
namespace {

const std::vector<glm::vec3> kTriangle = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};

void expect_near(const glm::vec3& a, const glm::vec3& b, float tolerance = 1e-5f) {
  EXPECT_NEAR(a.x, b.x, tolerance);
  EXPECT_NEAR(a.y, b.y, tolerance);
  EXPECT_NEAR(a.z, b.z, tolerance);
}

TEST(GltfLoader, LoadsTheSameTriangleFromGltfGlbAndSeparateBin) {
  const fs::path dir = temp_dir("gltf_forms");
  GltfBuilder b;
  b.single_mesh_scene({GltfBuilder::primitive(b.add_positions(kTriangle))});
  for (const fs::path& file : {b.write_gltf(dir / "inline.gltf"), b.write_glb(dir / "binary.glb"),
                               b.write_gltf_with_bin(dir / "external.gltf")}) {
    SCOPED_TRACE(file.string());
    const Scene scene = load_scene(file);
    ASSERT_EQ(scene.triangle_count(), 1u);
    EXPECT_EQ(scene.source, file.string());
    EXPECT_EQ(triangle_vertex_ids(scene, kTriangle), (std::vector<std::array<int, 3>>{{0, 1, 2}}));
    ASSERT_EQ(scene.material_ids.size(), 1u);
    ASSERT_LT(scene.material_ids[0], scene.materials.size());
    EXPECT_EQ(scene.materials[scene.material_ids[0]].base_color, Material{}.base_color);  // default
    EXPECT_FALSE(scene.camera.has_value());
  }
}

// Parent: TRS (translation, rotation, scale); child: a matrix; the mesh sits on the child.
TEST(GltfLoader, ComposesParentTrsWithChildMatrix) {
  const fs::path dir = temp_dir("gltf_transforms");
  GltfBuilder b;
  const std::vector<glm::vec3> local = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const int mesh = b.add_mesh({GltfBuilder::primitive(b.add_positions(local))});
  const double h = std::sqrt(0.5);
  // Column-major: scale x by 3, then translate by (0, 1, 0).
  const int child = b.add_node({{"mesh", mesh},
                                {"matrix", {3, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1}}});
  // 90 degrees about +Z: (x, y, z) -> (-y, x, z).
  const int parent = b.add_node({{"children", {child}},
                                 {"translation", {1, 2, 3}},
                                 {"rotation", {0, 0, h, h}},
                                 {"scale", {2, 2, 2}}});
  b.set_scene({parent});
  const Scene scene = load_scene(b.write_gltf(dir / "t.gltf"));
  ASSERT_EQ(scene.triangle_count(), 1u);
  // By hand: child (3x, y+1, z); scale 2; rotate (-y, x, z); translate (1, 2, 3).
  //   (1,0,0) -> (3,1,0) -> (6,2,0) -> (-2,6,0) -> (-1,8,3)
  //   (0,1,0) -> (0,2,0) -> (0,4,0) -> (-4,0,0) -> (-3,2,3)
  //   (0,0,1) -> (0,1,1) -> (0,2,2) -> (-2,0,2) -> (-1,2,5)
  const auto corners = triangle_corners(scene)[0];
  expect_near(corners[0], {-1, 8, 3});
  expect_near(corners[1], {-3, 2, 3});
  expect_near(corners[2], {-1, 2, 5});
}

TEST(GltfLoader, UsesTheDefaultSceneAndFallsBackToParentlessNodes) {
  const fs::path dir = temp_dir("gltf_scenes");
  GltfBuilder b;
  const int mesh = b.add_mesh({GltfBuilder::primitive(b.add_positions(kTriangle))});
  const int a = b.add_node({{"mesh", mesh}, {"translation", {10, 0, 0}}});
  const int c = b.add_node({{"mesh", mesh}, {"translation", {20, 0, 0}}});
  b.doc["scenes"] = json::array({json{{"nodes", {a}}}, json{{"nodes", {c}}}});
  b.doc["scene"] = 1;
  Scene scene = load_scene(b.write_gltf(dir / "default_scene.gltf"));
  ASSERT_EQ(scene.triangle_count(), 1u);
  EXPECT_FLOAT_EQ(scene.bounds().lo.x, 20.0f);

  // Without a scene, every parentless node is a root: here both, in order.
  b.doc.erase("scenes");
  b.doc.erase("scene");
  scene = load_scene(b.write_gltf(dir / "no_scene.gltf"));
  ASSERT_EQ(scene.triangle_count(), 2u);
  EXPECT_FLOAT_EQ(triangle_corners(scene)[0][0].x, 10.0f);
  EXPECT_FLOAT_EQ(triangle_corners(scene)[1][0].x, 20.0f);
}

TEST(GltfLoader, TriangleStripAndFan) {
  const fs::path dir = temp_dir("gltf_modes");
  const std::vector<glm::vec3> strip = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {2, 0, 0}};
  const std::vector<glm::vec3> fan = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {-1, 1, 0}};
  {
    GltfBuilder b;
    b.single_mesh_scene({GltfBuilder::primitive(b.add_positions(strip), -1, /*mode=*/5)});
    const Scene scene = load_scene(b.write_gltf(dir / "strip.gltf"));
    // glTF: triangle i = (v_i, v_{i+1+i%2}, v_{i+2-i%2}).
    EXPECT_EQ(triangle_vertex_ids(scene, strip),
              (std::vector<std::array<int, 3>>{{0, 1, 2}, {1, 3, 2}, {2, 3, 4}}));
  }
  {
    GltfBuilder b;
    b.single_mesh_scene({GltfBuilder::primitive(b.add_positions(fan), -1, /*mode=*/6)});
    const Scene scene = load_scene(b.write_gltf(dir / "fan.gltf"));
    // glTF: triangle i = (v_{i+1}, v_{i+2}, v_0).
    EXPECT_EQ(triangle_vertex_ids(scene, fan),
              (std::vector<std::array<int, 3>>{{1, 2, 0}, {2, 3, 0}, {3, 4, 0}}));
  }
  {
    // An indexed strip: the strip order follows the index list.
    GltfBuilder b;
    const int pos = b.add_positions(strip);
    const int indices = b.add_indices<std::uint16_t>({4, 3, 2, 1});
    b.single_mesh_scene({GltfBuilder::primitive(pos, indices, /*mode=*/5)});
    const Scene scene = load_scene(b.write_gltf(dir / "indexed_strip.gltf"));
    EXPECT_EQ(triangle_vertex_ids(scene, strip),
              (std::vector<std::array<int, 3>>{{4, 3, 2}, {3, 1, 2}}));
  }
}

TEST(GltfLoader, AllIndexComponentTypesAndNonIndexed) {
  const fs::path dir = temp_dir("gltf_indices");
  const std::vector<glm::vec3> quad = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const std::vector<std::array<int, 3>> expected = {{0, 1, 2}, {0, 2, 3}};
  GltfBuilder b;
  const int pos = b.add_positions(quad);
  b.single_mesh_scene({
      GltfBuilder::primitive(pos, b.add_indices<std::uint8_t>({0, 1, 2, 0, 2, 3})),
      GltfBuilder::primitive(pos, b.add_indices<std::uint16_t>({0, 1, 2, 0, 2, 3})),
      GltfBuilder::primitive(pos, b.add_indices<std::uint32_t>({0, 1, 2, 0, 2, 3})),
      GltfBuilder::primitive(
          b.add_positions({quad[0], quad[1], quad[2], quad[0], quad[2], quad[3]})),
  });
  const Scene scene = load_scene(b.write_gltf(dir / "indices.gltf"));
  const auto ids = triangle_vertex_ids(scene, quad);
  ASSERT_EQ(ids.size(), 8u);
  for (std::size_t p = 0; p < 4; ++p) {
    SCOPED_TRACE("primitive " + std::to_string(p));
    EXPECT_EQ(ids[2 * p], expected[0]);
    EXPECT_EQ(ids[2 * p + 1], expected[1]);
  }
  // Load order = primitive order.
  EXPECT_EQ(scene.source_index, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 6, 7}));
}

TEST(GltfLoader, QuantizedPositionsWithByteStride) {
  const fs::path dir = temp_dir("gltf_quantized");
  GltfBuilder b;
  b.doc["extensionsUsed"] = {"KHR_mesh_quantization"};
  b.doc["extensionsRequired"] = {"KHR_mesh_quantization"};
  // Normalized shorts, each vertex padded to 8 bytes (the 4th short is junk).
  const std::vector<std::int16_t> shorts = {32767, 0,     -32767, 999, 0,     16384,
                                            0,     999,   -32768, 0,   32767, 999};
  const int snorm_view = b.add_view(shorts.data(), shorts.size() * 2, /*stride=*/8);
  const int snorm = b.add_accessor(snorm_view, kShort, 3, "VEC3", /*normalized=*/true);
  // Plain (not normalized) unsigned bytes, padded to 4 bytes per vertex.
  const std::vector<std::uint8_t> bytes = {1, 2, 3, 77, 4, 5, 6, 77, 9, 8, 1, 77};
  const int u8_view = b.add_view(bytes.data(), bytes.size(), /*stride=*/4);
  const int u8 = b.add_accessor(u8_view, kUnsignedByte, 3, "VEC3");
  // Normalized signed bytes, tightly packed.
  const std::vector<std::int8_t> sbytes = {127, 0, 0, 0, -127, 0, 0, 0, -128};
  const int s8 = b.add_accessor(b.add_view(sbytes.data(), sbytes.size()), kByte, 3, "VEC3", true);
  b.single_mesh_scene(
      {GltfBuilder::primitive(snorm), GltfBuilder::primitive(u8), GltfBuilder::primitive(s8)});

  WarningLog log;
  const Scene scene = load_scene(b.write_gltf(dir / "quantized.gltf"), log.options());
  EXPECT_TRUE(log.lines.empty());
  ASSERT_EQ(scene.triangle_count(), 3u);
  const auto c = triangle_corners(scene);
  // snorm16: c / 32767, clamped at -1.
  expect_near(c[0][0], {1.0f, 0.0f, -1.0f}, 1e-7f);
  expect_near(c[0][1], {0.0f, 16384.0f / 32767.0f, 0.0f}, 1e-7f);
  expect_near(c[0][2], {-1.0f, 0.0f, 1.0f}, 1e-7f);
  expect_near(c[1][0], {1, 2, 3}, 0.0f);
  expect_near(c[1][1], {4, 5, 6}, 0.0f);
  expect_near(c[1][2], {9, 8, 1}, 0.0f);
  expect_near(c[2][0], {1, 0, 0}, 1e-7f);
  expect_near(c[2][1], {0, -1, 0}, 1e-7f);
  expect_near(c[2][2], {0, 0, -1}, 1e-7f);
}

TEST(GltfLoader, SkipsPointsPrimitivesWithOneWarning) {
  const fs::path dir = temp_dir("gltf_points");
  GltfBuilder b;
  const int pos = b.add_positions(kTriangle);
  b.single_mesh_scene({GltfBuilder::primitive(pos, -1, /*mode=*/0), GltfBuilder::primitive(pos),
                       GltfBuilder::primitive(pos, -1, /*mode=*/1)});
  WarningLog log;
  const Scene scene = load_scene(b.write_gltf(dir / "points.gltf"), log.options());
  EXPECT_EQ(scene.triangle_count(), 1u);
  ASSERT_EQ(log.lines.size(), 1u);
  EXPECT_NE(log.lines[0].find("skipped 2 primitives"), std::string::npos) << log.lines[0];
  EXPECT_NE(log.lines[0].find("points.gltf"), std::string::npos) << log.lines[0];
}

TEST(GltfLoader, MaterialFactorsAndEmissiveStrength) {
  const fs::path dir = temp_dir("gltf_materials");
  GltfBuilder b;
  b.doc["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  const int glow = b.add_material(
      {{"pbrMetallicRoughness",
        {{"baseColorFactor", {0.1, 0.2, 0.3, 1.0}},
         {"metallicFactor", 0.25},
         {"roughnessFactor", 0.75}}},
       {"emissiveFactor", {1.0, 0.5, 0.25}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}});
  const int plain = b.add_material({{"emissiveFactor", {0.0, 2.0, 0.0}}});  // no pbr block
  const int pos = b.add_positions(kTriangle);
  b.single_mesh_scene({GltfBuilder::primitive(pos, -1, 4, glow), GltfBuilder::primitive(pos),
                       GltfBuilder::primitive(pos, -1, 4, plain)});
  const Scene scene = load_scene(b.write_gltf(dir / "materials.gltf"));
  ASSERT_EQ(scene.triangle_count(), 3u);
  const Material& m0 = scene.materials.at(scene.material_ids[0]);
  expect_near(m0.base_color, {0.1f, 0.2f, 0.3f}, 1e-6f);
  expect_near(m0.emission, {4.0f, 2.0f, 1.0f}, 1e-6f);
  EXPECT_FLOAT_EQ(m0.metallic, 0.25f);
  EXPECT_FLOAT_EQ(m0.roughness, 0.75f);
  const Material& m1 = scene.materials.at(scene.material_ids[1]);  // no material: default
  EXPECT_EQ(m1.base_color, Material{}.base_color);
  EXPECT_EQ(m1.emission, glm::vec3(0.0f));
  const Material& m2 = scene.materials.at(scene.material_ids[2]);
  expect_near(m2.base_color, {1, 1, 1}, 0.0f);  // glTF's default factor
  expect_near(m2.emission, {0, 2, 0}, 0.0f);
  EXPECT_FLOAT_EQ(m2.metallic, 1.0f);  // glTF's default factor
}

TEST(GltfLoader, FirstCameraFromItsNodeTransform) {
  const fs::path dir = temp_dir("gltf_camera");
  GltfBuilder b;
  b.doc["cameras"] = json::array(
      {json{{"type", "perspective"}, {"perspective", {{"yfov", 0.6}, {"znear", 0.1}}}},
       json{{"type", "perspective"}, {"perspective", {{"yfov", 1.2}, {"znear", 0.1}}}}});
  const int mesh = b.add_mesh({GltfBuilder::primitive(b.add_positions(kTriangle))});
  const double h = std::sqrt(0.5);
  // 90 degrees about +Y turns the camera's -Z into -X.
  const int cam =
      b.add_node({{"camera", 0}, {"translation", {1, 2, 10}}, {"rotation", {0, h, 0, h}}});
  const int holder = b.add_node({{"children", {cam}}, {"translation", {0, 1, 0}}});
  const int second = b.add_node({{"camera", 1}});
  b.set_scene({b.add_node({{"mesh", mesh}}), holder, second});
  const Scene scene = load_scene(b.write_gltf(dir / "camera.gltf"));
  ASSERT_TRUE(scene.camera.has_value());
  const Camera& c = *scene.camera;
  EXPECT_FLOAT_EQ(c.yfov, 0.6f);
  expect_near(c.position, {1, 3, 10});
  expect_near(glm::normalize(c.target - c.position), {-1, 0, 0});
  expect_near(c.up, {0, 1, 0});
}

TEST(GltfLoader, ACameraBeyondTheRangeOfFloatRayTracingIsAnError) {
  const fs::path dir = temp_dir("gltf_far_camera");
  for (double z : {4e9, 5e9}) {
    GltfBuilder b;
    b.doc["cameras"] = json::array({json{{"type", "perspective"}, {"perspective", {{"yfov", 0.6}, {"znear", 0.1}}}}});
    const int mesh = b.add_mesh({GltfBuilder::primitive(b.add_positions(kTriangle))});
    b.set_scene({b.add_node({{"mesh", mesh}}), b.add_node({{"camera", 0}, {"translation", {0, 0, z}}})});
    const fs::path file = b.write_gltf(dir / (std::to_string(int(z / 1e9)) + ".gltf"));
    if (z < kMaxCoordinate) {
      EXPECT_EQ(load_scene(file).camera->position.z, float(z));
    } else {
      expect_input_error(file, "the camera's position reaches 5e+09, beyond the 4.29e+09");
    }
  }
}

// What a file uses that the scene will not show is named in one warning: extensions
// other than the two applied, and morph targets with non-zero weights.
TEST(GltfLoader, UnappliedExtensionsAndMorphTargetsAreNamedInOneWarning) {
  const fs::path dir = temp_dir("gltf_unapplied");
  GltfBuilder b;
  json prim = GltfBuilder::primitive(b.add_positions(kTriangle));
  prim["targets"] = json::array({json{{"POSITION", b.add_positions({{0, 0, 1}, {0, 0, 1}, {0, 0, 1}})}}});
  b.single_mesh_scene({prim});
  b.doc["meshes"][0]["weights"] = {0.5};
  b.doc["extensionsUsed"] = {"KHR_mesh_quantization", "KHR_materials_transmission", "EXT_mesh_gpu_instancing"};
  WarningLog log;
  EXPECT_EQ(load_scene(b.write_gltf(dir / "used.gltf"), log.options()).triangle_count(), 1u);
  ASSERT_EQ(log.lines.size(), 1u);
  EXPECT_EQ(log.count("used.gltf: not applied: extensions KHR_materials_transmission, EXT_mesh_gpu_instancing; "
                      "the morph targets of 1 meshes (their base shapes are rendered)"),
            1u)
      << log.lines[0];
  // Zero weights leave the base shape, which is what is rendered; applied extensions
  // are not named.
  b.doc["meshes"][0]["weights"] = {0.0};
  b.doc["extensionsUsed"] = {"KHR_mesh_quantization", "KHR_materials_emissive_strength"};
  WarningLog quiet;
  load_scene(b.write_gltf(dir / "applied.gltf"), quiet.options());
  EXPECT_TRUE(quiet.lines.empty()) << quiet.lines[0];
}

TEST(GltfLoader, DropsNonFiniteAndDegenerateTrianglesWithOneWarningEach) {
  const fs::path dir = temp_dir("gltf_nan");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<glm::vec3> soup = {
      {0, 0, 0}, {1, 0, 0}, {0, 1, 0},      // 0: fine
      {nan, 0, 0}, {1, 0, 0}, {0, 1, 0},    // 1: NaN
      {0, 0, 0}, {1, 0, 0}, {0, inf, 0},    // 2: Inf
      {0, 0, 0}, {1, 1, 1}, {2, 2, 2},      // 3: collinear
      {0, 0, 5}, {0, 0, 5}, {1, 0, 5},      // 4: repeated vertex
      {0, 0, 1}, {1, 0, 1}, {0, 1, 1},      // 5: fine
  };
  GltfBuilder b;
  b.single_mesh_scene({GltfBuilder::primitive(b.add_positions(soup))});
  WarningLog log;
  const Scene scene = load_scene(b.write_glb(dir / "nan.glb"), log.options());
  EXPECT_EQ(scene.triangle_count(), 2u);
  EXPECT_EQ(scene.source_index, (std::vector<std::uint32_t>{0, 5}));
  EXPECT_EQ(scene.dropped_triangles, 4u);
  EXPECT_EQ(log.lines.size(), 2u);
  EXPECT_EQ(log.count("dropped 2 triangles with non-finite vertices"), 1u);
  EXPECT_EQ(log.count("dropped 2 degenerate triangles"), 1u);
  EXPECT_EQ(log.count("nan.glb: "), 2u);
  for (const auto& corners : triangle_corners(scene)) {
    for (const glm::vec3& p : corners) EXPECT_TRUE(std::isfinite(p.x + p.y + p.z));
  }
}

TEST(GltfLoader, MissingTextureImagesWarnOnceAndLoad) {
  const fs::path dir = temp_dir("gltf_textures");
  GltfBuilder b;
  b.doc["images"] = json::array({json{{"uri", "textures/missing_one.png"}},
                                 json{{"uri", "missing%20two.png"}}, json{{"uri", "present.png"}}});
  b.doc["textures"] = json::array({json{{"source", 0}}, json{{"source", 1}}, json{{"source", 2}}});
  const int material =
      b.add_material({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
  b.single_mesh_scene({GltfBuilder::primitive(b.add_positions(kTriangle), -1, 4, material)});
  write_file(dir / "present.png", std::string("not really a png"));  // must not be decoded
  WarningLog log;
  const Scene scene = load_scene(b.write_gltf(dir / "textured.gltf"), log.options());
  EXPECT_EQ(scene.triangle_count(), 1u);
  ASSERT_EQ(log.lines.size(), 1u);
  EXPECT_NE(log.lines[0].find("textured.gltf: 2 of 3 texture image files missing"),
            std::string::npos)
      << log.lines[0];

  // Once the files exist, one warning says that textures are not applied.
  write_file(dir / "missing two.png", std::string("x"));
  fs::create_directories(dir / "textures");
  write_file(dir / "textures" / "missing_one.png", std::string("x"));
  WarningLog present;
  load_scene(dir / "textured.gltf", present.options());
  ASSERT_EQ(present.lines.size(), 1u);
  EXPECT_NE(present.lines[0].find("textured.gltf: 1 of 1 materials use textures, which are not applied yet"),
            std::string::npos)
      << present.lines[0];
  // Images that no material uses: nothing to say.
  b.doc["materials"][0]["pbrMetallicRoughness"].erase("baseColorTexture");
  WarningLog quiet;
  load_scene(b.write_gltf(dir / "untextured.gltf"), quiet.options());
  EXPECT_TRUE(quiet.lines.empty());
}

TEST(GltfLoader, AcceptsSupportedRequiredExtensions) {
  const fs::path dir = temp_dir("gltf_required_ok");
  GltfBuilder b;
  b.doc["extensionsUsed"] = {"KHR_texture_transform", "KHR_materials_emissive_strength",
                             "KHR_materials_transmission"};
  b.doc["extensionsRequired"] = b.doc["extensionsUsed"];
  b.single_mesh_scene({GltfBuilder::primitive(b.add_positions(kTriangle))});
  EXPECT_EQ(load_scene(b.write_gltf(dir / "ok.gltf")).triangle_count(), 1u);
}

}  // namespace
}  // namespace subcull::test
