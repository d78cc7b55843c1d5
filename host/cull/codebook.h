// codebook.h: 1 byte per child box: the index of a mask pattern in a 256-entry table.
//
// A child stores the index of a pattern that is a superset of its object mask (so
// the stored mask is conservative): the first superset in table order. Index 255 is
// always the all-set pattern. There are two tables, one for leaf children and one for
// inner children: the traversal knows which a child is from its reference, so this
// costs no bit, and the two populations differ (leaves: thin and sparse; inner:
// dense and varied).
//
// Builders:
// - frequency (the paper): the 255 most frequent masks of each table, ordered by bit
//   count, so a child gets the smallest superset.
// - optimized: maximizes the expected culling, sum over children of
//   weight(child) * P(a random ray's row misses the pattern), weight = the child
//   box's surface area (the chance a ray reaches it), P from the ray-mask table's
//   rows weighted by how often random rays use them. Patterns are ordered by that
//   probability, so a child gets the superset that culls most. Built like k-means for
//   supersets: seed with the masks worth most, assign every mask to its best
//   superset, shrink every pattern to the union of its members (which only raises its
//   culling), reseed unused slots with the masks that lose most; repeat.
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "cull/voxel_mask.h"

namespace subcull {

enum class CodebookKind { frequency, optimized };

inline constexpr int kCodebookSize = 256;
inline constexpr std::uint8_t kAllSetIndex = 255;

struct Codebook {
  int res = 4;
  // [0]: inner children, [1]: leaf children; [255] is all set.
  std::array<std::vector<VoxelMask>, 2> tables;

  std::uint8_t encode(const VoxelMask& mask, bool leaf) const;
  const VoxelMask& pattern(std::uint8_t index, bool leaf) const { return tables[leaf][index]; }
};

struct CodebookInput {
  std::span<const VoxelMask> masks;    // one per child record
  std::span<const float> weights;      // one per child record (e.g. surface area)
  std::span<const std::uint8_t> leaf;  // one per child record: 1 for a leaf child
  // For the optimized builder: ray masks and how likely each is (sample_row_weights).
  std::span<const VoxelMask> rays;
  std::span<const double> ray_weights;
};

Codebook build_codebook(const CodebookInput& input, int res, CodebookKind kind,
                        std::uint32_t threads = 0);

// The codebook index of every child (parallel).
std::vector<std::uint8_t> encode_masks(const Codebook& codebook, const CodebookInput& input,
                                       std::uint32_t threads = 0);

// The probability that a random ray (row) misses the pattern.
double cull_probability(const VoxelMask& pattern, std::span<const VoxelMask> rays,
                        std::span<const double> ray_weights);

}  // namespace subcull
