// bvh.cpp: build_wide_bvh(): binary build, greedy SAH collapse, depth-first flatten.
//
// Collapse: each wide node starts from the two children of a binary inner node and,
// while it has fewer than `width` children, replaces the inner child of largest
// surface area by its two children (in place, left then right). This is the greedy
// collapse of Embree-style BVH4/8 builders: it opens the children a ray is most likely
// to enter. Binary leaves stay leaves (at most max_leaf_size triangles each), so the
// child order is the binary tree's left-to-right order and every subtree's triangles
// are one contiguous range of BinaryBvh::prims, which is the leaf order.
//
// SAH cost of the wide tree, relative to the root's area A(root):
//   sum over inner nodes n  of A(n) / A(root) * traversal_cost
// + sum over leaves l       of A(l) / A(root) * count(l) * triangle_cost,
// where A is the surface area of the node's box (the union of its child boxes) and of
// the leaf's child box. The root contributes traversal_cost. A(root) = 0 (a scene of
// collinear triangles) counts every ratio as 1.
#include "bvh/bvh.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <string>

#include "bvh/binary_bvh.h"
#include "common/error.h"
#include "common/host_memory.h"
#include "common/parallel.h"

namespace subcull {
namespace {

constexpr std::uint32_t kMetaAllOnes = 255;  // codebook index of the all-ones mask
constexpr std::size_t kChunk = 1 << 14;      // triangles per parallel_for chunk

// The file an error message names.
std::string source_name(const Scene& scene) { return scene.source.empty() ? "BVH build" : scene.source; }

void validate(const Scene& scene, const BvhBuildOptions& options) {
  const std::string where = source_name(scene);
  if (options.width != 2 && options.width != 4 && options.width != 8)
    throw InputError(where + ": BVH width must be 2, 4 or 8, not " + std::to_string(options.width));
  if (options.max_leaf_size < 1 || options.max_leaf_size > gpu::SC_MAX_LEAF_SIZE)
    throw InputError(where + ": BVH leaf size must be 1.." + std::to_string(gpu::SC_MAX_LEAF_SIZE) +
                     ", not " + std::to_string(options.max_leaf_size));
  if (options.bins < 2 || options.bins > kMaxBins)
    throw InputError(where + ": BVH bins must be 2.." + std::to_string(kMaxBins) + ", not " +
                     std::to_string(options.bins));
  if (!(options.traversal_cost >= 0.0f && options.triangle_cost > 0.0f) ||
      !std::isfinite(options.traversal_cost) || !std::isfinite(options.triangle_cost))
    throw InputError(where + ": BVH SAH costs must be finite, traversal >= 0, triangle > 0");
  if (scene.triangles.empty()) throw InputError(where + ": the scene has no triangles");
  // Leaf refs hold 27 bits of first triangle; a tree has fewer than 2n child records.
  if (scene.triangles.size() > gpu::SC_LEAF_FIRST_MASK)
    throw InputError(where + ": too many triangles for the BVH layout (" +
                     std::to_string(scene.triangles.size()) + ")");
  if (!scene.material_ids.empty() && scene.material_ids.size() != scene.triangles.size())
    throw InputError(where + ": material_ids and triangles differ in size");
}

bool finite3(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

Aabb triangle_bounds(const Scene& scene, std::size_t i) {
  const glm::uvec3 t = scene.triangles[i];
  Aabb b;
  b.grow(scene.positions[t.x]);
  b.grow(scene.positions[t.y]);
  b.grow(scene.positions[t.z]);
  return b;
}

// Checks the vertex indices and that every triangle's bounds are usable by the
// builder: finite, with finite extents and doubled centroids (lo + hi). In parallel;
// the error is raised on the calling thread.
void validate_triangles(const Scene& scene, std::uint32_t threads) {
  const auto vertex_count = static_cast<std::uint32_t>(scene.positions.size());
  auto in_range = [vertex_count](const glm::uvec3& t) {
    return t.x < vertex_count && t.y < vertex_count && t.z < vertex_count;
  };
  std::atomic<bool> bad_index{false}, non_finite{false};
  parallel_for(scene.triangles.size(), kChunk, threads, [&](std::size_t begin, std::size_t end, std::uint32_t) {
    bool indices_ok = true, finite = true;
    for (std::size_t i = begin; i < end; ++i) {
      if (!in_range(scene.triangles[i])) {
        indices_ok = false;
        continue;
      }
      const Aabb b = triangle_bounds(scene, i);
      finite = finite && finite3(b.lo) && finite3(b.hi) && finite3(b.hi - b.lo) && finite3(b.lo + b.hi);
    }
    if (!indices_ok) bad_index = true;
    if (!finite) non_finite = true;
  });
  if (bad_index) {
    std::size_t i = 0;
    while (in_range(scene.triangles[i])) ++i;
    throw InputError(source_name(scene) + ": triangle " + std::to_string(i) + " has a vertex index out of range");
  }
  if (non_finite) throw InputError(source_name(scene) + ": the scene has non-finite or huge vertex positions");
}

// Writes the wide nodes depth first and gathers the statistics.
class Flattener {
 public:
  Flattener(const BinaryBvh& binary, const BvhBuildOptions& options, WideBvh& out)
      : binary_(binary), options_(options), out_(out) {
    const float root_area = binary.nodes[0].bounds.half_area();
    inv_root_area_ = root_area > 0.0f ? 1.0 / root_area : 0.0;
  }

  // Emits the wide node of a binary inner node (its child run at the end of
  // out.children, then the subtrees of its inner children in order) and returns its
  // reference. `stack_above`: siblings a traversal leaves on the stack above it.
  std::uint32_t emit_inner(std::uint32_t node, std::uint32_t depth, std::uint32_t stack_above) {
    std::uint32_t kids[gpu::SC_MAX_WIDTH];
    const std::uint32_t count = collapse(node, kids);
    const auto first = static_cast<std::uint32_t>(out_.children.size());
    out_.children.resize(first + count);

    BvhStats& s = out_.stats;
    ++s.inner_nodes;
    s.depth = std::max(s.depth, depth);
    s.max_stack = std::max(s.max_stack, stack_above + count);
    sah_ += area_ratio(binary_.nodes[node].bounds) * options_.traversal_cost;

    for (std::uint32_t i = 0; i < count; ++i) {
      const BinaryNode& child = binary_.nodes[kids[i]];
      const std::uint32_t ref = child.is_leaf()
                                    ? emit_leaf(child)
                                    : emit_inner(kids[i], depth + 1, stack_above + count - 1);
      out_.children[first + i] = {child.bounds.lo, ref, child.bounds.hi, kMetaAllOnes};
    }
    return gpu::make_inner_ref(first, count);
  }

  std::uint32_t emit_leaf(const BinaryNode& leaf) {
    ++out_.stats.leaves;
    sah_ += area_ratio(leaf.bounds) * leaf.count * options_.triangle_cost;
    return gpu::make_leaf_ref(leaf.first, leaf.count);
  }

  double sah() const { return sah_; }

 private:
  // Greedy: open the inner child of largest area until `width` children.
  std::uint32_t collapse(std::uint32_t node, std::uint32_t (&kids)[gpu::SC_MAX_WIDTH]) const {
    const std::uint32_t left = binary_.nodes[node].left;
    kids[0] = left;
    kids[1] = left + 1;
    std::uint32_t count = 2;
    while (count < options_.width) {
      std::uint32_t best = count;
      float best_area = -1.0f;
      for (std::uint32_t i = 0; i < count; ++i) {
        const BinaryNode& c = binary_.nodes[kids[i]];
        if (!c.is_leaf() && c.bounds.half_area() > best_area) {
          best = i;
          best_area = c.bounds.half_area();
        }
      }
      if (best == count) break;  // only leaves left
      const std::uint32_t opened = binary_.nodes[kids[best]].left;
      std::copy_backward(kids + best + 1, kids + count, kids + count + 1);
      kids[best] = opened;
      kids[best + 1] = opened + 1;
      ++count;
    }
    return count;
  }

  double area_ratio(const Aabb& b) const {
    return inv_root_area_ > 0.0 ? b.half_area() * inv_root_area_ : 1.0;
  }

  const BinaryBvh& binary_;
  const BvhBuildOptions& options_;
  WideBvh& out_;
  double inv_root_area_ = 0.0;
  double sah_ = 0.0;
};

WideBvh build_tree(const Scene& scene, const BvhBuildOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::uint32_t threads = resolve_threads(options.threads);
  validate_triangles(scene, threads);

  BinaryBuildConfig config;
  config.bins = options.bins;
  config.max_leaf_size = options.max_leaf_size;
  config.traversal_cost = options.traversal_cost;
  config.triangle_cost = options.triangle_cost;
  config.threads = threads;
  const BinaryBvh binary = build_binary_bvh(static_cast<std::uint32_t>(scene.triangles.size()),
                                            [&scene](std::uint32_t i) { return triangle_bounds(scene, i); }, config);

  WideBvh bvh;
  bvh.width = options.width;
  bvh.source = scene.source;
  bvh.bounds = binary.nodes[0].bounds;
  // Fresh memory costs a page fault per page when first written: the triangles' array
  // takes its faults on another thread while the tree is flattened.
  FirstError alloc_error;
  ThreadGroup triangles_alloc(1);
  auto alloc_triangles = [&] { alloc_error.run([&] { bvh.triangles.resize(binary.prims.size()); }); };
  if (threads <= 1 || !triangles_alloc.start(alloc_triangles)) alloc_triangles();
  bvh.children.reserve(binary.nodes.size());
  Flattener flattener(binary, options, bvh);
  if (binary.nodes[0].is_leaf()) {
    // The root stays an inner node: one record holding the whole scene as a leaf.
    bvh.children.push_back({bvh.bounds.lo, flattener.emit_leaf(binary.nodes[0]), bvh.bounds.hi, kMetaAllOnes});
    bvh.stats.inner_nodes = 1;
    bvh.stats.depth = 1;
    bvh.stats.max_stack = 1;
    bvh.root = gpu::make_inner_ref(0, 1);
    bvh.stats.sah_cost = options.traversal_cost + flattener.sah();
  } else {
    bvh.root = flattener.emit_inner(0, 1, 0);
    bvh.stats.sah_cost = flattener.sah();
  }
  if (bvh.children.size() > gpu::SC_INNER_FIRST_MASK)
    throw InputError(source_name(scene) + ": too many BVH nodes for the layout");

  // Triangles in leaf order.
  triangles_alloc.join();
  alloc_error.rethrow();
  parallel_for(binary.prims.size(), kChunk, threads, [&](std::size_t begin, std::size_t end, std::uint32_t) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t prim = binary.prims[i];
      const glm::uvec3 t = scene.triangles[prim];
      const std::uint32_t material = scene.material_ids.empty() ? 0u : scene.material_ids[prim];
      bvh.triangles[i] = {scene.positions[t.x], prim, scene.positions[t.y], material, scene.positions[t.z], 0u};
    }
  });

