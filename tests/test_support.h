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

// A fresh temporary folder for files a test writes itself. ctest runs every test in a
// process of its own, several at once (-j), and tests of one fixture share a name: the
// current test's name keeps their folders apart.
inline std::filesystem::path temp_dir(const std::string& name) {
  const ::testing::TestInfo* test = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string folder = "subcull_test_" + name;
  if (test) folder += std::string("_") + test->test_suite_name() + "." + test->name();
  for (char& c : folder)
    if (c == '/') c = '_';  // parameterized names hold slashes
  std::filesystem::path p = std::filesystem::temp_directory_path() / folder;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace subcull::test
