// obj_loader_test.cpp: OBJ faces, triangulation, .mtl materials and recoverable problems.
#include "scene_test_util.h"

namespace subcull::test {
namespace {

const std::string kSquare = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

TEST(ObjLoader, TriangulatesPolygonsInFileOrder) {
  const fs::path file = temp_dir("obj_basic") / "mesh.obj";
  write_file(file, kSquare + "v 2 0 0\nf 1 2 3 4\r\nf -4 5 3\nf 1/1 2/1 3/1\nvt 0 0\n");
  // (vt after its use is malformed: the last face refers to a texture coordinate not read yet.)
  expect_input_error(file, "texture coordinate");

  write_file(file, kSquare + "v 2 0 0\nvt 0 0\nvn 0 0 1\nf 1 2 3 4\r\nf -4/1 5//1 3/1/1\n");
  const Scene scene = load_scene(file);
  ASSERT_EQ(scene.triangle_count(), 3u);
  const std::vector<glm::vec3> vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0, 0}};
  const auto ids = triangle_vertex_ids(scene, vertices);
  // The quad becomes two triangles covering it; the third face is (v2, v5, v3).
  std::set<int> quad_corners;
  for (int t = 0; t < 2; ++t) {
    for (int id : ids[std::size_t(t)]) quad_corners.insert(id);
  }
  EXPECT_EQ(quad_corners, (std::set<int>{0, 1, 2, 3}));
  EXPECT_EQ(ids[2], (std::array<int, 3>{1, 4, 2}));
  EXPECT_EQ(scene.source_index, (std::vector<std::uint32_t>{0, 1, 2}));
}

TEST(ObjLoader, KdAndKeFromMtlPerFace) {
  const fs::path dir = temp_dir("obj_materials");
  write_file(dir / "looks.mtl",
             std::string("newmtl red\nKd 1 0 0\n\nnewmtl glow\nKd 0.5 0.25 0.125\nKe 2 3 4\n"));
  write_file(dir / "lit.obj", "mtllib looks.mtl\n" + kSquare +
                                  "f 1 2 3\n"           // before any usemtl: default
                                  "usemtl glow\nf 1 3 4\n"
                                  "usemtl red\nf 2 3 4\n"
                                  "usemtl glow\nf 1 2 4\n");
  WarningLog log;
  const Scene scene = load_scene(dir / "lit.obj", log.options());
  EXPECT_TRUE(log.lines.empty());
  ASSERT_EQ(scene.triangle_count(), 4u);
  auto material = [&](std::size_t t) { return scene.materials.at(scene.material_ids.at(t)); };
  EXPECT_EQ(material(0).base_color, Material{}.base_color);
  EXPECT_EQ(material(1).base_color, glm::vec3(0.5f, 0.25f, 0.125f));
  EXPECT_EQ(material(1).emission, glm::vec3(2, 3, 4));
  EXPECT_EQ(material(2).base_color, glm::vec3(1, 0, 0));
  EXPECT_EQ(material(2).emission, glm::vec3(0, 0, 0));
  EXPECT_EQ(scene.material_ids[1], scene.material_ids[3]);
}

TEST(ObjLoader, MissingMtlWarnsAndLoads) {
  const fs::path file = temp_dir("obj_missing_mtl") / "m.obj";
  write_file(file, "mtllib nowhere.mtl\n" + kSquare + "usemtl gone\nf 1 2 3\n");
  WarningLog log;
  const Scene scene = load_scene(file, log.options());
  EXPECT_EQ(scene.triangle_count(), 1u);
  ASSERT_EQ(log.lines.size(), 1u);
  EXPECT_NE(log.lines[0].find("m.obj: 1 of 1 material libraries (.mtl) missing"), std::string::npos)
      << log.lines[0];
  EXPECT_EQ(scene.materials.at(scene.material_ids[0]).base_color, Material{}.base_color);
}

