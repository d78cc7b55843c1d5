// ray_files.h: the binary ray and hit files of `subcull trace`.
//
// A ray file is a sequence of gpu::Ray records (8 little-endian float32: origin xyz,
// tmin, direction xyz, tmax); a hit file a sequence of gpu::Hit records (float32 t,
// +inf on a miss; uint32 triangle index in the scene's load order, 0xFFFFFFFF on a
// miss; float32 u, v). No header.
#pragma once
#include <filesystem>
#include <span>
#include <vector>

#include "subcull_layout.h"

namespace subcull {

// Throws InputError naming the file when it is missing, not a whole number of
// records, or holds a ray with a non-finite origin/direction, a zero direction or
// tmin > tmax. Subnormal values read as zeros of their sign, as the GPU sees them, so
// that `trace` and `trace --gpu` trace the same rays.
std::vector<gpu::Ray> read_rays(const std::filesystem::path& path);
void write_rays(const std::filesystem::path& path, std::span<const gpu::Ray> rays);
std::vector<gpu::Hit> read_hits(const std::filesystem::path& path);
void write_hits(const std::filesystem::path& path, std::span<const gpu::Hit> hits);

}  // namespace subcull
