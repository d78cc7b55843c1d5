// mask_scene_test.cpp: the masks as geometry (`subcull masks`): one cube per voxel
// that culling treats as occupied, where the voxel is, with the child's own voxels and
// those only the stored pattern adds apart.
#include <cstdlib>

#include <gtest/gtest.h>

#include "bvh/bvh.h"
#include "common/error.h"
#include "common/host_memory.h"
#include "cull/culling.h"
#include "cull/mask_scene.h"
#include "render/camera_rays.h"
#include "scene/hair.h"

namespace subcull {
namespace {

// The child records at `level` below the root, found by a recursive walk (mask_scene()
// walks breadth first).
void collect(const WideBvh& bvh, std::uint32_t ref, std::uint32_t depth, std::uint32_t level,
             std::vector<std::uint32_t>& out) {
  for (std::uint32_t r = gpu::inner_first(ref); r < gpu::inner_first(ref) + gpu::inner_count(ref); ++r) {
    if (depth == level) out.push_back(r);
    else if (!gpu::is_leaf(bvh.children[r].ref)) collect(bvh, bvh.children[r].ref, depth + 1, level, out);
  }
}

// The cubes of a mask scene: every 12 triangles of a voxel material span 8 vertices.
struct Cube {
  Aabb box;
  std::uint32_t material;
};
std::vector<Cube> cubes_of(const Scene& scene) {
  std::vector<Cube> cubes;
  std::size_t cube_triangles = 0;  // the subtrees' triangles come between the cubes
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.material_ids[t] == kTriangleMaterial) continue;
    if (cube_triangles++ % 12 == 0) cubes.push_back({Aabb{}, scene.material_ids[t]});
    EXPECT_EQ(cubes.back().material, scene.material_ids[t]) << "a cube of two materials, triangle " << t;
    for (int k = 0; k < 3; ++k) cubes.back().box.grow(scene.positions[scene.triangles[t][k]]);
  }
  return cubes;
}

int popcount_outside(const VoxelMask& stored, const VoxelMask& own) {
  int n = 0;
  for (int w = 0; w < kMaskWords; ++w) n += std::popcount(stored.words[w] & ~own.words[w]);
  return n;
}

TEST(MaskScene, ACubePerVoxelOfEachMaskAtItsPlaceAroundTheSubtreesTriangles) {
  const Scene hair = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(hair);
  for (const auto& [kind, res] : {std::pair{CodebookKind::frequency, 4}, std::pair{CodebookKind::optimized, 4},
                                  std::pair{CodebookKind::optimized, 6}}) {
    CullConfig config;
    config.codebook = kind;
    config.res = res;
    const CullData cull = build_cull_data(bvh, config, 2);
    for (std::uint32_t level : {0u, 2u}) {
      SCOPED_TRACE(config.name() + ", level " + std::to_string(level));
      std::vector<std::uint32_t> records;
      collect(bvh, bvh.root, 0, level, records);
      std::uint64_t own = 0, added = 0, triangles = 0;
      for (std::uint32_t r : records) {
        own += std::uint64_t(cull.masks[r].count());
        added += std::uint64_t(popcount_outside(cull.child_mask(r, bvh.children[r]), cull.masks[r]));
        triangles += subtree_triangles(bvh, bvh.children[r].ref).count;
      }
      MaskSceneSummary s;
      const Scene scene = mask_scene(bvh, cull, {.level = level, .gap = 0.0f, .triangles = true}, &s);
      EXPECT_EQ(s.children, records.size());
      EXPECT_EQ(s.voxels, own);
      EXPECT_EQ(s.stored_voxels, own + added);
      EXPECT_EQ(s.triangles, triangles);
      const std::vector<Cube> cubes = cubes_of(scene);
      std::uint64_t own_cubes = 0;
      for (const Cube& c : cubes) own_cubes += c.material == kMaskVoxelMaterial;
      EXPECT_EQ(own_cubes, own);
      EXPECT_EQ(cubes.size(), own + added);
      EXPECT_EQ(scene.triangle_count(), 12 * cubes.size() + triangles);
      // Each triangle's centroid lies in a cube of the own masks: the cubes stand where
      // the voxels its triangles touch are. Voxels have no common size, so the slack is
      // relative to the scene.
      const float slack = 1e-5f * glm::length(hair.bounds().hi - hair.bounds().lo);
      std::size_t outside = 0;
      for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
        if (scene.material_ids[t] != kTriangleMaterial) continue;
        const glm::uvec3 f = scene.triangles[t];
        const glm::vec3 c = (scene.positions[f.x] + scene.positions[f.y] + scene.positions[f.z]) / 3.0f;
        bool inside = false;
        for (const Cube& cube : cubes)
          inside = inside || (cube.material == kMaskVoxelMaterial && glm::all(glm::greaterThanEqual(c, cube.box.lo - slack)) &&
                              glm::all(glm::lessThanEqual(c, cube.box.hi + slack)));
        outside += !inside;
      }
      EXPECT_EQ(outside, 0u);
      if (kind == CodebookKind::frequency && level == 2) {
        EXPECT_GT(added, 0u) << "the codebook adds no voxel here";
      }

      // The gap shrinks every cube about its centre.
      const std::vector<Cube> apart = cubes_of(mask_scene(bvh, cull, {.level = level, .gap = 0.25f}));
      ASSERT_EQ(apart.size(), cubes.size());
      for (std::size_t i = 0; i < cubes.size(); ++i) {
        const glm::vec3 e = cubes[i].box.hi - cubes[i].box.lo, f = apart[i].box.hi - apart[i].box.lo;
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(f[a], 0.5f * e[a], 1e-4f * e[a]) << "cube " << i;
        EXPECT_LT(glm::length(cubes[i].box.center() - apart[i].box.center()), 1e-4f * glm::length(e)) << "cube " << i;
      }
    }
  }
}

