// commands.h: the subcommands of the subcull executable.
#pragma once
#include <string>
#include <vector>

namespace subcull::app {

// Each returns the process exit code; they throw InputError / UsageError /
// RuntimeError, which main() turns into one line and exit code 2, 2 or 1.
int run_info(const std::vector<std::string>& argv);
int run_trace(const std::vector<std::string>& argv);
int run_render(const std::vector<std::string>& argv);
int run_stats(const std::vector<std::string>& argv);
int run_view(const std::vector<std::string>& argv);   // app/view_command.cpp
int run_bench(const std::vector<std::string>& argv);  // app/bench_command.cpp
int run_devices(const std::vector<std::string>& argv);
int run_masks(const std::vector<std::string>& argv);  // app/masks_command.cpp

}  // namespace subcull::app
