// obj_loader.cpp: Wavefront .obj (+ .mtl) through tinyobjloader.
//
// tinyobjloader accepts almost any text and does not check face indices before it
// triangulates (an out-of-range index reads out of bounds), so a first pass here checks
// every `v` and `f` line; it also notes non-finite coordinates, which tinyobjloader
// would silently read as 0, so that sanitize() can drop their triangles.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>

#include <tiny_obj_loader.h>

#include "scene/scene_internal.h"

namespace subcull::scene_detail {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, "read error");
  return text.str();
}

std::vector<std::string_view> split_whitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

bool parse_number(std::string_view token, double& value) {
  const std::string s(token);
  char* end = nullptr;
  errno = 0;
  value = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && !s.empty();
}

// One OBJ index (1-based, or negative = relative to the elements read so far) into the
// `count` elements defined before it; returns false when malformed or out of range.
bool valid_index(std::string_view token, std::size_t count) {
  if (token.empty()) return false;
  std::size_t i = token[0] == '-' ? 1 : 0;
  if (i == token.size()) return false;
  long long value = 0;
  for (; i < token.size(); ++i) {
    if (token[i] < '0' || token[i] > '9') return false;
    value = value * 10 + (token[i] - '0');
    if (value > (1ll << 40)) return false;
  }
  return value != 0 && static_cast<unsigned long long>(value) <= count;
}

struct ObjSurvey {
  std::size_t vertices = 0;
  std::vector<std::size_t> non_finite_vertices;  // 0-based
  std::vector<std::string> material_libraries;
};

// Checks the lines tinyobjloader would trust; fails with the line number.
ObjSurvey survey_obj(const fs::path& path, const std::string& text) {
  ObjSurvey survey;
  std::size_t texcoords = 0;
  std::size_t normals = 0;
  std::size_t line_number = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string_view> tokens = split_whitespace(line);
    if (tokens.empty()) continue;
    const std::string_view key = tokens[0];
    const std::string where = "line " + std::to_string(line_number) + ": ";

    if (key == "v") {
      // x y z, optionally w or r g b (vertex colors).
      if (tokens.size() < 4 || tokens.size() > 8) fail(path, where + "malformed vertex");
      bool finite = true;
      for (std::size_t i = 1; i < tokens.size(); ++i) {
        double value = 0.0;
        if (!parse_number(tokens[i], value)) fail(path, where + "malformed vertex");
        if (i <= 3 && !std::isfinite(value)) finite = false;
      }
      if (!finite) survey.non_finite_vertices.push_back(survey.vertices);
      ++survey.vertices;
    } else if (key == "vt") {
      ++texcoords;
    } else if (key == "vn") {
      ++normals;
    } else if (key == "f") {
      if (tokens.size() < 4) fail(path, where + "a face needs at least 3 vertices");
      for (std::size_t i = 1; i < tokens.size(); ++i) {
        // v, v/t, v//n or v/t/n
        const std::string_view corner = tokens[i];
        const std::size_t slash1 = corner.find('/');
        const std::string_view v = corner.substr(0, slash1);
        if (!valid_index(v, survey.vertices)) {
          fail(path, where + "face vertex index '" + std::string(v) +
                         "' out of range or malformed (" + std::to_string(survey.vertices) +
                         " vertices so far)");
        }
        if (slash1 == std::string_view::npos) continue;
        const std::string_view rest = corner.substr(slash1 + 1);
        const std::size_t slash2 = rest.find('/');
        const std::string_view t = rest.substr(0, slash2);
        if (!t.empty() && !valid_index(t, texcoords)) {
          fail(path, where + "face texture coordinate index out of range or malformed");
        }
        if (slash2 == std::string_view::npos) continue;
        const std::string_view n = rest.substr(slash2 + 1);
        if ((t.empty() && n.empty()) || (!n.empty() && !valid_index(n, normals))) {
          fail(path, where + "face normal index out of range or malformed");
        }
      }
    } else if (key == "mtllib") {
      for (std::size_t i = 1; i < tokens.size(); ++i) {
        survey.material_libraries.emplace_back(tokens[i]);
      }
    }
  }
  return survey;
}

// The MTL's PBR keys, Pr (roughness) and Pm (metalness), per material name. They are
// read here: tinyobjloader gives 0 for an absent key, which for roughness would make
// every classic material a mirror, and 0 for "nan".
struct PbrFactors {
  std::optional<float> roughness, metallic;
};
std::map<std::string, PbrFactors> survey_pbr_factors(const std::string& mtl_text) {
  std::map<std::string, PbrFactors> factors;
  std::istringstream lines(mtl_text);
  std::string line, material;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string key, value;
    if (!(words >> key)) continue;
    if (key == "newmtl") {
      std::getline(words >> std::ws, material);
      while (!material.empty() && std::isspace(static_cast<unsigned char>(material.back()))) material.pop_back();
      continue;
    }
    if (key != "Pr" && key != "Pm") continue;
    words >> value;
    char* end = nullptr;
    float f = std::strtof(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size()) f = std::numeric_limits<float>::quiet_NaN();
    (key == "Pr" ? factors[material].roughness : factors[material].metallic) = f;
  }
  return factors;
}

