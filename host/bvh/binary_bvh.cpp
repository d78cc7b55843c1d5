// binary_bvh.cpp: binned-SAH binary BVH build, parallel over subtrees.
//
// Primitives are PrimRefs (bounds + index) partitioned in place, so binning and
// partitioning read memory sequentially; boxes are four 16-byte-aligned lanes, so the
// compiler turns each box update into one SSE min and one max.
//
// Parallelism: the top of the tree is built on the calling thread, each large node
// binned and partitioned by the whole thread team (chunks of the node's range, then
// an in-place exchange of the misplaced elements). Below a size threshold, subtrees
// become tasks that the team builds independently into their own node arrays,
// appended in a fixed order. Every split depends only on the set of primitives in a node, never
// on their order, and leaves are sorted by primitive index at the end, so the tree
// does not depend on the number of threads.
#include "bvh/binary_bvh.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <atomic>
#include <bit>
#include <cassert>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <thread>

#include "bvh/bvh.h"
#include "common/parallel.h"
#include "common/thread_team.h"

namespace subcull {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Four floats in one SSE register where available (every x86-64), else four lanes
// the compiler may vectorize. Operands never hold NaN, so min/max are exact and
// commutative except for the sign of zero, which PrimRef::make canonicalizes.
struct alignas(16) Float4 {
  float v[4];
};

#if defined(__SSE2__)
inline __m128 load(const Float4& a) { return _mm_load_ps(a.v); }
inline Float4 store(__m128 x) {
  Float4 r;
  _mm_store_ps(r.v, x);
  return r;
}
inline Float4 min4(const Float4& a, const Float4& b) { return store(_mm_min_ps(load(a), load(b))); }
inline Float4 max4(const Float4& a, const Float4& b) { return store(_mm_max_ps(load(a), load(b))); }
inline Float4 add4(const Float4& a, const Float4& b) { return store(_mm_add_ps(load(a), load(b))); }
#else
inline Float4 min4(Float4 a, const Float4& b) {
  for (int k = 0; k < 4; ++k) a.v[k] = std::min(a.v[k], b.v[k]);
  return a;
}
inline Float4 max4(Float4 a, const Float4& b) {
  for (int k = 0; k < 4; ++k) a.v[k] = std::max(a.v[k], b.v[k]);
  return a;
}
inline Float4 add4(Float4 a, const Float4& b) {
  for (int k = 0; k < 4; ++k) a.v[k] += b.v[k];
  return a;
}
#endif

// A primitive's bounds, with its index in lane 3 of lo as the bits of a positive
// normal float (index + 2^23), so the SIMD lanes never hold a NaN or a denormal.
// Centroids are used doubled, lo + hi: this scales the binning exactly. Trivially
// constructible, so its large arrays are not zeroed first.
struct PrimRef {
  static constexpr std::uint32_t kIndexBias = 0x00800000u;
  Float4 lo, hi;

  static PrimRef make(const Aabb& b, std::uint32_t prim) {
    // + 0 turns -0 into +0, so box unions are bitwise independent of their order.
    return {{{b.lo.x + 0.0f, b.lo.y + 0.0f, b.lo.z + 0.0f, std::bit_cast<float>(prim + kIndexBias)}},
            {{b.hi.x + 0.0f, b.hi.y + 0.0f, b.hi.z + 0.0f, 0.0f}}};
  }
  std::uint32_t prim() const { return std::bit_cast<std::uint32_t>(lo.v[3]) - kIndexBias; }
  Float4 centroid2() const { return add4(lo, hi); }
  float centroid2(int axis) const { return lo.v[axis] + hi.v[axis]; }
};

// A box in lanes 0..2; lane 3 is carried along and never read.
struct Box4 {
  Float4 lo{{kInf, kInf, kInf, kInf}};
  Float4 hi{{-kInf, -kInf, -kInf, -kInf}};

