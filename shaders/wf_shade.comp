// wf_shade.comp: paths whose ray hit a triangle: shade_hit() of path_shading.h (the
// same function the CPU renderer runs): emission (MIS-weighted against next-event
// estimation), a shadow ray toward a light chosen from the light CDF (pushed to the
// bounce's shadow queue), and the BSDF-sampled next ray with Russian roulette (pushed
// to the next bounce's ray queue).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#include "wavefront.glsl"

// The first light whose cdf exceeds u (the last when rounding leaves none), as
// select_light() of host/render/lights.cpp.
uint select_light(LightRef lights, uint count, float u) {
  uint lo = 0u, hi = count - 1u;
  while (lo < hi) {
    const uint mid = (lo + hi) / 2u;
    if (lights.v[mid].cdf > u) hi = mid;
    else lo = mid + 1u;
  }
  return lo;
}

void main() {
  const uint bounce = pc.p.bounce;
  const uint index = item_index();
  if (index >= control().v[queue_record(bounce, SC_WF_QUEUE_HIT)].count) return;
  const uint path = UintRef(SCENE.hit_queue).v[index];
  const Hit hit = HitRef(SCENE.hits).v[path];
  const Ray ray = RayRef(SCENE.rays).v[path];
  const vec4 throughput = Vec4Ref(SCENE.throughput).v[path];
  const uvec2 shading = Uvec2Ref(SCENE.prim_shading).v[hit.prim];  // (BVH triangle, light)
  const Triangle tri = TriangleRef(SCENE.triangles).v[shading.x];
  const GpuMaterial material = MaterialRef(SCENE.materials).v[tri.material];
  LightRef lights = LightRef(SCENE.lights);
  const uint key = path_key_of(path);

  EmissiveTriangle hit_light, nee_light;
  const bool has_hit_light = shading.y != SC_NO_LIGHT;
  if (has_hit_light) hit_light = lights.v[shading.y];
  const uint light_count = SCENE.light_count;
  const bool has_nee_light = light_count > 0u && bounce < pc.p.max_depth;
  if (has_nee_light) nee_light = lights.v[select_light(lights, light_count, path_random(key, bounce, SC_DIM_LIGHT_SELECT))];

  const ShadeResult r = shade_hit(material, tri.v0, tri.v1, tri.v2, hit, ray.dir, throughput, has_hit_light, hit_light,
                                  has_nee_light, nee_light, key, bounce, pc.p.max_depth);
  Vec4Ref radiance = Vec4Ref(SCENE.radiance);
  radiance.v[path] = vec4(radiance.v[path].xyz + r.emitted, 0.0);
  if (r.shadow) {
    Ray shadow;
    shadow.origin = r.shadow_origin;
    shadow.tmin = 0.0;
    shadow.dir = r.shadow_dir;
    shadow.tmax = 1.0;
    RayRef(SCENE.shadow_rays).v[path] = shadow;
    Vec4Ref(SCENE.shadow_weight).v[path] = vec4(r.shadow_weight, 0.0);
    queue_push(UintRef(SCENE.shadow_queue), queue_record(bounce, SC_WF_QUEUE_SHADOW), path);
  }
  if (r.extend) {
    Ray next;
    next.origin = r.next_origin;
    next.tmin = 0.0;
    next.dir = r.next_dir;
    next.tmax = uintBitsToFloat(0x7F800000u);
    RayRef(SCENE.rays).v[path] = next;
    Vec4Ref(SCENE.throughput).v[path] = vec4(r.next_throughput, r.next_pdf);
    queue_push(UintRef(SCENE.ray_queue), queue_record(bounce + 1u, SC_WF_QUEUE_RAY), path);
  }
}
