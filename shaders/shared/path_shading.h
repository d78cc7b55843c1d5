// path_shading.h: the integrator of both renderers, written once in the common subset
// of C++ (with glm) and GLSL: random numbers, camera rays, the BSDF, light sampling,
// multiple importance sampling and the work at one path vertex (shade_hit()).
//
// host/render/cpu_render.cpp runs these functions one path at a time; the wavefront
// kernels (shaders/wf_*.comp) run them one stage at a time. Both draw the same random
// numbers and round alike where the device's float operations are IEEE (lavapipe), so
// the two images are the same bit for bit there (render.RenderGpuTest.*GpuAndCpu*,
// DefaultSceneGpuAgreesWithCpu); on other devices, up to their rounding.
//
// The model:
// - Random numbers depend only on (seed, pixel, sample, bounce, dimension)
//   (path_random()), never on the order in which paths are processed.
// - BSDF: (1 - metallic) * Lambert(base_color) + metallic * GGX microfacet conductor
//   (Smith G, Schlick Fresnel with F0 = base_color, alpha = roughness^2), on the side
//   of the geometric normal the ray arrives from (two-sided surfaces, no transmission).
//   Metallic 0 is exactly Lambertian (a furnace keeps its energy).
// - Lights: emissive triangles (two-sided), chosen by area * luminance, then a point
//   uniformly by area: next-event estimation at every vertex below max_depth, combined
//   with BSDF sampling by the power heuristic. The environment is a uniform radiance
//   found by BSDF sampling only.
// - Russian roulette from bounce SC_RR_START on, with probability min(0.95, max
//   throughput). Paths have at most max_depth + 1 segments (max_depth bounces).
//
// Language rules of this file: literals carry the f suffix, no out/inout parameters
// (structs are returned), no arrays, no ternaries between structs, the same function
// names in both (glm mirrors GLSL's). So that both round alike: every float local is
// SC_PRECISE (GLSL's precise: no fused or reassociated operations; a return computes
// into such a local first), and no builtin whose rounding a driver chooses (sin, cos,
// dot, normalize, reflect, pow: cos_sin_turns(), dot3(), normalize3() and reflect3()
// instead).
#ifndef SUBCULL_PATH_SHADING_H
#define SUBCULL_PATH_SHADING_H

#include "wavefront_layout.h"