  void grow(const Box4& b) {
    lo = min4(lo, b.lo);
    hi = max4(hi, b.hi);
  }
  void grow(const PrimRef& r) {
    lo = min4(lo, r.lo);
    hi = max4(hi, r.hi);
  }
  void grow(const Float4& p) {
    lo = min4(lo, p);
    hi = max4(hi, p);
  }
  Aabb aabb() const { return {{lo.v[0], lo.v[1], lo.v[2]}, {hi.v[0], hi.v[1], hi.v[2]}}; }
  float half_area() const { return aabb().half_area(); }
};

struct Bin {
  Box4 box;
  std::uint32_t count = 0;
};

// A node whose bounds, first and count are set but whose split is not decided yet.
struct WorkItem {
  std::uint32_t node = 0;
  Box4 centroid_bounds;  // of the doubled centroids
  std::uint32_t depth = 0;
};

// Maps doubled centroids to bins along the axes of a node's centroid bounds:
// bin = min((c - lo) * scale, bins - 1), truncated. c >= lo, so the product is >= 0
// and finite; c = hi gives `bins`, hence the clamp (in float, exact for bins <= 64).
struct BinMapping {
  Float4 lo{{0, 0, 0, 0}};     // of the node's doubled centroids
  Float4 scale{{0, 0, 0, 0}};  // bins / extent; 0 on an axis that cannot be binned
  float last = 0.0f;

  std::uint32_t operator()(int axis, float c) const {
    return static_cast<std::uint32_t>(std::min((c - lo.v[axis]) * scale.v[axis], last));
  }
  // All three axes at once (the same arithmetic, in SIMD lanes).
  void operator()(const Float4& c, std::uint32_t (&bin)[3]) const {
#if defined(__SSE2__)
    const __m128 f = _mm_min_ps(_mm_mul_ps(_mm_sub_ps(load(c), load(lo)), load(scale)), _mm_set1_ps(last));
    alignas(16) std::int32_t i[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(i), _mm_cvttps_epi32(f));
    for (int k = 0; k < 3; ++k) bin[k] = static_cast<std::uint32_t>(i[k]);
#else
    for (int k = 0; k < 3; ++k) bin[k] = (*this)(k, c.v[k]);
#endif
  }
};

struct Range {
  std::uint32_t first, count;
};

// Part t of `parts` nearly equal parts of [first, first + count).
Range part(std::uint32_t first, std::uint32_t count, std::uint32_t t, std::uint32_t parts) {
  const auto begin = static_cast<std::uint32_t>(std::uint64_t{count} * t / parts);
  const auto end = static_cast<std::uint32_t>(std::uint64_t{count} * (t + 1) / parts);
  return {first + begin, end - begin};
}

// Nodes at least this large are binned and partitioned by the whole team.
constexpr std::uint32_t kTeamNodeMin = 4096;

class Builder {
 public:
  Builder(std::span<PrimRef> refs, const BinaryBuildConfig& config)
      : refs_(refs), config_(config), bins_(3 * config.bins), nonempty_(config.bins), right_cost_(config.bins) {}

  // Lets large nodes use the team.
  void use_team(ThreadTeam& team) {
    team_ = &team;
    team_bins_.assign(team.size() * bins_.size(), Bin{});
    chunk_sides_.resize(team.size());
    chunk_left_.resize(team.size());
    for (std::vector<Range>& m : misplaced_) m.reserve(team.size());
  }

  // Builds the subtree of nodes[root.node]. Nodes with at most defer_max primitives
  // are not split but appended to *deferred (when deferred is not null).
  void build(std::vector<BinaryNode>& nodes, const WorkItem& root, std::vector<WorkItem>* deferred,
             std::uint32_t defer_max) {
    stack_.clear();
    stack_.push_back(root);
    while (!stack_.empty()) {
      const WorkItem item = stack_.back();
      stack_.pop_back();
      const BinaryNode node = nodes[item.node];
      if (node.count <= 1) continue;  // a single primitive is always a leaf
      if (deferred != nullptr && node.count <= defer_max) {
        deferred->push_back(item);
        continue;
      }
      Child children[2];
      if (!split(node, item, children)) continue;  // stays a leaf
      const auto left = static_cast<std::uint32_t>(nodes.size());
      nodes[item.node].left = left;
      for (const Child& c : children) nodes.push_back(c.node);
      // Right first, so the left subtree is built (and numbered) first.
      stack_.push_back({left + 1, children[1].centroid_bounds, item.depth + 1});
      stack_.push_back({left, children[0].centroid_bounds, item.depth + 1});
    }
  }

 private:
  struct Child {
    BinaryNode node;
    Box4 centroid_bounds;
  };
  struct Split {
    std::uint32_t axis = 0;
    std::uint32_t bin = 0;  // the left side holds bins [0, bin)
    float cost = kInf;      // A_l n_l + A_r n_r
  };

