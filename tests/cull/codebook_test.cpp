// The codebook: the transposed row sets against the plain per-row cull probability,
// and the encoding's contract (the first superset of the mask in its table, all-set at
// 255) for both builders on random masks.
#include <algorithm>
#include <array>
#include <atomic>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "common/error.h"
#include "cull/codebook.h"
#include "cull/ray_mask.h"

namespace subcull {
namespace {

// A random mask of res^3 bits, each set with probability `density`.
VoxelMask random_mask(std::mt19937& rng, int res, double density) {
  std::bernoulli_distribution bit(density);
  VoxelMask m;
  for (int v = 0; v < res * res * res; ++v)
    if (bit(rng)) m.set(v);
  return m;
}

TEST(Codebook, RowSetsEqualThePerRowCullProbability) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::uint32_t> sample_count(1, 1000);
  for (int res : {2, 4, 6})
    for (std::size_t count : {1u, 63u, 64u, 65u, 1000u}) {
      std::vector<VoxelMask> rows;
      std::vector<std::uint32_t> counts;
      std::uint32_t samples = 0;
      for (std::size_t r = 0; r < count; ++r) {
        rows.push_back(random_mask(rng, res, 0.15));
        counts.push_back(sample_count(rng));
        samples += counts.back();
      }
      const RowSets sets(rows, counts, samples);
      for (int n = 0; n < 200; ++n) {
        const VoxelMask pattern = random_mask(rng, res, n % 2 ? 0.1 : 0.6);
        ASSERT_EQ(sets.cull_probability(pattern), cull_probability(pattern, rows, counts, samples))
            << "R=" << res << " rows " << count << " pattern " << n;
      }
      // No voxel misses every row; all voxels miss only the empty rows.
      std::uint32_t empty_rows = 0;
      for (std::size_t r = 0; r < count; ++r) empty_rows += rows[r].count() == 0 ? counts[r] : 0;
      EXPECT_EQ(sets.cull_probability(VoxelMask{}), 1.0);
      EXPECT_EQ(sets.cull_probability(VoxelMask::all_set(res)), double(empty_rows) / samples);
    }
}

TEST(Codebook, MasksWithinEqualThePairwiseSubsetTest) {
  std::mt19937 rng(5);
  for (int res : {2, 3, 4, 5, 6})
    for (std::size_t count : {1u, 63u, 64u, 65u, 300u}) {
      std::vector<VoxelMask> masks;
      for (std::size_t i = 0; i < count; ++i) {
        // Sparse and dense masks, repeats, and the empty and full ones.
        if (i % 7 == 3 && !masks.empty()) masks.push_back(masks[rng() % masks.size()]);
        else if (i % 11 == 5) masks.push_back(i % 2 ? VoxelMask{} : VoxelMask::all_set(res));
        else masks.push_back(random_mask(rng, res, i % 3 == 0 ? 0.1 : (i % 3 == 1 ? 0.5 : 0.9)));
      }
      const auto lists = masks_within(masks, 2);
      ASSERT_EQ(lists.size(), count);
      for (std::size_t i = 0; i < count; ++i) {
        std::vector<std::uint32_t> expected;
        for (std::size_t j = 0; j < count; ++j)
          if (masks[j].subset_of(masks[i])) expected.push_back(std::uint32_t(j));
        ASSERT_EQ(lists[i], expected) << "R=" << res << " masks " << count << " mask " << i;
      }
    }
}

// The threads take whole tables (and, beyond one per table, share a table's loops):
// neither may change a table or a code.
// 6000 random masks in every context, with repeats and weights, and the R = 4 table's rows.
struct RandomCodebookInput {
  static constexpr int res = 4;
  WeightedRows rows = sample_row_weights(build_ray_mask_lut({res, 0}));
  std::vector<VoxelMask> masks;
  std::vector<float> weights;
  std::vector<std::uint8_t> context;
  RandomCodebookInput() {
    std::mt19937 rng(13);
    for (int i = 0; i < 6000; ++i) {
      masks.push_back(i % 4 ? random_mask(rng, res, 0.3 + 0.1 * (i % 5)) : masks.empty() ? VoxelMask{} : masks[rng() % masks.size()]);
      weights.push_back(float(1 + rng() % 50));
      context.push_back(std::uint8_t((i * 7 + int(rng() % 3)) % kMaskContexts));
    }
  }
  CodebookInput input() const { return {masks, weights, context, rows.rows, rows.counts, rows.samples}; }
};

TEST(Codebook, TablesAndCodesDoNotDependOnTheThreads) {
  const RandomCodebookInput random;
  const CodebookInput input = random.input();
  const int res = random.res;
  const Codebook one = build_codebook(input, res, CodebookKind::optimized, 1);
  const std::vector<std::uint8_t> codes = encode_masks(one, input, 1);
  for (std::uint32_t threads : {2u, 5u, 30u}) {
    const Codebook book = build_codebook(input, res, CodebookKind::optimized, threads);
    for (int c = 0; c < kMaskContexts; ++c) EXPECT_EQ(book.tables[c], one.tables[c]) << threads << " threads, table " << c;
    EXPECT_EQ(encode_masks(book, input, threads), codes) << threads << " threads";
  }
}

// The viewer cancels a build the keys have moved on from: a set flag stops both
// builders and the encoding; a clear one changes no table and no code.
TEST(Codebook, ACancelFlagStopsTheBuildAndAClearOneChangesNothing) {
  const RandomCodebookInput random;
  const CodebookInput input = random.input();
  for (CodebookKind kind : {CodebookKind::frequency, CodebookKind::optimized}) {
    std::atomic<bool> cancel{true};
    EXPECT_THROW(build_codebook(input, random.res, kind, 2, &cancel), BuildCancelled);
    const Codebook book = build_codebook(input, random.res, kind, 2);
    EXPECT_THROW(encode_masks(book, input, 2, &cancel), BuildCancelled);
    EXPECT_THROW(build_coded_masks(input, random.res, kind, 2, &cancel), BuildCancelled);
    cancel = false;
    const Codebook same = build_codebook(input, random.res, kind, 2, &cancel);
    for (int c = 0; c < kMaskContexts; ++c) EXPECT_EQ(same.tables[c], book.tables[c]) << "table " << c;
    EXPECT_EQ(encode_masks(same, input, 2, &cancel), encode_masks(book, input, 2));
  }
}

// build_coded_masks() encodes each distinct mask once; it must give the tables of
// build_codebook() and, for every child, the code encode_masks() searches for it alone.
TEST(Codebook, CodingTheDistinctMasksOnceGivesTheSameTablesAndCodes) {
  std::mt19937 rng(21);
  for (int res : {4, 6}) {
    const WeightedRows rows = sample_row_weights(build_ray_mask_lut({res, 0}), 5000);
    std::vector<VoxelMask> masks;
    std::vector<float> weights;
    std::vector<std::uint8_t> context;
    for (int i = 0; i < 8000; ++i) {
      // Repeats within and across contexts: a mask repeated in another context is another
      // distinct mask there.
      masks.push_back(i % 3 ? random_mask(rng, res, 0.25 + 0.1 * (i % 6)) : masks.empty() ? VoxelMask{} : masks[rng() % masks.size()]);
      weights.push_back(float(1 + rng() % 40));
      context.push_back(std::uint8_t(rng() % kMaskContexts));
    }
    const CodebookInput input{masks, weights, context, rows.rows, rows.counts, rows.samples};
    for (CodebookKind kind : {CodebookKind::frequency, CodebookKind::optimized})
      for (std::uint32_t threads : {1u, 3u}) {
        const Codebook book = build_codebook(input, res, kind, threads);
        const std::vector<std::uint8_t> codes = encode_masks(book, input, threads);
        const CodedMasks coded = build_coded_masks(input, res, kind, threads);
        for (int c = 0; c < kMaskContexts; ++c) EXPECT_EQ(coded.codebook.tables[c], book.tables[c]) << "R=" << res << " table " << c;
        EXPECT_EQ(coded.codebook.res, res);
        ASSERT_EQ(coded.codes, codes) << "R=" << res << ", " << threads << " threads";
        std::size_t culling = 0;  // the comparison is not between two all-set encodings
        for (std::uint8_t code : codes) culling += code != kAllSetIndex;
        EXPECT_GT(culling, masks.size() / 10) << "R=" << res;
        if (kind != CodebookKind::frequency) continue;
        // The frequency builder counts masks: without weights it gives the same.
        CodebookInput unweighted = input;
        unweighted.weights = {};
        const CodedMasks counted = build_coded_masks(unweighted, res, kind, threads);
        for (int c = 0; c < kMaskContexts; ++c) EXPECT_EQ(counted.codebook.tables[c], book.tables[c]) << "R=" << res;
        EXPECT_EQ(counted.codes, codes) << "R=" << res;
        EXPECT_THROW(build_coded_masks(unweighted, res, CodebookKind::optimized, threads), InputError);  // it weighs
      }
  }
}

// The one-word search, in AVX2 and in the plain loop, against a scan of the subset test:
// tables of every length around the vector width, masks with and without a holder.
TEST(Codebook, TheOneWordSearchFindsTheFirstPatternThatHoldsTheMask) {
  std::mt19937_64 rng(3);
  for (std::size_t size : {0u, 1u, 3u, 4u, 5u, 8u, 9u, 255u})
    for (int trial = 0; trial < 400; ++trial) {
      std::vector<std::uint64_t> patterns(size);
      for (std::uint64_t& p : patterns) p = rng() | rng();  // about 3 in 4 bits set
      std::uint64_t mask = rng() & rng() & rng();          // about 1 in 8
      if (size && trial % 3 == 0) mask = patterns[rng() % size] & rng();  // held by at least one
      int expected = int(size);
      for (std::size_t k = 0; k < size; ++k)
        if ((mask & patterns[k]) == mask) {
          expected = int(k);
          break;
        }
      ASSERT_EQ(first_holding_word(patterns, mask), expected) << "size " << size << " trial " << trial;
      ASSERT_EQ(first_holding_word(patterns, mask, true), expected) << "size " << size << " trial " << trial;
    }
}

// The paper's codebook, derived here by counting: per context the 255 most frequent
// masks other than all set (ties by their words), ordered by voxel count (ties by
// words), padded with all set, all set at 255. Contexts with more distinct masks than
// that (ties at the cut), exactly 256 with and without all set among them, and fewer.
TEST(Codebook, TheFrequencyTablesHoldTheMostFrequentMasks) {
  std::mt19937 rng(5);
  const int res = 4;
  const VoxelMask full = VoxelMask::all_set(res);
  const std::array<int, kMaskContexts> distinct_in = {1500, 256, 256, 255, 40, 1, 700, 300, 257, 256, 3, 0};
  std::vector<VoxelMask> masks;
  std::vector<std::uint8_t> context;
  for (int c = 0; c < kMaskContexts; ++c) {
    std::vector<VoxelMask> pool;
    while (int(pool.size()) < distinct_in[c]) {
      const VoxelMask m = random_mask(rng, res, 0.1 + 0.8 * double(pool.size() % 7) / 7.0);
      if (std::find(pool.begin(), pool.end(), m) == pool.end() && !(m == full)) pool.push_back(m);
    }
    if (c == 2 || c == 8) pool.back() = full;  // all set among them
    for (std::size_t k = 0; k < pool.size(); ++k)
      for (std::uint32_t n = 1 + std::uint32_t(rng() % 4); n-- > 0;)  // counts of 1..4: many ties
        masks.push_back(pool[k]), context.push_back(std::uint8_t(c));
  }
  std::vector<std::size_t> shuffle(masks.size());
  for (std::size_t i = 0; i < shuffle.size(); ++i) shuffle[i] = i;
  std::shuffle(shuffle.begin(), shuffle.end(), rng);
  std::vector<VoxelMask> shuffled_masks;
  std::vector<std::uint8_t> shuffled_context;
  for (std::size_t i : shuffle) shuffled_masks.push_back(masks[i]), shuffled_context.push_back(context[i]);
  const CodebookInput input{shuffled_masks, {}, shuffled_context, {}, {}, 0};
  const Codebook book = build_codebook(input, res, CodebookKind::frequency, 2);
  for (int c = 0; c < kMaskContexts; ++c) {
    std::map<std::array<std::uint64_t, kMaskWords>, std::uint64_t> count;
    for (std::size_t i = 0; i < shuffled_masks.size(); ++i)
      if (shuffled_context[i] == c) ++count[shuffled_masks[i].words];
    std::vector<std::pair<std::uint64_t, VoxelMask>> by_count;
    for (const auto& [words, n] : count) {
      VoxelMask m;
      m.words = words;
      if (!(m == full)) by_count.push_back({n, m});
    }
    std::sort(by_count.begin(), by_count.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second.words < b.second.words;
    });
    std::vector<VoxelMask> expected;
    for (std::size_t k = 0; k < by_count.size() && k < kCodebookSize - 1; ++k) expected.push_back(by_count[k].second);
    std::sort(expected.begin(), expected.end(), [](const VoxelMask& a, const VoxelMask& b) {
      return a.count() != b.count() ? a.count() < b.count() : a.words < b.words;
    });
    expected.resize(kCodebookSize - 1, full);
    expected.push_back(full);
    EXPECT_EQ(book.tables[c], expected) << "context " << c << ", " << distinct_in[c] << " distinct masks";
  }
}

