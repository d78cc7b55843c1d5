// voxel_mask.h: an R x R x R occupancy bit grid over a box (R <= kMaxGridRes).
//
// Voxel (x, y, z) is bit x + R * (y + R * z). Bits at and above R^3 are always zero.
#pragma once
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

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
inline constexpr int mask_words(int res) { return (res * res * res + 63) / 64; }  // 1 up to R = 4
inline constexpr std::size_t mask_row_bytes(int res) { return std::size_t(mask_words(res)) * 8; }

// A mask from its first `stride` words (1, 2 or 4; the others zero). Unrolled: a copy
// of a run-time count of words is a call to memmove.
inline VoxelMask load_mask(const std::uint64_t* w, int stride) {
  VoxelMask m;
  m.words[0] = w[0];
  if (stride == 1) return m;
  m.words[1] = w[1];
  if (stride == 2) return m;
  m.words[2] = w[2], m.words[3] = w[3];
  return m;
}

// The masks of one resolution side by side, mask_words(res) words each (the words
// of a VoxelMask that can hold bits), as the device stores them. At R <= 4 they take a
// quarter of a std::vector<VoxelMask>'s memory: a build pays a page fault for every
// page it first touches, as much time as a phase of the masks' build
// (docs/experiments.md, "Session 22").
class MaskArray {
 public:
  MaskArray() = default;
  // `count` empty masks, or `count` copies of `fill`.
  MaskArray(std::size_t count, int res) : stride_(mask_words(res)), words_(count * std::size_t(stride_)) {}
  MaskArray(std::size_t count, int res, const VoxelMask& fill) : MaskArray(count, res) {
    for (std::size_t i = 0; i < count; ++i) set(i, fill);
  }
  // `masks`, each of which has no bit at or above res^3.
  MaskArray(std::span<const VoxelMask> masks, int res) : MaskArray(masks.size(), res) {
    for (std::size_t i = 0; i < masks.size(); ++i) set(i, masks[i]);
  }

  std::size_t size() const { return stride_ == 0 ? 0 : words_.size() / std::size_t(stride_); }
  bool empty() const { return words_.empty(); }
  int stride() const { return stride_; }
  std::span<const std::uint64_t> words() const { return words_; }

  VoxelMask operator[](std::size_t i) const { return load_mask(words_.data() + i * std::size_t(stride_), stride_); }
  void set(std::size_t i, const VoxelMask& m) {
    std::uint64_t* w = words_.data() + i * std::size_t(stride_);
    w[0] = m.words[0];
    if (stride_ == 1) return;
    w[1] = m.words[1];
    if (stride_ == 2) return;
    w[2] = m.words[2], w[3] = m.words[3];
  }
  void merge(std::size_t i, const VoxelMask& m) {
    VoxelMask both = (*this)[i];
    both |= m;
    set(i, both);
  }
  std::vector<VoxelMask> to_vector() const {
    std::vector<VoxelMask> out(size());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = (*this)[i];
    return out;
  }
  bool operator==(const MaskArray&) const = default;

 private:
  int stride_ = 0;
  std::vector<std::uint64_t> words_;
};

// Masks to read, held either way: a MaskArray or VoxelMasks.
class MaskView {
 public:
  MaskView() = default;
  MaskView(const MaskArray& masks) : words_(masks.words()), stride_(masks.stride()), size_(masks.size()) {}
  MaskView(std::span<const VoxelMask> masks) : masks_(masks), size_(masks.size()) {}
  MaskView(const std::vector<VoxelMask>& masks) : MaskView(std::span<const VoxelMask>(masks)) {}

  std::size_t size() const { return size_; }
  VoxelMask operator[](std::size_t i) const {
    return stride_ == 0 ? masks_[i] : load_mask(words_.data() + i * std::size_t(stride_), stride_);
  }
  const void* address(std::size_t i) const {
    return stride_ == 0 ? static_cast<const void*>(&masks_[i]) : words_.data() + i * std::size_t(stride_);
  }

 private:
  std::span<const VoxelMask> masks_;
  std::span<const std::uint64_t> words_;
  int stride_ = 0;  // 0: masks_
  std::size_t size_ = 0;
};

struct VoxelMaskHash {
  std::size_t operator()(const VoxelMask& m) const {
    std::uint64_t h = 0x9E3779B97F4A7C15ull;
    for (std::uint64_t w : m.words) h = (h ^ w) * 0xBF58476D1CE4E5B9ull, h ^= h >> 31;
    return std::size_t(h);
  }
};

}  // namespace subcull