TEST(ObjLoader, NonFiniteAndDegenerateFacesAreDropped) {
  const fs::path file = temp_dir("obj_nan") / "n.obj";
  write_file(file, kSquare + "v nan 0 0\nv 0 inf 0\nv 2 2 0\nv 0 1e-39 0\nv 0 2e-38 0\n" +
                       "f 1 2 3\n"   // 0: fine
                       "f 1 5 3\n"   // 1: NaN
                       "f 6 2 3\n"   // 2: Inf
                       "f 1 1 3\n"   // 3: repeated vertex
                       "f 1 3 7\n"   // 4: collinear
                       "f 1 3 4\n"   // 5: fine
                       "f 1 2 8\n"   // 6: a cross product of 1e-39, subnormal (zero on a GPU)
                       "f 1 2 9\n");  // 7: 2e-38, a normal float: kept
  WarningLog log;
  const Scene scene = load_scene(file, log.options());
  EXPECT_EQ(scene.source_index, (std::vector<std::uint32_t>{0, 5, 7}));
  EXPECT_EQ(scene.dropped_triangles, 5u);
  EXPECT_EQ(log.count("dropped 2 triangles with non-finite vertices"), 1u);
  EXPECT_EQ(log.count("dropped 3 degenerate triangles"), 1u);
  EXPECT_EQ(log.lines.size(), 2u);
}

// kSquare as s.obj in `dir`, its triangles of materials a and b of m.mtl (`mtl`).
Scene load_square_of_materials(const fs::path& dir, const std::string& mtl, WarningLog& log) {
  write_file(dir / "m.mtl", mtl);
  write_file(dir / "s.obj", "mtllib m.mtl\n" + kSquare + "usemtl a\nf 1 2 3\nusemtl b\nf 1 3 4\n");
  return load_scene(dir / "s.obj", log.options());
}

// The MTL's PBR keys: Pr (roughness) and Pm (metalness) where a material names them;
// a material without them keeps the defaults (rough, not metal), though tinyobjloader
// reads an absent Pr as 0.
TEST(ObjLoader, PrAndPmFromMtlWhereGivenAndTheDefaultsElsewhere) {
  WarningLog log;
  const std::string mtl = "newmtl a\nKd 0.9 0.6 0.2\nPm 1\nPr 0.25\nnewmtl b\nKd 0 1 0\nNs 250\nKs 0.5 0.5 0.5\n";
  const Scene scene = load_square_of_materials(temp_dir("obj_pbr"), mtl, log);
  EXPECT_TRUE(log.lines.empty()) << log.lines[0];
  const Material& metal = scene.materials[scene.material_ids[0]];
  EXPECT_EQ(metal.metallic, 1.0f);
  EXPECT_EQ(metal.roughness, 0.25f);
  const Material& plain = scene.materials[scene.material_ids[1]];
  EXPECT_EQ(plain.metallic, Material{}.metallic);
  EXPECT_EQ(plain.roughness, Material{}.roughness);
  EXPECT_EQ(plain.base_color, glm::vec3(0, 1, 0));
}

// Out of [0, 1] (a corrupt or foreign file) they are clamped, NaN is the default, with
// one warning for all.
TEST(ObjLoader, PrAndPmOutsideTheUnitRangeAreClampedWithOneWarning) {
  WarningLog log;
  const std::string mtl = "newmtl a\nPr 7\nPm -2\nnewmtl b\nPr nan\nPm 0.5\nnewmtl c\nPm shiny\n";
  const Scene scene = load_square_of_materials(temp_dir("obj_pbr_range"), mtl, log);
  ASSERT_EQ(log.lines.size(), 1u);
  EXPECT_EQ(log.count("s.obj: clamped the roughness (Pr) or metalness (Pm) of 3 materials to [0, 1] (the default where not a number)"), 1u)
      << log.lines[0];
  EXPECT_EQ(scene.materials[scene.material_ids[0]].roughness, 1.0f);
  EXPECT_EQ(scene.materials[scene.material_ids[0]].metallic, 0.0f);
  EXPECT_EQ(scene.materials[scene.material_ids[1]].roughness, Material{}.roughness);
  EXPECT_EQ(scene.materials[scene.material_ids[1]].metallic, 0.5f);
}