  // Decides the node: returns false for a leaf, or partitions its primitives and
  // fills both children.
  bool split(const BinaryNode& node, const WorkItem& item, Child (&children)[2]) {
    const bool may_be_leaf = node.count <= config_.max_leaf_size;
    if (item.depth < kMaxSahDepth) {
      BinMapping mapping;
      Split best;
      if (find_binned_split(node, item.centroid_bounds, mapping, best)) {
        const float area = node.bounds.half_area();
        const float split_cost = config_.traversal_cost * area + config_.triangle_cost * best.cost;
        const float leaf_cost = config_.triangle_cost * area * static_cast<float>(node.count);
        if (may_be_leaf && !(split_cost < leaf_cost)) return false;
        partition_binned(node, mapping, best, children);
        return true;
      }
    }
    if (may_be_leaf) return false;
    median_split(node, item.centroid_bounds, children);
    return true;
  }

  // Bins the node's centroids along every axis with a nonzero extent and sweeps for
  // the split of least A_l n_l + A_r n_r. False when no split has both sides nonempty.
  bool find_binned_split(const BinaryNode& node, const Box4& cb, BinMapping& mapping, Split& best) {
    const std::uint32_t bins = config_.bins;
    mapping.last = static_cast<float>(bins - 1);
    bool any_axis = false;
    for (int a = 0; a < 3; ++a) {
      const float extent = cb.hi.v[a] - cb.lo.v[a];
      const float scale = static_cast<float>(bins) / extent;
      // Binnable when (c - lo) * scale is finite for every centroid c of the node;
      // otherwise everything maps to bin 0 (lo = scale = 0, c is finite).
      if (extent > 0.0f && extent < kInf && scale < kInf) {
        mapping.lo.v[a] = cb.lo.v[a];
        mapping.scale.v[a] = scale;
        any_axis = true;
      }
    }
    if (!any_axis) return false;

    // The bins are empty here: the sweep below empties the ones it reads.
    Bin* bx = bins_.data();
    std::uint64_t used[3] = {0, 0, 0};
    if (uses_team(node)) {
      team_->run([&](std::uint32_t t) {
        const Range r = chunk(node, t);
        std::uint64_t chunk_used[3] = {0, 0, 0};
        bin_range(refs_.data() + r.first, refs_.data() + r.first + r.count, mapping,
                  team_bins_.data() + t * bins_.size(), chunk_used);
      });
      for (std::uint32_t t = 0; t < team_->size(); ++t)
        for (std::size_t i = 0; i < bins_.size(); ++i) {
          Bin& b = team_bins_[t * bins_.size() + i];
          bins_[i].box.grow(b.box);
          bins_[i].count += b.count;
          if (b.count != 0) used[i / bins] |= std::uint64_t{1} << (i % bins);
          b = Bin{};
        }
    } else {
      bin_range(refs_.data() + node.first, refs_.data() + node.first + node.count, mapping, bx, used);
    }

    // Sweep each axis over its nonempty bins only: every split between the same two
    // nonempty bins costs the same, and the first of them (bin index + 1) is taken.
    bool found = false;
    for (std::uint32_t a = 0; a < 3; ++a) {
      Bin* axis_bins = bx + a * bins;
      std::uint32_t m = 0;
      for (std::uint64_t left = used[a]; left != 0; left &= left - 1) {
        const auto i = static_cast<std::uint32_t>(std::countr_zero(left));
        nonempty_[m++] = {axis_bins[i], i};
        axis_bins[i] = Bin{};
      }
      if (mapping.scale.v[a] == 0.0f || m < 2) continue;
      // right_cost_[k]: A n of the nonempty bins k..m-1.
      Box4 acc;
      std::uint32_t n = 0;
      for (std::uint32_t k = m - 1; k > 0; --k) {
        acc.grow(nonempty_[k].bin.box);
        n += nonempty_[k].bin.count;
        right_cost_[k] = acc.half_area() * static_cast<float>(n);
      }
      acc = Box4{};
      n = 0;
      for (std::uint32_t k = 0; k + 1 < m; ++k) {
        acc.grow(nonempty_[k].bin.box);
        n += nonempty_[k].bin.count;
        const float cost = acc.half_area() * static_cast<float>(n) + right_cost_[k + 1];
        if (cost < best.cost) {
          best = {a, nonempty_[k].index + 1, cost};
          found = true;
        }
      }
    }
    return found;
  }

