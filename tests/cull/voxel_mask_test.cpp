// MaskArray keeps each mask in the words its resolution needs, and gives back exactly
// the masks put in; MaskView reads a MaskArray and VoxelMasks alike.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "cull/voxel_mask.h"

namespace subcull {
namespace {

// Random masks of resolution `res`: bits below res^3 only.
std::vector<VoxelMask> random_masks(int res, std::size_t count, std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  const VoxelMask all = VoxelMask::all_set(res);
  std::vector<VoxelMask> masks(count);
  for (VoxelMask& m : masks)
    for (int w = 0; w < kMaskWords; ++w) m.words[std::size_t(w)] = rng() & rng() & all.words[std::size_t(w)];
  return masks;
}

TEST(MaskArray, TakesTheWordsOfItsResolution) {
  const int words[] = {0, 0, 1, 1, 1, 2, 4};  // R = 2..6: 8, 27, 64, 125, 216 bits
  for (int res = 2; res <= kMaxGridRes; ++res) {
    EXPECT_EQ(mask_words(res), words[res]) << "R=" << res;
    EXPECT_EQ(mask_row_bytes(res), std::size_t(8 * words[res])) << "R=" << res;
    const MaskArray masks(100, res);
    EXPECT_EQ(masks.stride(), words[res]);
    EXPECT_EQ(masks.size(), 100u);
    EXPECT_EQ(masks.words().size(), std::size_t(100 * words[res]));
  }
  EXPECT_TRUE(MaskArray().empty());
  EXPECT_EQ(MaskArray().size(), 0u);
}

TEST(MaskArray, GivesBackTheMasksPutInAndTheirUnions) {
  for (int res = 2; res <= kMaxGridRes; ++res) {
    SCOPED_TRACE("R=" + std::to_string(res));
    const std::vector<VoxelMask> a = random_masks(res, 500, 1u + std::uint32_t(res));
    const std::vector<VoxelMask> b = random_masks(res, 500, 100u + std::uint32_t(res));
    const MaskArray from_span(a, res);
    MaskArray set(a.size(), res), merged(a.size(), res, VoxelMask::all_set(res));
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(merged[i], VoxelMask::all_set(res));
      set.set(i, b[i]);
      set.set(i, a[i]);  // overwrites
      merged.set(i, a[i]);
      merged.merge(i, b[i]);
    }
    EXPECT_EQ(from_span, set);
    EXPECT_EQ(set.to_vector(), a);
    const MaskView view_of_array(set), view_of_masks(a);
    ASSERT_EQ(view_of_array.size(), a.size());
    ASSERT_EQ(view_of_masks.size(), a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      VoxelMask both = a[i];
      both |= b[i];
      ASSERT_EQ(merged[i], both) << i;
      ASSERT_EQ(view_of_array[i], a[i]) << i;
      ASSERT_EQ(view_of_masks[i], a[i]) << i;
    }
    // Neighbours do not bleed into each other: changing one mask leaves the rest.
    MaskArray one = set;
    one.set(250, VoxelMask::all_set(res));
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(one[i], i == 250 ? VoxelMask::all_set(res) : a[i]) << i;
  }
}

}  // namespace
}  // namespace subcull
