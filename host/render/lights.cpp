#include "render/lights.h"

#include <algorithm>
#include <cmath>

namespace subcull {

std::uint32_t LightTable::select(float u) const {
  std::uint32_t lo = 0, hi = static_cast<std::uint32_t>(lights.size()) - 1u;
  while (lo < hi) {
    const std::uint32_t mid = (lo + hi) / 2u;
    if (lights[mid].cdf > u) hi = mid;
    else lo = mid + 1u;
  }
  return lo;
}

LightTable build_light_table(const Scene& scene) {
  LightTable t;
  t.triangle_light.assign(scene.triangle_count(), gpu::SC_NO_LIGHT);
  std::vector<double> weights;
  for (std::size_t i = 0; i < scene.triangle_count(); ++i) {
    const Material& m = scene.materials[scene.material_ids[i]];
    const glm::vec3 e = m.emission;
    const double luminance = 0.2126 * e.x + 0.7152 * e.y + 0.0722 * e.z;
    if (!(std::max({e.x, e.y, e.z}) > 0.0f) || !(luminance > 0.0)) continue;
    const glm::uvec3 tri = scene.triangles[i];
    const glm::dvec3 p0 = scene.positions[tri.x], p1 = scene.positions[tri.y], p2 = scene.positions[tri.z];
    const double area = 0.5 * glm::length(glm::cross(p1 - p0, p2 - p0));
    if (!(area > 0.0) || !std::isfinite(area)) continue;
    gpu::EmissiveTriangle l{};
    l.v0 = scene.positions[tri.x];
    l.v1 = scene.positions[tri.y];
    l.v2 = scene.positions[tri.z];
    l.area = static_cast<float>(area);
    l.emission = e;
    l.prim = static_cast<std::uint32_t>(i);
    if (!(l.area > 0.0f)) continue;  // underflows in float
    t.triangle_light[i] = static_cast<std::uint32_t>(t.lights.size());
    t.lights.push_back(l);
    weights.push_back(area * luminance);
  }
  double total = 0.0;
  for (double w : weights) total += w;
  double running = 0.0;
  float previous = 0.0f;
  for (std::size_t i = 0; i < t.lights.size(); ++i) {
    running += weights[i];
    const float cdf = i + 1 == t.lights.size() ? 1.0f : std::min(1.0f, static_cast<float>(running / total));
    t.lights[i].cdf = cdf;
    t.lights[i].select_pdf = cdf - previous;
    previous = cdf;
  }
  return t;
}

std::vector<gpu::GpuMaterial> shading_materials(const Scene& scene) {
  std::vector<gpu::GpuMaterial> out;
  for (const Material& m : scene.materials) out.push_back({m.base_color, m.metallic, m.emission, m.roughness});
  if (out.empty()) out.push_back({glm::vec3(0.8f), 0.0f, glm::vec3(0.0f), 1.0f});
  return out;
}

}  // namespace subcull