  // Adds [begin, end) to the bins (3 x config.bins) and marks the bins used.
  void bin_range(const PrimRef* begin, const PrimRef* end, const BinMapping& mapping, Bin* bins,
                 std::uint64_t (&used)[3]) const {
    Bin* bx = bins;
    Bin* by = bx + config_.bins;
    Bin* bz = by + config_.bins;
    std::uint64_t ux = 0, uy = 0, uz = 0;
    for (const PrimRef* r = begin; r != end; ++r) {
      std::uint32_t bin[3];
      mapping(r->centroid2(), bin);
      const std::uint32_t ix = bin[0], iy = bin[1], iz = bin[2];
      bx[ix].box.grow(*r);
      ++bx[ix].count;
      by[iy].box.grow(*r);
      ++by[iy].count;
      bz[iz].box.grow(*r);
      ++bz[iz].count;
      ux |= std::uint64_t{1} << ix;
      uy |= std::uint64_t{1} << iy;
      uz |= std::uint64_t{1} << iz;
    }
    used[0] |= ux;
    used[1] |= uy;
    used[2] |= uz;
  }

  bool uses_team(const BinaryNode& node) const { return team_ != nullptr && node.count >= kTeamNodeMin; }
  // Chunk t of the team's split of the node's range.
  Range chunk(const BinaryNode& node, std::uint32_t t) const { return part(node.first, node.count, t, team_->size()); }

  // The bounds and centroid bounds of both sides of a partition: [0] left, [1] right.
  struct SideBounds {
    Box4 bounds[2], cbounds[2];

    void grow(const SideBounds& o) {
      for (int side = 0; side < 2; ++side) {
        bounds[side].grow(o.bounds[side]);
        cbounds[side].grow(o.cbounds[side]);
      }
    }
  };

  // Partitions by bin < split.bin, gathering the children's bounds on the way. Both
  // sides are nonempty: the split was chosen between two nonempty bins.
  void partition_binned(const BinaryNode& node, const BinMapping& mapping, const Split& split,
                        Child (&children)[2]) {
    SideBounds sides;
    const std::uint32_t left_count =
        uses_team(node) ? partition_team(node, mapping, split, sides)
                        : partition_range(refs_.data() + node.first, refs_.data() + node.first + node.count, mapping,
                                          split, sides);
    assert(left_count > 0 && left_count < node.count);
    set_children(node, left_count, sides.bounds, sides.cbounds, children);
  }

  // Branch-free Lomuto partition of [begin, end): each element is swapped with the
  // first right one, and the boundary advances past a left one. Returns the number
  // of left elements, now first.
  std::uint32_t partition_range(PrimRef* begin, PrimRef* end, const BinMapping& mapping, const Split& split,
                                SideBounds& sides) const {
    PrimRef* mid = begin;
    const int a = static_cast<int>(split.axis);
    for (PrimRef* r = begin; r != end; ++r) {
      const PrimRef p = *r;
      const std::uint32_t left = mapping(a, p.centroid2(a)) < split.bin ? 1u : 0u;
      sides.bounds[1 - left].grow(p);
      sides.cbounds[1 - left].grow(p.centroid2());
      *r = *mid;
      *mid = p;
      mid += left;
    }
    return static_cast<std::uint32_t>(mid - begin);
  }

  // The team's partition, in place: every chunk partitions itself, then the right
  // elements left of the node's final boundary trade places with the left elements
  // right of it (there are as many of each), in parallel.
  std::uint32_t partition_team(const BinaryNode& node, const BinMapping& mapping, const Split& split,
                               SideBounds& sides) {
    const std::uint32_t size = team_->size();
    team_->run([&](std::uint32_t t) {
      const Range r = chunk(node, t);
      chunk_sides_[t] = SideBounds{};
      chunk_left_[t] = partition_range(refs_.data() + r.first, refs_.data() + r.first + r.count, mapping, split,
                                       chunk_sides_[t]);
    });
    std::uint32_t left_count = 0;
    for (std::uint32_t t = 0; t < size; ++t) {
      left_count += chunk_left_[t];
      sides.grow(chunk_sides_[t]);
    }
    const std::uint32_t boundary = node.first + left_count, end = node.first + node.count;
    auto clip = [](std::uint32_t lo, std::uint32_t hi, std::uint32_t min, std::uint32_t max) {
      lo = std::max(lo, min);
      hi = std::min(hi, max);
      return Range{lo, hi > lo ? hi - lo : 0};
    };
    misplaced_[0].clear();  // right elements before the boundary
    misplaced_[1].clear();  // left elements after it
    std::uint32_t count = 0;
    for (std::uint32_t t = 0; t < size; ++t) {
      const Range r = chunk(node, t);
      const std::uint32_t mid = r.first + chunk_left_[t];
      const Range right = clip(mid, r.first + r.count, node.first, boundary);
      const Range left = clip(r.first, mid, boundary, end);
      if (right.count > 0) misplaced_[0].push_back(right);
      if (left.count > 0) misplaced_[1].push_back(left);
      count += right.count;
    }
    team_->run([&](std::uint32_t t) {
      const Range k = part(0, count, t, size);
      if (k.count == 0) return;
      RangeCursor a(misplaced_[0], k.first), b(misplaced_[1], k.first);
      for (std::uint32_t i = 0; i < k.count; ++i, a.next(), b.next()) std::swap(refs_[a.position()], refs_[b.position()]);
    });
    return left_count;
  }

