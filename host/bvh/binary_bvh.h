// binary_bvh.h: the binned-SAH binary BVH that build_wide_bvh() collapses.
//
// An internal stage of the BVH build, exposed for the tests and the collapse.
// Entry point: build_binary_bvh().
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include <glm/glm.hpp>

#include "common/geometry.h"

namespace subcull {

struct BinaryNode {
  Aabb bounds;              // tight bounds of the subtree's primitives
  std::uint32_t first = 0;  // first of the subtree's primitives in BinaryBvh::prims
  std::uint32_t count = 0;  // primitives in the subtree
  // Index of the left child; the right child is left + 1. 0 marks a leaf (node 0 is
  // the root, never a child).
  std::uint32_t left = 0;

  bool is_leaf() const { return left == 0; }
};

struct BinaryBvh {
  std::vector<BinaryNode> nodes;     // nodes[0] is the root
  std::vector<std::uint32_t> prims;  // primitive indices; every node's range is contiguous
};

// The most SAH bins per axis (the used bins of an axis are one 64-bit mask).
inline constexpr std::uint32_t kMaxBins = 64;

struct BinaryBuildConfig {
  std::uint32_t bins = 16;  // 2..kMaxBins
  std::uint32_t max_leaf_size = 4;
  float traversal_cost = 1.0f;
  float triangle_cost = 1.0f;
  std::uint32_t threads = 1;  // >= 1
};

// The bounds of primitive i (called once per primitive, from several threads).
using PrimBounds = std::function<Aabb(std::uint32_t)>;

// Builds over `count` >= 1 primitives given by their bounds (finite, with finite
// extents and lo + hi); a primitive's centroid is the centre of its bounds. The
// result does not depend on config.threads.
//
// Per node: a leaf when count <= max_leaf_size and no binned split is cheaper than the
// leaf (SAH: traversal_cost * A + triangle_cost * (A_l n_l + A_r n_r) against
// triangle_cost * A n); otherwise the best binned split, or an object-median split on
// the axis of largest centroid extent when binning finds no split (all centroids
// coincide) or the node lies deeper than kMaxSahDepth.
BinaryBvh build_binary_bvh(std::uint32_t count, const PrimBounds& bounds_of, const BinaryBuildConfig& config);

}  // namespace subcull
