// mask_scene.h: the object masks as geometry, to look at (`subcull masks`): for each
// child box at one level of the BVH, a cube per voxel of its mask grid that culling
// treats as occupied. Cubes of the child's own mask (the voxels its subtree's triangles
// touch) and cubes that only the stored pattern sets (what the 1-byte code's codebook
// pattern adds) get different materials, so the codebook's loss shows; the subtrees'
// triangles may come along. The result is a Scene, written as OBJ (io/obj_writer.h)
// and rendered like any other (`subcull render masks.obj`).
#pragma once
#include <cstdint>
#include <vector>

#include "bvh/bvh.h"
#include "cull/culling.h"
#include "scene/scene.h"

namespace subcull {

struct MaskSceneOptions {
  // The child boxes of the inner nodes this many steps below the root (0: the root's
  // own children). Leaves above that level are not shown.
  std::uint32_t level = 2;
  // Each cube shrunk by this share of its voxel on every side, so that neighbours
  // stay apart; 0 gives the voxels' exact boxes. 0 .. kMaxMaskSceneGap.
  float gap = 0.1f;
  bool triangles = false;  // also the triangles of each shown child's subtree
};
inline constexpr float kMaxMaskSceneGap = 0.45f;

// The scenes' materials, by index (both scenes carry all five).
enum MaskSceneMaterial : std::uint32_t {
  kMaskVoxelMaterial = 0,   // a voxel of the child's own mask (ray_cull_scene(): of its stored mask)
  kStoredVoxelMaterial = 1, // a voxel only the stored pattern sets (codebook)
  kTriangleMaterial = 2,    // the scene's triangles
  kRayVoxelMaterial = 3,    // a voxel of the ray's mask (the table's row for its segment)
  kRayMaterial = 4,         // the ray itself
  kMaskSceneMaterials = 5,
};

struct MaskSceneSummary {
  std::uint32_t depth = 0;      // inner-node levels of the tree (BvhStats::depth): levels 0 .. depth - 1
  std::uint64_t children = 0;   // child boxes at the level
  std::uint64_t leaves = 0;     // of those, leaves
  std::uint64_t maskable = 0;   // of those, with a mask grid (maskable())
  std::uint64_t voxels = 0;     // set in their own masks
  std::uint64_t stored_voxels = 0;  // set in the stored patterns (a superset: >= voxels)
  std::uint64_t triangles = 0;  // subtree triangles added (options.triangles)
};

// The counts of mask_scene()'s summary for every level, without the geometry (`subcull
// masks --levels`); .triangles stays 0. Needs what mask_scene() needs.
std::vector<MaskSceneSummary> mask_levels(const WideBvh& bvh, const CullData& cull);

// Needs the raw masks (cull.masks: not released) and culling on (config.ray_mask not
// none). A child without a mask grid is skipped (culling never tests it). The scene
// has no light but a white environment. InputError when the level has no child boxes
// (it names the tree's depth), when the gap is out of range, or when its cubes would
// not fit the host memory (check_host_memory(), before they are made).
Scene mask_scene(const WideBvh& bvh, const CullData& cull, const MaskSceneOptions& options,
                 MaskSceneSummary* summary = nullptr);

struct RayCullSummary {
  std::uint64_t offered = 0;  // child boxes the ray hit whose turn came (the culling point)
  std::uint64_t culled = 0;   // of those, culled by the mask test: the boxes shown
  std::uint64_t voxels = 0, ray_voxels = 0;  // cubes of the culled boxes' masks and of the ray's
  std::uint64_t triangles = 0;  // subtree triangles added (options.triangles)
  gpu::Hit hit;               // the ray's closest hit (the same with culling as without)
  Aabb culled_bounds;         // of the culled boxes' mask grids (empty when none)
};

// One ray's culling as geometry: every child box whose mask test culled the ray, as the
// CPU traversal ran it (RayCuller), with a cube per voxel of its stored mask (what the
// traversal tests) and per voxel of the ray's mask in it (the table's row for the ray's
// segment through the box). The two never share a voxel: that is why the box was
// culled. The ray is a thin prism from its origin to its hit (or out of the scene's
// bounds). options.level is not used; options.gap and options.triangles are. Unlike
// mask_scene() it reads what the traversal reads, so released raw masks do not matter.
Scene ray_cull_scene(const WideBvh& bvh, const CullData& cull, const gpu::Ray& ray, const MaskSceneOptions& options,
                     RayCullSummary* summary = nullptr);

}  // namespace subcull