// --levels: every level's counts, as mask_scene() gives them level by level.
TEST(MaskScene, LevelCountsAreThoseOfEachLevelsScene) {
  const Scene hair = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(hair);
  CullConfig config;
  config.codebook = CodebookKind::frequency;
  const CullData cull = build_cull_data(bvh, config, 2);
  const std::vector<MaskSceneSummary> levels = mask_levels(bvh, cull);
  ASSERT_EQ(levels.size(), bvh.stats.depth);
  std::uint64_t children = 0, leaves = 0;
  for (std::uint32_t l = 0; l < levels.size(); ++l) {
    MaskSceneSummary s;
    mask_scene(bvh, cull, {.level = l, .gap = 0.1f}, &s);
    EXPECT_EQ(levels[l].children, s.children) << l;
    EXPECT_EQ(levels[l].leaves, s.leaves) << l;
    EXPECT_EQ(levels[l].maskable, s.maskable) << l;
    EXPECT_EQ(levels[l].voxels, s.voxels) << l;
    EXPECT_EQ(levels[l].stored_voxels, s.stored_voxels) << l;
    EXPECT_GE(levels[l].stored_voxels, levels[l].voxels) << l;
    children += levels[l].children;
    leaves += levels[l].leaves;
  }
  EXPECT_EQ(children, bvh.children.size());
  EXPECT_EQ(leaves, bvh.stats.leaves);
}

TEST(MaskScene, RawMasksAddNothingAndBadRequestsAreRefused) {
  const Scene hair = make_hair_scene(HairStyle::straight);
  const WideBvh bvh = build_wide_bvh(hair);
  CullConfig raw;
  raw.compressed = false;
  MaskSceneSummary s;
  const Scene scene = mask_scene(bvh, build_cull_data(bvh, raw, 2), {.level = 1}, &s);
  EXPECT_GT(s.voxels, 0u);
  EXPECT_EQ(s.stored_voxels, s.voxels);
  for (std::uint32_t m : scene.material_ids) EXPECT_EQ(m, kMaskVoxelMaterial);

  CullData released = build_cull_data(bvh, CullConfig{}, 2);
  EXPECT_NO_THROW(mask_scene(bvh, released, {}));
  released.release_encoded_masks();
  EXPECT_THROW(mask_scene(bvh, released, {}), RuntimeError);
  EXPECT_THROW(mask_scene(bvh, build_cull_data(bvh, CullConfig{.ray_mask = RayMaskMode::none}, 2), {}), InputError);
  const CullData cull = build_cull_data(bvh, CullConfig{}, 2);
  EXPECT_THROW(mask_scene(bvh, cull, {.gap = 0.5f}), InputError);
  EXPECT_THROW(mask_scene(bvh, cull, {.gap = -0.1f}), InputError);
  try {
    mask_scene(bvh, cull, {.level = bvh.stats.depth});
    ADD_FAILURE() << "a level below the deepest node";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no child boxes at level " + std::to_string(bvh.stats.depth) +
                                         " (the tree has levels 0.." + std::to_string(bvh.stats.depth - 1) + ")"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(mask_scene(bvh, cull, {.level = bvh.stats.depth - 1}));

  // Cubes past the host memory are refused before they are made: a budget of what is
  // resident now plus 64 KiB, where level 3's cubes need megabytes.
  const std::optional<std::uint64_t> resident = process_status_bytes("VmRSS");
  ASSERT_TRUE(resident);
  setenv("SUBCULL_HOST_MEMORY", std::to_string(*resident + (64 << 10)).c_str(), 1);
  try {
    mask_scene(bvh, cull, {.level = 3});
    ADD_FAILURE() << "cubes past the budget";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("too large for the host memory: the mask cubes of level 3 ("), std::string::npos)
        << e.what();
  }
  unsetenv("SUBCULL_HOST_MEMORY");
  EXPECT_NO_THROW(mask_scene(bvh, cull, {.level = 3}));
}

