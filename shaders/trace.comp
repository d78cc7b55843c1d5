// trace.comp: closest-hit / any-hit traversal of the wide BVH for a batch of rays,
// each workgroup's rays a pool its invocations draw from, with optional subspace
// culling. The exact mirror of the C++ reference traversal (host/trace/traversal.h):
// the same slab test, child order, stack discipline, triangle test and counters, so
// hits and counters agree bit for bit.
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

#define SC_RAY_POOL 1
#include "traverse.glsl"

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer RayBuf { Ray v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) writeonly buffer HitBuf { Hit v[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) writeonly buffer CostBuf { uint v[]; };

layout(push_constant, std430) uniform Push { TraceParams params; } pc;

// The workgroup's rays (SC_TRACE_GROUP_SIZE consecutive ones) are a pool: each
// invocation takes the next untaken ray whenever its current one is done.
shared uint pool_taken;

uint group_first_ray() {
  const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  return group * SC_TRACE_GROUP_SIZE;
}

bool sc_fetch_ray(out uint item, out Ray ray) {
  const uint taken = atomicAdd(pool_taken, 1u);
  item = group_first_ray() + taken;
  if (taken >= SC_TRACE_GROUP_SIZE || item >= pc.params.ray_count) return false;
  ray = RayBuf(pc.params.rays).v[item];
  return true;
}

void sc_finish_ray(uint item, Hit hit, TraversalCounts ray_counts) {
  HitBuf(pc.params.hits).v[item] = hit;
  if ((pc.params.flags & SC_TRACE_WRITE_COST) != 0u)
    CostBuf(pc.params.cost).v[item] = ray_counts.box_tests + ray_counts.tri_tests;
}

void main() {
  if (gl_LocalInvocationIndex == 0u) pool_taken = 0u;
  barrier();
  TraversalCounts c = no_traversal();
  trace_rays(pc.params.root, c);
  // Every invocation reaches the subgroup reduction.
  add_traversal_counters(CounterBuf(pc.params.counters), pc.params.ray_kind, c);
}
