#include "view/view_session.h"

#include <algorithm>
#include <chrono>

#include "common/error.h"
#include "render/camera_rays.h"

namespace subcull::view {

namespace {
constexpr std::size_t kKeptRenderers = 2;
constexpr std::size_t kKeptCullData = 4;

// The rendered size of a window side: divided by the downscale, rounded up, at least 1.
std::uint32_t rendered_size(std::uint32_t window, std::uint32_t downscale) {
  return std::max(1u, (window + downscale - 1) / downscale);
}
}

ViewSession::ViewSession(gpu::VulkanContext& ctx, const Scene& scene, const WideBvh& bvh,
                         const SessionSettings& settings)
    : ctx_(ctx),
      scene_(scene),
      bvh_(bvh),
      settings_(settings),
      window_width_(settings.width),
      window_height_(settings.height),
      downscale_(std::clamp(settings.downscale, 1u, kMaxDownscale)),
      width_(rendered_size(settings.width, downscale_)),
      height_(rendered_size(settings.height, downscale_)),
      controller_(settings.camera ? *settings.camera : scene_camera(scene, float(settings.width) / float(settings.height)),
                  scene.bounds()) {
  controller_.set_viewport(window_width_, window_height_);
  if (settings.cull.ray_mask != RayMaskMode::none)
    mode_ = !settings.cull.compressed ? 3 : settings.cull.codebook == CodebookKind::frequency ? 2 : 1;
  keys_ = settings.cull;
}

ViewSession::~ViewSession() {
  if (building_.empty()) return;
  build_cancel_->store(true);
  build_.wait();
}

void ViewSession::resize(std::uint32_t width, std::uint32_t height) {
  window_width_ = width;
  window_height_ = height;
  width_ = rendered_size(width, downscale_);
  height_ = rendered_size(height, downscale_);
  controller_.set_viewport(width, height);  // the mouse moves in window pixels
}

void ViewSession::coarser() {
  downscale_ = std::min(downscale_ + 1, kMaxDownscale);
  resize(window_width_, window_height_);
}
void ViewSession::finer() {
  downscale_ = std::max(downscale_ - 1, 1u);
  resize(window_width_, window_height_);
}

Image upscale_nearest(const Image& image, std::uint32_t factor, std::uint32_t width, std::uint32_t height) {
  if (factor == 1 && image.width == width && image.height == height) return image;
  Image out(width, height);
  if (image.width == 0 || image.height == 0) return out;  // nothing rendered yet: black
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x)
      out.at(x, y) = image.at(std::min(x / factor, image.width - 1), std::min(y / factor, image.height - 1));
  return out;
}

void ViewSession::cycle_culling() { mode_ = (mode_ + 1) % 4; }
void ViewSession::toggle_res() { keys_.res = keys_.res == 4 ? 6 : 4; }
void ViewSession::cycle_mask_build() {
  if (keys_.build == MaskBuild::exact) {
    keys_.build = MaskBuild::approx;
    keys_.approx_depth = 1;
  } else if (keys_.approx_depth < 3) {
    ++keys_.approx_depth;
  } else {
    keys_.build = MaskBuild::exact;
  }
}
void ViewSession::toggle_heatmap() { heatmap_ = !heatmap_; }
void ViewSession::toggle_triangle_masks() { keys_.triangle_masks = !keys_.triangle_masks; }

CullConfig ViewSession::culling() const {
  CullConfig c = keys_;
  c.ray_mask = mode_ == 0 ? RayMaskMode::none : RayMaskMode::lut;
  c.codebook = mode_ == 2 ? CodebookKind::frequency : CodebookKind::optimized;
  c.compressed = mode_ != 3;
  return c;
}

std::string ViewSession::culling_name() const { return mode_ == 0 ? "off" : culling().name(); }

