// wf_miss.comp: paths whose ray escaped: the environment's radiance times the path
// throughput (found by BSDF sampling only: no MIS weight).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#include "wavefront.glsl"

void main() {
  const uint index = item_index();
  if (index >= control().v[queue_record(pc.p.bounce, SC_WF_QUEUE_MISS)].count) return;
  const uint path = UintRef(SCENE.miss_queue).v[index];
  Vec4Ref radiance = Vec4Ref(SCENE.radiance);
  const vec3 beta = Vec4Ref(SCENE.throughput).v[path].xyz;
  precise vec3 sum = radiance.v[path].xyz + beta * SCENE.environment;  // as render_cpu() rounds it
  radiance.v[path] = vec4(sum, 0.0);
}
