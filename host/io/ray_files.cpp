#include "io/ray_files.h"

#include <cmath>
#include <fstream>
#include <string>

#include "common/error.h"
#include "io/write_file.h"

namespace subcull {

namespace {

template <typename Record>
std::vector<Record> read_records(const std::filesystem::path& path, const char* what) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw InputError(path.string() + ": no such file");
  if (!std::filesystem::is_regular_file(status)) throw InputError(path.string() + ": not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path.string() + ": cannot read: " + ec.message());
  if (size % sizeof(Record) != 0)
    throw InputError(path.string() + ": size " + std::to_string(size) + " is not a multiple of " +
                     std::to_string(sizeof(Record)) + " bytes (one " + what + ")");
  std::vector<Record> records(size / sizeof(Record));
  std::ifstream in(path, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(records.data()), std::streamsize(size)))
    throw InputError(path.string() + ": cannot read");
  return records;
}

template <typename Record>
void write_records(const std::filesystem::path& path, std::span<const Record> records) {
  write_file(path, {reinterpret_cast<const char*>(records.data()), records.size_bytes()});
}

bool finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// Subnormal -> zero of the same sign, as GPUs (lavapipe too) flush them in arithmetic.
float flush_subnormal(float x) { return std::fpclassify(x) == FP_SUBNORMAL ? std::copysign(0.0f, x) : x; }
glm::vec3 flush_subnormal(const glm::vec3& v) {
  return {flush_subnormal(v.x), flush_subnormal(v.y), flush_subnormal(v.z)};
}

}  // namespace

std::vector<gpu::Ray> read_rays(const std::filesystem::path& path) {
  auto rays = read_records<gpu::Ray>(path, "ray = 8 float32");
  for (std::size_t i = 0; i < rays.size(); ++i) {
    gpu::Ray& r = rays[i];
    // The CPU and the GPU must trace the same ray: a direction of subnormal components
    // alone would be a ray to the CPU and a zero vector to the device.
    r.origin = flush_subnormal(r.origin);
    r.dir = flush_subnormal(r.dir);
    r.tmin = flush_subnormal(r.tmin);
    r.tmax = flush_subnormal(r.tmax);
    if (!finite(r.origin) || !finite(r.dir) || std::isnan(r.tmin) || std::isnan(r.tmax) ||
        !(r.tmin <= r.tmax) || (r.dir.x == 0.0f && r.dir.y == 0.0f && r.dir.z == 0.0f))
      throw InputError(path.string() + ": ray " + std::to_string(i) +
                       " is invalid (non-finite, zero direction or tmin > tmax)");
  }
  return rays;
}

void write_rays(const std::filesystem::path& path, std::span<const gpu::Ray> rays) {
  write_records(path, rays);
}

std::vector<gpu::Hit> read_hits(const std::filesystem::path& path) {
  return read_records<gpu::Hit>(path, "hit = 16 bytes");
}

void write_hits(const std::filesystem::path& path, std::span<const gpu::Hit> hits) {
  write_records(path, hits);
}

}  // namespace subcull
