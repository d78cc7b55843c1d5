// bvh_checks.h: a full structural check of a WideBvh against its scene.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "scene/scene.h"

namespace subcull::test {

// Returns "" when the tree is valid, else the first violation found:
// - the root is inner at record 0 with 1..width children, 1 only for a scene of at
//   most max_leaf_size triangles (then its child is a leaf); other nodes have
//   2..width children;
// - child runs and leaves appear in depth-first pre-order: each inner child's run
//   starts right after everything emitted before it, each leaf's first triangle right
//   after the previous leaf's last, and together they use every record and triangle
//   exactly once (so every scene triangle is in exactly one leaf);
// - leaves hold 1..max_leaf_size triangles whose vertices, prim and material match
//   the scene; every child box equals the tight float bounds of its subtree's
//   triangles; subtree_triangles() gives each subtree's leaf range; meta is 255;
// - the statistics match a recount (SAH to 1e-9 relative).
class BvhChecker {
 public:
  BvhChecker(const Scene& scene, const WideBvh& bvh, const BvhBuildOptions& options)
      : scene_(scene), bvh_(bvh), options_(options), seen_(scene.triangles.size(), 0) {}

  std::string run() {
    const auto n = static_cast<std::uint32_t>(scene_.triangles.size());
    if (bvh_.width != options_.width) return fail("width ", bvh_.width);
    if (gpu::is_leaf(bvh_.root) || gpu::inner_first(bvh_.root) != 0) return fail("root ref ", bvh_.root);
    const std::uint32_t root_count = gpu::inner_count(bvh_.root);
    if (root_count == 1 &&
        (n > options_.max_leaf_size || bvh_.children.empty() || !gpu::is_leaf(bvh_.children[0].ref)))
      return fail("root has one child for ", n, " triangles");
    const double root_area = bvh_.bounds.half_area();
    inv_root_area_ = root_area > 0.0 ? 1.0 / root_area : 0.0;
    Aabb bounds;
    if (!visit(bvh_.root, 1, 0, bounds)) return error_;
    if (next_record_ != bvh_.children.size()) return fail("records used ", next_record_, " of ", bvh_.children.size());
    if (next_triangle_ != n || bvh_.triangles.size() != n) return fail("triangles used ", next_triangle_, " of ", n);
    if (!same(bounds, bvh_.bounds)) return fail("bvh.bounds differ from the triangles' bounds");
    const TriangleRange all = subtree_triangles(bvh_, bvh_.root);
    if (all.first != 0 || all.count != n) return fail("subtree_triangles(root) = ", all.first, "+", all.count);

    const BvhStats& s = bvh_.stats;
    if (s.inner_nodes != inner_) return fail("stats.inner_nodes ", s.inner_nodes, " != ", inner_);
    if (s.leaves != leaves_) return fail("stats.leaves ", s.leaves, " != ", leaves_);
    if (s.depth != depth_) return fail("stats.depth ", s.depth, " != ", depth_);
    if (s.max_stack != max_stack_) return fail("stats.max_stack ", s.max_stack, " != ", max_stack_);
    if (s.max_stack > kMaxTraversalStack || s.depth > kMaxTreeDepth) return fail("tree too deep ", s.depth);
    if (!(std::abs(s.sah_cost - sah_) <= 1e-9 * sah_)) return fail("stats.sah_cost ", s.sah_cost, " != ", sah_);
    const std::uint64_t bytes = bvh_.children.size() * sizeof(gpu::BvhChild) + n * sizeof(gpu::Triangle);
    if (s.bytes != bytes) return fail("stats.bytes ", s.bytes, " != ", bytes);
    if (!(s.build_seconds > 0.0 && s.build_seconds < 1e4)) return fail("stats.build_seconds ", s.build_seconds);
    return "";
  }

 private:
  template <typename... Args>
  std::string fail(const Args&... args) {
    std::ostringstream os;
    (os << ... << args);
    error_ = os.str();
    return error_;
  }

