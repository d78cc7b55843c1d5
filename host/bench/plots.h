// plots.h: the bench's plots, drawn by tools/bench_plots.py (python3-matplotlib) from
// DIR/bench.json into DIR/plots/.
#pragma once
#include <filesystem>
#include <string>

namespace subcull {

// tools/bench_plots.py of the source tree this was built from.
std::filesystem::path default_plot_script();

struct PlotOutcome {
  bool drawn = false;
  std::string note;  // where the plots are, or why there are none
};

// Runs `script` on `dir` with $SUBCULL_PYTHON, else /usr/bin/python3 (Debian's, where
// python3-matplotlib installs), else python3 from PATH. A missing script, python or
// matplotlib is a note, not an error.
PlotOutcome draw_plots(const std::filesystem::path& dir, const std::filesystem::path& script = default_plot_script());

}  // namespace subcull
