// manifest_test.cpp: scenes/manifest.json and the manifest API (load_manifest,
// load_manifest_scene): resolution of paths, missing files, errors, up/scale, lights.
#include <fstream>
#include <map>

#include "scene/manifest.h"
#include "scene_test_util.h"

namespace subcull::test {
namespace {

Manifest project_manifest() {
  return load_manifest(default_manifest_path(), fs::path(SUBCULL_SHARED_SCENES));
}

// Loads a manifest written by the test, expecting one InputError line naming the
// manifest and mentioning `fragment`.
void expect_manifest_error(const fs::path& file, const std::string& text, const std::string& fragment) {
  write_file(file, text);
  try {
    load_manifest(file);
    ADD_FAILURE() << "no InputError for " << text;
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << message;
  }
}

// A small OBJ: one triangle in the z = 0 plane.
fs::path write_triangle_obj(const fs::path& dir, const std::string& name) {
  const fs::path p = dir / name;
  write_file(p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  return p;
}

TEST(Manifest, ProjectManifestListsTheRequiredScenes) {
  const Manifest m = project_manifest();
  for (const char* name : {"default", "hair-straight", "hair-curly", "ponytail", "testhair1", "ponytail-7m"}) {
    EXPECT_NE(m.find(name), nullptr) << name;
  }
  ASSERT_NE(m.find("hair-curly"), nullptr);
  EXPECT_TRUE(m.find("hair-curly")->has_tag("quick"));
  EXPECT_TRUE(m.find("hair-straight")->has_tag("quick"));
  EXPECT_TRUE(m.find("ponytail-7m")->has_tag("large"));
  EXPECT_FALSE(m.find("ponytail-7m")->has_tag("quick"));
  EXPECT_EQ(m.find("ponytail-7m")->hair.follow, 47u);
  EXPECT_EQ(m.find("crypt")->up, "z");
  // Built-ins are always there.
  EXPECT_TRUE(m.find("hair-curly")->available);
  EXPECT_EQ(m.find("hair-curly")->files, std::vector<fs::path>{"hair-curly"});
}

TEST(Manifest, ListsEverySharedScene) {
  SUBCULL_REQUIRE_SHARED_SCENE(shared_manifest, "manifest.json");
  json shared;
  std::ifstream(shared_manifest) >> shared;
  const Manifest m = project_manifest();
  std::set<fs::path> listed;
  for (const ManifestEntry& e : m.scenes) {
    for (const fs::path& f : e.files) listed.insert(f.lexically_normal());
  }
  ASSERT_FALSE(shared.empty());
  for (auto it = shared.begin(); it != shared.end(); ++it) {
    const fs::path file = (fs::path(SUBCULL_SHARED_SCENES) / it.key()).lexically_normal();
    EXPECT_TRUE(listed.count(file)) << it.key() << " is not in scenes/manifest.json";
  }
  for (const ManifestEntry& e : m.scenes) EXPECT_TRUE(e.available) << e.name << ": " << e.missing;
}

TEST(Manifest, SharedRootIsResolvedRelativeToTheManifest) {
  const fs::path dir = temp_dir("manifest_root");
  fs::create_directories(dir / "a" / "b");
  fs::create_directories(dir / "shared" / "x");
  write_triangle_obj(dir / "shared" / "x", "t.obj");
  write_triangle_obj(dir / "a" / "b", "local.obj");
  write_file(dir / "a" / "b" / "m.json", R"({"shared_root": "../../shared", "scenes": [
      {"name": "s", "shared": ["x/t.obj"]}, {"name": "l", "files": ["local.obj"]}]})");
  const Manifest m = load_manifest(dir / "a" / "b" / "m.json");
  ASSERT_EQ(m.scenes.size(), 2u);
  EXPECT_TRUE(fs::equivalent(m.scenes[0].files.at(0), dir / "shared" / "x" / "t.obj"));
  EXPECT_TRUE(fs::equivalent(m.scenes[1].files.at(0), dir / "a" / "b" / "local.obj"));
  EXPECT_TRUE(m.scenes[0].available);
  EXPECT_EQ(load_manifest_scene(m.scenes[0]).triangle_count(), 1u);
}

TEST(Manifest, MissingFilesAreReportedNotFatal) {
  const fs::path dir = temp_dir("manifest_missing");
  write_triangle_obj(dir, "here.obj");
  write_file(dir / "m.json", R"({"scenes": [
      {"name": "gone", "files": ["here.obj", "nowhere.obj"]},
      {"name": "fine", "files": ["here.obj"]}]})");
  const Manifest m = load_manifest(dir / "m.json");
  ASSERT_EQ(m.scenes.size(), 2u);
  EXPECT_FALSE(m.scenes[0].available);
  EXPECT_EQ(m.scenes[0].missing, (dir / "nowhere.obj").string() + ": not found");
  EXPECT_TRUE(m.scenes[1].available);
  EXPECT_THROW(load_manifest_scene(m.scenes[0]), InputError);
  EXPECT_EQ(load_manifest_scene(m.scenes[1]).triangle_count(), 1u);
}