  // Walks the positions of a list of ranges from the k-th one on.
  class RangeCursor {
   public:
    RangeCursor(const std::vector<Range>& ranges, std::uint32_t k) : ranges_(ranges) {
      while (k >= ranges_[index_].count) k -= ranges_[index_++].count;
      offset_ = k;
    }
    std::uint32_t position() const { return ranges_[index_].first + offset_; }
    void next() {
      if (++offset_ == ranges_[index_].count) {
        ++index_;
        offset_ = 0;
      }
    }

   private:
    const std::vector<Range>& ranges_;
    std::size_t index_ = 0;
    std::uint32_t offset_ = 0;
  };

  // Object median on the axis of largest centroid extent; ties by primitive index, so
  // coincident centroids still split into halves deterministically.
  void median_split(const BinaryNode& node, const Box4& cb, Child (&children)[2]) {
    const glm::vec3 extent = cb.aabb().extent();
    int axis = 0;
    if (extent.y > extent[axis]) axis = 1;
    if (extent.z > extent[axis]) axis = 2;
    PrimRef* begin = refs_.data() + node.first;
    const std::uint32_t half = node.count / 2;
    std::nth_element(begin, begin + half, begin + node.count, [axis](const PrimRef& a, const PrimRef& b) {
      const float ca = a.centroid2(axis), cb_ = b.centroid2(axis);
      return ca < cb_ || (ca == cb_ && a.prim() < b.prim());
    });
    Box4 bounds[2], cbounds[2];
    for (std::uint32_t i = 0; i < node.count; ++i) {
      const int side = i < half ? 0 : 1;
      bounds[side].grow(begin[i]);
      cbounds[side].grow(begin[i].centroid2());
    }
    set_children(node, half, bounds, cbounds, children);
  }

  static void set_children(const BinaryNode& node, std::uint32_t left_count, const Box4 (&bounds)[2],
                           const Box4 (&cbounds)[2], Child (&children)[2]) {
    children[0] = {{bounds[0].aabb(), node.first, left_count, 0}, cbounds[0]};
    children[1] = {{bounds[1].aabb(), node.first + left_count, node.count - left_count, 0}, cbounds[1]};
  }

  struct IndexedBin {
    Bin bin;
    std::uint32_t index = 0;
  };

