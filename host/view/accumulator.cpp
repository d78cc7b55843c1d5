#include "view/accumulator.h"

#include "common/error.h"

namespace subcull::view {

void Accumulator::restart(std::uint32_t width, std::uint32_t height) {
  width_ = width;
  height_ = height;
  samples_ = 0;
  sum_.assign(std::size_t(width) * height, glm::vec3(0.0f));
  cost_sum_.assign(sum_.size(), 0);
}

void Accumulator::add(const RenderResult& r) {
  if (r.image.width != width_ || r.image.height != height_ || r.cost.size() != sum_.size())
    throw RuntimeError("view: a frame of another size than the accumulation");
  for (std::size_t i = 0; i < sum_.size(); ++i) {
    sum_[i] += glm::vec3(r.image.pixels[i]);
    cost_sum_[i] += std::uint64_t(r.cost[i]);  // a whole number for one sample
  }
  ++samples_;
}

Image Accumulator::average() const {
  Image image(width_, height_);
  const float n = float(samples_ ? samples_ : 1);
  for (std::size_t i = 0; i < sum_.size(); ++i) image.pixels[i] = glm::vec4(sum_[i] / n, 1.0f);
  return image;
}

std::vector<float> Accumulator::cost() const {
  std::vector<float> out(cost_sum_.size());
  const double n = double(samples_ ? samples_ : 1);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = float(double(cost_sum_[i]) / n);
  return out;
}

}  // namespace subcull::view
