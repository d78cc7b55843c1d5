// process_usage.h: what this process uses of the host: its peak resident set size
// (resettable per scene) and its CPU time.
#pragma once
#include <cstdint>

namespace subcull {

// Returns freed heap memory to the system (malloc_trim) and resets the kernel's
// peak-RSS mark of this process (Linux: "5" into /proc/self/clear_refs), so
// peak_rss_bytes() measures from what is in use now; false when the kernel does not
// allow the reset (then the peak is the process's since it started).
bool reset_peak_rss();
// VmHWM of /proc/self/status, else getrusage's ru_maxrss; bytes.
std::uint64_t peak_rss_bytes();

// CPU seconds of every thread of this process so far (user + system). On a CPU
// Vulkan driver such as lavapipe the device's work runs on this process's threads, so
// this counts that work and not the time the machine gave to other processes.
double process_cpu_seconds();

}  // namespace subcull