TEST(Codebook, SampledRowCountsAddUpToTheSamples) {
  for (int res : {4, 6}) {
    const WeightedRows rows = sample_row_weights(build_ray_mask_lut({res, 0}), 1000);
    ASSERT_EQ(rows.rows.size(), rows.counts.size());
    std::uint64_t sum = 0;
    for (std::uint32_t c : rows.counts) {
      EXPECT_GT(c, 0u);
      sum += c;
    }
    EXPECT_EQ(sum, 1000u);
    EXPECT_EQ(rows.samples, 1000u);
  }
}

TEST(Codebook, EveryCodeHoldsItsMaskAndAllSetIsLast) {
  std::mt19937 rng(8);
  for (int res : {4, 6}) {
    const RayMaskLut lut = build_ray_mask_lut({res, 0});
    const WeightedRows rows = sample_row_weights(lut);
    std::vector<VoxelMask> masks;
    std::vector<float> weights;
    std::vector<std::uint8_t> context;
    for (int i = 0; i < 20000; ++i) {
      // Many repeats (as leaf masks have) and many distinct dense masks (as inner ones).
      masks.push_back(i % 3 ? random_mask(rng, res, 0.5) : masks.empty() ? VoxelMask{} : masks[rng() % masks.size()]);
      weights.push_back(float(1 + rng() % 100));
      context.push_back(std::uint8_t(rng() % kMaskContexts));
    }
    masks.push_back(VoxelMask::all_set(res)), weights.push_back(1.0f), context.push_back(0);
    const CodebookInput input{masks, weights, context, rows.rows, rows.counts, rows.samples};
    for (CodebookKind kind : {CodebookKind::frequency, CodebookKind::optimized}) {
      const Codebook book = build_codebook(input, res, kind, 2);
      for (const std::vector<VoxelMask>& table : book.tables) {
        ASSERT_EQ(table.size(), std::size_t(kCodebookSize));
        EXPECT_EQ(table[kAllSetIndex], VoxelMask::all_set(res));
      }
      const std::vector<std::uint8_t> codes = encode_masks(book, input, 2);
      std::size_t culling = 0;  // children whose pattern is not all set
      for (std::size_t i = 0; i < masks.size(); ++i) {
        // encode_masks() searches the tables transposed; encode() scans them in order.
        ASSERT_EQ(codes[i], book.encode(masks[i], context[i])) << "R=" << res << " child " << i;
        const VoxelMask& pattern = book.pattern(codes[i], context[i]);
        ASSERT_TRUE(masks[i].subset_of(pattern)) << "R=" << res << " child " << i;
        culling += !(pattern == VoxelMask::all_set(res));
      }
      EXPECT_GT(culling, masks.size() / 10) << "R=" << res;  // the tables are not all-set only
      // The search may skip the patterns of fewer voxels than the mask's: right in any
      // order of the table, not only the builders' (by voxel count).
      Codebook shuffled = book;
      for (std::vector<VoxelMask>& table : shuffled.tables) std::shuffle(table.begin(), table.end() - 1, rng);
      const std::vector<std::uint8_t> shuffled_codes = encode_masks(shuffled, input, 2);
      for (std::size_t i = 0; i < masks.size(); ++i)
        ASSERT_EQ(shuffled_codes[i], shuffled.encode(masks[i], context[i])) << "R=" << res << " child " << i;
    }
  }
}

}  // namespace
}  // namespace subcull
