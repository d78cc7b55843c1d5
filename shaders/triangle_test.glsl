// triangle_test.glsl: the watertight ray/triangle test (Woop, Benthin, Wald 2013), the
// operation-for-operation twin of host/trace/triangle_test.cpp.
//
// Every float expression is `precise` (SPIR-V NoContraction), so the driver can neither
// fuse a multiply and an add nor reassociate: each operation rounds as in the C++ code
// (which builds without FP contraction). The exact-edge fallback uses double precision
// like the C++ code when SC_HAS_FLOAT64 is 1; without shaderFloat64 it uses an
// error-free float expansion of the same 2x2 determinant (see edge_exact()).
#ifndef SUBCULL_TRIANGLE_TEST_GLSL
#define SUBCULL_TRIANGLE_TEST_GLSL

struct WatertightRay {
  vec3 origin;
  int kx, ky, kz;
  float sx, sy, sz;
};

WatertightRay make_watertight_ray(vec3 o, vec3 d) {
  WatertightRay r;
  r.origin = o;
  int kz = 0;
  if (abs(d.y) > abs(d[kz])) kz = 1;
  if (abs(d.z) > abs(d[kz])) kz = 2;
  int kx = kz + 1 == 3 ? 0 : kz + 1;
  int ky = kx + 1 == 3 ? 0 : kx + 1;
  if (d[kz] < 0.0) {
    const int s = kx;
    kx = ky;
    ky = s;
  }
  r.kx = kx;
  r.ky = ky;
  r.kz = kz;
  precise float sx = d[kx] / d[kz];
  precise float sy = d[ky] / d[kz];
  precise float sz = 1.0 / d[kz];
  r.sx = sx;
  r.sy = sy;
  r.sz = sz;
  return r;
}

#if !SC_HAS_FLOAT64
// a * b = p + e exactly (for |a|, |b| below 2^100 and no underflow).
void two_product(float a, float b, out float p_out, out float e_out) {
  precise float p = a * b;
  precise float ca = 4097.0 * a;
  precise float ahi = ca - (ca - a);
  precise float alo = a - ahi;
  precise float cb = 4097.0 * b;
  precise float bhi = cb - (cb - b);
  precise float blo = b - bhi;
  precise float e = ((ahi * bhi - p) + ahi * blo + alo * bhi) + alo * blo;
  p_out = p;
  e_out = e;
}
#endif

// float(a * b - c * d) with the products and the difference as the C++ code rounds
// them: exact products in double, the difference rounded to double, then to float.
float edge_exact(float a, float b, float c, float d) {
#if SC_HAS_FLOAT64
  precise double p = double(a) * double(b);
  precise double q = double(c) * double(d);
  precise double r = p - q;
  return float(r);
#else
  // Without doubles: a * b = p + ep and c * d = q + eq exactly (Dekker's product with
  // Veltkamp splitting: no fma, which Vulkan does not promise to fuse), then the exact
  // difference (p - q) + (ep - eq) with one error-free TwoSum of p - q. The sign (all
  // the inside test needs from a zero-suspect edge) is exact unless the terms
  // underflow; the value can differ from the double path in its last bit (double
  // rounding), which moves t, u, v of such on-edge hits by an ulp.
  float p, ep, q, eq;
  two_product(a, b, p, ep);
  two_product(c, d, q, eq);
  precise float s = p - q;
  precise float bb = s - p;
  precise float ts = (p - (s - bb)) + (-q - bb);
  precise float r = s + (ts + (ep - eq));
  return r;
#endif
}

// True and t, u, v for a hit with tmin <= t < tmax (both faces).
bool intersect_triangle(WatertightRay ray, vec3 v0, vec3 v1, vec3 v2, float tmin, float tmax,
                        out float t_out, out float u_out, out float v_out) {
  precise vec3 a = v0 - ray.origin;
  precise vec3 b = v1 - ray.origin;
  precise vec3 c = v2 - ray.origin;
  precise float ax = a[ray.kx] - ray.sx * a[ray.kz];
  precise float ay = a[ray.ky] - ray.sy * a[ray.kz];
  precise float bx = b[ray.kx] - ray.sx * b[ray.kz];
  precise float by = b[ray.ky] - ray.sy * b[ray.kz];
  precise float cx = c[ray.kx] - ray.sx * c[ray.kz];
  precise float cy = c[ray.ky] - ray.sy * c[ray.kz];

  precise float e0 = cx * by - cy * bx;
  precise float e1 = ax * cy - ay * cx;
  precise float e2 = bx * ay - by * ax;
  if (e0 == 0.0 || e1 == 0.0 || e2 == 0.0) {
    e0 = edge_exact(cx, by, cy, bx);
    e1 = edge_exact(ax, cy, ay, cx);
    e2 = edge_exact(bx, ay, by, ax);
  }
  if ((e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0)) return false;
  precise float det = e0 + e1 + e2;
  if (det == 0.0) return false;

  precise float az = ray.sz * a[ray.kz];
  precise float bz = ray.sz * b[ray.kz];
  precise float cz = ray.sz * c[ray.kz];
  precise float scaled_t = e0 * az + e1 * bz + e2 * cz;
  precise float inv_det = 1.0 / det;
  precise float hit_t = scaled_t * inv_det;
  // Written positively: NaN fails both comparisons and misses, as in C++.
  if (hit_t >= tmin && hit_t < tmax) {
    precise float u = e1 * inv_det;
    precise float v = e2 * inv_det;
    t_out = hit_t;
    u_out = u;
    v_out = v;
    return true;
  }
  return false;
}

#endif  // SUBCULL_TRIANGLE_TEST_GLSL
