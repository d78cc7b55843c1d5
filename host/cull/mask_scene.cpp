#include "cull/mask_scene.h"

#include <algorithm>
#include <cmath>
#include <numeric>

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

// The scene both functions fill: materials and lighting.
Scene empty_mask_scene(const std::string& source) {
  Scene scene;
  scene.source = source;
  scene.materials.resize(kMaskSceneMaterials);
  scene.materials[kMaskVoxelMaterial].base_color = {0.25f, 0.55f, 0.9f};
  scene.materials[kStoredVoxelMaterial].base_color = {0.95f, 0.5f, 0.1f};
  scene.materials[kTriangleMaterial].base_color = {0.6f, 0.6f, 0.6f};
  scene.materials[kRayVoxelMaterial].base_color = {0.2f, 0.8f, 0.3f};
  scene.materials[kRayMaterial].base_color = {1.0f, 0.85f, 0.1f};
  scene.environment = glm::vec3(1.0f);  // lit from everywhere: the cubes' shapes show without a light
  return scene;
}

// The cubes of the voxels of `mask` on the child's grid, shrunk by `gap`, voxel v's of
// material material_of(v). Returns the count.
template <class MaterialOf>
std::uint64_t add_voxels(Scene& scene, const Aabb& grid, int res, float gap, const VoxelMask& mask,
                         MaterialOf&& material_of) {
  const glm::vec3 step = (grid.hi - grid.lo) / float(res);
  const glm::vec3 inset = step * gap;
  std::uint64_t n = 0;
  for (int z = 0; z < res; ++z)
    for (int y = 0; y < res; ++y)
      for (int x = 0; x < res; ++x) {
        const int v = voxel_index(res, x, y, z);
        if (!mask.test(v)) continue;
        ++n;
        // The last voxel ends at the grid's own corner, not at lo + res * step.
        const glm::vec3 lo = grid.lo + step * glm::vec3(float(x), float(y), float(z));
        const glm::vec3 hi = glm::vec3(x + 1 == res ? grid.hi.x : grid.lo.x + step.x * float(x + 1),
                                       y + 1 == res ? grid.hi.y : grid.lo.y + step.y * float(y + 1),
                                       z + 1 == res ? grid.hi.z : grid.lo.z + step.z * float(z + 1));
        add_box(scene, lo + inset, hi - inset, material_of(v));
      }
  return n;
}

std::uint64_t add_subtree_triangles(Scene& scene, const WideBvh& bvh, std::uint32_t ref) {
  const TriangleRange range = subtree_triangles(bvh, ref);
  for (std::uint32_t t = range.first; t < range.first + range.count; ++t) {
    const gpu::Triangle& tri = bvh.triangles[t];
    const auto base = std::uint32_t(scene.positions.size());
    scene.positions.insert(scene.positions.end(), {tri.v0, tri.v1, tri.v2});
    scene.triangles.push_back({base, base + 1, base + 2});
    scene.material_ids.push_back(kTriangleMaterial);
  }
  return range.count;
}

// mask_scene() and mask_levels() draw the own masks beside the stored patterns.
void require_raw_masks(const WideBvh& bvh, const CullData& cull) {
  if (cull.masks.size() != bvh.children.size())
    throw RuntimeError("masks: the raw masks were released (CullData::release_encoded_masks())");
}

void require_culling(const CullData& cull) {
  if (cull.config.ray_mask == RayMaskMode::none) throw InputError("masks: culling is off, so there are no masks");
}

void check_gap(const MaskSceneOptions& options) {
  if (!(options.gap >= 0.0f && options.gap <= kMaxMaskSceneGap))
    throw InputError("masks: the gap must be in 0.." + std::to_string(kMaxMaskSceneGap).substr(0, 4));
}

