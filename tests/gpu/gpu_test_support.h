// gpu_test_support.h: the shared Vulkan context (validation on) and the fixture of
// every GPU test.
#pragma once
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "common/error.h"
#include "gpu/vulkan_context.h"
#include "gpu_rays.h"
#include "test_support.h"

namespace subcull::test {

// One validated context per test process, created on first use; nullptr (and the
// reason) when the machine has no Vulkan device.
inline gpu::VulkanContext* gpu_context(std::string* why_missing = nullptr) {
  static std::string missing;
  static std::unique_ptr<gpu::VulkanContext> ctx = [] {
    try {
      gpu::ContextOptions o;
      o.validation = true;
      o.require_validation = true;
      return std::make_unique<gpu::VulkanContext>(o);
    } catch (const RuntimeError& e) {
      if (std::string(e.what()).find("no Vulkan device/driver") == std::string::npos) throw;
      missing = e.what();
      return std::unique_ptr<gpu::VulkanContext>{};
    }
  }();
  if (why_missing) *why_missing = missing;
  return ctx.get();
}

// Every GPU test: skips without a Vulkan device; after the test, no validation error
// or warning may have been reported.
class GpuTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    ctx_ = gpu_context(&why);
    if (!ctx_) GTEST_SKIP() << why;
    ctx_->clear_messages();
  }
  void TearDown() override {
    if (!ctx_) return;
    std::string text;
    for (const std::string& m : ctx_->validation_messages()) text += m + "\n";
    EXPECT_EQ(ctx_->validation_errors(), 0u) << text;
    EXPECT_EQ(ctx_->validation_warnings(), 0u) << text;
    ctx_->clear_messages();
  }
  gpu::VulkanContext& ctx() { return *ctx_; }
  bool on_lavapipe() const { return ctx_->device_info().name.find("llvmpipe") != std::string::npos; }

  gpu::VulkanContext* ctx_ = nullptr;
};

}  // namespace subcull::test
