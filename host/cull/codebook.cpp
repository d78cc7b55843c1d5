#include "cull/codebook.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <type_traits>
#include <unordered_map>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "common/error.h"
#include "common/parallel.h"

namespace subcull {

namespace {

// A distinct mask of a context: the first child record that has it (the mask is that
// child's, CodebookInput::masks) and how many children do. 8 bytes, not the mask's 32:
// a first build pays a page fault per new page, and the items' pages were half of the
// frequency codebook's time (docs/experiments.md, "Session 22").
struct Distinct {
  std::uint32_t child = 0;
  std::uint32_t count = 0;
};
// What the optimized builder keeps of each distinct mask.
struct Item {
  VoxelMask mask;
  double weight = 0.0;       // summed over the children with this mask
  double value = 0.0;        // cull probability of the mask itself
  double empty_worth = 0.0;  // weight times empty voxels, the preselection key
};

// The contexts in order of their lists' sizes, largest first (ties by context).
template <typename List>
std::array<std::size_t, kMaskContexts> largest_first(const std::array<List, kMaskContexts>& lists) {
  std::array<std::size_t, kMaskContexts> order;
  for (std::size_t c = 0; c < order.size(); ++c) order[c] = c;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return lists[a].size() > lists[b].size(); });
  return order;
}

// Whether a mask's bits all lie in its first word (every mask up to R = 4).
bool one_word(const VoxelMask& m) {
  for (int w = 1; w < kMaskWords; ++w)
    if (m.words[std::size_t(w)]) return false;
  return true;
}

// The distinct masks of each context, in order of first appearance (the children are
// sorted by context once, then the contexts run in parallel, each over its children in
// order), and for each child the index of its mask among its context's.
struct DistinctMasks {
  std::array<std::vector<Distinct>, kMaskContexts> items;
  std::array<std::vector<double>, kMaskContexts> weights;  // per item, its children's; none without input weights
  std::vector<std::uint32_t> item_of_child;
};
DistinctMasks distinct_masks(const CodebookInput& in, std::uint32_t threads) {
  std::array<std::vector<std::uint32_t>, kMaskContexts> children;
  for (std::size_t i = 0; i < in.masks.size(); ++i) {
    if (in.context[i] >= kMaskContexts) throw InputError("codebook: a mask context is out of range");
    children[in.context[i]].push_back(std::uint32_t(i));
  }
  DistinctMasks distinct;
  distinct.item_of_child.resize(in.masks.size());
  // Largest context first, so that each thread's table of slots, kept from context to
  // context, is allocated (and its pages touched) once.
  const std::array<std::size_t, kMaskContexts> order = largest_first(children);
  std::vector<std::vector<std::uint32_t>> slots_of(resolve_threads(threads));
  parallel_for(kMaskContexts, 1, threads, [&](std::size_t b, std::size_t e, std::uint32_t thread) {
    for (std::size_t next = b; next < e; ++next) {
      const std::size_t c = order[next];
      std::vector<Distinct>& items = distinct.items[c];
      std::vector<double>& weights = distinct.weights[c];
      const bool weighted = !in.weights.empty();
      // Room for every child's mask: only the pages of the items made are touched, and
      // no growth copies them (the copies and their new pages were a sixth of this step).
      items.reserve(children[c].size());
      if (weighted) weights.reserve(children[c].size());
      // Open addressing with linear probing over the items' indices: no allocation per
      // mask (a node-based map's allocations were most of this step's time).
      constexpr std::uint32_t kEmpty = ~0u;
      std::vector<std::uint32_t>& slots = slots_of[thread];
      slots.assign(std::bit_ceil(2 * children[c].size() + 1), kEmpty);
      const std::size_t wrap = slots.size() - 1;
      const std::vector<std::uint32_t>& list = children[c];
      for (std::size_t k = 0; k < list.size(); ++k) {
        // Each context's children are spread over all the masks: ask for the mask 32
        // children ahead (the loads of the masks were most of this loop's time; 8
        // ahead gained less).
        if (k + 32 < list.size()) __builtin_prefetch(in.masks.address(list[k + 32]));
        const std::uint32_t i = list[k];
        const VoxelMask mask = in.masks[i];
        std::size_t s = VoxelMaskHash{}(mask) & wrap;
        while (slots[s] != kEmpty && !(in.masks[items[slots[s]].child] == mask)) s = (s + 1) & wrap;
        if (slots[s] == kEmpty) {
          slots[s] = std::uint32_t(items.size());
          items.push_back({.child = i});
          if (weighted) weights.push_back(0.0);
        }
        items[slots[s]].count += 1;
        if (weighted) weights[slots[s]] += double(in.weights[i]);
        distinct.item_of_child[i] = slots[s];
      }
    }
  });
  return distinct;
}

