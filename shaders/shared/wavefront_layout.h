// wavefront_layout.h: the data layout of the wavefront path tracer, shared by the C++
// host (host/render/gpu_render.cpp) and the GLSL kernels (shaders/wf_*.comp).
//
// The renderer keeps a fixed set of path slots (at most 2^20) as structure-of-arrays
// storage buffers. Path slot i of a batch is pixel first_pixel + i at one sample
// index; the stages communicate through queues of path indices, each queue one
// QueueRecord per bounce in the control buffer (an atomic count and the indirect
// dispatch size that follows it). Every buffer address the kernels need is in one
// WavefrontScene record, itself passed by address in the push constants.
//
// Every struct is a multiple of 16 bytes of 4-byte scalars, vec3 + scalar pairs, vec4
// and uvec2 at 8-byte offsets, so std430 and C++ agree byte for byte (asserted below).
#ifndef SUBCULL_WAVEFRONT_LAYOUT_H
#define SUBCULL_WAVEFRONT_LAYOUT_H

#include "subcull_layout.h"

#ifdef __cplusplus
#include <cstddef>
namespace subcull::gpu {
using vec4 = glm::vec4;
#define SC_WF_CONST inline constexpr
#else
#define SC_WF_CONST const
#endif

// Invocations per workgroup of every wavefront kernel.
SC_WF_CONST uint SC_WF_GROUP_SIZE = 256u;
// Queues per bounce, in this order in the control buffer: record (bounce * 4 + queue).
SC_WF_CONST uint SC_WF_QUEUE_RAY = 0u;     // paths with an extension ray to trace (bounce)
SC_WF_CONST uint SC_WF_QUEUE_MISS = 1u;    // paths whose ray escaped (environment)
SC_WF_CONST uint SC_WF_QUEUE_HIT = 2u;     // paths whose ray hit a triangle (shade)
SC_WF_CONST uint SC_WF_QUEUE_SHADOW = 3u;  // paths with a shadow ray to a light (connect)
SC_WF_CONST uint SC_WF_QUEUES = 4u;
SC_WF_CONST uint SC_WF_MAX_DEPTH = 64u;    // so the control records fit one vkCmdUpdateBuffer
SC_WF_CONST uint SC_NO_LIGHT = 0xFFFFFFFFu;

// One queue of one bounce: groups_x..z are a VkDispatchIndirectCommand (groups_x =
// ceil(count / SC_WF_GROUP_SIZE), kept by the pushing invocations), count the items.
struct QueueRecord {
  uint groups_x;
  uint groups_y;
  uint groups_z;
  uint count;
};

struct GpuMaterial {
  vec3 base_color;
  float metallic;
  vec3 emission;
  float roughness;
};

// An emissive triangle of the light table (host/render/lights.h): chosen with
// probability select_pdf (cdf: the running sum, the last = 1), then a point uniformly
// by area. Emits `emission` from both faces.
struct EmissiveTriangle {
  vec3 v0;
  float cdf;
  vec3 v1;
  float select_pdf;
  vec3 v2;
  float area;
  vec3 emission;
  uint prim;  // the scene triangle
};

// Every buffer of the renderer (device addresses as (low, high) words) and the scene
// constants. Written once per render.
struct WavefrontScene {
  // Traversal counters (the BVH and its masks are set 0, SC_BINDING_*).
  uvec2 counters;         // uint64[SC_COUNTER_WORDS], summed over the whole render
  // Scene. Shading reads a hit's vertices and material from the BVH's own triangles
  // (no second copy of them), found through the scene triangle's entry.
  uvec2 triangles;        // Triangle[]: the BVH's, in leaf order (DeviceBvh)
  uvec2 prim_shading;     // uvec2[scene triangles], by Hit.prim: (index into triangles,
                          // light index into lights or SC_NO_LIGHT)
  uvec2 pad0;             // keeps camera_origin 16-byte aligned
  uvec2 materials;        // GpuMaterial[]
  uvec2 lights;           // EmissiveTriangle[light_count]
  // Queues.
  uvec2 control;          // QueueRecord[(max_depth + 1) * SC_WF_QUEUES]
  uvec2 ray_queue;        // uint[paths] path indices, one array per queue kind (each
  uvec2 miss_queue;       // is consumed before the next bounce refills it)
  uvec2 hit_queue;
  uvec2 shadow_queue;
  // Path state, structure of arrays (one entry per path slot).
  uvec2 rays;             // Ray: the extension ray to trace next (unit direction)
  uvec2 hits;             // Hit of that ray
  uvec2 throughput;       // vec4: rgb, w = pdf of the direction sampled (0: camera ray)
  uvec2 radiance;         // vec4: rgb so far
  uvec2 path_cost;        // uint: box + triangle tests of all the path's rays
  uvec2 shadow_rays;      // Ray: to the light point, direction unnormalized, tmax 1
  uvec2 shadow_weight;    // vec4: rgb added to radiance when the shadow ray is clear
  // Per pixel, summed over samples in sample order.
  uvec2 image;            // vec4[pixels]: rgb sums
  uvec2 pixel_cost;       // uint[pixels]: cost sums (saturating)
  // Camera (CameraFrame of render/camera_rays.h; w unused).
  vec4 camera_origin;
  vec4 camera_forward;
  vec4 camera_right;
  vec4 camera_up;
  vec3 environment;       // uniform environment radiance
  uint light_count;
  uint width;
  uint height;
  uint root;              // the BVH root reference
  uint flags;             // reserved, 0
};

// Push constants of every wavefront kernel.
struct WavefrontPush {
  uvec2 scene;          // WavefrontScene
  uint bounce;          // the path vertex the stage works on (0: the camera ray's hit)
  uint path_count;      // paths in this batch (generate, accumulate)
  uint first_pixel;     // path slot i is pixel first_pixel + i
  uint sample_index;    // the sample all paths of this batch take
  uint seed;
  uint max_depth;
};

#ifdef __cplusplus
static_assert(sizeof(QueueRecord) == 16);
static_assert(sizeof(GpuMaterial) == 32);
static_assert(sizeof(EmissiveTriangle) == 64);
static_assert(sizeof(WavefrontPush) == 32);
static_assert(offsetof(WavefrontScene, camera_origin) == 160);
static_assert(offsetof(WavefrontScene, environment) == 224);
static_assert(offsetof(WavefrontScene, light_count) == 236);
static_assert(sizeof(WavefrontScene) == 256);
}  // namespace subcull::gpu
#endif
#undef SC_WF_CONST

#endif  // SUBCULL_WAVEFRONT_LAYOUT_H
