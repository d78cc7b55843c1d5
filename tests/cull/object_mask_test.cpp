// Object masks: the separable voxelization against a plain per-voxel separating-axis
// test, points of the triangle always covered, and the mapped (approximated) masks.
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "bvh/bvh.h"
#include "common/error.h"
#include "cull/culling.h"
#include "cull/object_masks.h"
#include "scene/hair.h"
#include "bvh/test_scenes.h"

namespace subcull {
namespace {

// The plain test: the triangle (in grid units) against every voxel grown by `grow`,
// on all 13 separating axes, in double.
VoxelMask reference_mask(const glm::vec3& lo, const glm::vec3& hi, int res, double grow,
                         const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  using glm::dvec3;
  const dvec3 scale = double(res) / (dvec3(hi) - dvec3(lo));
  const dvec3 p[3] = {(dvec3(a) - dvec3(lo)) * scale, (dvec3(b) - dvec3(lo)) * scale,
                      (dvec3(c) - dvec3(lo)) * scale};
  const dvec3 e[3] = {p[1] - p[0], p[2] - p[1], p[0] - p[2]};
  std::vector<dvec3> axes = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, glm::cross(e[0], e[1])};
  for (const dvec3& edge : e)
    for (const dvec3& u : {dvec3(1, 0, 0), dvec3(0, 1, 0), dvec3(0, 0, 1)}) axes.push_back(glm::cross(u, edge));
  VoxelMask m;
  for (int z = 0; z < res; ++z)
    for (int y = 0; y < res; ++y)
      for (int x = 0; x < res; ++x) {
        const dvec3 center(x + 0.5, y + 0.5, z + 0.5);
        const double half = 0.5 + grow;
        bool separated = false;
        for (const dvec3& n : axes) {
          const double r = half * (std::abs(n.x) + std::abs(n.y) + std::abs(n.z));
          const double d0 = glm::dot(n, p[0] - center), d1 = glm::dot(n, p[1] - center),
                       d2 = glm::dot(n, p[2] - center);
          if (std::min({d0, d1, d2}) > r || std::max({d0, d1, d2}) < -r) separated = true;
        }
        if (!separated) m.set(voxel_index(res, x, y, z));
      }
  return m;
}

// Random triangles of every kind the voxelizer special-cases: large ones, small ones
// inside one cell on one, two or three axes, slivers, axis-aligned and degenerate
// (collinear or repeated vertices) ones.
struct TriangleCase {
  glm::vec3 lo, hi, a, b, c;
};

TriangleCase random_case(std::mt19937& rng, int kind) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  TriangleCase t;
  t.lo = glm::vec3(u(rng) * 10 - 5, u(rng) * 10 - 5, u(rng) * 10 - 5);
  t.hi = t.lo + glm::vec3(0.01f + u(rng), 0.01f + u(rng), 0.01f + u(rng));
  auto inside = [&] { return t.lo + glm::vec3(u(rng), u(rng), u(rng)) * (t.hi - t.lo); };
  t.a = inside();
  const float size = kind == 0 ? 1.0f : kind == 1 ? 0.3f : kind == 2 ? 0.05f : 0.01f;
  auto near_a = [&] {
    const glm::vec3 p = t.a + (glm::vec3(u(rng), u(rng), u(rng)) - 0.5f) * size * (t.hi - t.lo);
    return glm::clamp(p, t.lo, t.hi);
  };
  t.b = kind == 0 ? inside() : near_a();
  t.c = kind == 0 ? inside() : near_a();
  switch (rng() % 6) {
    case 0: t.c.z = t.b.z = t.a.z; break;                    // in a z plane
    case 1: t.c = t.a + 0.37f * (t.b - t.a); break;          // collinear
    case 2: t.c = t.b; break;                                // two equal vertices
    case 3: t.c = glm::mix(t.a, t.b, 0.5f) + 1e-4f * (t.hi - t.lo); break;  // sliver
    default: break;
  }
  return t;
}