// A factor in [0, 1]: clamped, NaN (or no number) the default; `clamped` notes a change.
float unit_factor(float value, float fallback, bool& clamped) {
  if (std::isnan(value)) {
    clamped = true;
    return fallback;
  }
  const float unit = std::clamp(value, 0.0f, 1.0f);
  clamped |= unit != value;
  return unit;
}

Material convert(const tinyobj::material_t& m, const std::map<std::string, PbrFactors>& pbr, bool& clamped) {
  Material out;
  out.base_color = glm::vec3(m.diffuse[0], m.diffuse[1], m.diffuse[2]);
  out.emission = glm::vec3(m.emission[0], m.emission[1], m.emission[2]);
  if (const auto it = pbr.find(m.name); it != pbr.end()) {
    if (it->second.roughness) out.roughness = unit_factor(*it->second.roughness, out.roughness, clamped);
    if (it->second.metallic) out.metallic = unit_factor(*it->second.metallic, out.metallic, clamped);
  }
  return out;
}

}  // namespace

Scene load_obj(const fs::path& path, const LoadOptions& options) {
  const std::string text = read_text(path);
  const ObjSurvey survey = survey_obj(path, text);

  // The .mtl files are read here, not by tinyobjloader, so a missing one is one
  // counted warning and the load goes on with default materials.
  std::string mtl_text;
  std::size_t missing_libraries = 0;
  std::set<std::string> libraries;
  for (const std::string& name : survey.material_libraries) {
    if (!libraries.insert(name).second) continue;  // named twice: read once
    const fs::path mtl = path.parent_path() / name;
    std::error_code ec;
    if (!fs::is_regular_file(mtl, ec)) {
      ++missing_libraries;
      continue;
    }
    mtl_text += read_text(mtl);
    mtl_text += "\n";
  }
  if (missing_libraries > 0) {
    warn(options, path,
         std::to_string(missing_libraries) + " of " + std::to_string(libraries.size()) +
             " material libraries (.mtl) missing; using default materials");
  }

  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  bool ok = false;
  try {
    ok = reader.ParseFromString(text, mtl_text, config);
  } catch (const std::exception& e) {
    fail(path, std::string("malformed OBJ: ") + e.what());
  }
  if (!ok) {
    fail(path, "malformed OBJ: " +
                   (reader.Error().empty() ? std::string("tinyobjloader failed") : reader.Error()));
  }

  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  Scene scene;
  const std::size_t vertex_count = attrib.vertices.size() / 3;
  if (vertex_count > std::numeric_limits<std::uint32_t>::max()) fail(path, "too many vertices");
  scene.positions.resize(vertex_count);
  for (std::size_t i = 0; i < vertex_count; ++i) {
    scene.positions[i] =
        glm::vec3(attrib.vertices[3 * i], attrib.vertices[3 * i + 1], attrib.vertices[3 * i + 2]);
  }
  // tinyobjloader reads "nan"/"inf" as 0; restore them so their triangles are dropped.
  if (vertex_count == survey.vertices) {
    for (std::size_t v : survey.non_finite_vertices) {
      scene.positions[v] = glm::vec3(std::numeric_limits<float>::quiet_NaN());
    }
  }

  std::size_t textured = 0, clamped_factors = 0;
  const std::map<std::string, PbrFactors> pbr = survey_pbr_factors(mtl_text);
  for (const tinyobj::material_t& m : reader.GetMaterials()) {
    bool clamped = false;
    scene.materials.push_back(convert(m, pbr, clamped));
    clamped_factors += clamped;
    textured += !m.diffuse_texname.empty() || !m.emissive_texname.empty() || !m.specular_texname.empty() ||
                !m.bump_texname.empty() || !m.alpha_texname.empty();
  }
  if (clamped_factors > 0) {
    warn(options, path,
         "clamped the roughness (Pr) or metalness (Pm) of " + std::to_string(clamped_factors) +
             " materials to [0, 1] (the default where not a number)");
  }
  if (textured > 0) {
    warn(options, path,
         std::to_string(textured) + " of " + std::to_string(reader.GetMaterials().size()) +
             " materials use textures, which are not applied yet (their colours are)");
  }
  DefaultMaterial default_material;

  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const tinyobj::mesh_t& mesh = shape.mesh;
    std::size_t offset = 0;
    for (std::size_t f = 0; f < mesh.num_face_vertices.size(); ++f) {
      const std::size_t corners = mesh.num_face_vertices[f];
      if (offset + corners > mesh.indices.size()) fail(path, "malformed OBJ: face index data");
      std::uint32_t material;
      const int id = f < mesh.material_ids.size() ? mesh.material_ids[f] : -1;
      if (id >= 0 && static_cast<std::size_t>(id) < scene.materials.size()) {
        material = static_cast<std::uint32_t>(id);
      } else {
        material = default_material.id(scene);
      }
      auto corner = [&](std::size_t k) {
        const int v = mesh.indices[offset + k].vertex_index;
        if (v < 0 || static_cast<std::size_t>(v) >= vertex_count) {
          fail(path, "vertex index out of range");
        }
        return static_cast<std::uint32_t>(v);
      };
      // Faces arrive triangulated; a fan covers anything else.
      for (std::size_t k = 1; k + 1 < corners; ++k) {
        scene.triangles.push_back(glm::uvec3(corner(0), corner(k), corner(k + 1)));
        scene.material_ids.push_back(material);
      }
      offset += corners;
    }
  }
  return scene;
}

}  // namespace subcull::scene_detail