// The subset test on the words that can hold bits. The builders' hot loops run on
// R = 4 masks of one word, so the word count is a compile-time constant, picked by
// with_words().
template <int Words>
bool subset(const VoxelMask& a, const VoxelMask& super) {
  std::uint64_t outside = 0;
  for (int w = 0; w < Words; ++w) outside |= a.words[w] & ~super.words[w];
  return outside == 0;
}

template <typename Body>
decltype(auto) with_words(int res, Body&& body) {
  switch ((res * res * res + 63) / 64) {
    case 1: return body(std::integral_constant<int, 1>{});
    case 2: return body(std::integral_constant<int, 2>{});
    case 3: return body(std::integral_constant<int, 3>{});
    default: return body(std::integral_constant<int, kMaskWords>{});
  }
}

// The index of the first pattern of `table` that holds `mask`; table.size() if none.
int first_superset(std::span<const VoxelMask> table, const VoxelMask& mask, int res) {
  return with_words(res, [&](auto words) {
    for (std::size_t k = 0; k < table.size(); ++k)
      if (subset<words>(mask, table[k])) return int(k);
    return int(table.size());
  });
}

// The masks transposed: per voxel, the set of the masks that hold it, `words` 64-bit
// words per voxel ((masks + 63) / 64; bit j % 64 of word j / 64 is mask j). The row
// sets, the subset lists and the superset search all start from it.
std::vector<std::uint64_t> masks_by_voxel(std::span<const VoxelMask> masks, std::size_t words) {
  std::vector<std::uint64_t> sets(std::size_t(kMaskWords) * 64 * words, 0);  // [voxel * words + word]
  for (std::size_t j = 0; j < masks.size(); ++j)
    for (int w = 0; w < kMaskWords; ++w)
      for (std::uint64_t bits = masks[j].words[std::size_t(w)]; bits; bits &= bits - 1)
        sets[(std::size_t(w) * 64 + std::size_t(std::countr_zero(bits))) * words + j / 64] |= 1ull << (j % 64);
  return sets;
}

// first_holding_word() one pattern at a time from `from` on.
int first_holding_from(std::span<const std::uint64_t> patterns, std::uint64_t mask, std::size_t from) {
  for (std::size_t k = from; k < patterns.size(); ++k)
    if (!(mask & ~patterns[k])) return int(k);
  return int(patterns.size());
}

#if defined(__x86_64__)
// first_holding_word() four patterns at a time, the rest one by one.
[[gnu::target("avx2")]] int first_holding_avx2(std::span<const std::uint64_t> patterns, std::uint64_t mask) {
  const __m256i m = _mm256_set1_epi64x(std::int64_t(mask));
  std::size_t k = 0;
  for (; k + 4 <= patterns.size(); k += 4) {
    const __m256i p = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(patterns.data() + k));
    const __m256i outside = _mm256_andnot_si256(p, m);  // mask & ~pattern
    const int held = _mm256_movemask_pd(_mm256_castsi256_pd(_mm256_cmpeq_epi64(outside, _mm256_setzero_si256())));
    if (held) return int(k) + std::countr_zero(unsigned(held));
  }
  return first_holding_from(patterns, mask, k);
}
#endif