TEST(Manifest, MalformedManifestsFailWithOneLine) {
  const fs::path dir = temp_dir("manifest_bad");
  const fs::path f = dir / "m.json";
  expect_manifest_error(f, "{\"scenes\": [", "malformed JSON");
  expect_manifest_error(f, "[]", "JSON object");
  expect_manifest_error(f, "{}", "'scenes'");
  expect_manifest_error(f, R"({"scenes": [{"files": ["a.obj"]}]})", "needs a 'name'");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["a.obj"]}, {"name": "a", "files": ["b.obj"]}]})",
                        "used twice");
  expect_manifest_error(f, R"({"scenes": [{"name": "a"}]})", "needs 'builtin'");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "builtin": "teapot"}]})", "unknown built-in");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "shared": ["x.obj"]}]})", "shared_root");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "up": "x"}]})", "'up'");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "scale": -1}]})", "'scale'");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "hair": {"folow": 3}}]})",
                        "unknown key 'folow'");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "hair": {"shape": "cone"}}]})",
                        "hair.shape");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "hair": {"sides": 2}}]})",
                        "hair.sides");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "hair": {"follow": -1}}]})",
                        "hair.follow");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "camera": {"position": [0,0,0]}}]})",
                        "camera");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"],
      "lights": [{"type": "quad", "corner": [0,0,0], "edge_u": [1,0,0], "edge_v": [2,0,0], "radiance": [1,1,1]}]}]})",
                        "no area");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "lights": [{"type": "spot"}]}]})",
                        "type");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "tags": "quick"}]})",
                        "(a): 'tags' must be an array of strings");
  expect_manifest_error(f, R"({"scenes": [{"name": "a", "files": ["x.obj"], "tags": ["quick", 7]}]})",
                        "(a): 'tags[1]' must be a string");
  expect_manifest_error(dir / "absent.json", "", "");  // written empty: malformed
  fs::remove(dir / "absent.json");
  try {
    load_manifest(dir / "absent.json");
    ADD_FAILURE() << "no error for a missing manifest";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "absent.json").string() + ": no such file");
  }
  try {
    load_manifest(dir);  // a folder is there: not "no such file"
    ADD_FAILURE() << "no error for a folder";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir.string() + ": not a regular file");
  }
}

TEST(Manifest, UpAxisScaleCameraAndEnvironmentApply) {
  const fs::path dir = temp_dir("manifest_frame");
  write_triangle_obj(dir, "t.obj");  // (0,0,0) (1,0,0) (0,1,0)
  write_file(dir / "m.json", R"({"scenes": [
      {"name": "z", "files": ["t.obj"], "up": "z", "scale": 2,
       "camera": {"position": [0, 1, 9], "target": [0, 1, 0], "fov": 90}, "environment": [0.5, 0.25, 0]}]})");
  const Manifest m = load_manifest(dir / "m.json");
  const Scene s = load_manifest_scene(m.scenes.at(0));
  ASSERT_EQ(s.triangle_count(), 1u);
  const auto c = triangle_corners(s)[0];
  // z up -> y up: (x, y, z) -> (x, z, -y), then x2.
  EXPECT_EQ(c[0], glm::vec3(0, 0, 0));
  EXPECT_EQ(c[1], glm::vec3(2, 0, 0));
  EXPECT_EQ(c[2], glm::vec3(0, 0, -2));
  ASSERT_TRUE(s.camera.has_value());
  EXPECT_EQ(s.camera->position, glm::vec3(0, 1, 9));
  EXPECT_NEAR(s.camera->yfov, 3.14159265f / 2.0f, 1e-6f);
  EXPECT_EQ(s.environment, glm::vec3(0.5f, 0.25f, 0.0f));
  EXPECT_EQ(s.source, "z");
}

// The range of coordinates is checked after the entry's scale.
TEST(Manifest, AScaleBeyondTheRangeOfFloatRayTracingIsAnError) {
  const fs::path dir = temp_dir("manifest_range");
  write_triangle_obj(dir, "t.obj");  // (0,0,0) (1,0,0) (0,1,0)
  write_file(dir / "m.json", R"({"scenes": [{"name": "huge", "files": ["t.obj"], "scale": 1e10},
                                           {"name": "fine", "files": ["t.obj"], "scale": 1e9}]})");
  const Manifest m = load_manifest(dir / "m.json");
  try {
    load_manifest_scene(m.scenes.at(0));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("huge: coordinates reach 1e+10, beyond", 0), 0u) << e.what();
  }
  EXPECT_EQ(load_manifest_scene(m.scenes.at(1)).triangle_count(), 1u);
}

