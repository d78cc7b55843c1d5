// lights.h: the emissive triangles of a scene as one table for next-event estimation,
// shared by both renderers (the GPU uploads it as it is).
#pragma once
#include <cstdint>
#include <vector>

#include "scene/scene.h"
#include "wavefront_layout.h"

namespace subcull {

struct LightTable {
  // Emissive triangles in load order, with the CDF of choosing each by area *
  // luminance (EmissiveTriangle.cdf, the last exactly 1) and the probability that
  // select() realizes (select_pdf = cdf[i] - cdf[i - 1], in float).
  std::vector<gpu::EmissiveTriangle> lights;
  // Per scene triangle: its index in `lights`, or gpu::SC_NO_LIGHT.
  std::vector<std::uint32_t> triangle_light;

  bool empty() const { return lights.empty(); }
  // The first light whose cdf exceeds u in [0, 1) (the last when rounding leaves
  // none), as select_light() of shaders/wf_shade.comp.
  std::uint32_t select(float u) const;
};

LightTable build_light_table(const Scene& scene);

// The scene's materials as the integrator reads them (at least one).
std::vector<gpu::GpuMaterial> shading_materials(const Scene& scene);

}  // namespace subcull
