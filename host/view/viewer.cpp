#include "view/viewer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>

#include <vulkan/vulkan.h>
#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>

#include "common/error.h"
#include "io/image_io.h"
#include "io/obj_writer.h"
#include "view/presenter.h"

namespace subcull::view {

namespace {

std::string g_glfw_error;  // the last GLFW error, for the messages below

void on_glfw_error(int, const char* description) { g_glfw_error = description ? description : "unknown error"; }

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

const char* const kXvfbHint = "run it under Xvfb: xvfb-run -a subcull view ...";

// The first PREFIX + N after `last` (which it advances to N) for which no file with any
// of the extensions exists in the current folder: P and X never overwrite a file.
std::string next_free_stem(const std::string& prefix, std::uint32_t& last,
                           std::initializer_list<const char*> extensions) {
  for (;;) {
    const std::string stem = prefix + std::to_string(++last);
    bool taken = false;
    for (const char* ext : extensions) taken = taken || std::filesystem::exists(stem + ext);
    if (!taken) return stem;
  }
}

}  // namespace

// What the callbacks reach: the session and the requests for the main loop.
struct Viewer::Input {
  ViewSession* session = nullptr;
  bool screenshot = false;
  bool inspect = false;  // X: write the culling of the ray under the cursor
};

Viewer::Viewer(const ViewerOptions& options) : options_(options) {
  glfwSetErrorCallback(on_glfw_error);
  if (!glfwInit()) {
    const char* display = std::getenv("DISPLAY");
    if (!display || !*display)
      throw RuntimeError(std::string("view: no display (DISPLAY is not set); ") + kXvfbHint);
    throw RuntimeError("view: cannot open the display DISPLAY=" + std::string(display) + " (" + g_glfw_error + "); " +
                       kXvfbHint);
  }
  glfw_ = true;
  try {
    if (!glfwVulkanSupported())
      throw RuntimeError("view: GLFW finds no Vulkan loader or no window-system support in it (" + g_glfw_error + ")");
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    window_ = glfwCreateWindow(int(options.session.width), int(options.session.height), options.title.c_str(),
                               nullptr, nullptr);
    if (!window_) throw RuntimeError("view: cannot create a window (" + g_glfw_error + ")");

    gpu::ContextOptions co;
    co.validation = options.validation;
    co.device_index = options.device_index;
    std::uint32_t count = 0;
    const char** names = glfwGetRequiredInstanceExtensions(&count);
    for (std::uint32_t i = 0; names && i < count; ++i) co.instance_extensions.push_back(names[i]);
    co.device_extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    GLFWwindow* window = window_;
    co.create_surface = [window](VkInstance instance) {
      VkSurfaceKHR surface = VK_NULL_HANDLE;
      if (glfwCreateWindowSurface(instance, window, nullptr, &surface) != VK_SUCCESS)
        throw RuntimeError("view: cannot create the window's Vulkan surface (" + g_glfw_error + ")");
      return surface;
    };
    ctx_ = std::make_unique<gpu::VulkanContext>(co);
  } catch (...) {
    ctx_.reset();
    if (window_) glfwDestroyWindow(window_);
    glfwTerminate();
    throw;
  }
}

Viewer::~Viewer() {
  ctx_.reset();  // the surface before the window
  if (window_) glfwDestroyWindow(window_);
  if (glfw_) glfwTerminate();
}

void Viewer::save_screenshot(const std::string& stem, const Image& image, const std::vector<std::uint8_t>& rgba,
                             std::uint32_t width, std::uint32_t height) {
  write_exr(stem + ".exr", image);
  // RGB like write_png: the same bytes give the same file.
  std::vector<std::uint8_t> rgb(std::size_t(width) * height * 3);
  for (std::size_t i = 0; i < rgb.size() / 3; ++i)
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = rgba[4 * i + c];
  write_png_rgb(stem + ".png", width, height, rgb);
}

void Viewer::write_ray_culling(ViewSession& session, std::uint32_t& number) {
  double x = 0.0, y = 0.0;
  int ww = 0, wh = 0;
  glfwGetCursorPos(window_, &x, &y);
  glfwGetWindowSize(window_, &ww, &wh);
  if (ww <= 0 || wh <= 0 || x < 0.0 || y < 0.0 || x >= ww || y >= wh) {
    std::fprintf(stderr, "view: the cursor is outside the window\n");
    return;
  }
  // Window coordinates to the view's pixels (they differ on high-density displays).
  const auto px = std::uint32_t(x / ww * session.width()), py = std::uint32_t(y / wh * session.height());
  try {
    RayCullSummary s;
    const Scene cubes = session.ray_culling(px, py, &s);
    const std::string name = next_free_stem("subcull-view-ray-", number, {".obj"}) + ".obj";
    write_obj(cubes, name);
    std::fprintf(stderr, "view: saved %s: the ray through pixel %u,%u, %llu boxes at the culling point, %llu culled\n",
                 name.c_str(), px, py, (unsigned long long)s.offered, (unsigned long long)s.culled);
  } catch (const InputError& e) {
    std::fprintf(stderr, "view: %s\n", e.what());
  }
}

// The window's callbacks: keys, buttons, cursor and wheel to the session of the Input
// that the window's user pointer holds (none: the events are dropped).
void Viewer::install_callbacks() {
  glfwSetKeyCallback(window_, [](GLFWwindow* w, int key, int, int action, int) {
    auto* in = static_cast<Input*>(glfwGetWindowUserPointer(w));
    if (!in) return;
    CameraController& cam = in->session->controller();
    const bool down = action != GLFW_RELEASE;
    switch (key) {
      case GLFW_KEY_W: cam.fly_key(FlyKey::forward, down); return;
      case GLFW_KEY_S: cam.fly_key(FlyKey::back, down); return;
      case GLFW_KEY_A: cam.fly_key(FlyKey::left, down); return;
      case GLFW_KEY_D: cam.fly_key(FlyKey::right, down); return;
      case GLFW_KEY_Q: cam.fly_key(FlyKey::down, down); return;
      case GLFW_KEY_E: cam.fly_key(FlyKey::up, down); return;
      default: break;
    }
    if (action != GLFW_PRESS) return;
    switch (key) {
      case GLFW_KEY_C: in->session->cycle_culling(); break;
      case GLFW_KEY_R: in->session->toggle_res(); break;
      case GLFW_KEY_M: in->session->cycle_mask_build(); break;
      case GLFW_KEY_H: in->session->toggle_heatmap(); break;
      case GLFW_KEY_T: in->session->toggle_triangle_masks(); break;
      case GLFW_KEY_F: cam.frame_scene(); break;
      case GLFW_KEY_P: in->screenshot = true; break;
      case GLFW_KEY_X: in->inspect = true; break;
      case GLFW_KEY_MINUS:
      case GLFW_KEY_KP_SUBTRACT: in->session->coarser(); break;
      case GLFW_KEY_EQUAL:
      case GLFW_KEY_KP_ADD: in->session->finer(); break;
      case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(w, GLFW_TRUE); break;
      default: break;
    }
  });
  glfwSetMouseButtonCallback(window_, [](GLFWwindow* w, int button, int action, int mods) {
    auto* in = static_cast<Input*>(glfwGetWindowUserPointer(w));
    if (!in || button > GLFW_MOUSE_BUTTON_MIDDLE) return;
    const MouseButton b = button == GLFW_MOUSE_BUTTON_LEFT     ? MouseButton::left
                          : button == GLFW_MOUSE_BUTTON_MIDDLE ? MouseButton::middle
                          : button == GLFW_MOUSE_BUTTON_RIGHT  ? MouseButton::right
                                                               : MouseButton::left;
    in->session->controller().button(b, action == GLFW_PRESS, (mods & GLFW_MOD_SHIFT) != 0);
  });
  glfwSetCursorPosCallback(window_, [](GLFWwindow* w, double x, double y) {
    if (auto* in = static_cast<Input*>(glfwGetWindowUserPointer(w))) in->session->controller().cursor(x, y);
  });
  glfwSetScrollCallback(window_, [](GLFWwindow* w, double, double dy) {
    if (auto* in = static_cast<Input*>(glfwGetWindowUserPointer(w))) in->session->controller().scroll(dy);
  });
}

namespace {

// The title bar: samples, ms, rays/s, the share culled, the culling (and the one being
// built), the heatmap and the downscale.
std::string window_title(const std::string& name, const FrameStats& frame, double seconds, const ViewSession& session) {
  const std::string building = frame.building.empty() ? "" : " (building " + frame.building + ")";
  const std::string scale = session.downscale() == 1 ? "" : " | 1/" + std::to_string(session.downscale()) + " res";
  char title[640];
  std::snprintf(title, sizeof title, "%s | %u spp%s | %.0f ms | %.2f M rays/s | %.1f%% culled | culling %s%s%s%s",
                name.c_str(), frame.samples, frame.converged ? " (converged)" : "", seconds * 1e3,
                seconds > 0.0 ? double(frame.counters.rays) / seconds * 1e-6 : 0.0, 100.0 * frame.culled_share(),
                frame.culling.c_str(), building.c_str(), session.heatmap() ? " | heatmap" : "", scale.c_str());
  return title;
}

}  // namespace

ViewerReport Viewer::run(const Scene& scene, const WideBvh& bvh) {
  auto session_ptr = std::make_unique<ViewSession>(*ctx_, scene, bvh, options_.session);
  auto presenter_ptr = std::make_unique<Presenter>(*ctx_);
  ViewSession& session = *session_ptr;
  Presenter& presenter = *presenter_ptr;
  Input input;
  input.session = &session;
  glfwSetWindowUserPointer(window_, &input);
  install_callbacks();

  ViewerReport report;
  double measured_seconds = 0.0, first_seconds = 0.0, measured_render = 0.0, first_render = 0.0;
  std::uint64_t measured_rays = 0, first_rays = 0, measured_culled = 0, measured_hits = 0;
  std::uint32_t screenshots = 0, ray_files = 0;
  int fb_width = -1, fb_height = -1;
  double last_input = now_seconds();
  const double pi = 3.14159265358979;
  bool converged = false;  // the last frame traced nothing: wait for input instead of spinning
  try {
    while (!glfwWindowShouldClose(window_)) {
      if (converged && options_.frames == 0 && options_.orbit_degrees == 0.0f) glfwWaitEventsTimeout(0.1);
      else glfwPollEvents();
      const double t = now_seconds();
      session.controller().advance(t - last_input);
      last_input = t;

      int w = 0, h = 0;
      glfwGetFramebufferSize(window_, &w, &h);
      if (w <= 0 || h <= 0) {  // minimized: nothing to draw into
        glfwWaitEventsTimeout(0.1);
        continue;
      }
      if (!presenter.has_swapchain() || presenter.out_of_date() || w != fb_width || h != fb_height) {
        fb_width = w;
        fb_height = h;
        if (!presenter.resize(std::uint32_t(w), std::uint32_t(h))) {
          glfwWaitEventsTimeout(0.1);
          continue;
        }
        session.resize(presenter.extent().width, presenter.extent().height);
      }

      const double start = now_seconds();
      const FrameStats frame = session.render_frame();
      converged = frame.converged;
      const bool last = options_.frames > 0 && report.frames + 1 >= options_.frames;
      const bool save = input.screenshot || (last && !options_.screenshot.empty());
      const Image shown = session.window_image();
      if (presenter.show(shown, save) == Presenter::Shown::no) continue;  // recreated next time round
      const double seconds = now_seconds() - start;

      ++report.frames;
      if (report.frames == 1) {
        first_seconds = seconds;
        first_render = frame.render_seconds;
        first_rays = frame.counters.rays;
      } else {
        measured_seconds += seconds;
        measured_render += frame.render_seconds;
        measured_rays += frame.counters.rays;
      }
      measured_culled += frame.counters.children_culled;
      measured_hits += frame.counters.box_hits;

      glfwSetWindowTitle(window_, window_title(options_.title, frame, seconds, session).c_str());

      const std::uint32_t sw = presenter.extent().width, sh = presenter.extent().height;
      if (input.screenshot) {
        input.screenshot = false;
        const std::string stem = next_free_stem("subcull-view-", screenshots, {".exr", ".png"});
        save_screenshot(stem, shown, presenter.shown_rgba(), sw, sh);
        std::fprintf(stderr, "view: saved %s.exr and %s.png\n", stem.c_str(), stem.c_str());
      }
      if (input.inspect) {
        input.inspect = false;
        write_ray_culling(session, ray_files);
      }
      if (last) {
        if (!options_.screenshot.empty()) save_screenshot(options_.screenshot, shown, presenter.shown_rgba(), sw, sh);
        break;
      }
      if (options_.orbit_degrees != 0.0f) session.controller().orbit(float(options_.orbit_degrees * pi / 180.0), 0.0f);
    }
  } catch (...) {
    glfwSetWindowUserPointer(window_, nullptr);
    throw;
  }
  glfwSetWindowUserPointer(window_, nullptr);
  glfwSetKeyCallback(window_, nullptr);
  glfwSetMouseButtonCallback(window_, nullptr);
  glfwSetCursorPosCallback(window_, nullptr);
  glfwSetScrollCallback(window_, nullptr);

  report.samples = session.samples();
  report.restarts = session.restarts();
  report.width = session.width();
  report.height = session.height();
  report.downscale = session.downscale();
  report.camera = session.camera();
  report.culling = session.shown_culling_name();
  if (report.frames > 1) {
    report.seconds_per_frame = measured_seconds / double(report.frames - 1);
    report.render_seconds_per_frame = measured_render / double(report.frames - 1);
    report.rays_per_second = measured_seconds > 0.0 ? double(measured_rays) / measured_seconds : 0.0;
  } else {
    report.seconds_per_frame = first_seconds;
    report.render_seconds_per_frame = first_render;
    report.rays_per_second = first_seconds > 0.0 ? double(first_rays) / first_seconds : 0.0;
  }
  report.culled_share = measured_hits ? double(measured_culled) / double(measured_hits) : 0.0;
  presenter_ptr.reset();  // so that what their teardown reports is counted
  session_ptr.reset();
  report.validation_errors = ctx_->validation_errors();
  report.validation_warnings = ctx_->validation_warnings();
  return report;
}

}  // namespace subcull::view