#ifdef __cplusplus
#include <cmath>
namespace subcull::gpu::shading {
using glm::abs;
using glm::clamp;
using glm::cross;
using glm::floor;
using glm::floatBitsToUint;
using glm::uintBitsToFloat;
using glm::vec2;
using glm::max;
using glm::min;
using glm::sqrt;
#define SC_FN inline
#define SC_PRECISE
#define SC_SH_CONST inline constexpr
#else
#define SC_FN
#define SC_PRECISE precise
#define SC_SH_CONST const
#endif

SC_SH_CONST float SC_PI = 3.14159265358979f;
// Random dimensions per bounce.
SC_SH_CONST uint SC_DIM_PIXEL_X = 0u;  // bounce 0 only: pixel jitter
SC_SH_CONST uint SC_DIM_PIXEL_Y = 1u;
SC_SH_CONST uint SC_DIM_LIGHT_SELECT = 2u;
SC_SH_CONST uint SC_DIM_LIGHT_U = 3u;
SC_SH_CONST uint SC_DIM_LIGHT_V = 4u;
SC_SH_CONST uint SC_DIM_LOBE = 5u;
SC_SH_CONST uint SC_DIM_BSDF_U = 6u;
SC_SH_CONST uint SC_DIM_BSDF_V = 7u;
SC_SH_CONST uint SC_DIM_ROULETTE = 8u;
SC_SH_CONST uint SC_RNG_DIMS = 16u;
SC_SH_CONST uint SC_RR_START = 2u;
// The smallest GGX alpha (roughness 0.1): sharper lobes only add fireflies to NEE.
SC_SH_CONST float SC_MIN_ALPHA = 0.01f;
// Light points seen this close to edge-on are left to BSDF sampling.
SC_SH_CONST float SC_MIN_LIGHT_COSINE = 1e-6f;

// ---- Random numbers ----------------------------------------------------------------
// The PCG hash (Jarzynski and Olano 2020), as render/sampling.h.
SC_FN uint sc_hash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// The key of one path: (seed, pixel, sample).
SC_FN uint path_key(uint seed, uint pixel, uint sample_index) {
  return sc_hash(seed ^ sc_hash(pixel ^ sc_hash(sample_index)));
}

// A uniform float in [0, 1) for (path, bounce, dimension).
SC_FN float path_random(uint key, uint bounce, uint dim) {
  SC_PRECISE float u = float(sc_hash(key ^ sc_hash(bounce * SC_RNG_DIMS + dim)) >> 8u) * (1.0f / 16777216.0f);
  return u;
}

SC_FN float max3(vec3 v) { return max(v.x, max(v.y, v.z)); }

// dot() and normalize() spelled out, so that both languages add the products in one
// order (a driver's dot may sum them in another).
SC_FN float dot3(vec3 a, vec3 b) {
  SC_PRECISE float d = a.x * b.x + a.y * b.y + a.z * b.z;
  return d;
}
// reflect(i, n) of a unit n, spelled out for the same reason.
SC_FN vec3 reflect3(vec3 i, vec3 n) {
  SC_PRECISE vec3 r = i - (2.0f * dot3(n, i)) * n;
  return r;
}
SC_FN vec3 normalize3(vec3 v) {
  SC_PRECISE vec3 n = v * (1.0f / sqrt(dot3(v, v)));
  return n;
}

// ---- Camera --------------------------------------------------------------------------
// The direction through image position (px, py) in pixels, (0, 0) the top-left corner,
// for a CameraFrame (right and up scaled by the field of view).
SC_FN vec3 camera_ray_direction(vec3 forward, vec3 right, vec3 up, float px, float py, uint width, uint height) {
  SC_PRECISE float sx = 2.0f * px / float(width) - 1.0f;
  SC_PRECISE float sy = 1.0f - 2.0f * py / float(height);
  SC_PRECISE vec3 d = forward + sx * right + sy * up;
  return normalize3(d);
}

// ---- Geometry ------------------------------------------------------------------------
// The unit normal of triangle (v0, v1, v2) at any scale: the cross product divided by
// its largest component before it is normalized, so that its squared length neither
// overflows (edges beyond about 1e9) nor underflows to zero (edges below about 1e-10),
// either of which left a zero or NaN normal.
SC_FN vec3 triangle_normal(vec3 v0, vec3 v1, vec3 v2) {
  SC_PRECISE vec3 c = cross(v1 - v0, v2 - v0);
  SC_PRECISE vec3 scaled = c / max3(abs(c));
  return normalize3(scaled);
}

// The magnitude of a triangle's coordinates as a power of two: the largest |coordinate|
// of its vertices with the mantissa cleared. It scales offset_origin()'s absolute
// offset, so scaling a scene by a power of two scales every ray origin by it exactly.
SC_FN float coordinate_scale(vec3 v0, vec3 v1, vec3 v2) {
  SC_PRECISE float m = max3(max(abs(v0), max(abs(v1), abs(v2))));
  return uintBitsToFloat(floatBitsToUint(m) & 0x7F800000u);
}

// One coordinate of offset_origin(): 256 ulps of p along n, or, within 1/32 of `scale`
// of zero, 1/65536 of `scale`. The ulps are added as unsigned bits, which wrap alike in
// C++ and GLSL (a coordinate of -0 would overflow a signed int; its result is not used).
SC_FN float offset_coordinate(float p, float n, float scale) {
  SC_PRECISE float p_i = uintBitsToFloat(floatBitsToUint(p) + uint(int(256.0f * (p < 0.0f ? -n : n))));
  SC_PRECISE float near_zero = scale * (1.0f / 32.0f);
  SC_PRECISE float p_z = p + scale * (1.0f / 65536.0f) * n;
  return abs(p) < near_zero ? p_z : p_i;
}

// A point just off the surface along n (facing the side the ray continues on), robust
// to the point's magnitude (Waechter and Binder 2019): 256 ulps of each coordinate,
// or, for a coordinate within 1/32 of `scale` of zero (where ulps are too fine for the
// hit's error, which follows the triangle's coordinates), 1/65536 of `scale` (the
// paper's constants for scale 1). scale: coordinate_scale() of the hit's triangle.
SC_FN vec3 offset_origin(vec3 p, vec3 n, float scale) {
  return vec3(offset_coordinate(p.x, n.x, scale), offset_coordinate(p.y, n.y, scale),
              offset_coordinate(p.z, n.z, scale));
}

// An orthonormal basis (t, b, n) around a unit normal (Duff et al. 2017).
struct Basis {
  vec3 t;
  vec3 b;
};

SC_FN Basis make_basis(vec3 n) {
  SC_PRECISE float sg = n.z >= 0.0f ? 1.0f : -1.0f;
  SC_PRECISE float a = -1.0f / (sg + n.z);
  SC_PRECISE float c = n.x * n.y * a;
  SC_PRECISE Basis f;
  f.t = vec3(1.0f + sg * n.x * n.x * a, sg * c, -sg * n.x);
  f.b = vec3(c, sg + n.y * n.y * a, -n.y);
  return f;
}

// (cos, sin) of 2 pi u, u in [0, 1), from a floor, additions and multiplications alone,
// so that C++ and GLSL round alike (the drivers' sin and cos are not libm's): the
// nearest quarter turn k, then Taylor polynomials on the rest, |x| <= pi / 4 (their
// truncation below 2e-9; in float, off by at most about 1e-7), turned by k quarters.
SC_FN vec2 cos_sin_turns(float u) {
  SC_PRECISE float y = 4.0f * u;
  SC_PRECISE float k = floor(y + 0.5f);
  SC_PRECISE float x = (y - k) * (0.5f * SC_PI);
  SC_PRECISE float x2 = x * x;
  // Horner's scheme, the highest terms first.
  SC_PRECISE float s_high = -1.0f / 5040.0f + x2 * (1.0f / 362880.0f);
  SC_PRECISE float s = x + x * x2 * (-1.0f / 6.0f + x2 * (1.0f / 120.0f + x2 * s_high));
  SC_PRECISE float c_high = 1.0f / 40320.0f + x2 * (-1.0f / 3628800.0f);
  SC_PRECISE float c = 1.0f + x2 * (-0.5f + x2 * (1.0f / 24.0f + x2 * (-1.0f / 720.0f + x2 * c_high)));
  int q = int(k) & 3;
  return vec2(q == 0 ? c : (q == 1 ? -s : (q == 2 ? -c : s)), q == 0 ? s : (q == 1 ? c : (q == 2 ? -s : -c)));
}

SC_FN vec3 sample_cosine(vec3 n, float u1, float u2) {
  SC_PRECISE float r = sqrt(u1);
  SC_PRECISE vec2 cs = cos_sin_turns(u2);
  SC_PRECISE Basis f = make_basis(n);
  SC_PRECISE vec3 d = (r * cs.x) * f.t + (r * cs.y) * f.b + sqrt(max(0.0f, 1.0f - u1)) * n;
  return normalize3(d);
}

// A point uniformly by area on the triangle.
SC_FN vec3 sample_triangle(vec3 v0, vec3 v1, vec3 v2, float u1, float u2) {
  SC_PRECISE float su = sqrt(u1);
  SC_PRECISE vec3 q = (1.0f - su) * v0 + (su * (1.0f - u2)) * v1 + (su * u2) * v2;
  return q;
}

// ---- BSDF ----------------------------------------------------------------------------
SC_FN float ggx_alpha2(float roughness) {
  SC_PRECISE float a = max(roughness * roughness, SC_MIN_ALPHA);
  SC_PRECISE float a2 = a * a;
  return a2;
}

SC_FN float ggx_d(float noh, float a2) {
  SC_PRECISE float d = noh * noh * (a2 - 1.0f) + 1.0f;
  SC_PRECISE float r = a2 / (SC_PI * d * d);
  return r;
}

SC_FN float smith_g1(float nov, float a2) {
  SC_PRECISE float g = 2.0f * nov / (nov + sqrt(a2 + (1.0f - a2) * nov * nov));
  return g;
}

SC_FN vec3 fresnel_schlick(vec3 f0, float voh) {
  SC_PRECISE float m = clamp(1.0f - voh, 0.0f, 1.0f);
  SC_PRECISE float m2 = m * m;
  SC_PRECISE vec3 f = f0 + (vec3(1.0f) - f0) * (m2 * m2 * m);
  return f;
}

// f(wo, wi) * cos(n, wi) and the pdf (solid angle) of bsdf_sample() choosing wi; both
// 0 below the surface. n faces wo's side.
struct BsdfEval {
  vec3 f_cos;
  float pdf;
};

SC_FN BsdfEval bsdf_evaluate(GpuMaterial m, vec3 n, vec3 wo, vec3 wi) {
  SC_PRECISE BsdfEval e;
  e.f_cos = vec3(0.0f);
  e.pdf = 0.0f;
  SC_PRECISE float nowi = dot3(n, wi);
  SC_PRECISE float nowo = dot3(n, wo);
  if (!(nowi > 0.0f) || !(nowo > 0.0f)) return e;
  if (m.metallic < 1.0f) {
    SC_PRECISE float diffuse = 1.0f - m.metallic;
    e.f_cos = m.base_color * (diffuse * nowi / SC_PI);
    e.pdf = diffuse * nowi / SC_PI;
  }
  if (m.metallic > 0.0f) {
    SC_PRECISE vec3 h = normalize3(wo + wi);
    SC_PRECISE float noh = max(dot3(n, h), 0.0f);
    SC_PRECISE float voh = max(dot3(wo, h), 1e-6f);
    SC_PRECISE float a2 = ggx_alpha2(m.roughness);
    SC_PRECISE float d = ggx_d(noh, a2);
    SC_PRECISE float g = smith_g1(nowo, a2) * smith_g1(nowi, a2);
    e.f_cos = e.f_cos + fresnel_schlick(m.base_color, voh) * (m.metallic * d * g / (4.0f * nowo));
    e.pdf = e.pdf + m.metallic * d * noh / (4.0f * voh);
  }
  return e;
}

// A direction by the lobes' weights (Lambert: cosine; GGX: the distribution of normals),
// weight = f cos / pdf; pdf 0: no direction (the path ends).
struct BsdfSample {
  vec3 wi;
  vec3 weight;
  float pdf;
};

SC_FN BsdfSample bsdf_sample(GpuMaterial m, vec3 n, vec3 wo, float u_lobe, float u1, float u2) {
  SC_PRECISE vec3 wi;
  if (u_lobe < m.metallic) {
    SC_PRECISE float a2 = ggx_alpha2(m.roughness);
    SC_PRECISE float cos2 = (1.0f - u1) / (1.0f + (a2 - 1.0f) * u1);
    SC_PRECISE float cos_h = sqrt(cos2);
    SC_PRECISE float sin_h = sqrt(max(0.0f, 1.0f - cos2));
    SC_PRECISE vec2 cs = cos_sin_turns(u2);
    SC_PRECISE Basis f = make_basis(n);
    SC_PRECISE vec3 h = (sin_h * cs.x) * f.t + (sin_h * cs.y) * f.b + cos_h * n;
    wi = reflect3(-wo, h);
  } else {
    wi = sample_cosine(n, u1, u2);
  }
  SC_PRECISE BsdfEval e = bsdf_evaluate(m, n, wo, wi);
  SC_PRECISE BsdfSample s;
  s.wi = wi;
  s.pdf = e.pdf;
  s.weight = vec3(0.0f);
  if (e.pdf > 0.0f) s.weight = e.f_cos / e.pdf;
  return s;
}

// ---- Lights and MIS ---------------------------------------------------------------------
// The power heuristic weight of a strategy with pdf a against one with pdf b (a > 0),
// written to survive huge pdfs.
SC_FN float power_heuristic(float a, float b) {
  SC_PRECISE float r = b / a;
  SC_PRECISE float w = 1.0f / (1.0f + r * r);
  return w;
}

// Next-event estimation from p toward a point of `light`: the shadow ray (origin,
// unnormalized direction to the offset light point, tmax 1) and the radiance it adds
// when clear (without the path throughput).
struct LightConnection {
  vec3 origin;
  vec3 dir;
  vec3 weight;
  bool valid;
};

SC_FN LightConnection connect_light(GpuMaterial m, vec3 p, vec3 n, float p_scale, vec3 wo, EmissiveTriangle light,
                                    float u1, float u2) {
  SC_PRECISE LightConnection c;
  c.origin = p;
  c.dir = vec3(0.0f);
  c.weight = vec3(0.0f);
  c.valid = false;
  SC_PRECISE vec3 q = sample_triangle(light.v0, light.v1, light.v2, u1, u2);
  SC_PRECISE vec3 nl = triangle_normal(light.v0, light.v1, light.v2);
  SC_PRECISE vec3 d = q - p;
  SC_PRECISE float dist2 = dot3(d, d);
  if (!(dist2 > 0.0f)) return c;
  SC_PRECISE vec3 wi = d / sqrt(dist2);
  SC_PRECISE float cos_l = abs(dot3(nl, wi));
  if (!(cos_l > SC_MIN_LIGHT_COSINE)) return c;
  SC_PRECISE BsdfEval e = bsdf_evaluate(m, n, wo, wi);
  if (!(e.pdf > 0.0f)) return c;
  SC_PRECISE float pdf_light = light.select_pdf / light.area * dist2 / cos_l;
  if (!(pdf_light > 0.0f)) return c;
  c.weight = e.f_cos * light.emission * (power_heuristic(pdf_light, e.pdf) / pdf_light);
  if (!(max3(c.weight) > 0.0f)) return c;
  c.origin = offset_origin(p, n, p_scale);
  SC_PRECISE vec3 target =
      offset_origin(q, dot3(nl, wi) > 0.0f ? -nl : nl, coordinate_scale(light.v0, light.v1, light.v2));
  c.dir = target - c.origin;
  c.valid = true;
  return c;
}

// The MIS weight of emission found by BSDF sampling (pdf prev_pdf, 0 for a camera ray)
// at distance t on `light`, seen at cosine cos_l.
SC_FN float emission_weight(float prev_pdf, EmissiveTriangle light, float t, float cos_l) {
  if (!(prev_pdf > 0.0f) || !(cos_l > SC_MIN_LIGHT_COSINE)) return 1.0f;
  SC_PRECISE float pdf_light = light.select_pdf / light.area * (t * t) / cos_l;
  if (!(pdf_light > 0.0f)) return 1.0f;
  return power_heuristic(prev_pdf, pdf_light);
}

// ---- One path vertex ------------------------------------------------------------------------
// Everything at the hit of a path's ray `ray_dir` (unit) on triangle (v0, v1, v2) with
// material m: the emission it adds, the shadow ray of next-event estimation (toward
// nee_light, chosen by the caller from path_random(key, bounce, SC_DIM_LIGHT_SELECT);
// skipped at max_depth), and the next ray. throughput.w is the pdf of the direction
// that brought the path here (0 for the camera ray). hit_light: the light record of
// this triangle when it is emissive.
struct ShadeResult {
  vec3 emitted;
  bool shadow;
  vec3 shadow_origin;
  vec3 shadow_dir;
  vec3 shadow_weight;
  bool extend;
  vec3 next_origin;
  vec3 next_dir;
  vec3 next_throughput;
  float next_pdf;
};

SC_FN ShadeResult shade_hit(GpuMaterial m, vec3 v0, vec3 v1, vec3 v2, Hit hit, vec3 ray_dir, vec4 throughput,
                            bool has_hit_light, EmissiveTriangle hit_light, bool has_nee_light,
                            EmissiveTriangle nee_light, uint key, uint bounce, uint max_depth) {
  SC_PRECISE ShadeResult r;
  r.emitted = vec3(0.0f);
  r.shadow = false;
  r.shadow_origin = vec3(0.0f);
  r.shadow_dir = vec3(0.0f);
  r.shadow_weight = vec3(0.0f);
  r.extend = false;
  r.next_origin = vec3(0.0f);
  r.next_dir = vec3(0.0f);
  r.next_throughput = vec3(0.0f);
  r.next_pdf = 0.0f;

  SC_PRECISE vec3 ng = triangle_normal(v0, v1, v2);
  if (dot3(ng, ray_dir) > 0.0f) ng = -ng;
  SC_PRECISE vec3 beta = vec3(throughput);
  if (max3(m.emission) > 0.0f) {
    SC_PRECISE float w = 1.0f;
    if (has_hit_light) w = emission_weight(throughput.w, hit_light, hit.t, abs(dot3(ng, ray_dir)));
    r.emitted = beta * m.emission * w;
  }
  if (bounce >= max_depth) return r;

  // Barycentric position is more accurate than origin + t * dir.
  SC_PRECISE vec3 p = (1.0f - hit.u - hit.v) * v0 + hit.u * v1 + hit.v * v2;
  SC_PRECISE float p_scale = coordinate_scale(v0, v1, v2);
  SC_PRECISE vec3 wo = -ray_dir;
  if (has_nee_light) {
    SC_PRECISE LightConnection c = connect_light(m, p, ng, p_scale, wo, nee_light,
                                                 path_random(key, bounce, SC_DIM_LIGHT_U),
                                                 path_random(key, bounce, SC_DIM_LIGHT_V));
    if (c.valid) {
      r.shadow = true;
      r.shadow_origin = c.origin;
      r.shadow_dir = c.dir;
      r.shadow_weight = beta * c.weight;
    }
  }
  SC_PRECISE BsdfSample s =
      bsdf_sample(m, ng, wo, path_random(key, bounce, SC_DIM_LOBE), path_random(key, bounce, SC_DIM_BSDF_U),
                  path_random(key, bounce, SC_DIM_BSDF_V));
  if (!(s.pdf > 0.0f)) return r;
  SC_PRECISE vec3 next = beta * s.weight;
  SC_PRECISE float q_max = max3(next);
  if (!(q_max > 0.0f)) return r;
  if (bounce >= SC_RR_START) {
    SC_PRECISE float q = min(0.95f, q_max);
    if (path_random(key, bounce, SC_DIM_ROULETTE) >= q) return r;
    next = next / q;
  }
  r.extend = true;
  r.next_origin = offset_origin(p, ng, p_scale);
  r.next_dir = s.wi;
  r.next_throughput = next;
  r.next_pdf = s.pdf;
  return r;
}

#ifdef __cplusplus
}  // namespace subcull::gpu::shading
#endif
#undef SC_FN
#undef SC_PRECISE
#undef SC_SH_CONST

#endif  // SUBCULL_PATH_SHADING_H