// Every R from 2 to 6: one, two and three groups of rows in the voxelizer's vectors.
// Both versions of its machine code (AVX2 where the CPU has it, SSE2) give the same
// masks.
TEST(ObjectMask, SeparableTestEqualsThePerVoxelSeparatingAxisTest) {
  std::mt19937 rng(5);
  int differing = 0, trials = 0;
  for (int res = 2; res <= kMaxGridRes; ++res)
    for (int n = 0; n < 24000; ++n) {
      const TriangleCase t = random_case(rng, n % 4);
      VoxelMask fast, portable;
      add_triangle(fast, t.lo, t.hi, res, 1.0 / 32.0, t.a, t.b, t.c);
      add_triangle(portable, t.lo, t.hi, res, 1.0 / 32.0, t.a, t.b, t.c, MaskCode::portable);
      ASSERT_EQ(fast, portable) << "R=" << res << " trial " << n;
      const VoxelMask slow = reference_mask(t.lo, t.hi, res, 1.0 / 32.0, t.a, t.b, t.c);
      // Rounding may only add voxels that touch the grown boundary within 1e-6.
      const VoxelMask loose = reference_mask(t.lo, t.hi, res, 1.0 / 32.0 + 1e-6, t.a, t.b, t.c);
      ++trials;
      if (!(fast == slow)) ++differing;
      ASSERT_TRUE(slow.subset_of(fast)) << "R=" << res << " trial " << n;
      ASSERT_TRUE(fast.subset_of(loose)) << "R=" << res << " trial " << n;
    }
  EXPECT_LE(differing, trials / 10000) << differing << " of " << trials << " masks differ";
}

// Whether a triangle has a vertex beyond kLaneReach voxels of its grid (or one not a
// number): voxelize_triangles() then gives it add_triangle()'s mask itself.
bool reaches_far(const GridTriangle& t, int res) {
  for (const glm::vec3& v : {t.v0, t.v1, t.v2})
    for (int a = 0; a < 3; ++a)
      if (!(std::abs((double(v[a]) - t.lo[a]) * res / (double(t.hi[a]) - t.lo[a])) <= kLaneReach)) return true;
  return false;
}

// What voxelize_triangles() gives a triangle against add_triangle(): up to R = 4 it
// works in float with the margin kLaneMargin, so it may set voxels within that margin
// more (within the mask of the triangle grown by twice the margin), never fewer.
// Returns whether the two differ.
bool expect_within_lane_margin(const VoxelMask& lanes, const GridTriangle& t, int res, double tolerance,
                               const std::string& where, MaskCode code = MaskCode::fastest) {
  VoxelMask alone, wider;
  add_triangle(alone, t.lo, t.hi, res, tolerance, t.v0, t.v1, t.v2, code);
  if (res > kMaxLaneGridRes || reaches_far(t, res)) {
    EXPECT_EQ(lanes, alone) << where << " (in double)";
    return false;
  }
  add_triangle(wider, t.lo, t.hi, res, tolerance + 2 * kLaneMargin, t.v0, t.v1, t.v2, code);
  EXPECT_TRUE(alone.subset_of(lanes)) << where << ": float dropped a voxel";
  EXPECT_TRUE(lanes.subset_of(wider)) << where << ": a voxel beyond the margin";
  return !(lanes == alone);
}

