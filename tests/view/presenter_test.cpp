// presenter_test.cpp: the window path on a private Xvfb, in this process, with
// validation: a GLFW window's surface and swapchain, an image shown and read back from
// the swapchain image byte for byte as the tone mapping made it, a resize (a new
// swapchain of the new size), a minimized (0 x 0) framebuffer with no swapchain and
// back, and no validation message on the way.
#include <memory>
#include <string>
#include <vector>

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "gpu/vulkan_context.h"
#include "view/presenter.h"
#include "view/tone_map.h"
#include "xvfb_server.h"

namespace subcull::view {
namespace {

Image test_pattern(std::uint32_t w, std::uint32_t h) {
  Image image(w, h);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x)
      image.at(x, y) = glm::vec4(float(x) / float(w), float(y) / float(h), float((x * 7 + y * 3) % 11) / 10.0f, 1.0f);
  return image;
}

std::vector<std::uint8_t> expected_rgba(const Image& image) {
  std::vector<std::uint8_t> bytes(image.pixels.size() * 4);
  tone_map(image, bytes, PixelOrder::rgba);
  return bytes;
}

class PresenterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SUBCULL_REQUIRE_XVFB();
    ASSERT_TRUE(glfwInit()) << "GLFW cannot open the Xvfb display";
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    window_ = glfwCreateWindow(64, 48, "presenter test", nullptr, nullptr);
    ASSERT_NE(window_, nullptr);
    try {
      ctx_ = make_context({}, -1);
    } catch (const RuntimeError& e) {
      if (std::string(e.what()).find("no Vulkan device/driver") != std::string::npos) GTEST_SKIP() << e.what();
      throw;
    }
  }
  // A validated context on the window's surface, with the swapchain extension and
  // `extra` device extensions.
  std::unique_ptr<gpu::VulkanContext> make_context(const std::vector<std::string>& extra, int device_index) {
    gpu::ContextOptions o;
    o.validation = true;
    o.device_index = device_index;
    std::uint32_t count = 0;
    const char** names = glfwGetRequiredInstanceExtensions(&count);
    for (std::uint32_t i = 0; i < count; ++i) o.instance_extensions.push_back(names[i]);
    o.device_extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    o.device_extensions.insert(o.device_extensions.end(), extra.begin(), extra.end());
    GLFWwindow* window = window_;
    o.create_surface = [window](VkInstance instance) {
      VkSurfaceKHR s = VK_NULL_HANDLE;
      if (glfwCreateWindowSurface(instance, window, nullptr, &s) != VK_SUCCESS) throw RuntimeError("no surface");
      return s;
    };
    return std::make_unique<gpu::VulkanContext>(o);
  }
  void TearDown() override {
    if (ctx_) {
      std::string text;
      for (const std::string& m : ctx_->validation_messages()) text += m + "\n";
      EXPECT_EQ(ctx_->validation_errors(), 0u) << text;
      EXPECT_EQ(ctx_->validation_warnings(), 0u) << text;
    }
    ctx_.reset();
    if (window_) glfwDestroyWindow(window_);
    glfwTerminate();
  }

  GLFWwindow* window_ = nullptr;
  std::unique_ptr<gpu::VulkanContext> ctx_;
};

TEST_F(PresenterTest, ShowsTheToneMappedBytesAndSurvivesResizeAndMinimize) {
  EXPECT_NE(ctx_->surface(), VK_NULL_HANDLE);
  Presenter presenter(*ctx_);
  EXPECT_FALSE(presenter.has_swapchain());
  ASSERT_TRUE(presenter.resize(64, 48));
  ASSERT_EQ(presenter.extent().width, 64u);
  ASSERT_EQ(presenter.extent().height, 48u);
  EXPECT_TRUE(presenter.reads_swapchain()) << "lavapipe's swapchain images allow transfer reads";
  const Image a = test_pattern(64, 48);
  for (int frame = 0; frame < 3; ++frame) {  // every swapchain image at least once
    ASSERT_EQ(presenter.show(a, true), Presenter::Shown::yes);
    EXPECT_EQ(presenter.shown_rgba(), expected_rgba(a)) << "frame " << frame;
  }
  EXPECT_THROW(presenter.show(test_pattern(32, 48)), RuntimeError) << "an image of another size";

  // Resize the window: the framebuffer follows, and so does a new swapchain.
  glfwSetWindowSize(window_, 100, 70);
  int w = 0, h = 0;
  for (int i = 0; i < 100 && (w != 100 || h != 70); ++i) {
    glfwWaitEventsTimeout(0.05);
    glfwGetFramebufferSize(window_, &w, &h);
  }
  ASSERT_EQ(w, 100);
  ASSERT_EQ(h, 70);
  ASSERT_TRUE(presenter.resize(std::uint32_t(w), std::uint32_t(h)));
  ASSERT_EQ(presenter.extent().width, 100u);
  ASSERT_EQ(presenter.extent().height, 70u);
  const Image b = test_pattern(100, 70);
  for (int frame = 0; frame < 2; ++frame) {
    ASSERT_EQ(presenter.show(b, true), Presenter::Shown::yes);
    EXPECT_EQ(presenter.shown_rgba(), expected_rgba(b));
  }
  ASSERT_EQ(presenter.show(b), Presenter::Shown::yes);  // without a read back

  // Minimized: a 0 x 0 framebuffer has no swapchain and shows nothing; then back.
  EXPECT_FALSE(presenter.resize(0, 0));
  EXPECT_FALSE(presenter.has_swapchain());
  EXPECT_EQ(presenter.show(b), Presenter::Shown::no);
  ASSERT_TRUE(presenter.resize(100, 70));
  ASSERT_EQ(presenter.show(b, true), Presenter::Shown::yes);
  EXPECT_EQ(presenter.shown_rgba(), expected_rgba(b));
}

}  // namespace
}  // namespace subcull::view

namespace subcull::view {
namespace {

// A device that cannot present (here: one that lacks a device extension the window
// needs, the same path as a queue without present support) is never chosen, and the
// error is one line that says so.
TEST_F(PresenterTest, ADeviceThatCannotPresentIsOneClearError) {
  const std::string device = ctx_->device_info().name;
  try {
    make_context({"VK_SUBCULL_not_an_extension"}, -1);
    ADD_FAILURE() << "a device without the extension was chosen";
  } catch (const RuntimeError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no Vulkan device can present to the window"), std::string::npos) << what;
    EXPECT_NE(what.find(device + ": no VK_SUBCULL_not_an_extension"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  try {
    make_context({"VK_SUBCULL_not_an_extension"}, 0);
    ADD_FAILURE() << "device 0 was chosen without the extension";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("Vulkan device 0 (" + device + ") cannot present to the window"),
              std::string::npos)
        << e.what();
  }
  // The working context picked a queue family that presents to its surface.
  VkBool32 present = VK_FALSE;
  ASSERT_EQ(vkGetPhysicalDeviceSurfaceSupportKHR(ctx_->physical_device(), ctx_->queue_family(), ctx_->surface(),
                                                 &present),
            VK_SUCCESS);
  EXPECT_TRUE(present);
}

}  // namespace
}  // namespace subcull::view