// The first pattern of a table (of at most 256) that holds a mask. Tables of one-word
// masks (R <= 4) are scanned in order (first_holding_word()). Others are searched
// through the table transposed: per voxel, the set of patterns that hold it. The
// patterns holding a mask are the intersection of its voxels' sets, and the first of
// them its lowest bit: one 256-bit AND per set voxel of the mask instead of a subset
// test per pattern.
class SupersetFinder {
 public:
  explicit SupersetFinder(std::span<const VoxelMask> table) : size_(table.size()) {
    assert(table.size() <= std::size_t(kCodebookSize));
    one_word_ = std::all_of(table.begin(), table.end(), one_word);
    if (one_word_) {
      for (const VoxelMask& p : table) words_.push_back(p.words[0]);
      // A pattern holds a mask only with at least as many voxels: the scan for a mask
      // of n voxels starts at the first pattern of n or more (the tables are ordered
      // by voxel count; the start is right in any order).
      std::size_t k = 0;
      for (int n = 0; n <= 64; ++n) {
        while (k < words_.size() && std::popcount(words_[k]) < n) ++k;
        start_[std::size_t(n)] = std::uint16_t(k);
      }
      return;
    }
    holding_.resize(std::size_t(kMaskWords) * 64);
    for (std::size_t k = 0; k < table.size(); ++k) every_[k / 64] |= 1ull << (k % 64);
    // Fixed 256-bit sets, so that the search's loops have a constant length.
    const std::size_t words = (table.size() + 63) / 64;
    const std::vector<std::uint64_t> sets = masks_by_voxel(table, words);
    for (std::size_t voxel = 0; voxel < holding_.size(); ++voxel)
      std::copy_n(sets.begin() + std::ptrdiff_t(voxel * words), words, holding_[voxel].begin());
  }
  // first_superset(table, mask): the index, or the table's size when none holds it.
  int first(const VoxelMask& mask) const {
    if (one_word_) {
      // R <= 4: a scan of the patterns in order beats intersecting the voxels' sets.
      if (!one_word(mask)) return int(size_);
      const std::size_t start = start_[std::size_t(std::popcount(mask.words[0]))];
      return int(start) + first_holding_word(std::span(words_).subspan(start), mask.words[0]);
    }
    Set candidates = every_;
    for (int w = 0; w < kMaskWords; ++w)
      for (std::uint64_t bits = mask.words[std::size_t(w)]; bits; bits &= bits - 1) {
        const Set& holding = holding_[std::size_t(w) * 64 + std::size_t(std::countr_zero(bits))];
        std::uint64_t any = 0;
        for (std::size_t i = 0; i < candidates.size(); ++i) any |= candidates[i] &= holding[i];
        if (!any) return int(size_);
      }
    for (std::size_t i = 0; i < candidates.size(); ++i)
      if (candidates[i]) return int(i * 64 + std::size_t(std::countr_zero(candidates[i])));
    return int(size_);
  }

 private:
  using Set = std::array<std::uint64_t, kCodebookSize / 64>;
  std::size_t size_;
  bool one_word_ = false;
  std::vector<std::uint64_t> words_;  // one-word tables: the patterns
  std::array<std::uint16_t, 65> start_{};  // one-word tables: where the scan for n voxels starts
  Set every_{};               // the whole table
  std::vector<Set> holding_;  // [voxel]
};