// voxelize_triangles() runs the triangles side by side, each in its own grid: every
// lane must give the mask the rows kernel gives that triangle alone, within the float
// margin, whatever its neighbours, for every kind of triangle the rows kernel
// special-cases and for non-finite vertices; groups that do not fill the lanes too.
// The margin's voxels are rare; far triangles take the rows kernel's own mask.
TEST(ObjectMask, TrianglesSideBySideEqualEachVoxelizedAloneWithinTheFloatMargin) {
  std::mt19937 rng(17);
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN(), kInf = std::numeric_limits<float>::infinity();
  std::size_t lane_masks = 0, differing = 0, far = 0;
  for (int res = 2; res <= kMaxGridRes; ++res)
    for (int group = 0; group < 2500; ++group) {
      std::vector<GridTriangle> tris;
      const std::size_t n = 1 + rng() % 19;
      for (std::size_t i = 0; i < n; ++i) {
        const TriangleCase t = random_case(rng, int(rng() % 4));
        GridTriangle g{t.lo, t.hi, t.a, t.b, t.c};
        switch (rng() % 40) {
          case 0: g.v1.y = kNaN; break;
          case 1: g.v2.x = kInf; break;
          case 2: g.hi = g.lo; break;                         // no extent: a division by zero
          case 3: g.v0 = g.v1 = g.v2 = t.lo; break;           // a point, at a corner
          case 4: g.v0 = g.v1 = g.v2 = t.lo - 1.0f; break;    // outside the grid
          case 5:                                             // across the grid, far beyond it
            for (glm::vec3* v : {&g.v0, &g.v1, &g.v2}) *v = (t.lo + t.hi) * 0.5f + (*v - t.lo) * 1000.0f;
            break;
          default: break;
        }
        tris.push_back(g);
      }
      for (MaskCode code : {MaskCode::fastest, MaskCode::portable}) {
        std::vector<VoxelMask> side_by_side(n + 1);
        side_by_side[n].set(0);  // past the triangles: must stay as it is
        voxelize_triangles(tris, res, 1.0 / 64.0, side_by_side, code);
        for (std::size_t i = 0; i < n; ++i) {
          const std::string where = "R=" + std::to_string(res) + " group " + std::to_string(group) + " triangle " +
                                    std::to_string(i) + " of " + std::to_string(n) +
                                    (code == MaskCode::portable ? " (SSE2)" : "");
          differing += expect_within_lane_margin(side_by_side[i], tris[i], res, 1.0 / 64.0, where, code);
          if (res <= kMaxLaneGridRes) ++lane_masks, far += reaches_far(tris[i], res);
          if (::testing::Test::HasFailure()) return;
        }
        VoxelMask untouched;
        untouched.set(0);
        ASSERT_EQ(side_by_side[n], untouched);
      }
    }
  EXPECT_GT(far, lane_masks / 100) << "far triangles";
  EXPECT_LE(differing, lane_masks / 1000) << differing << " of " << lane_masks << " masks differ";
}

TEST(ObjectMask, EveryPointOfTheTriangleIsInASetVoxel) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int n = 0; n < 5000; ++n) {
    const int res = 2 + n % 5;
    const glm::vec3 lo(-1.0f), hi(1.0f + u(rng), 1.0f, 0.5f + u(rng));
    auto inside = [&] { return lo + glm::vec3(u(rng), u(rng), u(rng)) * (hi - lo); };
    const glm::vec3 a = inside(), b = inside(), c = inside();
    VoxelMask m;
    add_triangle(m, lo, hi, res, 0.0, a, b, c);
    for (int s = 0; s < 50; ++s) {
      float w1 = u(rng), w2 = u(rng);
      if (w1 + w2 > 1.0f) w1 = 1.0f - w1, w2 = 1.0f - w2;
      const glm::vec3 p = a + w1 * (b - a) + w2 * (c - a);
      const glm::vec3 g = (p - lo) / (hi - lo) * float(res);
      const int x = std::clamp(int(g.x), 0, res - 1), y = std::clamp(int(g.y), 0, res - 1),
                z = std::clamp(int(g.z), 0, res - 1);
      ASSERT_TRUE(m.test(voxel_index(res, x, y, z))) << "R=" << res << " trial " << n;
    }
  }
}

