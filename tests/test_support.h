// test_support.h: helpers shared by the test executables.
#pragma once
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace subcull::test {

// A file of ../shared/scenes, or an empty path when the shared scenes are absent.
inline std::filesystem::path shared_scene(const std::string& relative) {
  std::filesystem::path p = std::filesystem::path(SUBCULL_SHARED_SCENES) / relative;
  return std::filesystem::exists(p) ? p : std::filesystem::path{};
}

// Skips the calling test when a shared scene is missing (a fresh clone without ../shared).
#define SUBCULL_REQUIRE_SHARED_SCENE(var, relative)                     \
  const std::filesystem::path var = ::subcull::test::shared_scene(relative); \
  if (var.empty()) GTEST_SKIP() << "shared scene missing: " << relative

// A fresh temporary folder for files a test writes itself.
inline std::filesystem::path temp_dir(const std::string& name) {
  std::filesystem::path p = std::filesystem::temp_directory_path() / ("subcull_test_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace subcull::test
