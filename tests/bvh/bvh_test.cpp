// bvh_test.cpp: the wide BVH build: option checks, invariants, split decisions.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <new>
#include <string>

#include <gtest/gtest.h>

#include "bvh/binary_bvh.h"
#include "bvh/bvh.h"
#include "bvh/bvh_checks.h"
#include "bvh/test_scenes.h"
#include "common/error.h"
#include "scene/scene.h"
#include "test_support.h"

namespace subcull {
namespace {

using test::add_triangle;
using test::check_bvh;
using test::shared_scene_cached;

BvhBuildOptions options_for(std::uint32_t width, std::uint32_t leaf) {
  BvhBuildOptions o;
  o.width = width;
  o.max_leaf_size = leaf;
  return o;
}

// Every width x leaf size the tests sweep.
constexpr std::uint32_t kWidths[] = {2, 4, 8};
constexpr std::uint32_t kLeafSizes[] = {1, 4, 8};

// The greedy collapse only stops short of `width` children when no child can be opened.
std::string check_nodes_full(const WideBvh& bvh) {
  std::string error;
  auto visit = [&](auto&& self, std::uint32_t ref) -> void {
    const std::uint32_t first = gpu::inner_first(ref), count = gpu::inner_count(ref);
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::uint32_t child = bvh.children[first + i].ref;
      if (gpu::is_leaf(child)) continue;
      if (count < bvh.width && error.empty())
        error = "node " + std::to_string(first) + " has " + std::to_string(count) + " children and an inner one";
      self(self, child);
    }
  };
  visit(visit, bvh.root);
  return error;
}

void check_all_configs(const Scene& scene) {
  for (std::uint32_t width : kWidths)
    for (std::uint32_t leaf : kLeafSizes) {
      SCOPED_TRACE("width " + std::to_string(width) + " leaf " + std::to_string(leaf));
      const BvhBuildOptions options = options_for(width, leaf);
      const WideBvh bvh = build_wide_bvh(scene, options);
      EXPECT_EQ(check_bvh(scene, bvh, options), "");
      EXPECT_EQ(check_nodes_full(bvh), "");
    }
}

TEST(BvhOptions, RejectsBadOptionsAndScenes) {
  const Scene scene = test::random_triangles(10, 1);
  for (std::uint32_t width : {0u, 1u, 3u, 5u, 16u})
    EXPECT_THROW(build_wide_bvh(scene, options_for(width, 4)), InputError) << width;
  for (std::uint32_t leaf : {0u, 17u, 100u}) EXPECT_THROW(build_wide_bvh(scene, options_for(4, leaf)), InputError) << leaf;
  for (std::uint32_t b : {0u, 1u, 65u}) {
    BvhBuildOptions bins;
    bins.bins = b;
    EXPECT_THROW(build_wide_bvh(scene, bins), InputError) << b;
  }
  BvhBuildOptions cost;
  cost.triangle_cost = 0.0f;
  EXPECT_THROW(build_wide_bvh(scene, cost), InputError);
  cost.triangle_cost = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(build_wide_bvh(scene, cost), InputError);

  EXPECT_THROW(build_wide_bvh(Scene{}), InputError);
  Scene bad_index = scene;
  bad_index.triangles[3].y = static_cast<std::uint32_t>(bad_index.positions.size());
  EXPECT_THROW(build_wide_bvh(bad_index), InputError);
  Scene non_finite = scene;
  non_finite.positions[5].z = std::numeric_limits<float>::infinity();
  EXPECT_THROW(build_wide_bvh(non_finite), InputError);
  // The extremes that are valid do build.
  EXPECT_NO_THROW(build_wide_bvh(scene, options_for(8, 16)));
  EXPECT_NO_THROW(build_wide_bvh(scene, options_for(2, 1)));
  for (std::uint32_t b : {2u, 64u}) {
    BvhBuildOptions bins;
    bins.bins = b;
    const WideBvh bvh = build_wide_bvh(scene, bins);
    EXPECT_EQ(test::check_bvh(scene, bvh, bins), "") << b;
  }
}

TEST(BvhInvariants, RandomScenes) {
  for (std::uint32_t n : {1u, 2u, 3u, 17u, 1000u, 20000u}) {
    SCOPED_TRACE(std::to_string(n) + " triangles");
    check_all_configs(test::random_triangles(n, n));
  }
}

TEST(BvhInvariants, CoincidentCentroids) {
  Scene cluster;
  test::add_coincident_cluster(cluster, 100, glm::vec3(1.0f, 2.0f, 3.0f), 7);
  {
    SCOPED_TRACE("cluster alone");
    check_all_configs(cluster);
    // Median splits halve: depth stays logarithmic.
    const WideBvh bvh = build_wide_bvh(cluster, options_for(2, 1));
    EXPECT_LE(bvh.stats.depth, 8u);
    EXPECT_EQ(bvh.stats.leaves, 100u);
  }
  Scene mixed = test::random_triangles(2000, 3);
  test::add_coincident_cluster(mixed, 300, glm::vec3(-2.0f, 0.5f, 4.0f), 8);
  SCOPED_TRACE("cluster in random triangles");
  check_all_configs(mixed);
}

TEST(BvhInvariants, DefaultScene) { check_all_configs(make_default_scene()); }

TEST(BvhInvariants, SharedScenes) {
  for (const char* name : {"scan_stanford_bunny/stanford-bunny.obj", "arch_openarena_oacmpdm1_crypt/oacmpdm1.glb",
                           "hair_tressfx_testhair1/testhair1_ribbons.glb"}) {
    SUBCULL_REQUIRE_SHARED_SCENE(path, name);
    SCOPED_TRACE(name);
    check_all_configs(shared_scene_cached(path));
  }
}

TEST(BvhInvariants, LargeSharedScene) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "foliage_stk_cocoa_temple/cocoa_temple.glb");
  const Scene& scene = shared_scene_cached(path);
  const BvhBuildOptions options;
  const WideBvh bvh = build_wide_bvh(scene, options);
  EXPECT_EQ(check_bvh(scene, bvh, options), "");
}