  std::span<PrimRef> refs_;
  BinaryBuildConfig config_;
  std::vector<Bin> bins_;             // 3 axes x config.bins, empty between nodes
  std::vector<IndexedBin> nonempty_;  // one axis' nonempty bins, in order
  std::vector<float> right_cost_;     // per nonempty bin
  std::vector<WorkItem> stack_;
  // Team use (large nodes of the top of the tree) only.
  ThreadTeam* team_ = nullptr;
  std::vector<Bin> team_bins_;                // per thread, like bins_
  std::vector<SideBounds> chunk_sides_;       // per thread
  std::vector<std::uint32_t> chunk_left_;     // per thread
  std::vector<Range> misplaced_[2];           // see partition_team()
};

// Builds the deferred subtrees on `threads` threads, largest first, each into its own
// node array (with its root at 0), then appends them in task order: local node
// i > 0 becomes base + i - 1.
void build_deferred(BinaryBvh& bvh, std::span<PrimRef> refs, const std::vector<WorkItem>& tasks,
                    const BinaryBuildConfig& config, ThreadTeam& team) {
  std::vector<std::uint32_t> order(tasks.size());
  for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return bvh.nodes[tasks[a].node].count > bvh.nodes[tasks[b].node].count;
  });
  std::vector<std::vector<BinaryNode>> subtrees(tasks.size());
  std::atomic<std::size_t> next{0};
  team.run([&](std::uint32_t) {
    Builder builder(refs, config);
    for (std::size_t k; (k = next.fetch_add(1)) < order.size();) {
      const WorkItem& task = tasks[order[k]];
      std::vector<BinaryNode>& local = subtrees[order[k]];
      local.reserve(2 * static_cast<std::size_t>(bvh.nodes[task.node].count) - 1);
      local.push_back(bvh.nodes[task.node]);
      builder.build(local, {0, task.centroid_bounds, task.depth}, nullptr, 0);
    }
  });

  for (std::size_t k = 0; k < tasks.size(); ++k) {
    const std::vector<BinaryNode>& local = subtrees[k];
    if (local[0].is_leaf()) continue;
    const auto base = static_cast<std::uint32_t>(bvh.nodes.size());
    auto remap = [base](std::uint32_t left) { return left == 0 ? 0 : left - 1 + base; };
    bvh.nodes[tasks[k].node].left = remap(local[0].left);
    for (std::size_t i = 1; i < local.size(); ++i) {
      BinaryNode node = local[i];
      node.left = remap(node.left);
      bvh.nodes.push_back(node);
    }
  }
}

}  // namespace

BinaryBvh build_binary_bvh(std::uint32_t count, const PrimBounds& bounds_of, const BinaryBuildConfig& config) {
  assert(count > 0);
  const std::uint32_t n = count;
  // The top of the tree is built by the team, subtrees below defer_max become tasks;
  // a few tasks per thread balance the uneven subtree sizes of SAH splits.
  const std::uint32_t threads = std::max(1u, config.threads);
  const std::uint32_t defer_max = std::max(n / (16 * threads), 1024u);
  std::optional<ThreadTeam> team;
  if (threads > 1 && n > defer_max) team.emplace(threads);
  const std::uint32_t parts = team ? team->size() : 1;
  auto for_parts = [&](std::uint32_t size, const std::function<void(Range, std::uint32_t)>& body) {
    if (!team) return body({0, size}, 0);
    team->run([&](std::uint32_t t) { body(part(0, size, t, parts), t); });
  };

  // The references and their bounds, in parts (min and max are exact, so the union
  // does not depend on the parts).
  const auto refs_storage = std::make_unique_for_overwrite<PrimRef[]>(n);
  const std::span<PrimRef> refs(refs_storage.get(), n);
  std::vector<Box4> part_bounds(parts), part_centroids(parts);
  for_parts(n, [&](Range r, std::uint32_t t) {
    Box4 b, c;
    for (std::uint32_t i = r.first; i < r.first + r.count; ++i) {
      refs[i] = PrimRef::make(bounds_of(i), i);
      b.grow(refs[i]);
      c.grow(refs[i].centroid2());
    }
    part_bounds[t] = b;
    part_centroids[t] = c;
  });
  Box4 bounds;
  WorkItem root;
  for (std::uint32_t t = 0; t < parts; ++t) {
    bounds.grow(part_bounds[t]);
    root.centroid_bounds.grow(part_centroids[t]);
  }
  BinaryBvh bvh;
  bvh.nodes.reserve(2 * static_cast<std::size_t>(n) - 1);
  bvh.nodes.push_back({bounds.aabb(), 0, n, 0});

  Builder top(refs, config);
  if (!team) {
    top.build(bvh.nodes, root, nullptr, 0);
  } else {
    top.use_team(*team);
    std::vector<WorkItem> tasks;
    top.build(bvh.nodes, root, &tasks, defer_max);
    build_deferred(bvh, refs, tasks, config, *team);
  }

  // Every leaf's primitives, in index order: the partitions' orders differ between
  // thread counts, their sets do not.
  bvh.prims.resize(n);
  for_parts(static_cast<std::uint32_t>(bvh.nodes.size()), [&](Range r, std::uint32_t) {
    for (std::uint32_t i = r.first; i < r.first + r.count; ++i) {
      const BinaryNode& node = bvh.nodes[i];
      if (!node.is_leaf()) continue;
      const auto first = bvh.prims.begin() + node.first;
      for (std::uint32_t k = 0; k < node.count; ++k) first[k] = refs[node.first + k].prim();
      std::sort(first, first + node.count);
    }
  });
  return bvh;
}

}  // namespace subcull