// Duplicates and all-set removed, ordered by key(pattern) ascending (ties in the order
// of their words), padded with all-set to 255 entries, all-set appended at 255. Each
// key is computed once: the frequency table's voxel counts, taken per comparison,
// were most of its time.
template <typename Key>
std::vector<VoxelMask> finalize(std::vector<VoxelMask> patterns, int res, Key key) {
  const VoxelMask full = VoxelMask::all_set(res);
  std::erase(patterns, full);
  std::sort(patterns.begin(), patterns.end(), [](const VoxelMask& a, const VoxelMask& b) { return a.words < b.words; });
  patterns.erase(std::unique(patterns.begin(), patterns.end()), patterns.end());
  std::vector<std::pair<double, std::size_t>> keyed(patterns.size());  // by key, then by position: stable
  for (std::size_t k = 0; k < patterns.size(); ++k) keyed[k] = {double(key(patterns[k])), k};
  std::sort(keyed.begin(), keyed.end());
  std::vector<VoxelMask> table;
  table.reserve(kCodebookSize);
  for (std::size_t k = 0; k < keyed.size() && table.size() < kCodebookSize - 1; ++k)
    table.push_back(patterns[keyed[k].second]);
  table.resize(kCodebookSize - 1, full);
  table.push_back(full);
  return table;
}

std::vector<VoxelMask> frequency_table(const std::vector<Distinct>& items, MaskView masks, int res) {
  // The 255 most frequent masks other than all set (ties by words; the order is total).
  // At most one item is all set (the items are distinct), so they are among the first
  // 256 of the order, and only which masks they are matters (finalize() orders them):
  // a selection, not a sort, of indices (moving the items was most of this builder's
  // time, and sorting them more).
  std::vector<std::uint32_t> order(items.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = std::uint32_t(k);
  const std::size_t leaders = std::min<std::size_t>(order.size(), kCodebookSize);
  if (order.size() >= kCodebookSize)  // the 256th in place, the 255 before it ahead of it
    std::nth_element(order.begin(), order.begin() + (kCodebookSize - 1), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      const Distinct &x = items[a], &y = items[b];
      return x.count != y.count ? x.count > y.count : masks[x.child].words < masks[y.child].words;
    });
  const VoxelMask full = VoxelMask::all_set(res);
  std::vector<VoxelMask> patterns;
  for (std::size_t k = 0; k < leaders; ++k)
    if (const VoxelMask m = masks[items[order[k]].child]; !(m == full)) patterns.push_back(m);
  // Without all set among them, the 256th is not one of the 255.
  if (patterns.size() == kCodebookSize) patterns.erase(patterns.begin() + (kCodebookSize - 1));
  return finalize(std::move(patterns), res, [](const VoxelMask& p) { return p.count(); });
}

