// host_memory.h: how much host memory this process may still use, and the checks that
// turn work too large for it into one error line. On Linux an allocation beyond the
// memory seldom fails: the kernel overcommits and its OOM killer ends the process
// later, without a word. So the stages that need memory in proportion to the scene,
// the image or the ray count check their estimate first, and a std::bad_alloc that
// still happens is named by the stage it happened in.
#pragma once
#include <cstdint>
#include <new>
#include <optional>
#include <string>
#include <string_view>

#include "common/error.h"

namespace subcull {

// MemAvailable of a /proc/meminfo text, in bytes.
std::optional<std::uint64_t> meminfo_available(std::string_view meminfo);
// A kB field of /proc/self/status ("VmRSS", "VmHWM"), in bytes.
std::optional<std::uint64_t> process_status_bytes(std::string_view key);

// The bytes this process can still get: MemAvailable, lowered to its cgroup's memory
// limit less the cgroup's anonymous memory (a container's limit; cgroup v2 or v1), and
// to the environment variable SUBCULL_HOST_MEMORY (bytes, for the whole process: less
// what is resident now) when set, which lets a shared machine or a test state a
// smaller budget. nullopt when nothing is known.
std::optional<std::uint64_t> available_host_memory();

// Throws InputError "NAME: too large for the host memory: WHAT needs about X MiB,
// Y MiB are available" (without "NAME: " when it is empty; exit code 2, as for the
// device) when `bytes` exceed `available`. The estimates passed here are below what
// was measured on real scenes, so the check refuses only work that cannot fit.
void check_host_memory(const std::string& name, const std::string& what, std::uint64_t bytes,
                       std::optional<std::uint64_t> available = available_host_memory());

// Runs work(); a std::bad_alloc from it becomes RuntimeError "NAME: out of host memory
// WHILE" (exit code 1, one line naming the scene and the stage).
template <class Work>
decltype(auto) naming_out_of_memory(const std::string& name, const std::string& while_doing, Work&& work) {
  try {
    return work();
  } catch (const std::bad_alloc&) {
    throw RuntimeError(name + ": out of host memory " + while_doing);
  }
}

}  // namespace subcull
