// object_masks.h: per child box, the R x R x R voxels its subtree's triangles occupy.
//
// Exact: every triangle of the subtree against the child's grid (closed voxels, a
// tiny outward tolerance). Approximated (the paper's hierarchical build): leaf
// children exact; an inner child takes the set voxels of its descendants `depth`
// levels down (or of leaves met before), each mapped onto every voxel of the
// child's grid that it comes within the tolerance of. Both err toward "set": every
// voxel within the tolerance of a subtree triangle is set.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "bvh/bvh.h"
#include "common/geometry.h"
#include "cull/voxel_mask.h"

namespace subcull {

enum class MaskBuild { exact, approx };

// The default growth of every voxel, in voxel units. The traversal culls with a mask
// only while its float error bound is below this (segment_error() in culling.h), so a
// smaller tolerance gives tighter masks but more lookups that the guard skips. Of 1/4
// to 1/256 measured on the shared scenes, 1/64 culled most (docs/benchmarks.md, "The
// masks' tolerance").
inline constexpr double kMaskTolerance = 1.0 / 64.0;

struct ObjectMaskOptions {
  int res = 4;                 // R, 2..kMaxGridRes
  MaskBuild build = MaskBuild::exact;
  int approx_depth = 1;        // levels below an inner child whose masks are mapped
  // Voxels are grown by this much (voxel units) on every side: a voxel within it of a
  // triangle is set. It must exceed the traversal's float error (see culling.h).
  double tolerance = kMaskTolerance;
  std::uint32_t threads = 0;   // 0: all hardware threads
  // When set (by another thread), the build stops within a few hundred masks by
  // throwing BuildCancelled: the viewer drops a build it no longer wants.
  const std::atomic<bool>* cancel = nullptr;
};

// A build's name: "exact", or "approx1".."approx9" (the approximated build of that
// depth). parse_mask_build() reads it back; false for any other word.
std::string mask_build_name(MaskBuild build, int approx_depth);
bool parse_mask_build(const std::string& word, MaskBuild& build, int& approx_depth);

// The box a child's mask grid spans: its box, with every axis thinner than 1/128 of its
// longest one grown by 1/256 of the longest on both sides (SC_MASK_GRID_PAD of
// subcull_layout.h). Walls, floors and other axis-aligned geometry make boxes flat or
// nearly flat on an axis (half the crypt's leaf boxes), whose own grid would have
// voxels of no depth that float error cannot place; in the grown grid the triangles
// take the middle layers and rays the same cells as in any other box. The grid holds the box, so masks and
// ray masks stay conservative. The kernel's twin is mask_grid_box() in cull_lut.glsl:
// the same float operations, so both cull the same children.
inline Aabb mask_grid_box(const glm::vec3& lo, const glm::vec3& hi) {
  const glm::vec3 e = hi - lo;
  const float pad = std::max(std::max(e.x, e.y), e.z) * gpu::SC_MASK_GRID_PAD;  // exact: a power of 2
  Aabb g{lo, hi};
  for (int a = 0; a < 3; ++a) {
    if (e[a] < pad + pad) {
      g.lo[a] = lo[a] - pad;
      g.hi[a] = hi[a] + pad;
    }
  }
  return g;
}
inline Aabb mask_grid_box(const gpu::BvhChild& child) { return mask_grid_box(child.lo, child.hi); }
// Whether the child is thin enough for its grid to be grown.
inline bool has_grown_grid(const gpu::BvhChild& child) {
  const Aabb g = mask_grid_box(child);
  return g.lo != child.lo || g.hi != child.hi;
}

// A grid box can carry a mask only with a positive, finite extent on every axis (a
// point box, or one whose extent overflows, cannot); other children get the all-set
// mask and are never culled.
bool maskable(const Aabb& grid);

// One mask per child record: result[i] belongs to bvh.children[i].
MaskArray build_object_masks(const WideBvh& bvh, const ObjectMaskOptions& options);

// An extension of the paper (CullConfig::triangle_masks): one mask per triangle, in
// the mask grid of its leaf (bvh.triangles order), the voxels that triangle alone
// overlaps, so a ray whose row misses it can skip that triangle's test. The union of a
// leaf's triangle masks is its exact mask. `leaf_record` (when given) gets the child
// record of each triangle's leaf (kNoRecord, bvh.h, under a root that is a leaf). A
// triangle whose leaf has no grid (maskable()), or no record, gets the all-set mask.
MaskArray build_triangle_masks(const WideBvh& bvh, const ObjectMaskOptions& options,
                               std::vector<std::uint32_t>* leaf_record = nullptr);

// The machine code of the voxelizer and the mapping: AVX2 where the CPU has it (the
// fastest), else SSE2, which every x86-64 has. Both give the same masks; the tests run
// both.
enum class MaskCode { fastest, portable };

// ORs into `mask` the voxels of the res^3 grid over [lo, hi] that the triangle
// overlaps once grown by `tolerance` voxels (exact separating-axis test in double).
void add_triangle(VoxelMask& mask, const glm::vec3& lo, const glm::vec3& hi, int res,
                  double tolerance, const glm::vec3& v0, const glm::vec3& v1,
                  const glm::vec3& v2, MaskCode code = MaskCode::fastest);

// A triangle with the box of its mask grid: the input of voxelize_triangles().
struct GridTriangle {
  glm::vec3 lo, hi;  // the grid's box
  glm::vec3 v0, v1, v2;
};
// Above this R a mask takes more than one 64-bit word, and voxelize_triangles() runs
// add_triangle() on each triangle.
inline constexpr int kMaxLaneGridRes = 4;
// Up to kMaxLaneGridRes voxelize_triangles() works in float, and grows each triangle by
// this many voxels beyond the tolerance, which holds float's rounding within
// kLaneReach voxels of the grid. A triangle with a vertex farther (never a leaf's own
// triangle) goes to add_triangle().
inline constexpr double kLaneMargin = 1e-4;
inline constexpr double kLaneReach = 64.0;
// out[i] = triangles[i] alone in its grid: the mask add_triangle() gives it, and up to
// R = 4 perhaps voxels within kLaneMargin more. Up to R = 4 the triangles are
// voxelized side by side, one per float lane (8 in AVX2): the leaves' masks, a
// triangle or two spanning each box, are built this way nearly 3x as fast as one by one.
// `out` holds at least as many masks.
void voxelize_triangles(std::span<const GridTriangle> triangles, int res, double tolerance, std::span<VoxelMask> out,
                        MaskCode code = MaskCode::fastest);

// ORs into `mask` (grid over [lo, hi]) every voxel that, grown by `tolerance` voxels,
// touches a set voxel of `inner` (grid over [inner_lo, inner_hi], same res).
void add_mapped_mask(VoxelMask& mask, const glm::vec3& lo, const glm::vec3& hi, int res,
                     double tolerance, const VoxelMask& inner, const glm::vec3& inner_lo,
                     const glm::vec3& inner_hi, MaskCode code = MaskCode::fastest);

}  // namespace subcull