// The culling of one ray as geometry: the boxes the traversal culled, each with its
// mask's cubes and the ray's. Along the ray's segment through each culled box, every
// point lies in a cube of the ray's mask and strictly inside no cube of a mask: the ray
// passes only through voxels that its mask holds and its boxes' masks do not.
TEST(RayCullScene, TheRayCrossesItsMasksVoxelsAndNoneOfTheCulledBoxesMasks) {
  const Scene hair = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(hair);
  const CullData cull = build_cull_data(bvh, CullConfig{}, 2);
  const CullData none = build_cull_data(bvh, CullConfig{.ray_mask = RayMaskMode::none}, 2);
  const Camera camera = scene_camera(hair, 1.0f);
  const CameraFrame frame(camera, 24, 24);
  std::uint64_t culled = 0;
  gpu::Ray culled_ray{};  // one that some box culled
  for (std::uint32_t py = 0; py < 24; ++py)
    for (std::uint32_t px = 0; px < 24; ++px) {
      SCOPED_TRACE("pixel " + std::to_string(px) + "," + std::to_string(py));
      const gpu::Ray ray = frame.ray(float(px) + 0.5f, float(py) + 0.5f, 24, 24);
      RayCullSummary s;
      const Scene scene = ray_cull_scene(bvh, cull, ray, {.gap = 0.0f, .triangles = true}, &s);
      TraceCounters with, without;
      std::vector<std::uint32_t> culled_records;
      const RayCuller culler(bvh, cull, ray);
      const gpu::Hit hit = closest_hit_filtered(bvh, ray, with, [&](std::uint32_t r, float t_entry, float t_exit) {
        const bool keep = culler(r, t_entry, t_exit);
        if (!keep) culled_records.push_back(r);
        return keep;
      });
      EXPECT_EQ(s.culled, with.children_culled);
      EXPECT_EQ(s.culled, culled_records.size());
      EXPECT_EQ(s.hit.t, hit.t);
      EXPECT_EQ(s.hit.prim, hit.prim);
      const gpu::Hit plain = closest_hit_filtered(bvh, ray, without, RayCuller(bvh, none, ray));
      EXPECT_EQ(s.hit.prim, plain.prim);
      culled += s.culled;
      if (s.culled > 0) culled_ray = ray;

      const std::vector<Cube> cubes = cubes_of(scene);
      std::uint64_t mask_cubes = 0, ray_cubes = 0;
      for (const Cube& c : cubes) {
        mask_cubes += c.material == kMaskVoxelMaterial;
        ray_cubes += c.material == kRayVoxelMaterial;
      }
      EXPECT_EQ(mask_cubes, s.voxels);
      EXPECT_EQ(ray_cubes, s.ray_voxels);
      EXPECT_EQ(s.triangles > 0, s.culled > 0);
      // The segment through each culled box's grid, sampled away from its faces.
      for (std::uint32_t record : culled_records) {
        const Aabb grid = mask_grid_box(bvh.children[record]);
        gpu::BvhChild box{};
        box.lo = grid.lo;
        box.hi = grid.hi;
        float t0 = 0.0f, t1 = 0.0f;
        ASSERT_TRUE(intersect_box(SlabRay(ray), box, ray.tmin, ray.tmax, t0, t1)) << record;
        const glm::vec3 slack = 1e-3f * (grid.hi - grid.lo);
        for (int k = 0; k <= 100; ++k) {
          const glm::vec3 p = ray.origin + (t0 + (t1 - t0) * float(k) / 100.0f) * ray.dir;
          if (!glm::all(glm::greaterThan(p, grid.lo + slack)) || !glm::all(glm::lessThan(p, grid.hi - slack))) continue;
          bool in_ray_cube = false;
          for (const Cube& c : cubes) {
            const bool inside = glm::all(glm::greaterThanEqual(p, c.box.lo - slack)) &&
                                glm::all(glm::lessThanEqual(p, c.box.hi + slack));
            const bool strictly = glm::all(glm::greaterThan(p, c.box.lo + slack)) &&
                                  glm::all(glm::lessThan(p, c.box.hi - slack));
            if (c.material == kRayVoxelMaterial) in_ray_cube = in_ray_cube || inside;
            EXPECT_FALSE(c.material == kMaskVoxelMaterial && strictly) << "record " << record << " sample " << k;
          }
          EXPECT_TRUE(in_ray_cube) << "record " << record << " sample " << k;
        }
      }
    }
  EXPECT_GT(culled, 20u) << "too few culled boxes to test";
  // It reads what the traversal reads: the same without the raw masks a codebook encodes.
  CullData released = cull;
  released.release_encoded_masks();
  RayCullSummary s;
  EXPECT_EQ(ray_cull_scene(bvh, released, culled_ray, {}, &s).positions,
            ray_cull_scene(bvh, cull, culled_ray, {}).positions);
  EXPECT_GT(s.culled, 0u);
}

}  // namespace
}  // namespace subcull