// The counts of one level's child records (no subtree triangles).
MaskSceneSummary count_level(const WideBvh& bvh, const CullData& cull, const std::vector<std::uint32_t>& records) {
  MaskSceneSummary s;
  s.depth = bvh.stats.depth;
  s.children = records.size();
  for (std::uint32_t record : records) {
    const gpu::BvhChild& child = bvh.children[record];
    s.leaves += gpu::is_leaf(child.ref);
    if (!maskable(mask_grid_box(child))) continue;
    ++s.maskable;
    s.voxels += std::uint64_t(cull.masks[record].count());
    s.stored_voxels += std::uint64_t(cull.child_mask(record, child).count());
  }
  return s;
}

// Numbers the scene's triangles as its own source (no triangle of a file is behind them).
void number_triangles(Scene& scene) {
  scene.source_index.resize(scene.triangles.size());
  std::iota(scene.source_index.begin(), scene.source_index.end(), 0u);
}

// The ray from tmin to t_end as a prism of square section `width` wide.
void add_ray_prism(Scene& scene, const gpu::Ray& ray, float t_end, float width) {
  const glm::vec3 d = glm::normalize(ray.dir);
  const glm::vec3 side = glm::abs(d.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  const glm::vec3 u = glm::normalize(glm::cross(d, side)) * (0.5f * width), v = glm::cross(d, u);
  const glm::vec3 a = ray.origin + ray.tmin * ray.dir, b = ray.origin + t_end * ray.dir;
  const auto base = std::uint32_t(scene.positions.size());
  for (const glm::vec3& end : {a, b})
    for (const glm::vec3& corner : {u + v, u - v, -u - v, -u + v}) scene.positions.push_back(end + corner);
  for (std::uint32_t k = 0; k < 4; ++k) {  // the four long sides, then the two ends
    const std::uint32_t k1 = (k + 1) % 4;
    scene.triangles.push_back({base + k, base + k1, base + 4 + k1});
    scene.triangles.push_back({base + k, base + 4 + k1, base + 4 + k});
  }
  scene.triangles.push_back({base, base + 2, base + 1});
  scene.triangles.push_back({base, base + 3, base + 2});
  scene.triangles.push_back({base + 4, base + 5, base + 6});
  scene.triangles.push_back({base + 4, base + 6, base + 7});
  scene.material_ids.resize(scene.triangles.size(), kRayMaterial);
}

// RayCuller, noting the records it culls.
struct RecordingCuller {
  const RayCuller& culler;
  std::vector<std::uint32_t>* culled;
  std::uint64_t* offered;
  bool operator()(std::uint32_t record, float t_entry, float t_exit) const {
    ++*offered;
    const bool keep = culler(record, t_entry, t_exit);
    if (!keep) culled->push_back(record);
    return keep;
  }
  bool keep_triangle(std::uint32_t record, std::uint32_t triangle) const {
    return culler.keep_triangle(record, triangle);
  }
};

}  // namespace

