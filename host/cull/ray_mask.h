// ray_mask.h: the voxels of a child's grid that a ray can touch, by table or by DDA.
//
// Look-up table (the paper's O(1) ray mask). The slab test gives the ends of the ray's
// segment in the child box. An end on the box surface is quantized to a cell of the
// box's faces (F x F cells per face, 6F^2 in all); the row for (entry cell, exit cell)
// holds every voxel whose interior meets the convex hull of the two cells. The start
// of a ray that starts inside the box is quantized to a cell of an F^3 grid instead,
// with a second table for (inner cell, exit face cell): the paper does not cull rays
// that start inside a box, yet secondary rays start inside several boxes each.
//
// Why it is conservative. In exact arithmetic: the segment lies in the hull, and a
// voxel whose closure holds a point of the (solid) hull has a neighbour of that point
// in the row; the object mask sets every voxel whose closure holds a triangle point.
// Face cells are given a hair of thickness along their normal so the hull stays solid
// for grazing rays whose entry and exit share a face. In float: the computed ends,
// and the triangle points the float triangle test accepts, are off by at most an
// error bound (segment_error() in culling.h); the hull of the computed cells then
// comes within that bound of every such triangle point, so a voxel within the bound
// of a triangle must be in its object mask: masks are grown by a tolerance, and the
// lookup is used only while the bound is below it. Growing the cells instead would
// cost a ring of voxels around every row, as cells and voxels share boundaries.
//
// DDA: Amanatides-Woo through the grid in double precision, with every voxel touching
// the segment (a supercover where the segment crosses edges or corners); the exact
// ray mask, for measuring what the masks can do.
#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "cull/voxel_mask.h"
#include "subcull_layout.h"

namespace subcull {

struct RayMaskLutOptions {
  int res = 4;          // R of the object masks
  int face_res = 0;     // F: cells per face edge; 0 means R
};

struct RayMaskLut {
  int res = 4, face_res = 4;
  std::vector<VoxelMask> face_face;    // [face cell * face_cells() + face cell]
  std::vector<VoxelMask> inner_face;   // [inner cell * face_cells() + face cell]

  int face_cells() const { return 6 * face_res * face_res; }
  int inner_cells() const { return face_res * face_res * face_res; }
  // Bytes of the tables, each row mask_row_bytes() (as the device holds them).
  std::size_t packed_bytes() const;
};

RayMaskLut build_ray_mask_lut(const RayMaskLutOptions& options);

// How often each distinct row is looked up by random rays through a cube: lines with
// the uniform (isotropic) line measure, and a quarter of rays starting uniformly
// inside. A codebook pattern culls the rays whose row misses it; these weights make
// that a probability. Deterministic. Counts, not fractions: a sum of counts is exact in
// any order, so the codebook builder may add them up however is fastest.
struct WeightedRows {
  std::vector<VoxelMask> rows;
  std::vector<std::uint32_t> counts;  // samples that looked up each row
  std::uint32_t samples = 0;          // the sum of counts
};
WeightedRows sample_row_weights(const RayMaskLut& lut, int samples = 1 << 12);

// The face cell of a point on (or near) face `face` = axis * 2 + side (side 1: the
// hi face); u is the point in box-normalized coordinates [0, 1]^3. Inline: every
// culling lookup of the CPU traversal takes one or two.
inline int face_cell(int face_res, int face, const glm::vec3& u) {
  const int axis = face >> 1;
  const int b = (axis + 1) % 3, c = (axis + 2) % 3;
  const float f = float(face_res);
  const int i = std::clamp(int(u[b] * f), 0, face_res - 1);
  const int j = std::clamp(int(u[c] * f), 0, face_res - 1);
  return (face * face_res + i) * face_res + j;
}
// The inner cell of a point inside the box, box-normalized.
inline int inner_cell(int face_res, const glm::vec3& u) {
  const float f = float(face_res);
  int k[3];
  for (int a = 0; a < 3; ++a) k[a] = std::clamp(int(u[a] * f), 0, face_res - 1);
  return (k[2] * face_res + k[1]) * face_res + k[0];
}

// The box-normalized bounds of a face cell (with its hair of thickness) and of an
// inner cell; exposed for tests.
void face_cell_bounds(int face_res, int cell, glm::dvec3& lo, glm::dvec3& hi);
void inner_cell_bounds(int face_res, int cell, glm::dvec3& lo, glm::dvec3& hi);

// True when the open box (vlo, vhi) meets the convex hull of the closed boxes A and B.
bool hull_meets_open_box(const glm::dvec3& alo, const glm::dvec3& ahi, const glm::dvec3& blo,
                         const glm::dvec3& bhi, const glm::dvec3& vlo, const glm::dvec3& vhi);

// Every voxel of the res^3 grid over [lo, hi] that the segment from p0 to p1 (world
// space, both inside or on the box) touches, or passes within `tolerance` of (in voxel
// units, for the float error of the traversal): Amanatides-Woo, then the neighbours of
// the walked voxels that the tolerance reaches.
VoxelMask dda_ray_mask(const glm::vec3& lo, const glm::vec3& hi, int res, const glm::dvec3& p0,
                       const glm::dvec3& p1, double tolerance = 0.0);

}  // namespace subcull
