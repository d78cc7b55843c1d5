// cpu_render.h: the CPU path tracer over the reference traversal.
//
// The same integrator as the GPU wavefront renderer (render/gpu_render.h): both run
// shade_hit() of shaders/shared/path_shading.h with the same random numbers, so the
// two images agree up to floating-point rounding. It stays as the reference image for
// tests and as the renderer where no Vulkan device exists.
#pragma once
#include <cstdint>

#include "bvh/bvh.h"
#include "cull/culling.h"
#include "render/render_types.h"
#include "scene/scene.h"

namespace subcull {

// `cull`: nullptr (or RayMaskMode::none) traces without culling; else every ray goes
// through RayCuller (never changes a hit, only the counters). progress: see Progress.
RenderResult render_cpu(const Scene& scene, const WideBvh& bvh, const RenderSettings& settings,
                        const Progress& progress = {}, const CullData* cull = nullptr);

}  // namespace subcull
