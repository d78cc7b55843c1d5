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
    for (const VoxelMask& m : build_object_masks(bvh, {.res = res})) set += std::uint64_t(m.count());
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

}  // namespace
}  // namespace subcull
