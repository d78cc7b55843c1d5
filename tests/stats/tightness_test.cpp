// Tightness of the masks in `subcull stats` (ConfigStats::voxels_set): the share of set
// voxels equals the masks' own count, and every looser mask the design promises (an
// approximated mask over the exact one, a codebook pattern over its mask) sets more.
#include <gtest/gtest.h>

#include "bvh/bvh.h"
#include "cull/object_masks.h"
#include "scene/hair.h"
#include "stats/stats.h"

namespace subcull {
namespace {

TEST(Tightness, VoxelsSetFollowTheMasksAndOnlyGrowWhenLoosened) {
  const Scene scene = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(scene);
  const StatsRays rays = make_stats_rays(scene, bvh, 16, 16, 1);
  for (int res : {4, 6}) {
    SCOPED_TRACE("R=" + std::to_string(res));
    const std::vector<CullConfig> configs =
        selected_configs(res, 0, "lut", "exact,approx1,approx2", "raw,cb-freq,cb-opt");
    const StatsReport report = run_stats(scene, bvh, rays, configs);
    EXPECT_EQ(report.baseline.voxels_set, 0.0);

    // The exact raw figure, counted here from the masks themselves.
    std::uint64_t set = 0;
    const MaskArray masks = build_object_masks(bvh, {.res = res});
    for (std::size_t i = 0; i < masks.size(); ++i) set += std::uint64_t(masks[i].count());
    const double exact = double(set) / (double(bvh.children.size()) * double(res * res * res));
    ASSERT_GT(exact, 0.0);
    ASSERT_LT(exact, 1.0);

    for (const ConfigStats& c : report.configs) {
      SCOPED_TRACE(c.config.name());
      if (c.config.build == MaskBuild::exact && !c.config.compressed) {
        EXPECT_DOUBLE_EQ(c.voxels_set, exact);
      }
      EXPECT_GE(c.voxels_set, exact);  // every mask holds the exact one
      EXPECT_LE(c.voxels_set, 1.0);
      if (!c.config.compressed) continue;
      // A codebook pattern holds its mask: compressed sets at least what raw does.
      for (const ConfigStats& raw : report.configs) {
        if (!raw.config.compressed && raw.config.build == c.config.build &&
            raw.config.approx_depth == c.config.approx_depth) {
          EXPECT_GE(c.voxels_set, raw.voxels_set);
        }
      }
    }
  }
}

// The stats rays and every counter (the table's figures) are the same for any thread
// count: rays are split among threads, and the counts add up alike.
TEST(StatsThreads, RaysAndCountersDoNotDependOnTheThreadCount) {
  const Scene scene = make_hair_scene(HairStyle::curly);
  const WideBvh bvh = build_wide_bvh(scene);
  const std::vector<CullConfig> configs = selected_configs(4, 0, "lut,dda", "exact,approx1", "raw,cb-opt");
  const StatsRays rays = make_stats_rays(scene, bvh, 24, 20, 3, 1);
  const StatsReport one = run_stats(scene, bvh, rays, configs, 1);
  ASSERT_GT(rays.diffuse.size(), 0u);
  for (std::uint32_t threads : {2u, 5u}) {
    SCOPED_TRACE(std::to_string(threads) + " threads");
    const StatsRays r = make_stats_rays(scene, bvh, 24, 20, 3, threads);
    ASSERT_EQ(r.diffuse.size(), rays.diffuse.size());
    for (std::size_t i = 0; i < r.diffuse.size(); ++i) {
      ASSERT_EQ(r.diffuse[i].origin, rays.diffuse[i].origin) << i;
      ASSERT_EQ(r.diffuse[i].dir, rays.diffuse[i].dir) << i;
    }
    const StatsReport report = run_stats(scene, bvh, r, configs, threads);
    EXPECT_EQ(report.baseline.total(), one.baseline.total());
    ASSERT_EQ(report.configs.size(), one.configs.size());
    for (std::size_t c = 0; c < one.configs.size(); ++c) {
      EXPECT_EQ(report.configs[c].total(), one.configs[c].total()) << one.configs[c].config.name();
      EXPECT_EQ(report.configs[c].mismatches, 0u);
    }
  }
}

}  // namespace
}  // namespace subcull
