// Culling on real scenes: every configuration returns the baseline's hits for every
// ray of the stats ray set, and the counters behave as the technique says.
#include <algorithm>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "cull/culling.h"
#include "scene/scene.h"
#include "stats/stats.h"
#include "test_support.h"
#include "trace/traversal.h"

namespace subcull {
namespace {

struct Prepared {
  Scene scene;
  WideBvh bvh;
  StatsRays rays;
};

Prepared prepare(const std::filesystem::path& path, std::uint32_t size) {
  Prepared p;
  p.scene = load_scene(path, {[](const std::string&) {}});
  p.bvh = build_wide_bvh(p.scene);
  p.rays = make_stats_rays(p.scene, p.bvh, size, size, 1);
  return p;
}

// Every default configuration at R = 4 and 6, each also with triangle masks.
std::vector<CullConfig> all_configs() {
  std::vector<CullConfig> configs;
  for (int res : {4, 6})
    for (CullConfig c : default_configs(res)) {
      configs.push_back(c);
      c.triangle_masks = true;
      configs.push_back(c);
    }
  return configs;
}

// The culling by level adds up to the traversal's counters: a culled child was a leaf
// or an inner child, and every inner child kept at its turn is visited, as is each
// ray's root (never offered to the filter).
void expect_levels_add_up(const ConfigStats& c) {
  const TraceCounters t = c.total();
  const CullingByLevel& l = c.levels;
  EXPECT_EQ(l.inner_culled + l.leaf_culled, t.children_culled) << c.config.name();
  EXPECT_EQ(t.nodes_visited, t.rays + l.inner_turns - l.inner_culled) << c.config.name();
  EXPECT_LE(l.inner_culled, l.inner_turns) << c.config.name();
  EXPECT_LE(l.leaf_culled, l.leaf_turns) << c.config.name();
  EXPECT_LE(l.inner_turns + l.leaf_turns, t.box_hits) << c.config.name();
  EXPECT_GT(l.leaf_turns, 0u) << c.config.name();
}

// max_tri_ratio: when below 1, every configuration's triangle tests must stay under
// that share of the baseline's.
void expect_same_hits_everywhere(const std::filesystem::path& path, bool expect_gain, double max_tri_ratio = 1.0) {
  const Prepared p = prepare(path, 96);
  ASSERT_GT(p.rays.diffuse.size(), 500u) << "too few primary hits to test bounces";
  const StatsReport report = run_stats(p.scene, p.bvh, p.rays, all_configs());
  const TraceCounters base = report.baseline.total();
  EXPECT_EQ(base.children_culled, 0u);
  expect_levels_add_up(report.baseline);
  for (const ConfigStats& c : report.configs) {
    expect_levels_add_up(c);
    const TraceCounters t = c.total();
    EXPECT_EQ(c.mismatches, 0u) << c.config.name();
    EXPECT_EQ(t.rays, base.rays) << c.config.name();
    EXPECT_LE(t.children_culled, t.box_hits) << c.config.name();
    // Culling only removes work.
    EXPECT_LE(t.box_tests, base.box_tests) << c.config.name();
    EXPECT_LE(t.tri_tests, base.tri_tests) << c.config.name();
    if (expect_gain) {
      EXPECT_LT(t.intersections(), base.intersections()) << c.config.name();
      EXPECT_GT(t.children_culled, 0u) << c.config.name();
    }
    if (max_tri_ratio < 1.0) {
      EXPECT_LT(double(t.tri_tests), max_tri_ratio * double(base.tri_tests)) << c.config.name();
    }
  }
}

TEST(CullingScenes, HairKeepsEveryHitAndCullsWork) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_testhair1/testhair1_ribbons.glb");
  expect_same_hits_everywhere(path, true);
}

// What issue 3 says of the simple codebooks: on hair they lose the inner children's
// culling, which the raw masks have, and the optimized codebook keeps part of it.
TEST(CullingScenes, HairCodebooksKeepLessInnerCullingThanRawMasks) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_testhair1/testhair1_ribbons.glb");
  const Prepared p = prepare(path, 96);
  const StatsReport report = run_stats(p.scene, p.bvh, p.rays, default_configs(4));
  auto inner_share = [&](const std::string& name) {
    for (const ConfigStats& c : report.configs)
      if (c.config.name() == name) return double(c.levels.inner_culled) / double(std::max<std::uint64_t>(1, c.levels.inner_turns));
    ADD_FAILURE() << "no configuration " << name;
    return 0.0;
  };
  const double raw = inner_share("R4 exact raw lut"), freq = inner_share("R4 exact cb-freq lut"),
               opt = inner_share("R4 exact cb-opt lut");
  EXPECT_GT(raw, 0.08);
  EXPECT_LT(freq, 0.5 * raw);
  EXPECT_GT(opt, freq);
  EXPECT_LT(opt, raw);
}