// The mask grid of a box: thin axes (under 2^-7 of the longest) grown by 2^-8 of the
// longest on both sides, the others left as they are; a point box or one whose extent
// overflows has no grid.
TEST(MaskGridBox, GrowsOnlyThinAxesAndHoldsTheBox) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Flat on z: z grows by 8 / 256 on each side, x and y stay.
  Aabb g = mask_grid_box(glm::vec3(0, 0, 5), glm::vec3(8, 2, 5));
  EXPECT_EQ(g.lo, glm::vec3(0, 0, 5.0f - 0.03125f));
  EXPECT_EQ(g.hi, glm::vec3(8, 2, 5.0f + 0.03125f));
  EXPECT_TRUE(maskable(g));
  EXPECT_FALSE(maskable(Aabb{glm::vec3(0, 0, 5), glm::vec3(8, 2, 5)}));
  // Just under and at the threshold (2 * pad = 1/16 of 8 = 0.0625 on y).
  g = mask_grid_box(glm::vec3(0), glm::vec3(8, 0.0624f, 1));
  EXPECT_EQ(g.lo.y, -0.03125f);
  EXPECT_EQ(g.hi.y, 0.0624f + 0.03125f);
  g = mask_grid_box(glm::vec3(0), glm::vec3(8, 0.0625f, 1));
  EXPECT_EQ(g.lo, glm::vec3(0));
  EXPECT_EQ(g.hi, glm::vec3(8, 0.0625f, 1));
  // Thin on two axes: a sliver along x.
  g = mask_grid_box(glm::vec3(1, 1, 1), glm::vec3(3, 1, 1.001f));
  EXPECT_LT(g.lo.y, 1.0f);
  EXPECT_LT(g.lo.z, 1.0f);
  EXPECT_EQ(g.lo.x, 1.0f);
  EXPECT_TRUE(maskable(g));
  // A point has nothing to grow by; a box wider than float has no finite grid.
  EXPECT_FALSE(maskable(mask_grid_box(glm::vec3(2), glm::vec3(2))));
  EXPECT_FALSE(maskable(mask_grid_box(glm::vec3(-3e38f, 0, 0), glm::vec3(3e38f, 1, 0))));
  EXPECT_FALSE(maskable(Aabb{glm::vec3(0), glm::vec3(kInf, 1, 1)}));
  // Random boxes, some flat, some huge: the grid always holds the box.
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int n = 0; n < 100000; ++n) {
    const float scale = std::pow(10.0f, 30.0f * u(rng));
    glm::vec3 lo(u(rng), u(rng), u(rng)), hi = lo;
    for (int a = 0; a < 3; ++a) hi[a] += n % 4 == a ? 0.0f : std::abs(u(rng)) * std::pow(10.0f, 3.0f * u(rng));
    lo *= scale;
    hi *= scale;
    g = mask_grid_box(lo, hi);
    ASSERT_TRUE(g.contains(Aabb{lo, hi})) << n;
  }
}

// The tree build prunes descendants inside one voxel; the result must equal every
// triangle of the subtree voxelized on its own in the child's mask grid (the leaves'
// masks, voxelized side by side in float, within the float margin). The flat grid
// has boxes of no depth (every one grown into a mask grid), the hair of every shape.
TEST(ObjectMask, TreeMasksEqualTheirTrianglesVoxelizedOneByOne) {
  for (const Scene& scene : {make_hair_scene(HairStyle::curly), test::flat_grid(40, 5)}) {
    const WideBvh bvh = build_wide_bvh(scene);
    std::size_t grown = 0;
    for (const gpu::BvhChild& child : bvh.children) {
      ASSERT_TRUE(mask_grid_box(child).contains(Aabb{child.lo, child.hi}));
      grown += has_grown_grid(child);
    }
    if (scene.source == "grid") {
      EXPECT_EQ(grown, bvh.children.size()) << "every box of a plane is flat";
    }
    for (int res : {4, 6}) {
      const MaskArray masks = build_object_masks(bvh, {.res = res});
      ASSERT_EQ(masks.size(), bvh.children.size());
      std::size_t sparse = 0, differing = 0;
      for (std::size_t i = 0; i < masks.size(); ++i) {
        const gpu::BvhChild& child = bvh.children[i];
        const Aabb g = mask_grid_box(child);
        VoxelMask direct, wider;
        const TriangleRange range = subtree_triangles(bvh, child.ref);
        for (std::uint32_t t = range.first; t < range.first + range.count; ++t) {
          const gpu::Triangle& tri = bvh.triangles[t];
          add_triangle(direct, g.lo, g.hi, res, kMaskTolerance, tri.v0, tri.v1, tri.v2);
          add_triangle(wider, g.lo, g.hi, res, kMaskTolerance + 2 * kLaneMargin, tri.v0, tri.v1, tri.v2);
        }
        const std::string where = scene.source + " R=" + std::to_string(res) + " record " + std::to_string(i);
        if (gpu::is_leaf(child.ref) && res <= kMaxLaneGridRes) {  // voxelize_triangles(), in float
          ASSERT_TRUE(direct.subset_of(masks[i])) << where;
          ASSERT_TRUE(masks[i].subset_of(wider)) << where;
          differing += !(masks[i] == direct);
        } else {
          ASSERT_EQ(masks[i], direct) << where;
        }
        sparse += masks[i].count() <= res * res * 2;
      }
      // In its grown grid a plane takes the middle layers: at most 2 of R.
      if (scene.source == "grid") {
        EXPECT_EQ(sparse, masks.size()) << "R=" << res;
      }
      // The margin is 1/156 of the tolerance: it widens few masks (0.4% of the curly
      // hair's at R = 4, by a voxel or two).
      EXPECT_LE(differing, masks.size() / 100) << scene.source << " R=" << res << ": leaves the float margin widened";
    }
  }
}