std::vector<VoxelMask> optimized_table(const std::vector<Distinct>& distinct, std::span<const double> weights,
                                       MaskView child_masks, int res, const RowSets& rows, std::uint32_t threads,
                                       const std::atomic<bool>* cancel) {
  std::vector<Item> items(distinct.size());
  for (std::size_t k = 0; k < items.size(); ++k)
    items[k].mask = child_masks[distinct[k].child], items[k].weight = weights[k];
  // Values are memoized: patterns recur from round to round.
  std::unordered_map<VoxelMask, double, VoxelMaskHash> memo;
  auto value = [&](const VoxelMask& p) {
    auto [it, fresh] = memo.try_emplace(p, 0.0);
    if (fresh) it->second = rows.cull_probability(p);
    return it->second;
  };
  // The refinement looks at the masks that matter most (the rest are encoded after):
  // a cheap preselection by weighted empty voxels, then by weighted culling value.
  const int full_bits = res * res * res;
  constexpr std::size_t kPreselect = 1 << 11, kMaxItems = 1 << 10;
  for (Item& it : items) it.empty_worth = it.weight * double(full_bits - it.mask.count());
  // Only which items lead matters, not their order (the sort by worth below is a
  // total order): a selection, not a sort.
  if (items.size() > kPreselect) {
    std::nth_element(items.begin(), items.begin() + kPreselect, items.end(), [&](const Item& a, const Item& b) {
      return a.empty_worth != b.empty_worth ? a.empty_worth > b.empty_worth : a.mask.words < b.mask.words;
    });
    items.resize(kPreselect);
  }
  parallel_for(items.size(), 64, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    for (std::size_t i = b; i < e; ++i) items[i].value = rows.cull_probability(items[i].mask);
  });
  check_cancel(cancel);
  for (const Item& it : items) memo.emplace(it.mask, it.value);
  // Masks no ray can cull through are worth nothing; the rest by weighted value.
  std::erase_if(items, [](const Item& it) { return it.value <= 0.0; });
  auto worth = [](const Item& it) { return it.weight * it.value; };
  std::sort(items.begin(), items.end(), [&](const Item& a, const Item& b) {
    return worth(a) != worth(b) ? worth(a) > worth(b) : a.mask.words < b.mask.words;
  });
  if (items.size() > kMaxItems) items.resize(kMaxItems);

  struct Pattern {
    VoxelMask mask;
    double value;
  };
  auto order = [&](std::vector<VoxelMask> masks) {
    std::vector<Pattern> ps;
    for (const VoxelMask& m : masks) ps.push_back({m, value(m)});
    std::sort(ps.begin(), ps.end(), [](const Pattern& a, const Pattern& b) {
      return a.value != b.value ? a.value > b.value : a.mask.words < b.mask.words;
    });
    std::vector<VoxelMask> table;
    for (const Pattern& p : ps) table.push_back(p.mask);
    return table;
  };
  // Seeds by lazy greedy selection among the masks themselves: each step adds the
  // pattern that raises sum over masks of weight * (best covering value) the most. The
  // objective is a facility-location function (monotone submodular), so greedy is
  // within 1 - 1/e of the best choice among these candidates.
  // subsets[i]: the items whose masks lie within item i's, the only ones a pattern
  // equal to it can cover (in item order, so the sums below are those of a full scan).
  std::vector<VoxelMask> item_masks;
  for (const Item& it : items) item_masks.push_back(it.mask);
  const std::vector<std::vector<std::uint32_t>> subsets = masks_within(item_masks, threads);
  check_cancel(cancel);
  std::vector<double> covered(items.size(), 0.0);
  auto gain_of = [&](std::size_t c) {
    const double v = items[c].value;
    double g = 0.0;
    for (std::uint32_t i : subsets[c])
      if (v > covered[i]) g += items[i].weight * (v - covered[i]);
    return g;
  };
  struct Candidate {
    double bound;
    std::size_t item;
    bool operator<(const Candidate& o) const { return bound < o.bound; }
  };
  std::vector<Candidate> heap;
  for (std::size_t i = 0; i < items.size(); ++i) heap.push_back({gain_of(i), i});
  std::make_heap(heap.begin(), heap.end());
  std::vector<VoxelMask> seeds;
  while (!heap.empty() && seeds.size() < kCodebookSize - 1) {
    std::pop_heap(heap.begin(), heap.end());
    Candidate top = heap.back();
    heap.pop_back();
    const double g = gain_of(top.item);
    if (g <= 0.0) continue;
    if (!heap.empty() && g < heap.front().bound) {  // stale bound: re-insert
      heap.push_back({g, top.item});
      std::push_heap(heap.begin(), heap.end());
      continue;
    }
    seeds.push_back(items[top.item].mask);
    for (std::uint32_t i : subsets[top.item]) covered[i] = std::max(covered[i], items[top.item].value);
  }
  std::vector<VoxelMask> patterns = order(std::move(seeds));

  std::vector<int> assigned(items.size());
  std::vector<double> loss(items.size());
  for (int round = 0; round < 8; ++round) {
    check_cancel(cancel);
    std::vector<double> pattern_value(patterns.size());
    for (std::size_t k = 0; k < patterns.size(); ++k) pattern_value[k] = value(patterns[k]);
    const SupersetFinder finder(patterns);
    parallel_for(items.size(), 512, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
      for (std::size_t i = b; i < e; ++i) {
        // Patterns are in descending value: the first superset is best; none (the
        // size) means the all-set fallback.
        const int best = finder.first(items[i].mask);
        assigned[i] = best;
        loss[i] = items[i].weight * (items[i].value - (best < int(patterns.size()) ? pattern_value[best] : 0.0));
      }
    });
    // Shrink each pattern to the union of the masks that chose it.
    std::vector<VoxelMask> unions(patterns.size());
    std::vector<std::uint8_t> used(patterns.size(), 0);
    for (std::size_t i = 0; i < items.size(); ++i)
      if (assigned[i] < int(patterns.size())) unions[assigned[i]] |= items[i].mask, used[assigned[i]] = 1;
    std::vector<VoxelMask> next;
    for (std::size_t k = 0; k < patterns.size(); ++k)
      if (used[k]) next.push_back(unions[k]);
    // Reseed the free slots with the masks that lose the most now.
    std::vector<std::size_t> by_loss(items.size());
    for (std::size_t i = 0; i < by_loss.size(); ++i) by_loss[i] = i;
    std::sort(by_loss.begin(), by_loss.end(), [&](std::size_t a, std::size_t b) {
      return loss[a] != loss[b] ? loss[a] > loss[b] : a < b;
    });
    for (std::size_t i : by_loss) {
      if (next.size() >= kCodebookSize - 1 || loss[i] <= 0.0) break;
      next.push_back(items[i].mask);
    }
    std::vector<VoxelMask> refined = order(std::move(next));
    if (refined == patterns) break;
    patterns = std::move(refined);
  }
  // Keep the value order, highest first (value() is memoized).
  return finalize(std::move(patterns), res, [&](const VoxelMask& p) { return -value(p); });
}

}  // namespace

