#include "cull/mask_scene.h"

#include <cmath>

#include "common/error.h"
#include "common/host_memory.h"
#include "cull/object_masks.h"

namespace subcull {

namespace {

// A closed box as 12 triangles with outward winding, appended to the scene.
void add_box(Scene& scene, const glm::vec3& lo, const glm::vec3& hi, std::uint32_t material) {
  const auto base = std::uint32_t(scene.positions.size());
  for (int i = 0; i < 8; ++i)
    scene.positions.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
  // Corner i has bit 0 = x, bit 1 = y, bit 2 = z high; two triangles per face.
  static constexpr std::uint32_t kFaces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                                 {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  for (const auto& f : kFaces) {
    scene.triangles.push_back({base + f[0], base + f[1], base + f[2]});
    scene.triangles.push_back({base + f[0], base + f[2], base + f[3]});
    scene.material_ids.push_back(material);
    scene.material_ids.push_back(material);
  }
}

}  // namespace

Scene mask_scene(const WideBvh& bvh, const CullData& cull, const MaskSceneOptions& options,
                 MaskSceneSummary* summary) {
  if (cull.config.ray_mask == RayMaskMode::none) throw InputError("masks: culling is off, so there are no masks");
  if (cull.masks.size() != bvh.children.size())
    throw RuntimeError("masks: the raw masks were released (CullData::release_encoded_masks())");
  if (!(options.gap >= 0.0f && options.gap <= kMaxMaskSceneGap))
    throw InputError("masks: the gap must be in 0.." + std::to_string(kMaxMaskSceneGap).substr(0, 4));
  const std::vector<std::vector<std::uint32_t>> levels = records_by_level(bvh);
  if (options.level >= levels.size())
    throw InputError((bvh.source.empty() ? std::string("masks") : bvh.source) + ": no child boxes at level " +
                     std::to_string(options.level) + " (the tree has levels 0.." +
                     std::to_string(levels.size() - 1) + ")");
  const std::vector<std::uint32_t>& records = levels[options.level];

  // The cubes first counted, so that a level too large for the host memory is refused
  // before the work (8 positions, 12 triangles and their materials per cube).
  std::uint64_t cubes = 0, subtree_triangles_total = 0;
  for (std::uint32_t record : records) {
    const gpu::BvhChild& child = bvh.children[record];
    if (!maskable(mask_grid_box(child))) continue;
    cubes += std::uint64_t(cull.child_mask(record, child).count());
    if (options.triangles) subtree_triangles_total += subtree_triangles(bvh, child.ref).count;
  }
  const std::uint64_t triangle_bytes = sizeof(glm::uvec3) + 2 * sizeof(std::uint32_t);  // + material, source index
  check_host_memory(bvh.source, "the mask cubes of level " + std::to_string(options.level) + " (" +
                                    std::to_string(cubes) + " cubes)",
                    cubes * (8 * sizeof(glm::vec3) + 12 * triangle_bytes) +
                        subtree_triangles_total * (3 * sizeof(glm::vec3) + triangle_bytes));

  Scene scene;
  scene.source = "masks of " + bvh.source;
  scene.materials = {
      Material{.base_color = {0.25f, 0.55f, 0.9f}},  // kMaskVoxelMaterial
      Material{.base_color = {0.95f, 0.5f, 0.1f}},   // kStoredVoxelMaterial
      Material{.base_color = {0.6f, 0.6f, 0.6f}},    // kTriangleMaterial
  };
  scene.environment = glm::vec3(1.0f);  // lit from everywhere: the cubes' shapes show without a light
  MaskSceneSummary s;
  s.depth = bvh.stats.depth;
  s.children = records.size();
  const int res = cull.config.res;
  for (std::uint32_t record : records) {
    const gpu::BvhChild& child = bvh.children[record];
    const Aabb grid = mask_grid_box(child);
    if (!maskable(grid)) continue;
    ++s.maskable;
    const VoxelMask& own = cull.masks[record];
    const VoxelMask& stored = cull.child_mask(record, child);
    const glm::vec3 step = (grid.hi - grid.lo) / float(res);
    const glm::vec3 inset = step * options.gap;
    for (int z = 0; z < res; ++z)
      for (int y = 0; y < res; ++y)
        for (int x = 0; x < res; ++x) {
          const int v = voxel_index(res, x, y, z);
          if (!stored.test(v)) continue;
          const bool is_own = own.test(v);
          s.voxels += is_own;
          ++s.stored_voxels;
          // The last voxel ends at the grid's own corner, not at lo + res * step.
          const glm::vec3 lo = grid.lo + step * glm::vec3(float(x), float(y), float(z));
          const glm::vec3 hi = glm::vec3(x + 1 == res ? grid.hi.x : grid.lo.x + step.x * float(x + 1),
                                         y + 1 == res ? grid.hi.y : grid.lo.y + step.y * float(y + 1),
                                         z + 1 == res ? grid.hi.z : grid.lo.z + step.z * float(z + 1));
          add_box(scene, lo + inset, hi - inset, is_own ? kMaskVoxelMaterial : kStoredVoxelMaterial);
        }
    if (!options.triangles) continue;
    const TriangleRange range = subtree_triangles(bvh, child.ref);
    for (std::uint32_t t = range.first; t < range.first + range.count; ++t) {
      const gpu::Triangle& tri = bvh.triangles[t];
      const auto base = std::uint32_t(scene.positions.size());
      scene.positions.insert(scene.positions.end(), {tri.v0, tri.v1, tri.v2});
      scene.triangles.push_back({base, base + 1, base + 2});
      scene.material_ids.push_back(kTriangleMaterial);
      ++s.triangles;
    }
  }
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) scene.source_index.push_back(t);
  if (summary) *summary = s;
  return scene;
}

}  // namespace subcull
