// cull_lut.glsl: the culling filter with the ray-mask look-up table, the twin of
// RayCuller::operator(), ray_mask() and keep_triangle() in host/cull/culling.cpp
// (RayMaskMode::lut; codebook or raw masks, and the triangle masks).
//
// Needs, before inclusion: RES, FACE_RES, MASK_WORDS, CULL_TOLERANCE, TRIANGLE_MASKS
// (specialization constants), the sc_codebook and sc_lut texel buffers and the SlabRay
// of traverse.glsl.
#ifndef SUBCULL_CULL_LUT_GLSL
#define SUBCULL_CULL_LUT_GLSL

// segment_error() of culling.h: 5.96e-8f written as bits, so the GLSL and C++
// literals cannot round differently.
#define SC_SEGMENT_ULP uintBitsToFloat(0x337FFAE5u)

float segment_error(vec3 dir, vec3 lo, vec3 hi, float t_exit) {
  precise vec3 ad = abs(dir);
  precise vec3 ab = max(abs(lo), abs(hi));
  precise float distance = abs(t_exit) * max(max(ad.x, ad.y), ad.z);
  precise float error = SC_SEGMENT_ULP * (14.0 * distance + 4.0 * max(max(ab.x, ab.y), ab.z));
  precise vec3 e = hi - lo;
  precise float r = error / min(min(e.x, e.y), e.z);
  return r;
}

// int(x * f) clamped to [0, n - 1], as face_cell() / inner_cell() compute it. The
// float clamp first keeps the conversion in range on every device; for every finite
// x it gives what the C++ integer clamp gives.
int cell_coordinate(float x, float f, int n) {
  precise float s = x * f;
  return clamp(int(clamp(s, 0.0, f)), 0, n - 1);
}

// The face's two in-plane coordinates, u[(axis + 1) % 3] and u[(axis + 2) % 3], are
// picked by selects: a CPU driver would turn a per-invocation vector index into a
// memory round trip per lane.
int face_cell(int face, vec3 u) {
  const int axis = face >> 1;
  const float ub = axis == 0 ? u.y : (axis == 1 ? u.z : u.x);
  const float uc = axis == 0 ? u.z : (axis == 1 ? u.x : u.y);
  const int n = int(FACE_RES);
  const float f = float(FACE_RES);
  const int i = cell_coordinate(ub, f, n);
  const int j = cell_coordinate(uc, f, n);
  return (face * n + i) * n + j;
}

int inner_cell(vec3 u) {
  const int n = int(FACE_RES);
  const float f = float(FACE_RES);
  const int k0 = cell_coordinate(u.x, f, n);
  const int k1 = cell_coordinate(u.y, f, n);
  const int k2 = cell_coordinate(u.z, f, n);
  return (k2 * n + k1) * n + k0;
}

vec3 box_normalized(vec3 origin, vec3 dir, vec3 lo, vec3 inv_extent, float t) {
  precise vec3 p = origin + t * dir;
  precise vec3 r = (p - lo) * inv_extent;
  return r;
}

// mask_grid_box() of object_masks.h: the child's box, an axis thinner than 1/128 of the
// longest grown by 1/256 of the longest on both sides (the same float operations).
void mask_grid_box(vec3 box_lo, vec3 box_hi, out vec3 lo, out vec3 hi) {
  precise vec3 e = box_hi - box_lo;
  precise float pad = max(max(e.x, e.y), e.z) * SC_MASK_GRID_PAD;
  precise float two_pad = pad + pad;
  precise vec3 grown_lo = box_lo - pad;
  precise vec3 grown_hi = box_hi + pad;
  lo = vec3(e.x < two_pad ? grown_lo.x : box_lo.x, e.y < two_pad ? grown_lo.y : box_lo.y,
            e.z < two_pad ? grown_lo.z : box_lo.z);
  hi = vec3(e.x < two_pad ? grown_hi.x : box_hi.x, e.y < two_pad ? grown_hi.y : box_hi.y,
            e.z < two_pad ? grown_hi.z : box_hi.z);
}

