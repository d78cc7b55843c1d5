#include "bench/process_usage.h"

#include <malloc.h>
#include <sys/resource.h>
#include <time.h>

#include <fstream>

#include "common/host_memory.h"

namespace subcull {

bool reset_peak_rss() {
  // Hand freed heap pages back first, so the new mark starts from what is in use, not
  // from what earlier work left in the allocator.
  malloc_trim(0);
  std::ofstream out("/proc/self/clear_refs");
  if (!out) return false;
  out << "5";
  out.flush();
  return bool(out);
}

std::uint64_t peak_rss_bytes() {
  if (const auto peak = process_status_bytes("VmHWM")) return *peak;
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return std::uint64_t(usage.ru_maxrss) * 1024;  // KiB on Linux
}

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

}  // namespace subcull