TEST(ObjLoader, TexturedMaterialsAreNamedInOneWarning) {
  WarningLog log;
  const std::string mtl = "newmtl a\nKd 1 0 0\nmap_Kd a.png\nnewmtl b\nKd 0 1 0\nnewmtl c\nmap_Ke glow.png\n";
  const Scene scene = load_square_of_materials(temp_dir("obj_textured"), mtl, log);
  ASSERT_EQ(log.lines.size(), 1u);
  EXPECT_EQ(log.count("s.obj: 2 of 3 materials use textures, which are not applied yet"), 1u) << log.lines[0];
  EXPECT_EQ(scene.materials[scene.material_ids[0]].base_color, glm::vec3(1, 0, 0));
}

// Emission beyond kMaxRadiance (a corrupt file) is clamped to it, with one warning.
TEST(ObjLoader, EmissionBeyondTheLargestRadianceIsClamped) {
  WarningLog log;
  const std::string mtl = "newmtl a\nKe 1e38 1 0\nnewmtl b\nKe 1e30 0 0\n";
  const Scene scene = load_square_of_materials(temp_dir("obj_hot"), mtl, log);
  EXPECT_EQ(log.count("clamped the emission of 1 materials to 1e30"), 1u);
  EXPECT_EQ(log.lines.size(), 1u);
  EXPECT_EQ(scene.materials[scene.material_ids[0]].emission, glm::vec3(kMaxRadiance, 1.0f, 0.0f));
  EXPECT_EQ(scene.materials[scene.material_ids[1]].emission, glm::vec3(1e30f, 0.0f, 0.0f));
}

// One vertex moved far out (as a corrupt file does) leaves float spacing there coarser
// than the triangles: a warning says so. Unit triangles 1e5 away are fine (spacing 1/128).
TEST(ObjLoader, AFarOutVertexBeyondFloatPrecisionIsWarnedOf) {
  const fs::path dir = temp_dir("obj_far");
  const std::string square = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf 1 2 4\n";
  write_file(dir / "far.obj", square + "v 1e9 1e9 0\nf 1 2 5\n");  // float spacing 64 there
  WarningLog log;
  EXPECT_EQ(load_scene(dir / "far.obj", log.options()).triangle_count(), 4u);
  ASSERT_EQ(log.count("coordinates reach 1e+09, where float spacing"), 1u)
      << (log.lines.empty() ? "no warning" : log.lines[0]);
  EXPECT_EQ(log.lines.size(), 1u);

  write_file(dir / "near.obj", "v 100000 0 0\nv 100001 0 0\nv 100001 1 0\nv 100000 1 0\nf 1 2 3\nf 1 3 4\n");
  WarningLog quiet;
  load_scene(dir / "near.obj", quiet.options());
  EXPECT_TRUE(quiet.lines.empty()) << quiet.lines[0];
}

// Beyond kMaxCoordinate (or a whole scene below kMinSceneMagnitude) the triangle test's
// products overflow (underflow): one error naming the file, not an empty image.
TEST(ObjLoader, CoordinatesOutsideTheRangeOfFloatRayTracingAreAnError) {
  const fs::path dir = temp_dir("obj_range");
  const auto square = [](double s) {
    char text[256];
    std::snprintf(text, sizeof text, "v 0 0 0\nv %.9g 0 0\nv %.9g %.9g 0\nv 0 %.9g 0\nf 1 2 3\nf 1 3 4\n", s, s, s, s);
    return std::string(text);
  };
  const double max = kMaxCoordinate, min = kMinSceneMagnitude;
  write_file(dir / "edge_big.obj", square(max));
  write_file(dir / "edge_small.obj", square(min));
  WarningLog quiet;
  EXPECT_EQ(load_scene(dir / "edge_big.obj", quiet.options()).triangle_count(), 2u);
  EXPECT_EQ(load_scene(dir / "edge_small.obj", quiet.options()).triangle_count(), 2u);
  write_file(dir / "big.obj", square(2.0 * max));
  expect_input_error(dir / "big.obj", "coordinates reach 8.59e+09, beyond the 4.29e+09 that float ray tracing handles");
  write_file(dir / "small.obj", square(0.5 * min));
  expect_input_error(dir / "small.obj", "coordinates reach only 1.16e-10, below the 2.33e-10");
  // One far vertex is enough.
  write_file(dir / "one.obj", square(1.0) + "v 0 0 -1e12\nf 1 2 5\n");
  expect_input_error(dir / "one.obj", "coordinates reach 1e+12");
}

}  // namespace
}  // namespace subcull::test
