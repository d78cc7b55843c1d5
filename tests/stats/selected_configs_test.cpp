// selected_configs(): the cross product the stats command runs, and its errors.
#include <gtest/gtest.h>

#include "common/error.h"
#include "stats/stats.h"

namespace subcull {
namespace {

TEST(SelectedConfigs, CrossProductInOrder) {
  const auto configs = selected_configs(6, 12, "lut,dda", "exact,approx2", "raw,cb-opt");
  ASSERT_EQ(configs.size(), 8u);
  EXPECT_EQ(configs[0].name(), "R6 exact raw lut/F12");
  EXPECT_EQ(configs[1].name(), "R6 exact cb-opt lut/F12");
  EXPECT_EQ(configs[3].name(), "R6 approx2 cb-opt lut/F12");
  EXPECT_EQ(configs[3].approx_depth, 2);
  EXPECT_EQ(configs[4].ray_mask, RayMaskMode::dda);
  EXPECT_FALSE(configs[4].compressed);
  for (const CullConfig& c : configs) EXPECT_EQ(c.res, 6);
}

TEST(SelectedConfigs, UnknownWordsAreInputErrors) {
  EXPECT_THROW(selected_configs(4, 0, "lut,ray", "exact", "raw"), InputError);
  EXPECT_THROW(selected_configs(4, 0, "lut", "approx", "raw"), InputError);
  EXPECT_THROW(selected_configs(4, 0, "lut", "approx0", "raw"), InputError);
  EXPECT_THROW(selected_configs(4, 0, "lut", "approx10", "raw"), InputError);
  EXPECT_THROW(selected_configs(4, 0, "lut", "exactly", "raw"), InputError);
  EXPECT_THROW(selected_configs(4, 0, "lut", "exact", "zip"), InputError);
  EXPECT_THROW(selected_configs(4, 0, "", "exact", "raw"), InputError);
}

TEST(SelectedConfigs, TriangleMaskChoices) {
  EXPECT_EQ(parse_triangle_masks("off"), std::vector<bool>{false});
  EXPECT_EQ(parse_triangle_masks("off,on"), (std::vector<bool>{false, true}));
  EXPECT_EQ(parse_triangle_masks("on"), std::vector<bool>{true});
  EXPECT_THROW(parse_triangle_masks("yes"), InputError);
  EXPECT_THROW(parse_triangle_masks(""), InputError);
  CullConfig c;
  c.triangle_masks = true;
  EXPECT_EQ(c.name(), "R4 exact cb-opt lut +tri");
}

}  // namespace
}  // namespace subcull
