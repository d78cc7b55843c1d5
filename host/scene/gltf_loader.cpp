// gltf_loader.cpp: glTF 2.0 (.gltf and .glb) through tinygltf.
//
// tinygltf parses the JSON and the buffers; everything read from the buffers here is
// bounds-checked first (tinygltf does not check every accessor and buffer view), so a
// hostile file fails with an InputError instead of reading out of bounds.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "scene/scene_internal.h"

namespace subcull::scene_detail {
namespace {

namespace fs = std::filesystem;

constexpr int kModeTriangles = TINYGLTF_MODE_TRIANGLES;
constexpr int kModeTriangleStrip = TINYGLTF_MODE_TRIANGLE_STRIP;
constexpr int kModeTriangleFan = TINYGLTF_MODE_TRIANGLE_FAN;

// Required extensions we can honour; KHR_materials_* is accepted as a family (their
// data only refines materials, which fall back to the core factors).
bool supported_required_extension(const std::string& name) {
  static const std::set<std::string> supported = {
      "KHR_mesh_quantization", "KHR_materials_emissive_strength", "KHR_texture_transform"};
  return supported.count(name) > 0 || name.rfind("KHR_materials_", 0) == 0;
}

std::vector<unsigned char> read_whole_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open file");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  if (in.bad()) fail(path, "read error");
  return bytes;
}

std::uint32_t read_u32_le(const unsigned char* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
         std::uint32_t(p[3]) << 24;
}

// Validates the GLB container (header and chunk lengths) before tinygltf sees it, and
// returns the JSON chunk. tinygltf trusts some of these lengths.
std::string glb_json_chunk(const fs::path& path, const std::vector<unsigned char>& bytes) {
  constexpr std::uint32_t kMagic = 0x46546C67;      // "glTF"
  constexpr std::uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
  constexpr std::uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
  const std::uint64_t size = bytes.size();
  if (size < 12) fail(path, "truncated GLB (no header)");
  if (read_u32_le(bytes.data()) != kMagic) fail(path, "not a GLB file (bad magic)");
  if (read_u32_le(bytes.data() + 4) != 2) fail(path, "unsupported GLB version (expected 2)");
  const std::uint64_t length = read_u32_le(bytes.data() + 8);
  if (length > size) {
    fail(path, "truncated GLB (header says " + std::to_string(length) + " bytes, file has " +
                   std::to_string(size) + ")");
  }
  if (size < 20) fail(path, "truncated GLB (no JSON chunk)");
  const std::uint64_t json_length = read_u32_le(bytes.data() + 12);
  if (read_u32_le(bytes.data() + 16) != kChunkJson) fail(path, "GLB: first chunk is not JSON");
  if (20 + json_length > length) fail(path, "truncated GLB (JSON chunk exceeds the file)");
  std::uint64_t next = 20 + ((json_length + 3) & ~std::uint64_t(3));
  if (next < length) {
    if (next + 8 > length) fail(path, "truncated GLB (BIN chunk header)");
    const std::uint64_t bin_length = read_u32_le(bytes.data() + next);
    if (read_u32_le(bytes.data() + next + 4) != kChunkBin) {
      fail(path, "GLB: second chunk is not BIN");
    }
    if (next + 8 + bin_length > length) fail(path, "truncated GLB (BIN chunk exceeds the file)");
  }
  return std::string(reinterpret_cast<const char*>(bytes.data() + 20), json_length);
}

// Reads only what must be known before tinygltf runs: that the JSON is well-formed and
// which extensions it requires (an unsupported one, e.g. Draco, would otherwise surface
// as a confusing accessor error).
void check_json(const fs::path& path, const std::string& json_text) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("malformed glTF JSON: ") + e.what());
  }
  if (!root.is_object()) fail(path, "malformed glTF JSON: top level is not an object");
  const auto required = root.find("extensionsRequired");
  if (required == root.end()) return;
  if (!required->is_array()) fail(path, "malformed glTF: extensionsRequired is not an array");
  for (const auto& name : *required) {
    if (!name.is_string()) fail(path, "malformed glTF: extensionsRequired holds a non-string");
    if (!supported_required_extension(name.get<std::string>())) {
      fail(path, "unsupported required extension " + name.get<std::string>());
    }
  }
}

