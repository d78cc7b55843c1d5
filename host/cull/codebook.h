// codebook.h: 1 byte per child box: the index of a mask pattern in a 256-entry table.
//
// A child stores the index of a pattern that is a superset of its object mask (so
// the stored mask is conservative): the first superset in table order. Index 255 is
// always the all-set pattern. There is one table per context: leaf or inner child,
// times the child box's longest axis. The traversal knows both from the child's
// reference and box, so contexts cost no bit, and they separate populations whose
// masks differ (leaves thin and sparse, inner children dense; strands along x leave
// other voxels empty than strands along z): six tables of 256 hold more patterns.
//
// Builders:
// - frequency (the paper): the 255 most frequent masks of each table, ordered by bit
//   count, so a child gets the smallest superset.
// - optimized: maximizes the expected culling, sum over children of
//   weight(child) * P(a random ray's row misses the pattern), weight = what culling
//   the child saves (see child_weights() in culling.cpp), P from the ray-mask table's
//   rows weighted by how often random rays use them. Patterns are ordered by that
//   probability, so a child gets the superset that culls most. Seeded by lazy greedy
//   selection among the masks (the objective is submodular), then refined like
//   k-means for supersets: assign every mask to its best superset, shrink every
//   pattern to the union of its members (which only raises its culling), reseed
//   unused slots with the masks that lose most; repeat.
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <span>
#include <vector>

#include "cull/voxel_mask.h"
#include "subcull_layout.h"

namespace subcull {

enum class CodebookKind { frequency, optimized };

inline constexpr int kCodebookSize = 256;
inline constexpr std::uint8_t kAllSetIndex = 255;
inline constexpr int kMaskContexts = int(gpu::SC_MASK_CONTEXTS);  // the kernels index the tables too
inline constexpr int kFirstLeafContext = int(gpu::SC_LEAF_CONTEXT_FIRST);  // leaf contexts: the rest

// The table a child's code indexes: 6 * leaf + the order of the box's extents (one
// of the 6 permutations of the axes, ties broken toward x, then y).
inline int mask_context(const gpu::BvhChild& child) {
  const glm::vec3 e = child.hi - child.lo;
  const int order = (e.x >= e.y ? 1 : 0) + (e.y >= e.z ? 2 : 0) + (e.x >= e.z ? 4 : 0);
  // Of the 8 bit combinations, 3 and 4 are impossible; compact the rest to 0..5.
  static constexpr int compact[8] = {0, 1, 2, 0, 0, 3, 4, 5};
  return (gpu::is_leaf(child.ref) ? kFirstLeafContext : 0) + compact[order];
}

struct Codebook {
  int res = 4;
  std::array<std::vector<VoxelMask>, kMaskContexts> tables;  // [255] is all set

  std::uint8_t encode(const VoxelMask& mask, int context) const;
  const VoxelMask& pattern(std::uint8_t index, int context) const { return tables[context][index]; }
};

struct CodebookInput {
  MaskView masks;                         // one per child record
  std::span<const float> weights;         // one per child record (e.g. surface area); none for the frequency builder
  std::span<const std::uint8_t> context;  // one per child record: mask_context()
  // For the optimized builder: ray masks and how often random rays look each up
  // (sample_row_weights(): ray_counts sum to ray_samples).
  std::span<const VoxelMask> rays;
  std::span<const std::uint32_t> ray_counts;
  std::uint32_t ray_samples = 0;
};

// `cancel`: when another thread sets it, the build throws BuildCancelled
// (common/error.h), checked between the builder's stages and rounds.
Codebook build_codebook(const CodebookInput& input, int res, CodebookKind kind,
                        std::uint32_t threads = 0, const std::atomic<bool>* cancel = nullptr);

// The codebook index of every child (parallel); `cancel` as for build_codebook().
std::vector<std::uint8_t> encode_masks(const Codebook& codebook, const CodebookInput& input,
                                       std::uint32_t threads = 0, const std::atomic<bool>* cancel = nullptr);

// build_codebook() and encode_masks() in one: the same tables and codes, with each
// distinct mask encoded once (children share masks: 110k child records of the
// ponytail hold 38k distinct masks at R = 4) and found once, by the builder's own pass.
struct CodedMasks {
  Codebook codebook;
  std::vector<std::uint8_t> codes;  // per child record
};
CodedMasks build_coded_masks(const CodebookInput& input, int res, CodebookKind kind, std::uint32_t threads = 0,
                             const std::atomic<bool>* cancel = nullptr);

// The index of the first of `patterns` (one-word masks: R <= 4) that holds `mask`
// (mask & ~pattern == 0), patterns.size() if none: the encoding's search in tables of
// such masks, four patterns at a time in AVX2 where the CPU has it. `portable` runs
// the plain loop instead (the tests compare the two).
int first_holding_word(std::span<const std::uint64_t> patterns, std::uint64_t mask, bool portable = false);

// For every mask i, the indices j of the masks within it (masks[j] a subset of
// masks[i], i itself included), ascending: the optimized builder's seeding walks these
// lists. Found through the masks transposed (per voxel, the masks holding it), not by
// a test per pair.
std::vector<std::vector<std::uint32_t>> masks_within(std::span<const VoxelMask> masks, std::uint32_t threads = 0);

// The probability that a random ray (row) misses the pattern: the counts of the rows
// it misses over `samples`.
double cull_probability(const VoxelMask& pattern, std::span<const VoxelMask> rays,
                        std::span<const std::uint32_t> counts, std::uint32_t samples);

// The same for many patterns against one set of rows, transposed: per voxel, the bit
// set of the rows holding it. A pattern misses the rows outside the union of its
// voxels' sets, found in (set voxels) x (rows / 64) word operations instead of one
// test per row. Equals cull_probability() exactly (integer counts add up exactly).
class RowSets {
 public:
  RowSets(std::span<const VoxelMask> rows, std::span<const std::uint32_t> counts, std::uint32_t samples);
  double cull_probability(const VoxelMask& pattern) const;

 private:
  std::size_t row_words_ = 0;                // 64-bit words per voxel's row set
  std::vector<std::uint64_t> rows_of_voxel_;  // [voxel * row_words_ + word]
  // [byte * 256 + v]: the summed counts of the rows that the bits of v pick among
  // rows 8 * byte .. 8 * byte + 7.
  std::vector<std::uint32_t> count_of_byte_;
  double samples_ = 1.0;
};

}  // namespace subcull
