// slab_bench.comp: how fast this device tests boxes when it does nothing else, for
// tests/gpu/bench/gpu_trace_bench.cpp. Every invocation tests its ray against `boxes`
// consecutive child records of the BVH, from a pseudo-random first one, with the
// traversal's own record fetch and slab test (traverse.glsl): no stack, no sort, no
// triangles, no divergence between lanes. The traversal's box tests per second over
// this kernel's is the share of the device's box-test speed the traversal keeps.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

#define SC_FAST 0
#define SC_HAS_FLOAT64 0

#include "shared/subcull_layout.h"

layout(local_size_x = 256, local_size_y = 1, local_size_z = 1) in;

#include "traverse.glsl"

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer SlabRays { Ray v[]; };
layout(buffer_reference, std430, buffer_reference_align = 8) writeonly buffer SlabOut { uvec2 v[]; };

layout(push_constant, std430) uniform Push {
  uvec2 rays;
  uvec2 out_words;  // per ray: (boxes hit, XOR of the hit boxes' entry distances)
  uint ray_count;
  uint record_count;
  uint boxes;
  uint pad;
} pc;

void main() {
  const uint index = gl_GlobalInvocationID.x;
  if (index >= pc.ray_count) return;
  const Ray ray = SlabRays(pc.rays).v[index];
  const SlabRay slab = make_slab_ray(ray);
  uint record = (index * 2654435761u) % pc.record_count;
  uint hits = 0u, entries = 0u;
  for (uint k = 0u; k < pc.boxes; ++k) {
    vec3 lo, hi;
    uint ref, meta;
    load_child(record, lo, hi, ref, meta);
    float t_entry, t_exit;
    if (intersect_box(slab, lo, hi, ray.tmin, ray.tmax, t_entry, t_exit)) {
      ++hits;
      entries ^= floatBitsToUint(t_entry);
    }
    record = record + 1u == pc.record_count ? 0u : record + 1u;
  }
  SlabOut(pc.out_words).v[index] = uvec2(hits, entries);
}
