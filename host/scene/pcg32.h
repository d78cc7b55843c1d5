// pcg32.h: a small deterministic random generator for the procedural scenes and follow
// hairs (the std distributions differ between standard libraries, this does not).
#pragma once
#include <cstdint>

namespace subcull::scene_detail {

// PCG32 (O'Neill, pcg-random.org), the minimal XSH-RR variant; `stream` selects one of
// 2^63 independent sequences.
class Pcg32 {
 public:
  explicit Pcg32(std::uint64_t seed, std::uint64_t stream = 0x5ca1ab1e) : inc_(stream << 1 | 1u) {
    next();
    state_ += seed;
    next();
  }
  std::uint32_t next() {
    const std::uint64_t old = state_;
    state_ = old * 6364136223846793005ull + inc_;
    const auto xorshifted = static_cast<std::uint32_t>(((old >> 18u) ^ old) >> 27u);
    const auto rot = static_cast<std::uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }
  // Uniform in [0, 1).
  float uniform() { return static_cast<float>(next() >> 8) * (1.0f / 16777216.0f); }
  // Uniform in [-1, 1).
  float symmetric() { return 2.0f * uniform() - 1.0f; }

 private:
  std::uint64_t state_ = 0;
  std::uint64_t inc_;
};

}  // namespace subcull::scene_detail