  template <typename... Args>
  bool reject(const Args&... args) {
    fail(args...);
    return false;
  }

  static bool same(const Aabb& a, const Aabb& b) { return a.lo == b.lo && a.hi == b.hi; }

  double ratio(const Aabb& b) const { return inv_root_area_ > 0.0 ? b.half_area() * inv_root_area_ : 1.0; }

  bool visit(std::uint32_t ref, std::uint32_t depth, std::uint32_t stack_above, Aabb& bounds) {
    const std::uint32_t first = gpu::inner_first(ref), count = gpu::inner_count(ref);
    if (first != next_record_) return reject("node run at ", first, ", expected ", next_record_);
    if (count > options_.width || (count < 2 && ref != bvh_.root))
      return reject("node at ", first, " has ", count, " children");
    if (first + count > bvh_.children.size()) return reject("node at ", first, " out of range");
    next_record_ += count;
    ++inner_;
    depth_ = std::max(depth_, depth);
    max_stack_ = std::max(max_stack_, stack_above + count);
    for (std::uint32_t i = 0; i < count; ++i) {
      const gpu::BvhChild& child = bvh_.children[first + i];
      if (child.meta != 255u) return reject("meta ", child.meta);
      const std::uint32_t range_first = next_triangle_;
      Aabb sub;
      if (gpu::is_leaf(child.ref)) {
        if (!leaf(child.ref, sub)) return false;
      } else if (!visit(child.ref, depth + 1, stack_above + count - 1, sub)) {
        return false;
      }
      if (!same(sub, Aabb{child.lo, child.hi}))
        return reject("child ", first + i, " box is not the tight bound of its triangles");
      const TriangleRange r = subtree_triangles(bvh_, child.ref);
      if (r.first != range_first || r.count != next_triangle_ - range_first)
        return reject("subtree_triangles of child ", first + i, " wrong");
      bounds.grow(sub);
    }
    sah_ += ratio(bounds) * options_.traversal_cost;
    return true;
  }

  bool leaf(std::uint32_t ref, Aabb& bounds) {
    const std::uint32_t first = gpu::leaf_first(ref), count = gpu::leaf_count(ref);
    if (first != next_triangle_) return reject("leaf at ", first, ", expected ", next_triangle_);
    if (count > options_.max_leaf_size) return reject("leaf of ", count, " triangles");
    if (first + count > bvh_.triangles.size()) return reject("leaf at ", first, " out of range");
    next_triangle_ += count;
    ++leaves_;
    for (std::uint32_t i = first; i < first + count; ++i) {
      const gpu::Triangle& t = bvh_.triangles[i];
      if (t.prim >= seen_.size() || seen_[t.prim]++ != 0)
        return reject("prim ", t.prim, " out of range or in two leaves");
      const glm::uvec3 idx = scene_.triangles[t.prim];
      if (t.v0 != scene_.positions[idx.x] || t.v1 != scene_.positions[idx.y] || t.v2 != scene_.positions[idx.z])
        return reject("triangle ", i, " vertices differ from prim ", t.prim);
      const std::uint32_t material = scene_.material_ids.empty() ? 0u : scene_.material_ids[t.prim];
      if (t.material != material) return reject("triangle ", i, " material");
      bounds.grow(t.v0);
      bounds.grow(t.v1);
      bounds.grow(t.v2);
    }
    sah_ += ratio(bounds) * count * options_.triangle_cost;
    return true;
  }

  const Scene& scene_;
  const WideBvh& bvh_;
  BvhBuildOptions options_;
  std::vector<std::uint8_t> seen_;
  std::string error_;
  double inv_root_area_ = 0.0;
  std::uint32_t next_record_ = 0, next_triangle_ = 0, depth_ = 0, max_stack_ = 0;
  std::uint64_t inner_ = 0, leaves_ = 0;
  double sah_ = 0.0;
};

inline std::string check_bvh(const Scene& scene, const WideBvh& bvh, const BvhBuildOptions& options) {
  return BvhChecker(scene, bvh, options).run();
}

}  // namespace subcull::test