Scene mask_scene(const WideBvh& bvh, const CullData& cull, const MaskSceneOptions& options,
                 MaskSceneSummary* summary) {
  require_culling(cull);
  check_gap(options);
  require_raw_masks(bvh, cull);
  const std::vector<std::vector<std::uint32_t>> levels = records_by_level(bvh);
  if (options.level >= levels.size())
    throw InputError((bvh.source.empty() ? std::string("masks") : bvh.source) + ": no child boxes at level " +
                     std::to_string(options.level) + " (the tree has levels 0.." +
                     std::to_string(levels.size() - 1) + ")");
  const std::vector<std::uint32_t>& records = levels[options.level];

  // The cubes first counted, so that a level too large for the host memory is refused
  // before the work (8 positions, 12 triangles and their materials per cube).
  MaskSceneSummary s = count_level(bvh, cull, records);
  std::uint64_t subtree_triangles_total = 0;
  if (options.triangles)
    for (std::uint32_t record : records)
      if (maskable(mask_grid_box(bvh.children[record])))
        subtree_triangles_total += subtree_triangles(bvh, bvh.children[record].ref).count;
  const std::uint64_t triangle_bytes = sizeof(glm::uvec3) + 2 * sizeof(std::uint32_t);  // + material, source index
  check_host_memory(bvh.source, "the mask cubes of level " + std::to_string(options.level) + " (" +
                                    std::to_string(s.stored_voxels) + " cubes)",
                    s.stored_voxels * (8 * sizeof(glm::vec3) + 12 * triangle_bytes) +
                        subtree_triangles_total * (3 * sizeof(glm::vec3) + triangle_bytes));

  Scene scene = empty_mask_scene("masks of " + bvh.source);
  for (std::uint32_t record : records) {
    const gpu::BvhChild& child = bvh.children[record];
    const Aabb grid = mask_grid_box(child);
    if (!maskable(grid)) continue;
    const VoxelMask own = cull.masks[record];
    add_voxels(scene, grid, cull.config.res, options.gap, cull.child_mask(record, child),
               [&](int v) { return own.test(v) ? kMaskVoxelMaterial : kStoredVoxelMaterial; });
    if (options.triangles) s.triangles += add_subtree_triangles(scene, bvh, child.ref);
  }
  number_triangles(scene);
  if (summary) *summary = s;
  return scene;
}

std::vector<MaskSceneSummary> mask_levels(const WideBvh& bvh, const CullData& cull) {
  require_culling(cull);
  require_raw_masks(bvh, cull);
  std::vector<MaskSceneSummary> out;
  for (const std::vector<std::uint32_t>& records : records_by_level(bvh)) out.push_back(count_level(bvh, cull, records));
  return out;
}

Scene ray_cull_scene(const WideBvh& bvh, const CullData& cull, const gpu::Ray& ray, const MaskSceneOptions& options,
                     RayCullSummary* summary) {
  require_culling(cull);
  check_gap(options);
  RayCullSummary s;
  std::vector<std::uint32_t> culled;
  TraceCounters counters;
  const RayCuller culler(bvh, cull, ray);
  s.hit = closest_hit_filtered(bvh, ray, counters, RecordingCuller{culler, &culled, &s.offered});
  s.culled = culled.size();

  Scene scene = empty_mask_scene("culling of one ray in " + bvh.source);
  for (std::uint32_t record : culled) {
    const gpu::BvhChild& child = bvh.children[record];
    VoxelMask row;
    culler.ray_mask(child, row);  // usable: the box was culled through it
    const Aabb grid = mask_grid_box(child);
    s.culled_bounds.grow(grid);
    s.voxels += add_voxels(scene, grid, cull.config.res, options.gap, cull.child_mask(record, child),
                           [](int) { return kMaskVoxelMaterial; });
    s.ray_voxels += add_voxels(scene, grid, cull.config.res, options.gap, row, [](int) { return kRayVoxelMaterial; });
    if (options.triangles) s.triangles += add_subtree_triangles(scene, bvh, child.ref);
  }

  // The ray: a prism of square section, 1/1000 of the scene's diagonal wide, to its hit
  // or to where it leaves the scene's bounds.
  const glm::vec3 extent = bvh.bounds.hi - bvh.bounds.lo;
  const float width = 1e-3f * glm::length(extent);
  float t_end = s.hit.prim != gpu::SC_NO_HIT ? s.hit.t : 0.0f;
  if (s.hit.prim == gpu::SC_NO_HIT) {
    float t_entry = 0.0f, t_exit = 0.0f;
    gpu::BvhChild bounds{};
    bounds.lo = bvh.bounds.lo;
    bounds.hi = bvh.bounds.hi;
    if (intersect_box(SlabRay(ray), bounds, ray.tmin, ray.tmax, t_entry, t_exit)) t_end = std::min(t_exit, ray.tmax);
  }
  add_ray_prism(scene, ray, t_end, width);
  number_triangles(scene);
  if (summary) *summary = s;
  return scene;
}

}  // namespace subcull
