// voxel_mask.h: an R x R x R occupancy bit grid over a box (R <= kMaxGridRes).
//
// Voxel (x, y, z) is bit x + R * (y + R * z). Bits at and above R^3 are always zero.
#pragma once
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

namespace subcull {

inline constexpr int kMaxGridRes = 6;  // 216 bits: four 64-bit words
inline constexpr int kMaskWords = 4;

struct VoxelMask {
  std::array<std::uint64_t, kMaskWords> words{};

  static VoxelMask all_set(int res) {
    VoxelMask m;
    const int bits = res * res * res;
    for (int w = 0; w < kMaskWords; ++w) {
      const int lo = w * 64;
      if (bits >= lo + 64) m.words[w] = ~0ull;
      else if (bits > lo) m.words[w] = (1ull << (bits - lo)) - 1ull;
    }
    return m;
  }
  void set(int bit) { words[bit >> 6] |= 1ull << (bit & 63); }
  bool test(int bit) const { return (words[bit >> 6] >> (bit & 63)) & 1ull; }
  int count() const {
    int n = 0;
    for (std::uint64_t w : words) n += std::popcount(w);
    return n;
  }
  bool any() const { return (words[0] | words[1] | words[2] | words[3]) != 0; }
  bool intersects(const VoxelMask& o) const {
    return ((words[0] & o.words[0]) | (words[1] & o.words[1]) | (words[2] & o.words[2]) |
            (words[3] & o.words[3])) != 0;
  }
  // True when every set bit of this mask is set in `super`.
  bool subset_of(const VoxelMask& super) const {
    return ((words[0] & ~super.words[0]) | (words[1] & ~super.words[1]) |
            (words[2] & ~super.words[2]) | (words[3] & ~super.words[3])) == 0;
  }
  VoxelMask& operator|=(const VoxelMask& o) {
    for (int w = 0; w < kMaskWords; ++w) words[w] |= o.words[w];
    return *this;
  }
  // Word by word: the defaulted comparison became a call to memcmp, 9% of a culling
  // trace with raw masks (RayCuller skips the lookup for all-set masks).
  bool operator==(const VoxelMask& o) const {
    return ((words[0] ^ o.words[0]) | (words[1] ^ o.words[1]) | (words[2] ^ o.words[2]) |
            (words[3] ^ o.words[3])) == 0;
  }
};

inline int voxel_index(int res, int x, int y, int z) { return x + res * (y + res * z); }

// Bytes of one stored mask (a codebook pattern, a raw child mask or a LUT row): R^3
// bits in whole 64-bit words, as the device holds and reads them (RG32UI texels). R = 6
// takes 32 bytes, not the 27 its bits need.
inline constexpr std::size_t mask_row_bytes(int res) {
  return (static_cast<std::size_t>(res) * res * res + 63) / 64 * 8;
}

struct VoxelMaskHash {
  std::size_t operator()(const VoxelMask& m) const {
    std::uint64_t h = 0x9E3779B97F4A7C15ull;
    for (std::uint64_t w : m.words) h = (h ^ w) * 0xBF58476D1CE4E5B9ull, h ^= h >> 31;
    return std::size_t(h);
  }
};

}  // namespace subcull