TEST(Manifest, FilesAreMergedInOrder) {
  const fs::path dir = temp_dir("manifest_merge");
  write_triangle_obj(dir, "a.obj");
  // Two triangles, the first degenerate (dropped), the second kept.
  write_file(dir / "b.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n");
  write_file(dir / "m.json", R"({"scenes": [{"name": "ab", "files": ["a.obj", "b.obj", "a.obj"]}]})");
  WarningLog log;
  const Scene s = load_manifest_scene(load_manifest(dir / "m.json").scenes.at(0), log.options());
  ASSERT_EQ(s.triangle_count(), 3u);
  EXPECT_EQ(s.dropped_triangles, 1u);
  // Load order runs on across files: a (0), b (1 dropped, 2), a (3).
  EXPECT_EQ(s.source_index, (std::vector<std::uint32_t>{0, 2, 3}));
  const auto c = triangle_corners(s);
  EXPECT_EQ(c[1][2], glm::vec3(0, 0, 1));
  EXPECT_EQ(c[2][1], glm::vec3(1, 0, 0));
  for (std::uint32_t id : s.material_ids) EXPECT_LT(id, s.materials.size());
}

TEST(Manifest, LightsBecomeEmissiveQuads) {
  const fs::path dir = temp_dir("manifest_lights");
  write_triangle_obj(dir, "t.obj");
  write_file(dir / "m.json", R"({"scenes": [{"name": "lit", "files": ["t.obj"], "lights": [
      {"type": "quad", "corner": [0, 5, 0], "edge_u": [2, 0, 0], "edge_v": [0, 0, 3], "radiance": [4, 5, 6]},
      {"type": "sun", "direction": [0, 1, 0], "radiance": [10, 10, 10]}]}]})");
  const Scene s = load_manifest_scene(load_manifest(dir / "m.json").scenes.at(0));
  ASSERT_EQ(s.triangle_count(), 5u);  // the triangle + 2 quads
  std::map<std::uint32_t, float> area;  // per emissive material
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    const Material& m = s.materials.at(s.material_ids[t]);
    if (m.emission == glm::vec3(0.0f)) continue;
    const auto c = triangle_corners(s)[t];
    area[s.material_ids[t]] += 0.5f * glm::length(glm::cross(c[1] - c[0], c[2] - c[0]));
  }
  ASSERT_EQ(area.size(), 2u);
  const std::uint32_t quad = area.begin()->first, sun = std::next(area.begin())->first;
  EXPECT_EQ(s.materials[quad].emission, glm::vec3(4, 5, 6));
  EXPECT_NEAR(area[quad], 6.0f, 1e-5f);
  EXPECT_EQ(s.materials[sun].emission, glm::vec3(10.0f));
  // The sun's quad: above the triangle (towards +y), facing down at it, away by 3 radii.
  const float radius = 0.5f * std::sqrt(2.0f);
  EXPECT_NEAR(area[sun], (0.5f * radius) * (0.5f * radius), 1e-5f);
  const auto corners = triangle_corners(s);
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    if (s.material_ids[t] != sun) continue;
    for (const glm::vec3& p : corners[t]) EXPECT_NEAR(p.y, 0.5f + 3.0f * radius, 1e-5f);
  }
  // With lights and no camera, the camera frames the geometry, not the far sun.
  ASSERT_TRUE(s.camera.has_value());
  EXPECT_LT(glm::length(s.camera->target - glm::vec3(0.5f, 0.5f, 0.0f)), 1e-5f);
  EXPECT_LT(s.camera->position.y, 3.0f);
}

TEST(Manifest, SharedPonytailEntryMatchesItsGlb) {
  SUBCULL_REQUIRE_SHARED_SCENE(tail, "hair_tressfx_ponytail/tail.tfx");
  const Manifest m = project_manifest();
  const ManifestEntry* e = m.find("ponytail");
  ASSERT_NE(e, nullptr);
  ASSERT_TRUE(e->available) << e->missing;
  const Scene s = load_manifest_scene(*e);
  // The shared .glb: 147,990 ribbon triangles, bounds from ../shared/scenes/manifest.json.
  EXPECT_EQ(s.triangle_count(), 147990u);
  const Aabb b = s.bounds();
  const glm::vec3 lo(-32.465f, -3.1646f, -36.3213f), hi(32.9497f, 123.735f, 78.0463f);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(b.lo[k], lo[k], 0.05f);
    EXPECT_NEAR(b.hi[k], hi[k], 0.05f);
  }
  EXPECT_EQ(s.source, "ponytail");
}

}  // namespace
}  // namespace subcull::test
