#include "bench/plots.h"

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <iterator>

namespace subcull {

std::filesystem::path default_plot_script() {
  return std::filesystem::path(SUBCULL_SOURCE_DIR) / "tools" / "bench_plots.py";
}

namespace {

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string python() {
  if (const char* p = std::getenv("SUBCULL_PYTHON"); p && *p) return p;
  if (std::filesystem::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

}  // namespace

PlotOutcome draw_plots(const std::filesystem::path& dir, const std::filesystem::path& script) {
  PlotOutcome outcome;
  if (!std::filesystem::exists(script)) {
    outcome.note = "no plots: " + script.string() + " not found";
    return outcome;
  }
  const std::filesystem::path log = dir / "plots.log";
  const std::string command = quote(python()) + " " + quote(script.string()) + " " + quote(dir.string()) +
                              " </dev/null >" + quote(log.string()) + " 2>&1";
  const int status = std::system(command.c_str());
  const int code = status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(log);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  if (code == 0) {
    outcome.drawn = true;
    outcome.note = "plots in " + (dir / "plots").string() + ", heatmaps in " + (dir / "heatmaps").string();
  } else {
    const std::size_t last = text.rfind('\n');
    outcome.note = "no plots (" + python() + " " + script.filename().string() + " exited " + std::to_string(code) +
                   (text.empty() ? "" : ": " + text.substr(last == std::string::npos ? 0 : last + 1)) +
                   "); heatmaps in " + (dir / "heatmaps").string();
  }
  return outcome;
}

}  // namespace subcull