// Ray by ray, a codebook never saves work that the raw masks do not: each pattern
// holds its child's raw mask and the ray's row is the same, so a child that the
// pattern keeps and the raw mask culls holds no hit; visiting it leaves tmax, and every
// later decision, as it was, and only adds box and triangle tests. So the raw masks
// bound what any 1-byte codebook can reach on a ray set (docs/benchmarks.md, "The
// targets at a glance"). (The voxel walk against the table has no such order ray by
// ray: float rounding can move a segment's end across a cell boundary, and on this
// ray set 2 of 10,000 rays take fewer tests with the table at R = 4.)
TEST(CullingScenes, ACodebookNeverCostsARayFewerTestsThanItsRawMasks) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_ponytail/ponytail_ribbons.glb");
  const Prepared p = prepare(path, 96);
  std::vector<gpu::Ray> rays = p.rays.primary;
  rays.insert(rays.end(), p.rays.diffuse.begin(), p.rays.diffuse.end());
  auto per_ray = [&](const CullConfig& config) {
    const CullData cull = build_cull_data(p.bvh, config, 2);
    std::vector<TraceCounters> counts(rays.size());
    for (std::size_t i = 0; i < rays.size(); ++i)
      closest_hit_filtered(p.bvh, rays[i], counts[i], RayCuller(p.bvh, cull, rays[i]));
    return counts;
  };
  // Every ray of `loose` takes at least the box and triangle tests of `tight`, and some
  // take more (else the comparison would show nothing).
  auto expect_no_fewer = [&](const std::vector<TraceCounters>& loose, const std::vector<TraceCounters>& tight,
                             const std::string& what) {
    std::size_t fewer = 0, more = 0, first_fewer = rays.size();
    for (std::size_t i = 0; i < rays.size(); ++i) {
      if (loose[i].box_tests < tight[i].box_tests || loose[i].tri_tests < tight[i].tri_tests) {
        if (fewer++ == 0) first_fewer = i;
      }
      if (loose[i].intersections() > tight[i].intersections()) ++more;
    }
    EXPECT_EQ(fewer, 0u) << what << ": first at ray " << first_fewer;
    EXPECT_GT(more, 0u) << what;
  };
  for (int res : {4, 6}) {
    CullConfig raw;
    raw.res = res;
    raw.compressed = false;
    CullConfig opt = raw;
    opt.compressed = true;
    opt.codebook = CodebookKind::optimized;
    CullConfig freq = opt;
    freq.codebook = CodebookKind::frequency;
    const std::vector<TraceCounters> raw_counts = per_ray(raw);
    expect_no_fewer(per_ray(opt), raw_counts, opt.name() + " against " + raw.name());
    expect_no_fewer(per_ray(freq), raw_counts, freq.name() + " against " + raw.name());
  }
}

TEST(CullingScenes, FoliageKeepsEveryHit) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "tree_sketchfab_smallpine/scene.gltf");
  expect_same_hits_everywhere(path, true);
}

TEST(CullingScenes, ScanKeepsEveryHit) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "scan_stanford_bunny/stanford-bunny.obj");
  expect_same_hits_everywhere(path, false);
}

// Half the crypt's leaf boxes are flat (walls, floors), culled in grown mask grids
// (mask_grid_box()): every configuration keeps under 85% of the baseline's triangle
// tests (the reference implementation: 85.8% with exact masks at R = 4). Without the
// grown grids they kept 87-95% here.
TEST(CullingScenes, InteriorKeepsEveryHitAndCullsItsFlatBoxes) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "arch_openarena_oacmpdm1_crypt/oacmpdm1.glb");
  expect_same_hits_everywhere(path, true, 0.85);
}