void ViewSession::collect_build() {
  if (building_.empty() || build_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
  const std::string name = std::move(building_);
  building_.clear();
  try {
    keep_cull(name, build_.get());  // rethrows what the build threw
  } catch (const BuildCancelled&) {
  }
}

void ViewSession::wait_for_build() {
  if (!building_.empty()) build_.wait();
}

std::string ViewSession::ready_culling(const std::string& wanted, const CullConfig& config) {
  collect_build();
  if (wanted == "off" || kept_cull(wanted)) return wanted;
  // The other side of the T toggle, if kept: the same masks and codebook.
  CullConfig other = config;
  other.triangle_masks = !config.triangle_masks;
  std::shared_ptr<const CullData> twin = kept_cull(other.name());
  if (twin && !config.triangle_masks) {
    CullData without = *twin;
    without.drop_triangle_masks();
    keep_cull(wanted, std::move(without));
    return wanted;
  }
  auto build = [&bvh = bvh_, config, twin, threads = settings_.threads](const std::atomic<bool>* cancel) {
    return twin ? add_triangle_masks(*twin, bvh, threads, cancel) : build_cull_data(bvh, config, threads, cancel);
  };
  if (settings_.background_builds && started_) {
    // One build at a time: one the keys have left is cancelled (and resumes, if not
    // stopped yet, when they come back to it), and the configuration asked for starts
    // once it has stopped.
    if (!building_.empty()) build_cancel_->store(building_ != wanted);
    if (building_.empty()) {
      building_ = wanted;
      build_cancel_ = std::make_shared<std::atomic<bool>>(false);
      build_ = std::async(std::launch::async, [build, gate = settings_.build_gate, cancel = build_cancel_] {
        if (gate.valid()) gate.wait();
        return build(cancel.get());
      });
    }
    return view_culling_;
  }
  keep_cull(wanted, build(nullptr));
  return wanted;
}

std::shared_ptr<const CullData> ViewSession::kept_cull(const std::string& name) {
  for (auto it = cull_data_.begin(); it != cull_data_.end(); ++it)
    if (it->first == name) {
      cull_data_.splice(cull_data_.begin(), cull_data_, it);
      return cull_data_.front().second;
    }
  return nullptr;
}

void ViewSession::keep_cull(const std::string& name, CullData cull) {
  cull.release_encoded_masks();  // the device takes codes and tables
  cull_data_.emplace_front(name, std::make_shared<const CullData>(std::move(cull)));
  while (cull_data_.size() > kKeptCullData) cull_data_.pop_back();
}

Scene ViewSession::ray_culling(std::uint32_t px, std::uint32_t py, RayCullSummary* summary) {
  if (px >= width_ || py >= height_)
    throw InputError("viewer: pixel " + std::to_string(px) + "," + std::to_string(py) + " is outside the view");
  const std::shared_ptr<const CullData> cull = view_culling_ == "off" ? nullptr : kept_cull(view_culling_);
  if (!cull) throw InputError("viewer: culling is off (press C), so no box culls the ray");
  const gpu::Ray ray = CameraFrame(camera(), width_, height_).ray(float(px) + 0.5f, float(py) + 0.5f, width_, height_);
  return ray_cull_scene(bvh_, *cull, ray, {}, summary);
}

GpuRenderer& ViewSession::renderer(const std::string& name) {
  for (auto it = renderers_.begin(); it != renderers_.end(); ++it)
    if (it->first == name) {
      renderers_.splice(renderers_.begin(), renderers_, it);
      return *renderers_.front().second;
    }
  const std::shared_ptr<const CullData> cull = name == "off" ? nullptr : kept_cull(name);
  // ready_culling() has just kept the masks of a configuration new to the renderers.
  if (name != "off" && !cull) throw RuntimeError("viewer: no masks kept for " + name);
  while (renderers_.size() >= kKeptRenderers) renderers_.pop_back();
  renderers_.emplace_front(name, std::make_unique<GpuRenderer>(ctx_, scene_, bvh_, cull.get()));
  return *renderers_.front().second;
}

FrameStats ViewSession::render_frame() {
  FrameStats stats;
  const std::string wanted = culling_name();
  const std::string name = ready_culling(wanted, culling());
  stats.culling = name;
  if (name != wanted) stats.building = wanted;
  if (!started_ || !same_camera(view_camera_, camera()) || view_culling_ != name ||
      accumulator_.width() != width_ || accumulator_.height() != height_) {
    if (started_) ++restarts_;
    started_ = true;
    accumulator_.restart(width_, height_);
    view_camera_ = camera();
    view_culling_ = name;
    stats.restarted = true;
  }
  ++frames_;
  if (accumulator_.samples() >= settings_.max_samples) {
    stats.converged = true;
    stats.samples = accumulator_.samples();
    return stats;
  }
  RenderSettings st;
  st.width = width_;
  st.height = height_;
  st.spp = 1;
  st.first_sample = accumulator_.samples();
  st.max_depth = settings_.max_depth;
  st.seed = settings_.seed;
  st.max_paths = settings_.max_paths;
  st.camera = view_camera_;
  GpuRenderer& r = renderer(name);
  const auto start = std::chrono::steady_clock::now();
  const RenderResult result = r.render(st);
  stats.render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  accumulator_.add(result);
  for (const TraceCounters& c : result.counters) stats.counters += c;
  stats.samples = accumulator_.samples();
  return stats;
}

Image ViewSession::display() const {
  if (!heatmap_) return accumulator_.average();
  return subcull::heatmap(accumulator_.cost(), accumulator_.width(), accumulator_.height());
}

Image ViewSession::window_image() const {
  return upscale_nearest(display(), downscale_, window_width_, window_height_);
}

}  // namespace subcull::view
