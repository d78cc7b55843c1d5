// manifest.cpp: reading scenes/manifest.json and loading its entries.
#include "scene/manifest.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "common/host_memory.h"
#include "scene/scene_internal.h"

namespace subcull {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr float kPi = 3.14159265358979f;

// Reading one entry: every problem is "MANIFEST: scenes[i] (NAME): problem".
class EntryReader {
 public:
  EntryReader(const fs::path& manifest, std::size_t index) : manifest_(manifest), index_(index) {}

  [[noreturn]] void fail(const std::string& problem) const {
    std::string where = "scenes[" + std::to_string(index_) + "]";
    if (!name_.empty()) where += " (" + name_ + ")";
    scene_detail::fail(manifest_, where + ": " + problem);
  }
  void set_name(const std::string& name) { name_ = name; }

  std::string string(const json& v, const std::string& key) const {
    if (!v.is_string()) fail("'" + key + "' must be a string");
    return v.get<std::string>();
  }
  std::vector<std::string> strings(const json& v, const std::string& key) const {
    if (!v.is_array()) fail("'" + key + "' must be an array of strings");
    std::vector<std::string> out;
    for (std::size_t i = 0; i < v.size(); ++i) out.push_back(string(v[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }
  float number(const json& v, const std::string& key) const {
    if (!v.is_number()) fail("'" + key + "' must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::abs(d) > 1e30) fail("'" + key + "' is out of range");
    return static_cast<float>(d);
  }
  std::uint32_t count(const json& v, const std::string& key) const {
    if (!v.is_number_integer() || v.get<std::int64_t>() < 0 ||
        v.get<std::int64_t>() > std::int64_t(0xFFFFFFFFu)) {
      fail("'" + key + "' must be a non-negative integer");
    }
    return static_cast<std::uint32_t>(v.get<std::int64_t>());
  }
  glm::vec3 vec3(const json& v, const std::string& key) const {
    if (!v.is_array() || v.size() != 3) fail("'" + key + "' must be an array of 3 numbers");
    return {number(v[0], key), number(v[1], key), number(v[2], key)};
  }
  // Fails on a key outside `known` (catches typos such as "folow").
  void only_keys(const json& object, std::initializer_list<const char*> known,
                 const std::string& what) const {
    for (auto it = object.begin(); it != object.end(); ++it) {
      if (std::none_of(known.begin(), known.end(), [&](const char* k) { return it.key() == k; })) {
        fail("unknown key '" + it.key() + "'" + (what.empty() ? "" : " in '" + what + "'"));
      }
    }
  }

  Camera camera(const json& v) const {
    if (!v.is_object()) fail("'camera' must be an object");
    only_keys(v, {"position", "target", "up", "fov"}, "camera");
    if (!v.contains("position") || !v.contains("target")) fail("'camera' needs position and target");
    Camera c;
    c.position = vec3(v["position"], "camera.position");
    c.target = vec3(v["target"], "camera.target");
    if (v.contains("up")) c.up = vec3(v["up"], "camera.up");
    if (v.contains("fov")) {
      const float degrees = number(v["fov"], "camera.fov");
      if (!(degrees > 0.0f && degrees < 180.0f)) fail("'camera.fov' must be in (0, 180) degrees");
      c.yfov = degrees * kPi / 180.0f;
    }
    const glm::vec3 forward = c.target - c.position;
    if (glm::length(glm::cross(forward, c.up)) <= 0.0f) {
      fail("'camera' position equals target or its up is parallel to the view");
    }
    return c;
  }

  ManifestLight light(const json& v) const {
    if (!v.is_object()) fail("each light must be an object");
    ManifestLight l;
    const std::string type = v.contains("type") ? string(v["type"], "light.type") : "";
    if (type == "quad") {
      only_keys(v, {"type", "corner", "edge_u", "edge_v", "radiance"}, "light");
      if (!v.contains("corner") || !v.contains("edge_u") || !v.contains("edge_v")) {
        fail("a quad light needs corner, edge_u and edge_v");
      }
      l.kind = ManifestLight::Kind::quad;
      l.direction_or_corner = vec3(v["corner"], "light.corner");
      l.edge_u = vec3(v["edge_u"], "light.edge_u");
      l.edge_v = vec3(v["edge_v"], "light.edge_v");
      if (glm::length(glm::cross(l.edge_u, l.edge_v)) <= 0.0f) fail("a quad light has no area");
    } else if (type == "sun") {
      only_keys(v, {"type", "direction", "radiance"}, "light");
      if (!v.contains("direction")) fail("a sun light needs a direction");
      l.kind = ManifestLight::Kind::sun;
      l.direction_or_corner = vec3(v["direction"], "light.direction");
      if (!(glm::length(l.direction_or_corner) > 0.0f)) fail("a sun light's direction is zero");
    } else {
      fail("a light's 'type' must be \"quad\" or \"sun\"");
    }
    if (!v.contains("radiance")) fail("a light needs a radiance");
    l.radiance = vec3(v["radiance"], "light.radiance");
    if (l.radiance.x < 0.0f || l.radiance.y < 0.0f || l.radiance.z < 0.0f) {
      fail("a light's radiance must be >= 0");
    }
    return l;
  }

  HairOptions hair(const json& v) const {
    if (!v.is_object()) fail("'hair' must be an object");
    only_keys(v, {"shape", "width", "sides", "follow", "follow_radius", "seed", "tip_separation", "jitter"},
              "hair");
    HairOptions h;
    if (v.contains("shape")) {
      const std::string shape = string(v["shape"], "hair.shape");
      if (shape == "ribbon") {
        h.shape = HairOptions::Shape::ribbon;
      } else if (shape == "tube") {
        h.shape = HairOptions::Shape::tube;
      } else {
        fail("'hair.shape' must be \"ribbon\" or \"tube\"");
      }
    }
    auto non_negative = [&](const char* key, float& out) {
      if (!v.contains(key)) return;
      out = number(v[key], std::string("hair.") + key);
      if (out < 0.0f) fail(std::string("'hair.") + key + "' must be >= 0");
    };
    non_negative("width", h.width);
    non_negative("follow_radius", h.follow_radius);
    non_negative("tip_separation", h.tip_separation);
    non_negative("jitter", h.jitter);
    if (v.contains("sides")) h.sides = count(v["sides"], "hair.sides");
    if (h.sides < 3 || h.sides > 64) fail("'hair.sides' must be 3..64");
    if (v.contains("follow")) h.follow = count(v["follow"], "hair.follow");
    if (h.follow > 10000) fail("'hair.follow' must be at most 10000");
    if (v.contains("seed")) h.seed = count(v["seed"], "hair.seed");
    return h;
  }

 private:
  fs::path manifest_;
  std::size_t index_;
  std::string name_;
};

bool is_hair_file(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".tfx";
}

// The entry's change of frame: z up -> y up (x, y, z) -> (x, z, -y), then the scale.
struct Frame {
  bool z_up = false;
  float scale = 1.0f;
  glm::vec3 direction(glm::vec3 v) const { return z_up ? glm::vec3(v.x, v.z, -v.y) : v; }
  glm::vec3 point(glm::vec3 p) const { return direction(p) * scale; }
  bool identity() const { return !z_up && scale == 1.0f; }
};

void transform_scene(Scene& scene, const Frame& frame) {
  if (frame.identity()) return;
  for (glm::vec3& p : scene.positions) p = frame.point(p);
  if (scene.camera) {
    scene.camera->position = frame.point(scene.camera->position);
    scene.camera->target = frame.point(scene.camera->target);
    scene.camera->up = frame.direction(scene.camera->up);
  }
}

// Appends `part` to `scene`: indices, material ids and source indices shifted.
void merge_into(Scene& scene, Scene&& part) {
  if (scene.positions.empty() && scene.triangles.empty()) {
    scene = std::move(part);
    return;
  }
  const auto vertex_offset = static_cast<std::uint32_t>(scene.positions.size());
  const auto material_offset = static_cast<std::uint32_t>(scene.materials.size());
  // The parts' load order continues where the previous part's (dropped included) ended.
  const auto source_offset = static_cast<std::uint32_t>(scene.triangle_count() + scene.dropped_triangles);
  scene.positions.insert(scene.positions.end(), part.positions.begin(), part.positions.end());
  for (const glm::uvec3& t : part.triangles) scene.triangles.push_back(t + glm::uvec3(vertex_offset));
  for (std::uint32_t m : part.material_ids) scene.material_ids.push_back(m + material_offset);
  for (std::uint32_t s : part.source_index) scene.source_index.push_back(s + source_offset);
  scene.materials.insert(scene.materials.end(), part.materials.begin(), part.materials.end());
  scene.dropped_triangles += part.dropped_triangles;
  if (!scene.camera) scene.camera = part.camera;
  scene.environment = glm::max(scene.environment, part.environment);
}

// A two-sided emissive parallelogram.
void add_emissive_quad(Scene& scene, glm::vec3 corner, glm::vec3 u, glm::vec3 v, glm::vec3 radiance) {
  Material light;
  light.base_color = glm::vec3(0.0f);
  light.emission = radiance;
  const auto material = static_cast<std::uint32_t>(scene.materials.size());
  scene.materials.push_back(light);
  const auto a = static_cast<std::uint32_t>(scene.positions.size());
  scene.positions.insert(scene.positions.end(), {corner, corner + u, corner + u + v, corner + v});
  const auto source = static_cast<std::uint32_t>(scene.triangle_count() + scene.dropped_triangles);
  scene.triangles.insert(scene.triangles.end(), {glm::uvec3(a, a + 1, a + 2), glm::uvec3(a, a + 2, a + 3)});
  scene.material_ids.insert(scene.material_ids.end(), {material, material});
  scene.source_index.insert(scene.source_index.end(), {source, source + 1});
}

void add_light(Scene& scene, const ManifestLight& light, const Aabb& bounds) {
  if (light.kind == ManifestLight::Kind::quad) {
    add_emissive_quad(scene, light.direction_or_corner, light.edge_u, light.edge_v, light.radiance);
    return;
  }
  // Sun: a square facing the scene's centre, 3 bounding radii away towards the sun.
  const float radius = 0.5f * glm::length(bounds.extent());  // > 0: a scene has a triangle
  const glm::vec3 to_sun = glm::normalize(light.direction_or_corner);
  const glm::vec3 u = glm::normalize(glm::cross(to_sun, std::abs(to_sun.y) < 0.9f ? glm::vec3(0, 1, 0)
                                                                                    : glm::vec3(1, 0, 0)));
  const glm::vec3 v = glm::cross(to_sun, u);
  const float side = 0.5f * radius;
  const glm::vec3 centre = bounds.center() + to_sun * (3.0f * radius);
  add_emissive_quad(scene, centre - 0.5f * side * (u + v), side * u, side * v, light.radiance);
}

}  // namespace

bool ManifestEntry::has_tag(const std::string& tag) const {
  return std::find(tags.begin(), tags.end(), tag) != tags.end();
}

const ManifestEntry* Manifest::find(const std::string& name) const {
  for (const ManifestEntry& e : scenes) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

namespace {

Manifest read_manifest(const fs::path& path, const std::optional<fs::path>& shared_override) {
  using scene_detail::fail;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(path, "no such file");
  if (!fs::is_regular_file(path, ec)) fail(path, "not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    fail(path, std::string("malformed JSON: ") + e.what());
  }
  if (!doc.is_object()) fail(path, "the manifest must be a JSON object");
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (it.key() != "shared_root" && it.key() != "scenes" && it.key() != "comment") {
      fail(path, "unknown key '" + it.key() + "'");
    }
  }
  if (!doc.contains("scenes") || !doc["scenes"].is_array()) fail(path, "needs a 'scenes' array");

  Manifest manifest;
  manifest.path = path;
  const fs::path dir = path.parent_path();
  if (shared_override) {
    manifest.shared_root = *shared_override;
  } else if (doc.contains("shared_root")) {
    if (!doc["shared_root"].is_string()) fail(path, "'shared_root' must be a string");
    manifest.shared_root = (dir / doc["shared_root"].get<std::string>()).lexically_normal();
  }

  std::set<std::string> names;
  const json& scenes = doc["scenes"];
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const json& s = scenes[i];
    EntryReader r(path, i);
    if (!s.is_object()) r.fail("must be an object");
    if (!s.contains("name")) r.fail("needs a 'name'");
    ManifestEntry e;
    e.name = r.string(s["name"], "name");
    r.set_name(e.name);
    if (e.name.empty()) r.fail("'name' is empty");
    if (!names.insert(e.name).second) r.fail("the name is used twice");
    r.only_keys(s, {"name", "description", "builtin", "files", "shared", "tags", "camera", "lights",
                    "environment", "up", "scale", "hair"},
                "");

    if (s.contains("builtin")) {
      if (s.contains("files") || s.contains("shared")) r.fail("'builtin' excludes 'files' and 'shared'");
      const std::string builtin = r.string(s["builtin"], "builtin");
      if (!is_builtin_scene(builtin)) r.fail("unknown built-in scene '" + builtin + "'");
      e.files.push_back(builtin);
    }
    if (s.contains("files")) {
      for (const std::string& f : r.strings(s["files"], "files")) e.files.push_back((dir / f).lexically_normal());
    }
    if (s.contains("shared")) {
      if (manifest.shared_root.empty()) r.fail("'shared' files need the manifest's 'shared_root'");
      for (const std::string& f : r.strings(s["shared"], "shared")) {
        e.files.push_back((manifest.shared_root / f).lexically_normal());
      }
    }
    if (e.files.empty()) r.fail("needs 'builtin', 'files' or 'shared'");
    if (s.contains("description")) e.description = r.string(s["description"], "description");
    if (s.contains("tags")) e.tags = r.strings(s["tags"], "tags");
    if (s.contains("camera")) e.camera = r.camera(s["camera"]);
    if (s.contains("lights")) {
      if (!s["lights"].is_array()) r.fail("'lights' must be an array");
      for (const json& l : s["lights"]) e.lights.push_back(r.light(l));
    }
    if (s.contains("environment")) {
      e.environment = r.vec3(s["environment"], "environment");
      if (e.environment->x < 0.0f || e.environment->y < 0.0f || e.environment->z < 0.0f) {
        r.fail("'environment' must be >= 0");
      }
    }
    if (s.contains("up")) {
      e.up = r.string(s["up"], "up");
      if (e.up != "y" && e.up != "z") r.fail("'up' must be \"y\" or \"z\"");
    }
    if (s.contains("scale")) {
      e.scale = r.number(s["scale"], "scale");
      if (!(e.scale > 0.0f)) r.fail("'scale' must be > 0");
    }
    if (s.contains("hair")) e.hair = r.hair(s["hair"]);

    for (const fs::path& f : e.files) {
      if (e.files.size() == 1 && is_builtin_scene(f.string())) break;
      if (!fs::is_regular_file(f, ec)) {
        e.available = false;
        e.missing = f.string() + ": not found";
        break;
      }
    }
    manifest.scenes.push_back(std::move(e));
  }
  return manifest;
}

}  // namespace

Manifest load_manifest(const fs::path& path) { return read_manifest(path, std::nullopt); }

Manifest load_manifest(const fs::path& path, const fs::path& shared_root) {
  return read_manifest(path, shared_root);
}

namespace {

Scene load_manifest_entry(const ManifestEntry& entry, const LoadOptions& options) {
  if (!entry.available) throw InputError(entry.missing);
  if (entry.files.empty()) throw InputError(entry.name + ": no files");
  Frame frame;
  frame.z_up = entry.up == "z";
  frame.scale = entry.scale;

  Scene scene;
  const std::string first = entry.files.front().string();
  if (entry.files.size() == 1 && is_builtin_scene(first)) {
    // Built-ins are made in their own units: hair lengths are divided by the scale.
    HairOptions hair = entry.hair;
    hair.width /= entry.scale;
    hair.follow_radius /= entry.scale;
    scene = make_builtin_scene(first, hair);
    transform_scene(scene, frame);
  } else {
    // All .tfx files of the entry make one set of strands (one width, one follow radius),
    // merged at the place of the first of them.
    Strands strands;
    std::size_t hair_slot = 0;
    std::vector<Scene> parts;
    for (const fs::path& file : entry.files) {
      if (is_hair_file(file)) {
        if (strands.points.empty()) hair_slot = parts.size();
        Strands more = load_tfx(file);
        for (glm::vec3& p : more.points) p = frame.point(p);
        append_strands(strands, more, file);
      } else {
        parts.push_back(load_scene(file, options));
        transform_scene(parts.back(), frame);
      }
    }
    if (!strands.points.empty()) {
      Scene hair = make_strand_scene(strands, entry.hair, entry.name, options);
      parts.insert(parts.begin() + static_cast<std::ptrdiff_t>(hair_slot), std::move(hair));
    }
    for (Scene& part : parts) merge_into(scene, std::move(part));
  }

  const Aabb geometry = scene.bounds();
  for (const ManifestLight& light : entry.lights) add_light(scene, light, geometry);
  if (entry.environment) scene.environment = *entry.environment;
  if (entry.camera) {
    scene.camera = entry.camera;
  } else if (!scene.camera && !entry.lights.empty()) {
    // A light outside the geometry would widen the renderer's fitted view: frame the
    // geometry alone (for the default 16:9 image).
    scene.camera = fit_camera(geometry, 16.0f / 9.0f);
  }
  check_coordinate_range(scene, entry.name);  // after the entry's scale
  scene.source = entry.name;
  return scene;
}

}  // namespace

Scene load_manifest_scene(const ManifestEntry& entry, const LoadOptions& options) {
  return naming_out_of_memory(entry.name, "while loading the scene", [&] { return load_manifest_entry(entry, options); });
}

std::filesystem::path default_manifest_path() {
  return std::filesystem::path(SUBCULL_SOURCE_DIR) / "scenes" / "manifest.json";
}

}  // namespace subcull
