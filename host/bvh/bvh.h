// bvh.h: binned-SAH binary build, collapsed by SAH into a wide BVH (width 2, 4 or 8),
// flattened into the shared layout of subcull_layout.h.
//
// Entry point: build_wide_bvh(). The tree is the same for every thread count. Every
// node has 2..width children except a root over a scene the binary build kept as a
// single leaf (at most max_leaf_size triangles): that root has one leaf child. Child
// boxes are the exact float bounds of their subtree's triangles; children keep the
// binary tree's left-to-right order; triangles within a leaf are in Scene order.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "scene/scene.h"
#include "subcull_layout.h"

namespace subcull {

struct BvhBuildOptions {
  std::uint32_t width = 4;          // children per node: 2, 4 or 8
  std::uint32_t max_leaf_size = 4;  // triangles per leaf, 1..SC_MAX_LEAF_SIZE
  std::uint32_t bins = 16;          // SAH bins per axis, 2..64
  float traversal_cost = 1.0f;      // SAH cost of one node visit, relative to
  float triangle_cost = 1.0f;       // one triangle test
  std::uint32_t threads = 0;        // 0: all hardware threads
};

struct BvhStats {
  std::uint64_t inner_nodes = 0;
  std::uint64_t leaves = 0;
  std::uint32_t depth = 0;          // inner-node levels of the wide tree, root = 1
  // Of the wide tree, relative to the root's area: sum over inner nodes of
  // A(node) / A(root) * traversal_cost + sum over leaves of A(leaf) / A(root) *
  // triangles * triangle_cost (A: surface area of the node's / leaf's box).
  double sah_cost = 0.0;
  double build_seconds = 0.0;       // all of build_wide_bvh()
  std::uint64_t bytes = 0;          // children + triangles
  // The most stack entries a traversal that pushes every child of every node it
  // visits can hold: max over inner nodes of the siblings left on the path from the
  // root plus the node's own children. At most kMaxTraversalStack.
  std::uint32_t max_stack = 0;
};

// The binary build uses SAH splits down to this depth and object-median splits
// below it, so the binary tree (and hence the wide tree) has at most
// kMaxSahDepth + 27 inner levels (median splits halve up to 2^27 triangles).
inline constexpr std::uint32_t kMaxSahDepth = 40;
inline constexpr std::uint32_t kMaxTreeDepth = kMaxSahDepth + 27;
// A bound on BvhStats::max_stack for every tree build_wide_bvh returns.
inline constexpr std::uint32_t kMaxTraversalStack = kMaxTreeDepth * (gpu::SC_MAX_WIDTH - 1u) + 1u;
// "No child record": the root, which no record references.
inline constexpr std::uint32_t kNoRecord = 0xFFFFFFFFu;

struct WideBvh {
  std::uint32_t width = 4;
  // The root node's reference (always an inner node, even for one triangle).
  std::uint32_t root = 0;
  Aabb bounds;
  std::vector<gpu::BvhChild> children;   // all nodes' child records, depth first
  std::vector<gpu::Triangle> triangles;  // leaf order; .prim = index into Scene::triangles
  BvhStats stats;
  std::string source;  // the scene's name (Scene::source), for messages
};

WideBvh build_wide_bvh(const Scene& scene, const BvhBuildOptions& options = {});

// The contiguous range [first, first + count) of bvh.triangles under a reference.
struct TriangleRange {
  std::uint32_t first = 0;
  std::uint32_t count = 0;
};
TriangleRange subtree_triangles(const WideBvh& bvh, std::uint32_t ref);

// The child records by level: [L] holds those of the inner nodes L steps below the
// root ([0]: the root's own children), ascending (records are depth first, so a level's
// nodes come in the order of their parents); stats.depth levels in all.
std::vector<std::vector<std::uint32_t>> records_by_level(const WideBvh& bvh);

}  // namespace subcull
