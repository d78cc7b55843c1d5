// accumulator.h: the viewer's running sum of one-sample frames.
//
// GpuRenderer::render() adds each pixel's samples in sample order in float and divides
// by their number at the end; adding one-sample frames here in the same order does the
// same float operations, so after N frames average() equals a render of N samples bit
// for bit, and cost() its per-sample traversal cost.
#pragma once
#include <cstdint>
#include <vector>

#include "io/image_io.h"
#include "render/render_types.h"

namespace subcull::view {

class Accumulator {
 public:
  void restart(std::uint32_t width, std::uint32_t height);
  // Adds the image and cost of a render of one sample per pixel (RuntimeError if its
  // size differs).
  void add(const RenderResult& one_sample);

  std::uint32_t samples() const { return samples_; }
  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }
  Image average() const;          // linear radiance, alpha 1 (black before any sample)
  std::vector<float> cost() const;  // box + triangle tests per pixel and sample

 private:
  std::uint32_t width_ = 0, height_ = 0, samples_ = 0;
  std::vector<glm::vec3> sum_;
  std::vector<std::uint64_t> cost_sum_;
};

}  // namespace subcull::view
