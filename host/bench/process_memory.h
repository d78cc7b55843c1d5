// process_memory.h: the host's peak resident set size, resettable per scene.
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

}  // namespace subcull