// We do not use textures yet: accept every image without decoding it, so an image that
// is missing or in a format stb cannot read does not fail the load.
bool accept_image_without_decoding(tinygltf::Image*, const int, std::string*, std::string*,
                                   int, int, const unsigned char*, int, void*) {
  return true;
}

// Materials that name a texture of any kind (colour, metal-roughness, emission, normal,
// occlusion).
std::size_t textured_materials(const tinygltf::Model& model) {
  std::size_t count = 0;
  for (const tinygltf::Material& m : model.materials) {
    count += m.pbrMetallicRoughness.baseColorTexture.index >= 0 ||
             m.pbrMetallicRoughness.metallicRoughnessTexture.index >= 0 || m.emissiveTexture.index >= 0 ||
             m.normalTexture.index >= 0 || m.occlusionTexture.index >= 0;
  }
  return count;
}

// Meshes with morph targets whose weights (the mesh's defaults or a node's) are not
// all zero: the base shape is what is rendered, which differs from such a mesh.
std::size_t morphed_meshes(const tinygltf::Model& model) {
  auto nonzero = [](const std::vector<double>& w) {
    return std::any_of(w.begin(), w.end(), [](double x) { return x != 0.0; });
  };
  std::vector<bool> weighted(model.meshes.size(), false);
  for (std::size_t i = 0; i < model.meshes.size(); ++i) weighted[i] = nonzero(model.meshes[i].weights);
  for (const tinygltf::Node& node : model.nodes) {
    const auto mesh = static_cast<std::size_t>(node.mesh);
    if (node.mesh >= 0 && mesh < weighted.size() && nonzero(node.weights)) weighted[mesh] = true;
  }
  std::size_t count = 0;
  for (std::size_t i = 0; i < model.meshes.size(); ++i) {
    const auto& prims = model.meshes[i].primitives;
    const bool targets =
        std::any_of(prims.begin(), prims.end(), [](const tinygltf::Primitive& p) { return !p.targets.empty(); });
    count += weighted[i] && targets;
  }
  return count;
}

// What the file uses that the scene will not show, for one warning: extensions other
// than the two applied (mesh quantization, emissive strength), such as transmission or
// GPU instancing (whose instances would be missing), and weighted morph targets.
// Empty when there is nothing.
std::string unapplied_features(const tinygltf::Model& model) {
  std::string out;
  for (const std::string& name : model.extensionsUsed) {
    if (name == "KHR_mesh_quantization" || name == "KHR_materials_emissive_strength") continue;
    out += (out.empty() ? "extensions " : ", ") + name;
  }
  if (const std::size_t morphs = morphed_meshes(model); morphs > 0) {
    out += (out.empty() ? "" : "; ") + std::string("the morph targets of ") + std::to_string(morphs) +
           " meshes (their base shapes are rendered)";
  }
  return out;
}

std::string percent_decode(const std::string& uri) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && hex(uri[i + 1]) >= 0 && hex(uri[i + 2]) >= 0) {
      out += static_cast<char>(hex(uri[i + 1]) * 16 + hex(uri[i + 2]));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

struct ImageFiles {
  std::size_t referenced = 0;  // images that name a file (not a data URI or buffer view)
  std::size_t missing = 0;
};

ImageFiles count_image_files(const tinygltf::Model& model, const fs::path& base_dir) {
  ImageFiles files;
  for (const tinygltf::Image& image : model.images) {
    if (image.uri.empty() || image.uri.rfind("data:", 0) == 0) continue;
    ++files.referenced;
    std::error_code ec;
    if (!fs::exists(base_dir / percent_decode(image.uri), ec)) ++files.missing;
  }
  return files;
}

int component_size(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    case TINYGLTF_COMPONENT_TYPE_DOUBLE: return 8;
    default: return 0;
  }
}

