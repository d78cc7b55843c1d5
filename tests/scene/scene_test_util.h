// scene_test_util.h: helpers the scene tests share: a small glTF writer (JSON with a
// base64 buffer, a separate .bin, or a .glb), a warning collector and error checks.
#pragma once
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "scene/scene.h"
#include "test_support.h"

namespace subcull::test {

namespace fs = std::filesystem;
using nlohmann::json;

// glTF component types.
constexpr int kByte = 5120;
constexpr int kUnsignedByte = 5121;
constexpr int kShort = 5122;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kFloat = 5126;

inline void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
}

inline void write_file(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

inline std::vector<std::uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
}

inline std::string base64(const std::vector<std::uint8_t>& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t chunk = std::uint32_t(bytes[i]) << 16;
    if (i + 1 < bytes.size()) chunk |= std::uint32_t(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) chunk |= bytes[i + 2];
    out += table[(chunk >> 18) & 63];
    out += table[(chunk >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(chunk >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? table[chunk & 63] : '=';
  }
  return out;
}

// Builds a glTF document with one binary buffer.
class GltfBuilder {
 public:
  json doc = {{"asset", {{"version", "2.0"}}}};
  std::vector<std::uint8_t> bin;

  // Appends raw bytes (4-byte aligned) as a new buffer view; returns its index.
  int add_view(const void* data, std::size_t size, int stride = 0) {
    while (bin.size() % 4 != 0) bin.push_back(0);
    const std::size_t offset = bin.size();
    bin.resize(offset + size);
    std::memcpy(bin.data() + offset, data, size);
    json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", size}};
    if (stride > 0) view["byteStride"] = stride;
    return push("bufferViews", view);
  }

  int add_accessor(int view, int component_type, std::size_t count, const std::string& type,
                   bool normalized = false) {
    json a = {{"bufferView", view},
              {"componentType", component_type},
              {"count", count},
              {"type", type}};
    if (normalized) a["normalized"] = true;
    return push("accessors", a);
  }

  int add_positions(const std::vector<glm::vec3>& positions) {
    const int view = add_view(positions.data(), positions.size() * sizeof(glm::vec3));
    return add_accessor(view, kFloat, positions.size(), "VEC3");
  }

  template <class Index>
  int add_indices(const std::vector<Index>& indices) {
    static_assert(sizeof(Index) == 1 || sizeof(Index) == 2 || sizeof(Index) == 4);
    const int type = sizeof(Index) == 1   ? kUnsignedByte
                     : sizeof(Index) == 2 ? kUnsignedShort
                                          : kUnsignedInt;
    const int view = add_view(indices.data(), indices.size() * sizeof(Index));
    return add_accessor(view, type, indices.size(), "SCALAR");
  }

  static json primitive(int positions, int indices = -1, int mode = 4, int material = -1) {
    json p = {{"attributes", {{"POSITION", positions}}}, {"mode", mode}};
    if (indices >= 0) p["indices"] = indices;
    if (material >= 0) p["material"] = material;
    return p;
  }

  int add_mesh(const std::vector<json>& primitives) {
    return push("meshes", json{{"primitives", primitives}});
  }
  int add_node(const json& node) { return push("nodes", node); }
  int add_material(const json& material) { return push("materials", material); }
  void set_scene(const std::vector<int>& roots) {
    doc["scenes"] = json::array({json{{"nodes", roots}}});
    doc["scene"] = 0;
  }
  // The usual case: one node with one mesh of one triangle primitive.
  void single_mesh_scene(const std::vector<json>& primitives) {
    const int mesh = add_mesh(primitives);
    set_scene({add_node({{"mesh", mesh}})});
  }

  // .gltf with the buffer inline as a data URI.
  fs::path write_gltf(const fs::path& path) const {
    json d = doc;
    if (!bin.empty()) {
      d["buffers"] = json::array(
          {json{{"byteLength", bin.size()},
                {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
    }
    write_file(path, d.dump());
    return path;
  }

  // .gltf beside a separate .bin file of the same stem.
  fs::path write_gltf_with_bin(const fs::path& path) const {
    const fs::path bin_path = fs::path(path).replace_extension(".bin");
    json d = doc;
    d["buffers"] = json::array(
        {json{{"byteLength", bin.size()}, {"uri", bin_path.filename().string()}}});
    write_file(path, d.dump());
    write_file(bin_path, bin);
    return path;
  }

  std::vector<std::uint8_t> glb_bytes() const {
    json d = doc;
    std::vector<std::uint8_t> payload = bin;
    while (payload.size() % 4 != 0) payload.push_back(0);
    d["buffers"] = json::array({json{{"byteLength", bin.size()}}});
    std::string text = d.dump();
    while (text.size() % 4 != 0) text += ' ';
    std::vector<std::uint8_t> out;
    auto u32 = [&out](std::uint32_t v) {
      for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    };
    const auto total = static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + payload.size());
    u32(0x46546C67);  // "glTF"
    u32(2);
    u32(total);
    u32(static_cast<std::uint32_t>(text.size()));
    u32(0x4E4F534A);  // "JSON"
    out.insert(out.end(), text.begin(), text.end());
    u32(static_cast<std::uint32_t>(payload.size()));
    u32(0x004E4942);  // "BIN\0"
    out.insert(out.end(), payload.begin(), payload.end());
    return out;
  }

  fs::path write_glb(const fs::path& path) const {
    write_file(path, glb_bytes());
    return path;
  }

 private:
  int push(const char* key, const json& value) {
    if (!doc.contains(key)) doc[key] = json::array();
    doc[key].push_back(value);
    return static_cast<int>(doc[key].size()) - 1;
  }
};

// Collects warnings instead of printing them.
struct WarningLog {
  std::vector<std::string> lines;
  LoadOptions options() {
    LoadOptions o;
    o.warn = [this](const std::string& line) { lines.push_back(line); };
    return o;
  }
  // How many warnings contain `fragment`.
  std::size_t count(const std::string& fragment) const {
    std::size_t n = 0;
    for (const std::string& l : lines) n += l.find(fragment) != std::string::npos ? 1 : 0;
    return n;
  }
};

// Loads `file` expecting an InputError of one line "FILE: ..." that mentions `fragment`.
inline void expect_input_error(const fs::path& file, const std::string& fragment) {
  WarningLog log;
  try {
    load_scene(file, log.options());
    ADD_FAILURE() << "no InputError for " << file;
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_EQ(message.find('\r'), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos)
        << "expected '" << fragment << "' in: " << message;
  }
}

// The three corner positions of every triangle.
inline std::vector<std::array<glm::vec3, 3>> triangle_corners(const Scene& scene) {
  std::vector<std::array<glm::vec3, 3>> out;
  for (const glm::uvec3& t : scene.triangles) {
    out.push_back({scene.positions[t.x], scene.positions[t.y], scene.positions[t.z]});
  }
  return out;
}

// Each triangle's corners as indices into `vertices` (exact match), -1 when absent.
inline std::vector<std::array<int, 3>> triangle_vertex_ids(const Scene& scene,
                                                           const std::vector<glm::vec3>& vertices) {
  std::vector<std::array<int, 3>> out;
  for (const auto& corners : triangle_corners(scene)) {
    std::array<int, 3> ids{-1, -1, -1};
    for (int k = 0; k < 3; ++k) {
      for (std::size_t v = 0; v < vertices.size(); ++v) {
        if (corners[std::size_t(k)] == vertices[v]) ids[std::size_t(k)] = static_cast<int>(v);
      }
    }
    out.push_back(ids);
  }
  return out;
}

}  // namespace subcull::test
