// host_memory.cpp: /proc/meminfo, the cgroup's limit and SUBCULL_HOST_MEMORY.
#include "common/host_memory.h"

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

#include "common/text.h"

namespace subcull {

namespace {

namespace fs = std::filesystem;

// A limit this large is "no limit" (cgroup v1 writes 2^63 rounded down to a page).
constexpr std::uint64_t kNoLimit = std::uint64_t(1) << 60;

std::optional<std::string> read_small_file(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::optional<std::uint64_t> leading_number(std::string_view text) {
  std::uint64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end == text.data()) return std::nullopt;
  return value;
}

// The number after "key" at the start of a line of `text` ("key N" or "key: N kB").
std::optional<std::uint64_t> keyed_number(std::string_view text, std::string_view key) {
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    if (line.substr(0, key.size()) != key) continue;
    line.remove_prefix(key.size());
    if (!line.empty() && line.front() == ':') line.remove_prefix(1);
    if (line.empty() || (line.front() != ' ' && line.front() != '\t')) continue;  // a longer key
    line.remove_prefix(std::min(line.find_first_not_of(" \t"), line.size()));
    return leading_number(line);
  }
  return std::nullopt;
}

// Lowers `bound` to `bytes` when that is known: the least of several known limits.
void lower_to(std::optional<std::uint64_t>& bound, std::optional<std::uint64_t> bytes) {
  if (bytes) bound = bound ? std::min(*bound, *bytes) : *bytes;
}

// The least of (limit - used) over a cgroup and its ancestors, from `root` + `path`.
std::optional<std::uint64_t> cgroup_room(const fs::path& root, const std::string& path, const char* limit_file,
                                         std::string_view used_key) {
  std::optional<std::uint64_t> room;
  fs::path dir = root / fs::path(path).relative_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) dir = root;  // a cgroup namespace: our cgroup is the root
  for (;;) {
    const auto limit_text = read_small_file(dir / limit_file);
    const auto limit = limit_text ? leading_number(*limit_text) : std::nullopt;  // "max": none
    if (limit && *limit < kNoLimit) {
      const auto stat = read_small_file(dir / "memory.stat");
      const std::uint64_t used = stat ? keyed_number(*stat, used_key).value_or(0) : 0;
      lower_to(room, *limit > used ? *limit - used : 0);
    }
    if (dir == root || !dir.has_parent_path() || dir.parent_path() == dir) break;
    dir = dir.parent_path();
  }
  return room;
}

// The room left by the cgroup limits of this process (v2, then v1), if any.
std::optional<std::uint64_t> cgroup_available() {
  const auto groups = read_small_file("/proc/self/cgroup");
  if (!groups) return std::nullopt;
  std::optional<std::uint64_t> room;
  std::istringstream lines(*groups);
  for (std::string line; std::getline(lines, line);) {
    // "hierarchy-id:controllers:path"; cgroup v2 is "0::path".
    const std::size_t a = line.find(':'), b = a == std::string::npos ? a : line.find(':', a + 1);
    if (b == std::string::npos) continue;
    const std::string id = line.substr(0, a), controllers = line.substr(a + 1, b - a - 1), path = line.substr(b + 1);
    if (id == "0" && controllers.empty()) {
      lower_to(room, cgroup_room("/sys/fs/cgroup", path, "memory.max", "anon"));
    } else {
      const std::vector<std::string> names = split_list(controllers);
      if (std::find(names.begin(), names.end(), "memory") != names.end())
        lower_to(room, cgroup_room("/sys/fs/cgroup/memory", path, "memory.limit_in_bytes", "total_rss"));
    }
  }
  return room;
}

}  // namespace

std::optional<std::uint64_t> meminfo_available(std::string_view meminfo) {
  const auto kib = keyed_number(meminfo, "MemAvailable");
  if (!kib) return std::nullopt;
  return *kib * 1024;
}

std::optional<std::uint64_t> process_status_bytes(std::string_view key) {
  const auto status = read_small_file("/proc/self/status");
  if (!status) return std::nullopt;
  const auto kib = keyed_number(*status, key);
  if (!kib) return std::nullopt;
  return *kib * 1024;
}

std::optional<std::uint64_t> available_host_memory() {
  std::optional<std::uint64_t> available;
  if (const auto meminfo = read_small_file("/proc/meminfo")) lower_to(available, meminfo_available(*meminfo));
  lower_to(available, cgroup_available());
  if (const char* budget = std::getenv("SUBCULL_HOST_MEMORY"); budget && *budget) {  // empty: unset
    const std::string_view text(budget);
    const auto bytes = leading_number(text);
    if (!bytes || text.find_first_not_of("0123456789") != std::string_view::npos)
      throw InputError("SUBCULL_HOST_MEMORY: '" + std::string(text) + "' is not a number of bytes");
    // A budget for the whole process: what is resident already counts against it.
    const std::uint64_t resident = process_status_bytes("VmRSS").value_or(0);
    lower_to(available, *bytes > resident ? *bytes - resident : 0);
  }
  return available;
}

void check_host_memory(const std::string& name, const std::string& what, std::uint64_t bytes,
                       std::optional<std::uint64_t> available) {
  if (!available || bytes <= *available) return;
  throw InputError((name.empty() ? "" : name + ": ") + "too large for the host memory: " + what +
                   " needs about " + mib_string(bytes) + " MiB, " + mib_string(*available) + " MiB are available");
}

}  // namespace subcull