TEST(BvhBuild, OneTriangleIsARootWithOneLeaf) {
  Scene scene;
  add_triangle(scene, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 5);
  for (std::uint32_t width : kWidths) {
    const WideBvh bvh = build_wide_bvh(scene, options_for(width, 1));
    ASSERT_EQ(bvh.children.size(), 1u);
    EXPECT_EQ(bvh.root, gpu::make_inner_ref(0, 1));
    EXPECT_EQ(bvh.children[0].ref, gpu::make_leaf_ref(0, 1));
    EXPECT_EQ(bvh.triangles[0].prim, 0u);
    EXPECT_EQ(bvh.triangles[0].material, 5u);
    EXPECT_EQ(bvh.stats.inner_nodes, 1u);
    EXPECT_EQ(bvh.stats.leaves, 1u);
    EXPECT_EQ(bvh.stats.depth, 1u);
    EXPECT_EQ(bvh.stats.max_stack, 1u);
    // One node visit plus one triangle test over the same area.
    EXPECT_DOUBLE_EQ(bvh.stats.sah_cost, 2.0);
  }
}

TEST(BvhBuild, SahSplitsFarTrianglesAndKeepsOverlappingOnesInALeaf) {
  Scene far;
  add_triangle(far, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  add_triangle(far, {100, 0, 0}, {101, 0, 0}, {100, 1, 0});
  WideBvh bvh = build_wide_bvh(far, options_for(4, 4));
  EXPECT_EQ(gpu::inner_count(bvh.root), 2u);
  EXPECT_EQ(bvh.stats.leaves, 2u);

  // Identical triangles: a split only adds a traversal step, so up to the leaf size they
  // stay one leaf; one more forces the (median) split.
  Scene same;
  for (int i = 0; i < 8; ++i) add_triangle(same, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  bvh = build_wide_bvh(same, options_for(4, 8));
  ASSERT_EQ(gpu::inner_count(bvh.root), 1u);
  EXPECT_EQ(bvh.children[0].ref, gpu::make_leaf_ref(0, 8));
  add_triangle(same, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  bvh = build_wide_bvh(same, options_for(4, 8));
  ASSERT_EQ(gpu::inner_count(bvh.root), 2u);
  EXPECT_EQ(bvh.children[0].ref, gpu::make_leaf_ref(0, 4));
  EXPECT_EQ(bvh.children[1].ref, gpu::make_leaf_ref(4, 5));
}

TEST(BvhBuild, RootSeparatesTwoClusters) {
  Scene scene = test::random_triangles(500, 11);
  const Scene other = test::random_triangles(500, 12);
  for (std::size_t i = 0; i < other.triangles.size(); ++i) {
    const glm::uvec3 t = other.triangles[i];
    const glm::vec3 shift(1000.0f, 0.0f, 0.0f);
    add_triangle(scene, other.positions[t.x] + shift, other.positions[t.y] + shift, other.positions[t.z] + shift);
  }
  const WideBvh bvh = build_wide_bvh(scene, options_for(2, 4));
  ASSERT_EQ(gpu::inner_count(bvh.root), 2u);
  for (std::uint32_t c = 0; c < 2; ++c) {
    const TriangleRange r = subtree_triangles(bvh, bvh.children[c].ref);
    EXPECT_EQ(r.count, 500u);
    for (std::uint32_t i = r.first; i < r.first + r.count; ++i)
      ASSERT_EQ(bvh.triangles[i].prim >= 500u, c == 1) << "child " << c << " triangle " << i;
  }
}

TEST(BvhBuild, SameTreeForAnyThreadCount) {
  const Scene scene = test::random_triangles(30000, 5);
  BvhBuildOptions options;
  options.threads = 1;
  const WideBvh reference = build_wide_bvh(scene, options);
  for (std::uint32_t threads : {2u, 3u, 8u}) {
    options.threads = threads;
    const WideBvh bvh = build_wide_bvh(scene, options);
    EXPECT_EQ(bvh.root, reference.root);
    ASSERT_EQ(bvh.children.size(), reference.children.size()) << threads;
    ASSERT_EQ(bvh.triangles.size(), reference.triangles.size()) << threads;
    EXPECT_EQ(std::memcmp(bvh.children.data(), reference.children.data(),
                          bvh.children.size() * sizeof(gpu::BvhChild)), 0) << threads;
    EXPECT_EQ(std::memcmp(bvh.triangles.data(), reference.triangles.data(),
                          bvh.triangles.size() * sizeof(gpu::Triangle)), 0) << threads;
  }
}

// A failure on one of the build's threads (std::bad_alloc, in practice) reaches the
// caller: before, an exception on a team thread ended the process (std::terminate).
TEST(BvhBuild, AFailureOnAnyBuildThreadReachesTheCaller) {
  const std::uint32_t n = 100000;  // large enough for the thread team
  for (std::uint32_t failing : {1u, n / 2, n - 1}) {
    BinaryBuildConfig config;
    config.threads = 4;
    const PrimBounds bounds = [failing](std::uint32_t i) {
      if (i == failing) throw std::bad_alloc();
      Aabb b;
      b.grow(glm::vec3(float(i), 0.0f, 0.0f));
      b.grow(glm::vec3(float(i) + 0.5f, 1.0f, 1.0f));
      return b;
    };
    EXPECT_THROW(build_binary_bvh(n, bounds, config), std::bad_alloc) << failing;
  }
}

TEST(BvhBuild, WiderTreesAreShallower) {
  const Scene scene = test::random_triangles(20000, 9);
  const WideBvh b2 = build_wide_bvh(scene, options_for(2, 4));
  const WideBvh b4 = build_wide_bvh(scene, options_for(4, 4));
  const WideBvh b8 = build_wide_bvh(scene, options_for(8, 4));
  // Same binary tree and leaves, fewer inner nodes per level.
  EXPECT_EQ(b2.stats.leaves, b4.stats.leaves);
  EXPECT_EQ(b4.stats.leaves, b8.stats.leaves);
  EXPECT_LT(b4.stats.depth, b2.stats.depth);
  EXPECT_LT(b8.stats.depth, b4.stats.depth);
  EXPECT_LT(b4.stats.inner_nodes, b2.stats.inner_nodes);
  EXPECT_LT(b8.stats.inner_nodes, b4.stats.inner_nodes);
  EXPECT_LT(b4.stats.sah_cost, b2.stats.sah_cost);
  // A binary tree of L leaves has L - 1 inner nodes.
  EXPECT_EQ(b2.stats.inner_nodes, b2.stats.leaves - 1);
}

// records_by_level() against a recursive walk: every record once, at its depth.
TEST(BvhLevels, EveryRecordOnceAtItsDepthAndAsManyLevelsAsTheTreeIsDeep) {
  for (std::uint32_t width : kWidths) {
    const WideBvh bvh = build_wide_bvh(test::random_triangles(5000, 3), options_for(width, 4));
    std::vector<std::uint32_t> level_of(bvh.children.size(), kNoRecord);
    auto visit = [&](auto&& self, std::uint32_t ref, std::uint32_t level) -> void {
      for (std::uint32_t r = gpu::inner_first(ref); r < gpu::inner_first(ref) + gpu::inner_count(ref); ++r) {
        level_of[r] = level;
        if (!gpu::is_leaf(bvh.children[r].ref)) self(self, bvh.children[r].ref, level + 1);
      }
    };
    visit(visit, bvh.root, 0);
    const std::vector<std::vector<std::uint32_t>> levels = records_by_level(bvh);
    EXPECT_EQ(levels.size(), bvh.stats.depth) << width;
    std::size_t records = 0;
    for (std::uint32_t l = 0; l < levels.size(); ++l) {
      EXPECT_TRUE(std::is_sorted(levels[l].begin(), levels[l].end())) << width << " level " << l;
      for (std::uint32_t r : levels[l]) EXPECT_EQ(level_of[r], l) << width << " record " << r;
      records += levels[l].size();
    }
    EXPECT_EQ(records, bvh.children.size()) << width;
  }
}

}  // namespace
}  // namespace subcull