  bvh.stats.bytes = bvh.children.size() * sizeof(gpu::BvhChild) + bvh.triangles.size() * sizeof(gpu::Triangle);
  bvh.stats.build_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return bvh;
}

// The build's peak above the scene, per triangle: the primitive references (32 bytes),
// the binary tree, its primitive order, the wide tree's child records and the leaf-
// ordered triangles (48 bytes). Measured: 94 bytes on ponytail-7m, 101 on the mansion.
constexpr std::uint64_t kBuildBytesPerTriangle = 88;

}  // namespace

WideBvh build_wide_bvh(const Scene& scene, const BvhBuildOptions& options) {
  validate(scene, options);
  const std::string name = source_name(scene);
  check_host_memory(name, "building the BVH of " + std::to_string(scene.triangles.size()) + " triangles",
                    scene.triangles.size() * kBuildBytesPerTriangle);
  return naming_out_of_memory(name, "while building the BVH", [&] { return build_tree(scene, options); });
}

TriangleRange subtree_triangles(const WideBvh& bvh, std::uint32_t ref) {
  // Depth first order: the range runs from the first child's first leaf to the last
  // child's last leaf.
  std::uint32_t lo = ref, hi = ref;
  while (!gpu::is_leaf(lo)) lo = bvh.children[gpu::inner_first(lo)].ref;
  while (!gpu::is_leaf(hi)) hi = bvh.children[gpu::inner_first(hi) + gpu::inner_count(hi) - 1].ref;
  const std::uint32_t first = gpu::leaf_first(lo);
  return {first, gpu::leaf_first(hi) + gpu::leaf_count(hi) - first};
}

std::vector<std::vector<std::uint32_t>> records_by_level(const WideBvh& bvh) {
  std::vector<std::vector<std::uint32_t>> levels;
  std::vector<std::uint32_t> nodes = {bvh.root};  // the inner nodes of the current level
  while (!nodes.empty()) {
    std::vector<std::uint32_t>& records = levels.emplace_back();
    std::vector<std::uint32_t> next;
    for (std::uint32_t ref : nodes)
      for (std::uint32_t r = gpu::inner_first(ref); r < gpu::inner_first(ref) + gpu::inner_count(ref); ++r) {
        records.push_back(r);
        if (!gpu::is_leaf(bvh.children[r].ref)) next.push_back(bvh.children[r].ref);
      }
    nodes = std::move(next);
  }
  return levels;
}

}  // namespace subcull
