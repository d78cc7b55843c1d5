// trace.comp: closest-hit / any-hit traversal of the wide BVH, one ray per
// invocation, with optional subspace culling. The exact mirror of the C++ reference
// traversal (host/trace/traversal.h): the same slab test, child order, stack
// discipline, triangle test and counters, so hits and counters agree bit for bit.
//
// Build variants (preprocessor, one SPIR-V module each; the host picks by features):
//   SC_FAST 1: double-precision edge fallback (shaderFloat64), 64-bit counter atomics
//              (shaderBufferInt64Atomics), SignedZeroInfNanPreserve for fp32.
//   SC_FAST 0: none of those: float edge fallback, 32-bit (low, high) counter pairs.
// Specialization constants (ids in subcull_layout.h, SC_SPEC_*, declared in
// traverse.glsl): culling mode, R, F, stack size, any hit, tolerance, subgroup
// reduction. The traversal itself is traverse.glsl, shared with the wavefront renderer.
//
// Rays, hits, counters and costs come by device address in the push constants
// (TraceParams); the BVH and its masks are the texel buffers of set 0 (SC_BINDING_*).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

#ifndef SC_FAST
#define SC_FAST 1
#endif
#if SC_FAST
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
#extension GL_EXT_spirv_intrinsics : require
#define SC_HAS_FLOAT64 1
// OpExecutionMode SignedZeroInfNanPreserve (4461) for 32-bit floats; capability
// SignedZeroInfNanPreserve (4466), SPV_KHR_float_controls (core in SPIR-V 1.4).
spirv_execution_mode(capabilities = [4466], 4461, 32);
#else
#define SC_HAS_FLOAT64 0
#endif

#include "shared/subcull_layout.h"

layout(local_size_x = 256, local_size_y = 1, local_size_z = 1) in;  // SC_TRACE_GROUP_SIZE

#include "traverse.glsl"

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer RayBuf { Ray v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) writeonly buffer HitBuf { Hit v[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) writeonly buffer CostBuf { uint v[]; };

layout(push_constant, std430) uniform Push { TraceParams params; } pc;

void main() {
  const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  const uint index = group * SC_TRACE_GROUP_SIZE + gl_LocalInvocationID.x;
  const bool in_range = index < pc.params.ray_count;

  TraversalCounts c = no_traversal();
  // No early return: every invocation reaches the subgroup reduction below.
  if (in_range) {
    const Ray ray = RayBuf(pc.params.rays).v[index];
    const Hit hit = traverse_bvh(ray, pc.params.root, c);
    HitBuf(pc.params.hits).v[index] = hit;
    if ((pc.params.flags & SC_TRACE_WRITE_COST) != 0u)
      CostBuf(pc.params.cost).v[index] = c.box_tests + c.tri_tests;
  }
  add_traversal_counters(CounterBuf(pc.params.counters), pc.params.ray_kind, in_range, c);
}