// Triangle masks skip triangle tests and nothing else: each configuration with them
// visits, tests and culls the same boxes as without, finds the same triangle hits, and
// every triangle test it skips is one the other made (and missed).
TEST(CullingScenes, TriangleMasksSkipOnlyTriangleTestsThatMiss) {
  const Scene scene = make_default_scene();
  const WideBvh bvh = build_wide_bvh(scene);
  const StatsRays rays = make_stats_rays(scene, bvh, 96, 96, 3);
  std::vector<CullConfig> configs;
  for (const CullConfig& c : default_configs(4)) {
    configs.push_back(c);
    configs.push_back(c);
    configs.back().triangle_masks = true;
  }
  const StatsReport report = run_stats(scene, bvh, rays, configs);
  ASSERT_EQ(report.configs.size(), configs.size());
  for (std::size_t i = 0; i + 1 < report.configs.size(); i += 2) {
    const ConfigStats& without = report.configs[i];
    const ConfigStats& with = report.configs[i + 1];
    const std::string name = with.config.name();
    ASSERT_EQ(name, without.config.name() + " +tri");
    EXPECT_EQ(with.mismatches, 0u) << name;
    EXPECT_EQ(without.levels.triangles_culled, 0u) << name;
    for (const auto& [a, b] : {std::pair{with.primary, without.primary}, std::pair{with.diffuse, without.diffuse}}) {
      EXPECT_EQ(a.nodes_visited, b.nodes_visited) << name;
      EXPECT_EQ(a.box_tests, b.box_tests) << name;
      EXPECT_EQ(a.box_hits, b.box_hits) << name;
      EXPECT_EQ(a.children_culled, b.children_culled) << name;
      EXPECT_EQ(a.tri_hits, b.tri_hits) << name;
      EXPECT_LT(a.tri_tests, b.tri_tests) << name;
    }
    EXPECT_EQ(with.total().tri_tests + with.levels.triangles_culled, without.total().tri_tests) << name;
    EXPECT_GT(with.triangle_mask_bytes, 0u) << name;
    EXPECT_EQ(without.triangle_mask_bytes, 0u) << name;
  }
}

TEST(CullingScenes, DefaultSceneKeepsEveryHitAndCullsWork) {
  const Scene scene = make_default_scene();
  const WideBvh bvh = build_wide_bvh(scene);
  const StatsRays rays = make_stats_rays(scene, bvh, 96, 96, 3);
  const StatsReport report = run_stats(scene, bvh, rays, default_configs(4));
  for (const ConfigStats& c : report.configs) {
    EXPECT_EQ(c.mismatches, 0u) << c.config.name();
    EXPECT_LT(c.total().intersections(), report.baseline.total().intersections()) << c.config.name();
  }
}

// The filter is offered only children whose box the ray hit (with that box test's
// distances), so every culled child was a box hit; with culling off the culled count
// is zero and every other counter equals the unfiltered traversal's.
TEST(CullingCounters, CulledChildrenWereBoxHitsAndOffMatchesBaseline) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_testhair1/testhair1_ribbons.glb");
  const Prepared p = prepare(path, 64);
  CullConfig on;
  const CullData cull = build_cull_data(p.bvh, on);
  CullConfig off_config;
  off_config.ray_mask = RayMaskMode::none;
  const CullData off = build_cull_data(p.bvh, off_config);

  std::uint64_t offered = 0, culled = 0;
  TraceCounters with_culling, without, baseline;
  for (const gpu::Ray& ray : p.rays.primary) {
    const RayCuller culler(p.bvh, cull, ray);
    const SlabRay slab(ray);
    auto checking = [&](std::uint32_t record, float t_entry, float t_exit) {
      float e0, e1;
      EXPECT_TRUE(intersect_box(slab, p.bvh.children[record], ray.tmin, t_exit, e0, e1));
      EXPECT_EQ(e0, t_entry);
      ++offered;
      const bool keep = culler(record, t_entry, t_exit);
      culled += keep ? 0 : 1;
      return keep;
    };
    const gpu::Hit a = closest_hit_filtered(p.bvh, ray, with_culling, checking);
    const gpu::Hit b = closest_hit_filtered(p.bvh, ray, without, RayCuller(p.bvh, off, ray));
    const gpu::Hit c = closest_hit(p.bvh, ray, baseline);
    EXPECT_EQ(a.t, c.t);
    EXPECT_EQ(a.prim, c.prim);
    EXPECT_EQ(b.t, c.t);
    EXPECT_EQ(b.prim, c.prim);
  }
  // A child that a closer hit skips is never offered (traversal.h).
  EXPECT_LE(offered, with_culling.box_hits);
  EXPECT_GT(offered, culled);
  EXPECT_EQ(culled, with_culling.children_culled);
  EXPECT_GT(culled, 0u);
  EXPECT_EQ(without.children_culled, 0u);
  EXPECT_EQ(without, baseline);
}