// Triangle masks (the extension): each is its triangle alone in its leaf's mask grid,
// and a leaf's triangle masks make up its exact mask, for any thread count.
TEST(TriangleMasks, EachIsItsTriangleInItsLeafsGridAndTogetherTheLeafsMask) {
  for (const Scene& scene : {make_hair_scene(HairStyle::curly), test::flat_grid(40, 5)}) {
    const WideBvh bvh = build_wide_bvh(scene);
    for (int res : {4, 6}) {
      const MaskArray leaf_masks = build_object_masks(bvh, {.res = res});
      std::vector<std::uint32_t> leaf_of;
      const MaskArray masks = build_triangle_masks(bvh, {.res = res, .threads = 3}, &leaf_of);
      ASSERT_EQ(masks.size(), bvh.triangles.size());
      EXPECT_EQ(build_triangle_masks(bvh, {.res = res, .threads = 1}), masks) << "thread count";
      std::size_t leaves = 0, partial = 0;
      for (std::uint32_t i = 0; i < bvh.children.size(); ++i) {
        const gpu::BvhChild& child = bvh.children[i];
        if (!gpu::is_leaf(child.ref)) continue;
        ++leaves;
        const Aabb g = mask_grid_box(child);
        VoxelMask together;
        for (std::uint32_t t = gpu::leaf_first(child.ref); t < gpu::leaf_first(child.ref) + gpu::leaf_count(child.ref); ++t) {
          ASSERT_EQ(leaf_of[t], i) << "triangle " << t;
          const gpu::Triangle& tri = bvh.triangles[t];
          expect_within_lane_margin(masks[t], {g.lo, g.hi, tri.v0, tri.v1, tri.v2}, res, kMaskTolerance,
                                    scene.source + " R=" + std::to_string(res) + " triangle " + std::to_string(t));
          ASSERT_FALSE(::testing::Test::HasFailure());
          together |= masks[t];
          partial += !(masks[t] == leaf_masks[i]);
        }
        ASSERT_EQ(together, leaf_masks[i]) << scene.source << " R=" << res << " leaf record " << i;
      }
      EXPECT_GT(leaves, 100u);
      // Leaves of several triangles: a triangle's own mask is usually less than its leaf's.
      EXPECT_GT(partial, bvh.triangles.size() / 4) << scene.source << " R=" << res;
    }
  }
}

// The builds split the tree among threads (the approximated one bottom-up, each mask
// after the masks it maps): any thread count gives the masks of one thread.
TEST(ObjectMask, MasksDoNotDependOnTheThreadCount) {
  const Scene scene = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(scene);
  for (const auto& [build, depth] : {std::pair{MaskBuild::exact, 1}, std::pair{MaskBuild::approx, 1},
                                     std::pair{MaskBuild::approx, 3}}) {
    const ObjectMaskOptions one{.res = 4, .build = build, .approx_depth = depth, .threads = 1};
    const MaskArray reference = build_object_masks(bvh, one);
    for (std::uint32_t threads : {2u, 3u, 8u}) {
      ObjectMaskOptions options = one;
      options.threads = threads;
      EXPECT_EQ(build_object_masks(bvh, options), reference) << mask_build_name(build, depth) << ", " << threads;
    }
  }
}