int first_holding_word(std::span<const std::uint64_t> patterns, std::uint64_t mask, bool portable) {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2 && !portable) return first_holding_avx2(patterns, mask);
#endif
  return first_holding_from(patterns, mask, 0);
}

std::vector<std::vector<std::uint32_t>> masks_within(std::span<const VoxelMask> masks, std::uint32_t threads) {
  // Transposed, as in SupersetFinder: per voxel, the set of masks that hold it. The
  // masks within mask i are those holding none of the voxels outside it: (voxels
  // outside) x (masks / 64) word operations instead of a subset test per pair. Only
  // voxels that some mask holds can rule one out.
  const std::size_t n = masks.size(), set_words = (n + 63) / 64;
  const std::vector<std::uint64_t> holding = masks_by_voxel(masks, set_words);
  VoxelMask held_by_any;
  for (const VoxelMask& m : masks) held_by_any |= m;
  std::vector<std::vector<std::uint32_t>> within_lists(n);
  parallel_for(n, 16, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    // Plain pointers and a local count, so the compiler vectorizes the word loop.
    const std::size_t words = set_words;
    std::vector<std::uint64_t> within_set(words);
    std::uint64_t* __restrict within = within_set.data();
    const std::uint64_t* __restrict held = holding.data();
    for (std::size_t i = b; i < e; ++i) {
      std::fill(within_set.begin(), within_set.end(), ~0ull);
      if (n % 64) within[words - 1] = (1ull << (n % 64)) - 1;
      for (int w = 0; w < kMaskWords; ++w)
        for (std::uint64_t out = held_by_any.words[std::size_t(w)] & ~masks[i].words[std::size_t(w)]; out;
             out &= out - 1) {
          const std::uint64_t* not_within = held + (std::size_t(w) * 64 + std::size_t(std::countr_zero(out))) * words;
          for (std::size_t k = 0; k < words; ++k) within[k] &= ~not_within[k];
        }
      for (std::size_t k = 0; k < words; ++k)
        for (std::uint64_t bits = within[k]; bits; bits &= bits - 1)
          within_lists[i].push_back(std::uint32_t(k * 64 + std::size_t(std::countr_zero(bits))));
    }
  });
  return within_lists;
}