// Culling at the push, as the paper describes it: the children are filtered right
// after their box tests and only the kept ones are sorted and pushed. Written out here
// (recursion instead of a stack) as the independent reference for the traversal's
// culling at the visit.
void eager_visit(const WideBvh& bvh, const gpu::Ray& ray, const SlabRay& slab, const WatertightRay& wray,
                 const RayCuller& culler, std::uint32_t ref, float& tmax, gpu::Hit& hit, TraceCounters& c) {
  if (gpu::is_leaf(ref)) {
    for (std::uint32_t i = gpu::leaf_first(ref); i < gpu::leaf_first(ref) + gpu::leaf_count(ref); ++i) {
      ++c.tri_tests;
      float t, u, v;
      const gpu::Triangle& tri = bvh.triangles[i];
      if (!intersect_triangle(wray, tri.v0, tri.v1, tri.v2, ray.tmin, tmax, t, u, v)) continue;
      ++c.tri_hits;
      tmax = t;
      hit = {t, tri.prim, u, v};
    }
    return;
  }
  ++c.nodes_visited;
  std::vector<std::pair<float, std::uint32_t>> kept;  // (entry t, ref), stable by t
  for (std::uint32_t i = 0; i < gpu::inner_count(ref); ++i) {
    const std::uint32_t record = gpu::inner_first(ref) + i;
    ++c.box_tests;
    float t0, t1;
    if (!intersect_box(slab, bvh.children[record], ray.tmin, tmax, t0, t1)) continue;
    ++c.box_hits;
    if (!culler(record, t0, t1)) {
      ++c.children_culled;
      continue;
    }
    kept.emplace_back(t0, bvh.children[record].ref);
  }
  std::stable_sort(kept.begin(), kept.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [t_entry, child] : kept)
    if (!(t_entry > tmax)) eager_visit(bvh, ray, slab, wray, culler, child, tmax, hit, c);
}

// Culling a child when its turn comes visits exactly the nodes and triangles that
// culling at the push visits, with the same hits; it offers fewer children to the
// lookup (those a closer hit skips) and so counts fewer as culled.
TEST(CullingCounters, CullingAtTheVisitVisitsWhatCullingAtThePushVisits) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_testhair1/testhair1_ribbons.glb");
  const Prepared p = prepare(path, 64);
  for (const int res : {4, 6}) {
    CullConfig config;
    config.res = res;
    const CullData cull = build_cull_data(p.bvh, config);
    TraceCounters at_visit, at_push;
    for (const std::vector<gpu::Ray>* rays : {&p.rays.primary, &p.rays.diffuse})
      for (const gpu::Ray& ray : *rays) {
        const RayCuller culler(p.bvh, cull, ray);
        const gpu::Hit a = closest_hit_filtered(p.bvh, ray, at_visit, culler);
        gpu::Hit b{std::numeric_limits<float>::infinity(), gpu::SC_NO_HIT, 0.0f, 0.0f};
        float tmax = ray.tmax;
        eager_visit(p.bvh, ray, SlabRay(ray), WatertightRay(ray.origin, ray.dir), culler, p.bvh.root, tmax, b,
                    at_push);
        ASSERT_EQ(a.t, b.t);
        ASSERT_EQ(a.prim, b.prim);
      }
    EXPECT_EQ(at_visit.nodes_visited, at_push.nodes_visited) << res;
    EXPECT_EQ(at_visit.box_tests, at_push.box_tests) << res;
    EXPECT_EQ(at_visit.tri_tests, at_push.tri_tests) << res;
    EXPECT_EQ(at_visit.tri_hits, at_push.tri_hits) << res;
    EXPECT_GT(at_visit.children_culled, 0u) << res;
    EXPECT_LE(at_visit.children_culled, at_push.children_culled) << res;
    std::printf("  R%d: culled at the visit %llu, at the push %llu; box tests %llu, triangle tests %llu\n", res,
                (unsigned long long)at_visit.children_culled, (unsigned long long)at_push.children_culled,
                (unsigned long long)at_visit.box_tests, (unsigned long long)at_visit.tri_tests);
  }
}

}  // namespace
}  // namespace subcull