// A set cancel flag stops every builder with BuildCancelled (the viewer drops builds
// so); a clear one changes no mask.
TEST(ObjectMask, ACancelFlagStopsTheBuildsAndAClearOneChangesNothing) {
  const Scene scene = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(scene);
  std::atomic<bool> cancel{true};
  for (const auto& [build, depth] : {std::pair{MaskBuild::exact, 1}, std::pair{MaskBuild::approx, 1}}) {
    ObjectMaskOptions options{.res = 4, .build = build, .approx_depth = depth, .threads = 2, .cancel = &cancel};
    EXPECT_THROW(build_object_masks(bvh, options), BuildCancelled) << mask_build_name(build, depth);
    EXPECT_THROW(build_triangle_masks(bvh, options), BuildCancelled) << mask_build_name(build, depth);
    cancel = false;
    const MaskArray masks = build_object_masks(bvh, options);
    options.cancel = nullptr;
    EXPECT_EQ(masks, build_object_masks(bvh, options)) << mask_build_name(build, depth);
    cancel = true;
  }
  CullConfig config;
  config.ray_mask = RayMaskMode::lut;
  config.triangle_masks = true;
  EXPECT_THROW(build_cull_data(bvh, config, 2, &cancel), BuildCancelled);
  cancel = false;
  const CullData built = build_cull_data(bvh, config, 2, &cancel);
  EXPECT_EQ(built.codes, build_cull_data(bvh, config, 2).codes);
}

// The same culling data, field by field (timings apart).
void expect_same_cull(const CullData& a, const CullData& b, const std::string& what) {
  EXPECT_EQ(a.config.name(), b.config.name()) << what;
  EXPECT_EQ(a.masks, b.masks) << what;
  EXPECT_EQ(a.codes, b.codes) << what;
  EXPECT_EQ(a.codebook.tables, b.codebook.tables) << what;
  EXPECT_EQ(a.triangle_masks, b.triangle_masks) << what;
  EXPECT_EQ(a.triangle_context, b.triangle_context) << what;
  EXPECT_EQ(a.triangle_codes, b.triangle_codes) << what;
  EXPECT_EQ(a.triangle_codebook.tables, b.triangle_codebook.tables) << what;
  EXPECT_EQ(a.mask_bytes() + a.triangle_mask_bytes(), b.mask_bytes() + b.triangle_mask_bytes()) << what;
}

// The bench and the viewer derive a "+tri" configuration from its twin and back:
// each way gives what a build of that configuration gives.
TEST(TriangleMasks, AddedToTheirTwinOrDroppedTheyEqualTheBuildOfThatConfiguration) {
  const Scene scene = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(scene);
  for (int storage = 0; storage < 3; ++storage) {
    CullConfig twin;
    twin.compressed = storage != 0;
    twin.codebook = storage == 1 ? CodebookKind::frequency : CodebookKind::optimized;
    twin.build = storage == 2 ? MaskBuild::approx : MaskBuild::exact;
    CullConfig tri = twin;
    tri.triangle_masks = true;
    const CullData built_twin = build_cull_data(bvh, twin, 2);
    const CullData built_tri = build_cull_data(bvh, tri, 2);
    ASSERT_FALSE(built_tri.triangle_masks.empty()) << tri.name();
    const CullData added = add_triangle_masks(built_twin, bvh, 2);
    expect_same_cull(added, built_tri, "added: " + tri.name());
    EXPECT_GT(added.triangle_seconds, 0.0) << tri.name();
    CullData dropped = built_tri;
    dropped.drop_triangle_masks();
    expect_same_cull(dropped, built_twin, "dropped: " + twin.name());
    EXPECT_EQ(dropped.triangle_seconds, 0.0) << twin.name();
  }
  EXPECT_THROW(add_triangle_masks(build_cull_data(bvh, CullConfig{.triangle_masks = true}, 2), bvh), RuntimeError);
  std::atomic<bool> cancel{true};
  EXPECT_THROW(add_triangle_masks(build_cull_data(bvh, CullConfig{}, 2), bvh, 2, &cancel), BuildCancelled);
}