double cull_probability(const VoxelMask& pattern, std::span<const VoxelMask> rays,
                        std::span<const std::uint32_t> counts, std::uint32_t samples) {
  std::uint64_t missed = 0;
  for (std::size_t r = 0; r < rays.size(); ++r)
    if (!rays[r].intersects(pattern)) missed += counts[r];
  return double(missed) / double(samples);
}

RowSets::RowSets(std::span<const VoxelMask> rows, std::span<const std::uint32_t> counts, std::uint32_t samples)
    : row_words_((rows.size() + 63) / 64),
      rows_of_voxel_(masks_by_voxel(rows, row_words_)),
      count_of_byte_(row_words_ * 8 * 256, 0),
      samples_(double(samples)) {
  // Entry v of byte b: the counts of the rows 8b + (bits of v), each from the entry
  // without its lowest bit. Rows past the end count 0.
  for (std::size_t b = 0; b < row_words_ * 8; ++b)
    for (std::size_t v = 1; v < 256; ++v) {
      const std::size_t row = b * 8 + std::size_t(std::countr_zero(v));
      count_of_byte_[b * 256 + v] = count_of_byte_[b * 256 + (v & (v - 1))] + (row < counts.size() ? counts[row] : 0);
    }
}

double RowSets::cull_probability(const VoxelMask& pattern) const {
  thread_local std::vector<std::uint64_t> met_rows;
  met_rows.assign(row_words_, 0);
  // Plain pointers and a local count: the compiler may then keep the loop in registers
  // and vectorize it (the vector members could alias each other for all it knows).
  std::uint64_t* __restrict met = met_rows.data();
  const std::uint64_t* __restrict all_rows = rows_of_voxel_.data();
  const std::size_t words = row_words_;
  for (int w = 0; w < kMaskWords; ++w)
    for (std::uint64_t bits = pattern.words[w]; bits; bits &= bits - 1) {
      const std::uint64_t* rows = all_rows + (std::size_t(w) * 64 + std::size_t(std::countr_zero(bits))) * words;
      for (std::size_t k = 0; k < words; ++k) met[k] |= rows[k];
    }
  // The missed rows' counts, a byte of rows at a time (a walk over the missed rows'
  // bits was this function's bottleneck). Integer sums are exact in any order.
  const std::uint32_t* __restrict count_of_byte = count_of_byte_.data();
  std::uint64_t missed_count = 0;
  for (std::size_t k = 0; k < words; ++k) {
    const std::uint64_t missed = ~met[k];
    for (std::size_t b = 0; b < 8; ++b)
      missed_count += count_of_byte[(k * 8 + b) * 256 + ((missed >> (8 * b)) & 0xFF)];
  }
  return double(missed_count) / samples_;
}

std::uint8_t Codebook::encode(const VoxelMask& mask, int context) const {
  // The last entry is all set: the fallback when no other pattern holds the mask.
  const std::vector<VoxelMask>& table = tables[context];
  return std::uint8_t(first_superset(std::span(table).first(table.size() - 1), mask, res));
}

