// tfx_loader.cpp: TressFX .tfx strand files (versions 3.0 and 4.0).
//
// Layout (little endian): float32 version, uint32 strand count, uint32 vertices per
// strand. Version 3.0: positions from byte 296 as float32[3] per vertex. Version 4.0: a
// 160-byte header whose uint32 at byte 12 is the byte offset of the positions, stored
// as float32[4] (xyz + w, w unused here). Strands follow each other, root first.
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>

#include "scene/hair.h"
#include "scene/scene_internal.h"

namespace subcull {
namespace {

static_assert(std::endian::native == std::endian::little, "the .tfx reader assumes little endian");

constexpr std::size_t kV3PositionOffset = 296;
constexpr std::size_t kV4HeaderSize = 160;

std::uint32_t read_u32(const std::vector<char>& bytes, std::size_t offset) {
  std::uint32_t v;
  std::memcpy(&v, bytes.data() + offset, sizeof v);
  return v;
}

float read_f32(const std::vector<char>& bytes, std::size_t offset) {
  float v;
  std::memcpy(&v, bytes.data() + offset, sizeof v);
  return v;
}

std::vector<char> read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) scene_detail::fail(path, "cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) scene_detail::fail(path, "cannot read");
  std::vector<char> bytes(static_cast<std::size_t>(size));
  in.seekg(0);
  if (!bytes.empty() && !in.read(bytes.data(), size)) scene_detail::fail(path, "cannot read");
  return bytes;
}

}  // namespace

Strands load_tfx(const std::filesystem::path& path) {
  using scene_detail::fail;
  const std::vector<char> bytes = read_file(path);
  if (bytes.size() < 12) {
    fail(path, "truncated .tfx header (" + std::to_string(bytes.size()) + " bytes)");
  }
  const float version = read_f32(bytes, 0);
  const std::uint32_t strands = read_u32(bytes, 4);
  const std::uint32_t vertices = read_u32(bytes, 8);

  std::size_t offset = 0;
  std::size_t stride = 0;  // bytes per vertex
  if (version == 3.0f) {
    offset = kV3PositionOffset;
    stride = 3 * sizeof(float);
  } else if (version == 4.0f) {
    if (bytes.size() < kV4HeaderSize) {
      fail(path, "truncated .tfx 4.0 header (" + std::to_string(bytes.size()) + " of " +
                     std::to_string(kV4HeaderSize) + " bytes)");
    }
    offset = read_u32(bytes, 12);
    if (offset < kV4HeaderSize) {
      fail(path, "vertex position offset " + std::to_string(offset) + " lies inside the header");
    }
    stride = 4 * sizeof(float);
  } else {
    fail(path, "unknown .tfx version " + std::to_string(version) + " (expected 3.0 or 4.0)");
  }
  if (strands == 0) fail(path, "no strands");
  if (vertices < 2) {
    fail(path, std::to_string(vertices) + " vertices per strand (at least 2 needed)");
  }
  // 64-bit arithmetic: the product of two uint32 counts and a stride of 16 fits.
  const std::uint64_t vertex_count = std::uint64_t(strands) * vertices;
  const std::uint64_t needed = offset + vertex_count * stride;
  if (needed > bytes.size()) {
    fail(path, std::to_string(strands) + " strands x " + std::to_string(vertices) +
                   " vertices need " + std::to_string(needed) + " bytes, the file has " +
                   std::to_string(bytes.size()));
  }

  Strands out;
  out.vertices_per_strand = vertices;
  out.points.resize(static_cast<std::size_t>(vertex_count));
  for (std::size_t v = 0; v < out.points.size(); ++v) {
    const std::size_t at = offset + v * stride;
    const glm::vec3 p(read_f32(bytes, at), read_f32(bytes, at + 4), read_f32(bytes, at + 8));
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      fail(path, "non-finite position at strand " + std::to_string(v / vertices) + ", vertex " +
                     std::to_string(v % vertices));
    }
    out.points[v] = p;
  }
  return out;
}

}  // namespace subcull