int component_count(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT2: return 4;
    case TINYGLTF_TYPE_MAT3: return 9;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

// An accessor whose every element has been checked to lie inside its buffer.
struct AccessorView {
  const unsigned char* data = nullptr;
  std::size_t stride = 0;
  std::size_t count = 0;
  int component_type = 0;
  int component_bytes = 0;
  int components = 0;
  bool normalized = false;

  const unsigned char* component(std::size_t element, int k) const {
    return data + element * stride + std::size_t(k) * std::size_t(component_bytes);
  }
};

class GltfLoader {
 public:
  GltfLoader(const fs::path& path, const tinygltf::Model& model, const LoadOptions& options)
      : path_(path), model_(model), options_(options) {}

  Scene load() {
    for (const tinygltf::Material& m : model_.materials) scene_.materials.push_back(convert(m));
    traverse_nodes();
    report_skipped();
    return std::move(scene_);
  }

 private:
  [[noreturn]] void fail_here(const std::string& problem) const { fail(path_, problem); }

  static Material convert(const tinygltf::Material& m) {
    Material out;
    const auto& pbr = m.pbrMetallicRoughness;
    if (pbr.baseColorFactor.size() >= 3) {
      out.base_color = glm::vec3(static_cast<float>(pbr.baseColorFactor[0]),
                                 static_cast<float>(pbr.baseColorFactor[1]),
                                 static_cast<float>(pbr.baseColorFactor[2]));
    } else {
      out.base_color = glm::vec3(1.0f);  // the glTF default factor
    }
    out.metallic = static_cast<float>(pbr.metallicFactor);
    out.roughness = static_cast<float>(pbr.roughnessFactor);
    double strength = 1.0;
    const auto ext = m.extensions.find("KHR_materials_emissive_strength");
    if (ext != m.extensions.end() && ext->second.IsObject() &&
        ext->second.Has("emissiveStrength") && ext->second.Get("emissiveStrength").IsNumber()) {
      strength = ext->second.Get("emissiveStrength").GetNumberAsDouble();
    }
    if (m.emissiveFactor.size() >= 3) {
      out.emission = glm::vec3(static_cast<float>(m.emissiveFactor[0] * strength),
                               static_cast<float>(m.emissiveFactor[1] * strength),
                               static_cast<float>(m.emissiveFactor[2] * strength));
    }
    return out;
  }

  glm::dmat4 local_transform(const tinygltf::Node& node, int index) const {
    const std::string where = "node " + std::to_string(index) + ": ";
    if (!node.matrix.empty()) {
      if (node.matrix.size() != 16) fail_here(where + "matrix must have 16 numbers");
      glm::dmat4 m;
      for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) m[c][r] = node.matrix[std::size_t(c * 4 + r)];  // column-major
      }
      return m;
    }
    glm::dvec3 t(0.0), s(1.0);
    glm::dvec4 q(0.0, 0.0, 0.0, 1.0);  // x, y, z, w
    if (!node.translation.empty()) {
      if (node.translation.size() != 3) fail_here(where + "translation must have 3 numbers");
      t = glm::dvec3(node.translation[0], node.translation[1], node.translation[2]);
    }
    if (!node.rotation.empty()) {
      if (node.rotation.size() != 4) fail_here(where + "rotation must have 4 numbers");
      q = glm::dvec4(node.rotation[0], node.rotation[1], node.rotation[2], node.rotation[3]);
      const double len = glm::length(q);
      q = len > 0.0 ? q / len : glm::dvec4(0.0, 0.0, 0.0, 1.0);
    }
    if (!node.scale.empty()) {
      if (node.scale.size() != 3) fail_here(where + "scale must have 3 numbers");
      s = glm::dvec3(node.scale[0], node.scale[1], node.scale[2]);
    }
    // T * R * S, with R from the unit quaternion.
    const double x = q.x, y = q.y, z = q.z, w = q.w;
    glm::dmat4 m(1.0);
    m[0] = glm::dvec4(1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y), 0) * s.x;
    m[1] = glm::dvec4(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x), 0) * s.y;
    m[2] = glm::dvec4(2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y), 0) * s.z;
    m[3] = glm::dvec4(t, 1.0);
    return m;
  }

  std::vector<int> root_nodes() const {
    const int node_count = static_cast<int>(model_.nodes.size());
    auto checked = [&](const std::vector<int>& nodes) {
      for (int n : nodes) {
        if (n < 0 || n >= node_count) {
          fail_here("scene node index " + std::to_string(n) + " out of range");
        }
      }
      return nodes;
    };
    if (model_.defaultScene >= 0) {
      if (static_cast<std::size_t>(model_.defaultScene) >= model_.scenes.size()) {
        fail_here("default scene index out of range");
      }
      return checked(model_.scenes[std::size_t(model_.defaultScene)].nodes);
    }
    if (!model_.scenes.empty()) return checked(model_.scenes[0].nodes);
    // No scene: every node that is nobody's child is a root.
    std::vector<char> is_child(model_.nodes.size(), 0);
    for (const tinygltf::Node& node : model_.nodes) {
      for (int c : node.children) {
        if (c >= 0 && c < node_count) is_child[std::size_t(c)] = 1;
      }
    }
    std::vector<int> roots;
    for (int n = 0; n < node_count; ++n) {
      if (!is_child[std::size_t(n)]) roots.push_back(n);
    }
    return roots;
  }

  // Depth-first, children in order (the load order of triangles), with an explicit
  // stack so a deep hierarchy cannot overflow the call stack.
  void traverse_nodes() {
    struct Pending {
      int node;
      glm::dmat4 parent;
    };
    const std::vector<int> roots = root_nodes();
    std::vector<Pending> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) {
      stack.push_back({*it, glm::dmat4(1.0)});
    }
    std::vector<char> visited(model_.nodes.size(), 0);
    while (!stack.empty()) {
      const Pending p = stack.back();
      stack.pop_back();
      if (visited[std::size_t(p.node)]) {
        fail_here("node " + std::to_string(p.node) +
                  " is reached more than once (glTF nodes must form a tree)");
      }
      visited[std::size_t(p.node)] = 1;
      const tinygltf::Node& node = model_.nodes[std::size_t(p.node)];
      const glm::dmat4 world = p.parent * local_transform(node, p.node);
      if (node.mesh >= 0) {
        if (static_cast<std::size_t>(node.mesh) >= model_.meshes.size()) {
          fail_here("node " + std::to_string(p.node) + ": mesh index out of range");
        }
        add_mesh(node.mesh, world);
      }
      if (node.camera >= 0) add_camera(p.node, node.camera, world);
      for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) {
        if (*it < 0 || static_cast<std::size_t>(*it) >= model_.nodes.size()) {
          fail_here("node " + std::to_string(p.node) + ": child index out of range");
        }
        stack.push_back({*it, world});
      }
    }
  }

  // The first perspective camera met in traversal order; camera looks down -Z, up +Y.
  void add_camera(int node_index, int camera_index, const glm::dmat4& world) {
    if (static_cast<std::size_t>(camera_index) >= model_.cameras.size()) {
      fail_here("node " + std::to_string(node_index) + ": camera index out of range");
    }
    if (scene_.camera) return;
    const tinygltf::Camera& cam = model_.cameras[std::size_t(camera_index)];
    if (cam.type != "perspective") {
      ++skipped_cameras_;
      return;
    }
    const glm::dvec3 position(world * glm::dvec4(0, 0, 0, 1));
    const glm::dvec3 forward(world * glm::dvec4(0, 0, -1, 0));
    const glm::dvec3 up(world * glm::dvec4(0, 1, 0, 0));
    const double yfov = cam.perspective.yfov;
    const bool usable = yfov > 0.0 && yfov < 3.14159 && glm::length(forward) > 0.0 &&
                        glm::length(up) > 0.0 && std::isfinite(glm::length(position)) &&
                        std::isfinite(glm::length(forward)) && std::isfinite(glm::length(up));
    if (!usable) {
      ++skipped_cameras_;
      return;
    }
    Camera c;
    c.position = glm::vec3(position);
    c.target = glm::vec3(position + glm::normalize(forward));
    c.up = glm::vec3(glm::normalize(up));
    c.yfov = static_cast<float>(yfov);
    scene_.camera = c;
  }

  AccessorView view(int accessor_index, const std::string& what) const {
    if (accessor_index < 0 || static_cast<std::size_t>(accessor_index) >= model_.accessors.size()) {
      fail_here(what + " accessor index " + std::to_string(accessor_index) + " out of range");
    }
    const tinygltf::Accessor& a = model_.accessors[std::size_t(accessor_index)];
    const std::string name = "accessor " + std::to_string(accessor_index);
    if (a.sparse.isSparse) fail_here(name + ": sparse accessors are not supported");
    AccessorView v;
    v.component_type = a.componentType;
    v.component_bytes = component_size(a.componentType);
    v.components = component_count(a.type);
    v.normalized = a.normalized;
    v.count = a.count;
    if (v.component_bytes == 0 || v.components == 0) fail_here(name + ": invalid type");
    if (a.bufferView < 0 || static_cast<std::size_t>(a.bufferView) >= model_.bufferViews.size()) {
      fail_here(name + ": buffer view index out of range");
    }
    const tinygltf::BufferView& bv = model_.bufferViews[std::size_t(a.bufferView)];
    const std::string bv_name = "buffer view " + std::to_string(a.bufferView);
    if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= model_.buffers.size()) {
      fail_here(bv_name + ": buffer index out of range");
    }
    const std::vector<unsigned char>& buffer = model_.buffers[std::size_t(bv.buffer)].data;
    if (bv.byteOffset > buffer.size() || bv.byteLength > buffer.size() - bv.byteOffset) {
      fail_here(bv_name + " out of range of buffer " + std::to_string(bv.buffer));
    }
    const std::size_t element = std::size_t(v.components) * std::size_t(v.component_bytes);
    v.stride = bv.byteStride > 0 ? bv.byteStride : element;
    if (v.count == 0) return v;
    // The last element must end inside the view; written so nothing can overflow.
    const std::size_t available = bv.byteLength;
    if (a.byteOffset > available || element > available - a.byteOffset ||
        (v.count - 1) > (available - a.byteOffset - element) / v.stride) {
      fail_here(name + " out of range of " + bv_name);
    }
    v.data = buffer.data() + bv.byteOffset + a.byteOffset;
    return v;
  }

  // A position component: float, or integer (KHR_mesh_quantization), normalized or not.
  static float read_position_component(const AccessorView& v, const unsigned char* p) {
    switch (v.component_type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float f;
        std::memcpy(&f, p, sizeof f);
        return f;
      }
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        std::int8_t i;
        std::memcpy(&i, p, sizeof i);
        return v.normalized ? std::max(float(i) / 127.0f, -1.0f) : float(i);
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
        std::uint8_t i;
        std::memcpy(&i, p, sizeof i);
        return v.normalized ? float(i) / 255.0f : float(i);
      }
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        std::int16_t i;
        std::memcpy(&i, p, sizeof i);
        return v.normalized ? std::max(float(i) / 32767.0f, -1.0f) : float(i);
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        std::uint16_t i;
        std::memcpy(&i, p, sizeof i);
        return v.normalized ? float(i) / 65535.0f : float(i);
      }
      default: return 0.0f;  // rejected before reading
    }
  }

  static std::uint32_t read_index(const AccessorView& v, std::size_t element) {
    const unsigned char* p = v.component(element, 0);
    switch (v.component_type) {
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return *p;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        std::uint16_t i;
        std::memcpy(&i, p, sizeof i);
        return i;
      }
      default: {
        std::uint32_t i;
        std::memcpy(&i, p, sizeof i);
        return i;
      }
    }
  }

  void add_mesh(int mesh_index, const glm::dmat4& world) {
    const tinygltf::Mesh& mesh = model_.meshes[std::size_t(mesh_index)];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      add_primitive(mesh.primitives[p],
                    "mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(p),
                    world);
    }
  }

  void add_primitive(const tinygltf::Primitive& prim, const std::string& where,
                     const glm::dmat4& world) {
    const int mode = prim.mode < 0 ? kModeTriangles : prim.mode;
    if (mode != kModeTriangles && mode != kModeTriangleStrip && mode != kModeTriangleFan) {
      ++skipped_non_triangle_;
      return;
    }
    const auto position_attr = prim.attributes.find("POSITION");
    if (position_attr == prim.attributes.end()) {
      ++skipped_no_position_;
      return;
    }
    const AccessorView pos = view(position_attr->second, where + ": POSITION");
    if (pos.components != 3) fail_here(where + ": POSITION must be VEC3");
    if (pos.component_type != TINYGLTF_COMPONENT_TYPE_FLOAT &&
        pos.component_type != TINYGLTF_COMPONENT_TYPE_BYTE &&
        pos.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        pos.component_type != TINYGLTF_COMPONENT_TYPE_SHORT &&
        pos.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      fail_here(where + ": unsupported POSITION component type");
    }

    std::uint32_t material;
    if (prim.material < 0) {
      material = default_material_.id(scene_);
    } else if (static_cast<std::size_t>(prim.material) < model_.materials.size()) {
      material = static_cast<std::uint32_t>(prim.material);
    } else {
      fail_here(where + ": material index out of range");
    }

    // Vertex indices of the primitive, in order (generated when it is not indexed).
    std::vector<std::uint32_t> indices;
    if (prim.indices >= 0) {
      const AccessorView idx = view(prim.indices, where + ": indices");
      if (idx.components != 1 || (idx.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
                                  idx.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
                                  idx.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)) {
        fail_here(where + ": indices must be unsigned byte, short or int scalars");
      }
      indices.resize(idx.count);
      for (std::size_t i = 0; i < idx.count; ++i) {
        indices[i] = read_index(idx, i);
        if (indices[i] >= pos.count) {
          fail_here(where + ": index " + std::to_string(indices[i]) + " out of range (" +
                    std::to_string(pos.count) + " vertices)");
        }
      }
    } else {
      if (pos.count > std::numeric_limits<std::uint32_t>::max()) {
        fail_here(where + ": too many vertices");
      }
      indices.resize(pos.count);
      for (std::size_t i = 0; i < pos.count; ++i) indices[i] = static_cast<std::uint32_t>(i);
    }

    const std::size_t base = scene_.positions.size();
    if (pos.count > std::numeric_limits<std::uint32_t>::max() - base) {
      fail_here("too many vertices");
    }
    scene_.positions.reserve(base + pos.count);
    for (std::size_t i = 0; i < pos.count; ++i) {
      glm::dvec4 p(0.0, 0.0, 0.0, 1.0);
      for (int k = 0; k < 3; ++k) p[k] = read_position_component(pos, pos.component(i, k));
      scene_.positions.push_back(glm::vec3(world * p));
    }

    const auto b = static_cast<std::uint32_t>(base);
    auto emit = [&](std::uint32_t i0, std::uint32_t i1, std::uint32_t i2) {
      scene_.triangles.push_back(glm::uvec3(b + i0, b + i1, b + i2));
      scene_.material_ids.push_back(material);
    };
    const std::size_t n = indices.size();
    if (mode == kModeTriangles) {
      for (std::size_t i = 0; i + 2 < n; i += 3) emit(indices[i], indices[i + 1], indices[i + 2]);
    } else if (mode == kModeTriangleStrip) {
      // glTF: triangle i is (v_i, v_{i+1+i%2}, v_{i+2-i%2}), which keeps the winding.
      for (std::size_t i = 0; i + 2 < n; ++i) {
        const std::size_t odd = i % 2;
        emit(indices[i], indices[i + 1 + odd], indices[i + 2 - odd]);
      }
    } else {
      // glTF: triangle i is (v_{i+1}, v_{i+2}, v_0).
      for (std::size_t i = 0; i + 2 < n; ++i) emit(indices[i + 1], indices[i + 2], indices[0]);
    }
  }

  void report_skipped() const {
    if (skipped_non_triangle_ > 0) {
      warn(options_, path_,
           "skipped " + std::to_string(skipped_non_triangle_) +
               " primitives that are not triangles (points or lines)");
    }
    if (skipped_no_position_ > 0) {
      warn(options_, path_,
           "skipped " + std::to_string(skipped_no_position_) + " primitives without POSITION");
    }
    if (skipped_cameras_ > 0) {
      warn(options_, path_,
           "ignored " + std::to_string(skipped_cameras_) +
               " cameras that are not usable perspective cameras");
    }
  }

  const fs::path& path_;
  const tinygltf::Model& model_;
  const LoadOptions& options_;
  Scene scene_;
  DefaultMaterial default_material_;
  std::size_t skipped_non_triangle_ = 0;
  std::size_t skipped_no_position_ = 0;
  std::size_t skipped_cameras_ = 0;
};

}  // namespace