// The ray's LUT row on the child's mask grid, as RayCuller::ray_mask() finds it; false
// when this ray/box pair is not culled (a box with no grid, float error above the mask
// tolerance).
bool lut_row(SlabRay slab, vec3 dir, float tmin, BvhChild child, out uint row) {
  row = 0u;
  vec3 lo, hi;
  mask_grid_box(child.lo, child.hi, lo, hi);
  // maskable(): a positive, finite extent on every axis (positive forms: NaN keeps).
  precise vec3 extent = hi - lo;
  if (!(extent.x > 0.0 && extent.y > 0.0 && extent.z > 0.0 && extent.x < SC_INF && extent.y < SC_INF &&
        extent.z < SC_INF))
    return false;
  vec3 t_near, t_far;
  slab_distances(slab, lo, hi, t_near, t_far);

  // The entry face is the near plane of the axis with the largest near distance, the
  // exit face the far plane of the smallest far distance (face = axis * 2 + side; the
  // near plane is the high one, side 1, when the direction is negative).
  precise float box_entry = -SC_INF;
  precise float box_exit = SC_INF;
  int entry_face = 0, exit_face = 1;
#define SC_FACES(a, component)                                                  \
  if (t_near.component > box_entry) {                                           \
    box_entry = t_near.component;                                               \
    entry_face = a * 2 + (slab.near_is_hi[a] ? 1 : 0);                          \
  }                                                                             \
  if (t_far.component < box_exit) {                                             \
    box_exit = t_far.component;                                                 \
    exit_face = a * 2 + (slab.near_is_hi[a] ? 0 : 1);                           \
  }
  SC_FACES(0, x)
  SC_FACES(1, y)
  SC_FACES(2, z)
#undef SC_FACES
  const bool start_inner = tmin > box_entry;
  const float t_start = start_inner ? tmin : box_entry;
  precise float error = segment_error(dir, lo, hi, box_exit) * float(RES);
  // C++: if (!(double(error) < tolerance)) keep. CULL_TOLERANCE is the tolerance
  // rounded up to float, which makes the float comparison the same test.
  if (!(error < CULL_TOLERANCE)) return false;
  precise vec3 inv_extent = 1.0 / (hi - lo);
  const int face_cells = 6 * int(FACE_RES * FACE_RES);
  const int exit_cell = face_cell(exit_face, box_normalized(slab.origin, dir, lo, inv_extent, box_exit));
  const vec3 start = box_normalized(slab.origin, dir, lo, inv_extent, t_start);
  if (start_inner) {
    row = uint(face_cells * face_cells) + uint(inner_cell(start) * face_cells + exit_cell);
  } else {
    row = uint(face_cell(entry_face, start) * face_cells + exit_cell);
  }
  return true;
}

// Whether LUT row `row` and codebook pattern `pattern` (or with SC_CULL_LUT_RAW a child
// record's own mask) share a voxel. Masks are MASK_WORDS / 2 texels of 64 bits, read
// one by one until a shared voxel is found (R = 6: four texels, most rows meet the
// pattern in the first).
bool row_meets_pattern(uint row, uint pattern) {
  const uint texels = MASK_WORDS / 2u;
  uint shared_bits = 0u;
  for (uint w = 0u; w < texels && shared_bits == 0u; ++w) {
    const uvec2 m = texelFetch(sc_lut, int(row * texels + w)).xy & texelFetch(sc_codebook, int(pattern * texels + w)).xy;
    shared_bits = m.x | m.y;
  }
  return shared_bits != 0u;
}

// False when the child's mask (codebook pattern, or with SC_CULL_LUT_RAW its own mask,
// child record `record`) and the ray's LUT row share no voxel: RayCuller::operator().
// With triangle masks a leaf child's row comes back for its triangles (leaf_row, and
// whether it is usable), also when its own code is all set, as RayCuller keeps it.
bool keep_child(SlabRay slab, vec3 dir, float tmin, BvhChild child, uint record, out bool leaf_row_usable,
                out uint leaf_row) {
  const uint code = child.meta & SC_META_CODE_MASK;
  const bool leaf_needs_row = TRIANGLE_MASKS && is_leaf(child.ref);
  leaf_row_usable = false;
  leaf_row = 0u;
  if (code == SC_CODE_ALL_SET && !leaf_needs_row) return true;  // nothing to cull: skip the lookup
  uint row;
  const bool usable = lut_row(slab, dir, tmin, child, row);
  if (leaf_needs_row) {
    leaf_row_usable = usable;
    leaf_row = row;
  }
  if (code == SC_CODE_ALL_SET || !usable) return true;
  const uint context = (child.meta >> SC_META_CONTEXT_SHIFT) & SC_META_CONTEXT_MASK;
  return row_meets_pattern(row, CULL_MODE == SC_CULL_LUT_RAW ? record : context * SC_CODEBOOK_SIZE + code);
}

// The triangle-mask extension: the pattern of a triangle (its Triangle.meta) in a leaf
// of mask context `leaf_context` (subcull_layout.h, SC_MASK_CONTEXTS); with raw masks
// meta is the index of the triangle's own mask.
uint triangle_pattern(uint leaf_context, uint triangle_meta) {
  if (CULL_MODE == SC_CULL_LUT_RAW) return triangle_meta;
  return (SC_MASK_CONTEXTS + leaf_context - SC_LEAF_CONTEXT_FIRST) * SC_CODEBOOK_SIZE + (triangle_meta & SC_META_CODE_MASK);
}

#endif  // SUBCULL_CULL_LUT_GLSL
