// The host-memory checks: /proc/meminfo, SUBCULL_HOST_MEMORY, the error they give and
// the naming of a std::bad_alloc by the stage it happened in.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <new>
#include <stdexcept>
#include <string>

#include "common/host_memory.h"

namespace subcull {
namespace {

// Sets an environment variable for one test's scope (each test runs in its own process
// under ctest, but not when the binary runs them all).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) setenv(name_, old_->c_str(), 1);
    else unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

std::uint64_t resident_bytes() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  return 0;
}

TEST(HostMemory, MeminfoAvailableIsReadInBytes) {
  const std::string meminfo =
      "MemTotal:       24681184 kB\nMemFree:        10000000 kB\nMemAvailable:   23985856 kB\nBuffers: 1 kB\n";
  EXPECT_EQ(meminfo_available(meminfo), std::uint64_t(23985856) * 1024);
  EXPECT_EQ(meminfo_available("MemTotal: 5 kB\n"), std::nullopt);
  EXPECT_EQ(meminfo_available("MemAvailableSoon: 5 kB\n"), std::nullopt);  // another key
  EXPECT_EQ(meminfo_available("MemAvailable:\t7 kB"), std::uint64_t(7) * 1024);  // tabs, no last line break
}

TEST(HostMemory, ThisMachineHasSomeAndABudgetLowersIt) {
  const auto available = available_host_memory();
  ASSERT_TRUE(available.has_value());  // Linux: /proc/meminfo
  EXPECT_GT(*available, 0u);
  {
    // A budget for the whole process: what is resident already counts against it.
    ScopedEnv budget("SUBCULL_HOST_MEMORY", std::to_string(resident_bytes() + (8u << 20)));
    const auto within = available_host_memory();
    ASSERT_TRUE(within.has_value());
    EXPECT_LE(*within, std::uint64_t(9) << 20);
  }
  {
    ScopedEnv budget("SUBCULL_HOST_MEMORY", "1");
    EXPECT_EQ(available_host_memory(), 0u);
  }
  {
    ScopedEnv budget("SUBCULL_HOST_MEMORY", "");  // empty: as if unset
    EXPECT_NO_THROW(available_host_memory());
  }
  for (const char* bad : {"12x", "-5", "1e9", " 7"}) {
    ScopedEnv budget("SUBCULL_HOST_MEMORY", bad);
    EXPECT_THROW(available_host_memory(), InputError) << "'" << bad << "'";
  }
}

TEST(HostMemory, TheCheckNamesTheSceneTheWorkAndBothSizes) {
  EXPECT_NO_THROW(check_host_memory("s", "w", 100, 100));
  try {
    check_host_memory("", "buffer 'x'", 2u << 20, 0);  // no name: the caller adds the scene's
    FAIL() << "no refusal";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "too large for the host memory: buffer 'x' needs about 2.0 MiB, 0.0 MiB are available");
  }
  EXPECT_NO_THROW(check_host_memory("s", "w", std::uint64_t(1) << 50, std::nullopt));  // unknown: no refusal
  try {
    check_host_memory("hair.tfx", "building the BVH of 7 triangles", 3u << 20, 1u << 20);
    FAIL() << "no refusal";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(),
                 "hair.tfx: too large for the host memory: building the BVH of 7 triangles needs about "
                 "3.0 MiB, 1.0 MiB are available");
  }
}

TEST(HostMemory, ABadAllocIsNamedByItsStage) {
  EXPECT_EQ(naming_out_of_memory("s", "while x", [] { return 42; }), 42);
  try {
    naming_out_of_memory("ponytail", "while building the BVH", []() -> int { throw std::bad_alloc(); });
    FAIL() << "no exception";
  } catch (const RuntimeError& e) {
    EXPECT_STREQ(e.what(), "ponytail: out of host memory while building the BVH");
  }
  // Anything else passes through unchanged.
  EXPECT_THROW(naming_out_of_memory("s", "while x", []() -> int { throw std::length_error("x"); }),
               std::length_error);
}

}  // namespace
}  // namespace subcull