Scene load_gltf(const fs::path& path, bool binary, const LoadOptions& options) {
  const std::vector<unsigned char> bytes = read_whole_file(path);
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) fail(path, "file too large");
  check_json(path, binary ? glb_json_chunk(path, bytes)
                          : std::string(bytes.begin(), bytes.end()));

  fs::path base_dir = path.parent_path();
  if (base_dir.empty()) base_dir = ".";

  tinygltf::TinyGLTF gltf;
  gltf.SetImageLoader(&accept_image_without_decoding, nullptr);
  tinygltf::Model model;
  std::string error;
  std::string tinygltf_warnings;  // ours are more specific; image ones are counted below
  bool ok = false;
  try {
    const auto size = static_cast<unsigned int>(bytes.size());
    if (binary) {
      ok = gltf.LoadBinaryFromMemory(&model, &error, &tinygltf_warnings, bytes.data(), size,
                                     base_dir.string());
    } else {
      ok = gltf.LoadASCIIFromString(&model, &error, &tinygltf_warnings,
                                    reinterpret_cast<const char*>(bytes.data()), size,
                                    base_dir.string());
    }
  } catch (const std::exception& e) {
    fail(path, std::string("malformed glTF: ") + e.what());
  }
  if (!ok) {
    fail(path, "malformed glTF: " + (error.empty() ? std::string("tinygltf failed") : error));
  }

  const ImageFiles images = count_image_files(model, base_dir);
  if (images.missing > 0) {
    warn(options, path,
         std::to_string(images.missing) + " of " + std::to_string(images.referenced) +
             " texture image files missing (ignored: textures are not used yet)");
  } else if (const std::size_t textured = textured_materials(model); textured > 0) {
    // Present textures are not applied either: say so, since the image will differ.
    warn(options, path,
         std::to_string(textured) + " of " + std::to_string(model.materials.size()) +
             " materials use textures, which are not applied yet (their factors are)");
  }
  if (const std::string what = unapplied_features(model); !what.empty()) warn(options, path, "not applied: " + what);
  return GltfLoader(path, model, options).load();
}

}  // namespace subcull::scene_detail