// The plain mapping: every outer voxel whose closed box, grown by `grow`, touches the
// closed box of a set inner voxel, one voxel pair at a time.
VoxelMask reference_mapped_mask(const glm::vec3& lo, const glm::vec3& hi, int res, double grow,
                                const VoxelMask& inner, const glm::vec3& inner_lo,
                                const glm::vec3& inner_hi) {
  using glm::dvec3;
  const dvec3 scale = double(res) / (dvec3(hi) - dvec3(lo));
  const dvec3 base = (dvec3(inner_lo) - dvec3(lo)) * scale;
  const dvec3 step = (dvec3(inner_hi) - dvec3(inner_lo)) / double(res) * scale;
  VoxelMask m;
  for (int i = 0; i < res * res * res; ++i) {
    if (!inner.test(i)) continue;
    const int in[3] = {i % res, i / res % res, i / (res * res)};
    for (int o = 0; o < res * res * res; ++o) {
      const int out[3] = {o % res, o / res % res, o / (res * res)};
      bool touches = true;
      for (int a = 0; a < 3; ++a) {
        const double g0 = base[a] + step[a] * in[a], g1 = base[a] + step[a] * (in[a] + 1);
        touches = touches && out[a] <= g1 + grow && out[a] + 1 >= g0 - grow;
      }
      if (touches) m.set(o);
    }
  }
  return m;
}

// Both versions of the machine code (as for the voxelizer) give the same mapping.
TEST(ObjectMask, MappedMaskEqualsThePerVoxelMapping) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int res : {2, 3, 4, 5, 6})
    for (int n = 0; n < 3000; ++n) {
      const glm::vec3 lo(u(rng) * 4 - 2, u(rng) * 4 - 2, u(rng) * 4 - 2);
      const glm::vec3 hi = lo + glm::vec3(0.1f + u(rng), 0.1f + u(rng), 0.1f + u(rng));
      // Mostly inside the outer box, as a child is; sometimes past it, or flat.
      const float reach = n % 8 == 0 ? 1.5f : 1.0f;
      glm::vec3 a = lo + glm::vec3(u(rng), u(rng), u(rng)) * (hi - lo) * reach;
      glm::vec3 b = lo + glm::vec3(u(rng), u(rng), u(rng)) * (hi - lo) * reach;
      glm::vec3 inner_lo = glm::min(a, b), inner_hi = glm::max(a, b);
      if (n % 16 == 1) inner_hi.y = inner_lo.y;
      VoxelMask inner;
      const int density = 1 + int(rng() % 4);  // about 1 in `density` voxels set
      for (int i = 0; i < res * res * res; ++i)
        if (rng() % density == 0) inner.set(i);
      const double tolerance = n % 2 ? 1.0 / 32.0 : 0.0;
      VoxelMask mapped, portable;
      add_mapped_mask(mapped, lo, hi, res, tolerance, inner, inner_lo, inner_hi);
      add_mapped_mask(portable, lo, hi, res, tolerance, inner, inner_lo, inner_hi, MaskCode::portable);
      ASSERT_EQ(mapped, portable) << "R=" << res << " trial " << n;
      const VoxelMask slow = reference_mapped_mask(lo, hi, res, tolerance, inner, inner_lo, inner_hi);
      // The build adds 1e-9 voxels to the tolerance against its own rounding.
      const VoxelMask loose = reference_mapped_mask(lo, hi, res, tolerance + 1e-6, inner, inner_lo, inner_hi);
      ASSERT_TRUE(slow.subset_of(mapped)) << "R=" << res << " trial " << n;
      ASSERT_TRUE(mapped.subset_of(loose)) << "R=" << res << " trial " << n;
    }
}

TEST(ObjectMask, MappedMaskCoversTheChildsVoxels) {
  // A child box in the middle of its parent, its lower-left voxel set: the parent's
  // voxels overlapping that voxel (and no far one) must be set.
  const glm::vec3 plo(0.0f), phi(4.0f), clo(1.0f), chi(3.0f);
  VoxelMask child;
  child.set(voxel_index(4, 0, 0, 0));  // child voxel [1, 1.5]^3 in parent grid units
  VoxelMask parent;
  add_mapped_mask(parent, plo, phi, 4, 0.0, child, clo, chi);
  EXPECT_TRUE(parent.test(voxel_index(4, 1, 1, 1)));
  EXPECT_TRUE(parent.test(voxel_index(4, 0, 0, 0)));  // touches its corner at (1, 1, 1)
  EXPECT_FALSE(parent.test(voxel_index(4, 2, 2, 2)));
  EXPECT_FALSE(parent.test(voxel_index(4, 3, 3, 3)));
  EXPECT_EQ(parent.count(), 8);
}

}  // namespace
}  // namespace subcull
