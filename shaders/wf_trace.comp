// wf_trace.comp: the extend stage (ANY_HIT false: closest hit of the bounce's ray
// queue; each path then joins the miss or the hit queue) and the connect stage
// (ANY_HIT true: the shadow queue; a clear shadow ray adds its weight to the path's
// radiance). The traversal is traverse.glsl, the same code as trace.comp, with the
// same specialization constants (culling mode, R, F, stack, any hit, tolerance).
// Counters: primary (extend at bounce 0), secondary (extend later), shadow (connect).
//
// Build variants as trace.comp: SC_FAST 1 (doubles, 64-bit atomics, fp32 NaN
// preservation) or 0.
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
spirv_execution_mode(capabilities = [4466], 4461, 32);  // SignedZeroInfNanPreserve, fp32
#else
#define SC_HAS_FLOAT64 0
#endif

#include "shared/subcull_layout.h"
#include "wavefront.glsl"
#include "traverse.glsl"

void main() {
  const uint bounce = pc.p.bounce;
  const uint record = queue_record(bounce, ANY_HIT ? SC_WF_QUEUE_SHADOW : SC_WF_QUEUE_RAY);
  const uint index = item_index();
  const bool in_range = index < control().v[record].count;

  TraversalCounts c = no_traversal();
  // No early return: every invocation reaches the subgroup reduction below.
  if (in_range) {
    const uint path = UintRef(ANY_HIT ? SCENE.shadow_queue : SCENE.ray_queue).v[index];
    const Ray ray = RayRef(ANY_HIT ? SCENE.shadow_rays : SCENE.rays).v[path];
    const Hit hit = traverse_bvh(ray, SCENE.root, c);
    UintRef(SCENE.path_cost).v[path] += c.box_tests + c.tri_tests;
    if (ANY_HIT) {
      if (hit.prim == SC_NO_HIT) {
        Vec4Ref radiance = Vec4Ref(SCENE.radiance);
        radiance.v[path] = vec4(radiance.v[path].xyz + Vec4Ref(SCENE.shadow_weight).v[path].xyz, 0.0);
      }
    } else {
      HitRef(SCENE.hits).v[path] = hit;
      if (hit.prim == SC_NO_HIT) queue_push(UintRef(SCENE.miss_queue), queue_record(bounce, SC_WF_QUEUE_MISS), path);
      else queue_push(UintRef(SCENE.hit_queue), queue_record(bounce, SC_WF_QUEUE_HIT), path);
    }
  }
  const uint kind = ANY_HIT ? SC_RAY_KIND_SHADOW : (bounce == 0u ? SC_RAY_KIND_PRIMARY : SC_RAY_KIND_SECONDARY);
  add_traversal_counters(CounterBuf(SCENE.counters), kind, in_range, c);
}