namespace {

void check_input(const CodebookInput& input, CodebookKind kind) {
  // The frequency builder counts masks: it may have no weights.
  const bool weights_fit = input.weights.size() == input.masks.size() ||
                           (kind == CodebookKind::frequency && input.weights.empty());
  if (!weights_fit || input.masks.size() != input.context.size())
    throw InputError("codebook: masks, weights and contexts differ in length");
  if (kind == CodebookKind::optimized &&
      (input.rays.empty() || input.rays.size() != input.ray_counts.size() || input.ray_samples == 0))
    throw InputError("codebook: the optimized builder needs ray masks with their sample counts");
}

// The tables from the distinct masks of each context, which stay as they are (the
// optimized builder works on a copy).
Codebook build_tables(const DistinctMasks& distinct, const CodebookInput& input, int res, CodebookKind kind,
                      std::uint32_t threads, const std::atomic<bool>* cancel) {
  const std::array<std::vector<Distinct>, kMaskContexts>& items = distinct.items;
  Codebook book;
  book.res = res;
  check_cancel(cancel);
  if (kind == CodebookKind::frequency) {
    parallel_for(kMaskContexts, 1, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
      for (std::size_t context = b; context < e; ++context)
        book.tables[context] = frequency_table(items[context], input.masks, res);
    });
    return book;
  }
  const RowSets rows(input.rays, input.ray_counts, input.ray_samples);  // only the optimized builder weighs patterns
  // The tables are independent, and each builder has serial parts (the greedy seeding,
  // the rounds' bookkeeping): the threads take whole tables, largest first, rather
  // than sharing the loops of one (only threads beyond one per table share those).
  // Each table is the same either way.
  const std::array<std::size_t, kMaskContexts> order = largest_first(items);
  const std::uint32_t per_table = std::max(1u, resolve_threads(threads) / kMaskContexts);
  parallel_for(kMaskContexts, 1, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    for (std::size_t k = b; k < e; ++k) {
      const std::size_t context = order[k];
      book.tables[context] = optimized_table(items[context], distinct.weights[context], input.masks, res, rows,
                                             per_table, cancel);
    }
  });
  return book;
}

// One finder per table, without the all-set fallback at its end (as Codebook::encode()).
std::vector<SupersetFinder> finders_of(const Codebook& codebook) {
  std::vector<SupersetFinder> finders;
  for (const std::vector<VoxelMask>& table : codebook.tables)
    finders.emplace_back(std::span(table).first(table.empty() ? 0 : table.size() - 1));
  return finders;
}

}  // namespace

Codebook build_codebook(const CodebookInput& input, int res, CodebookKind kind,
                        std::uint32_t threads, const std::atomic<bool>* cancel) {
  check_input(input, kind);
  return build_tables(distinct_masks(input, threads), input, res, kind, threads, cancel);
}

CodedMasks build_coded_masks(const CodebookInput& input, int res, CodebookKind kind, std::uint32_t threads,
                             const std::atomic<bool>* cancel) {
  check_input(input, kind);
  const DistinctMasks distinct = distinct_masks(input, threads);
  // The codes are searched for the distinct masks, in their order of first appearance,
  // and handed to their children.
  std::array<std::size_t, kMaskContexts + 1> first{};  // each context's offset among all distinct masks
  for (int c = 0; c < kMaskContexts; ++c) first[c + 1] = first[c] + distinct.items[c].size();
  CodedMasks coded;
  coded.codebook = build_tables(distinct, input, res, kind, threads, cancel);
  const std::vector<SupersetFinder> finders = finders_of(coded.codebook);
  std::vector<std::uint8_t> code_of_distinct(first.back());
  parallel_for(first.back(), 1024, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    check_cancel(cancel);
    int c = int(std::upper_bound(first.begin(), first.end(), b) - first.begin()) - 1;
    for (std::size_t i = b; i < e; ++i) {
      while (i >= first[std::size_t(c) + 1]) ++c;
      const Distinct& item = distinct.items[std::size_t(c)][i - first[std::size_t(c)]];
      code_of_distinct[i] = std::uint8_t(finders[std::size_t(c)].first(input.masks[item.child]));
    }
  });
  coded.codes.resize(input.masks.size());
  for (std::size_t i = 0; i < coded.codes.size(); ++i)
    coded.codes[i] = code_of_distinct[first[input.context[i]] + distinct.item_of_child[i]];
  return coded;
}

std::vector<std::uint8_t> encode_masks(const Codebook& codebook, const CodebookInput& input,
                                       std::uint32_t threads, const std::atomic<bool>* cancel) {
  const std::vector<SupersetFinder> finders = finders_of(codebook);
  std::vector<std::uint8_t> codes(input.masks.size());
  parallel_for(codes.size(), 1024, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    check_cancel(cancel);
    for (std::size_t i = b; i < e; ++i) codes[i] = std::uint8_t(finders[input.context[i]].first(input.masks[i]));
  });
  return codes;
}

}  // namespace subcull
