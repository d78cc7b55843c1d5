// report.h: what `subcull bench` writes: the paper's two tables (relative
// intersections, relative rendering time) as Markdown and CSV, the per-scene table
// (build time, memory, rays per second, the Embree peer), bench.json, heatmaps, and
// the generated part of docs/benchmarks.md.
//
// CSV files are one row per (scene, device, configuration), baseline rows included,
// each row carrying its baseline's raw figures; Markdown files are the paper's
// layout: one row per scene, one column per configuration.
#pragma once
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/bench.h"

namespace subcull {

struct BenchRun {
  std::string command;  // as typed, for the record
  std::string date;     // UTC, "2026-12-13 07:30 UTC"
  std::string machine;  // machine_description()
  bool quick = false;
  BenchSettings settings;
  std::vector<SceneBench> scenes;
  std::vector<std::pair<std::string, std::string>> skipped;  // scene name, why
  std::string plots_note;  // where the plots went, or why there are none
};

std::string intersections_markdown(const BenchRun& run);
std::string intersections_csv(const BenchRun& run);
std::string times_markdown(const BenchRun& run);
std::string times_csv(const BenchRun& run);
std::string scenes_markdown(const BenchRun& run);
std::string scenes_csv(const BenchRun& run);
nlohmann::json to_json(const BenchRun& run);

// The generated part of docs/benchmarks.md: the command, machine and date, then the
// tables above and the skipped scenes.
std::string report_markdown(const BenchRun& run);

inline constexpr const char* kGeneratedBegin = "<!-- bench:begin -->";
inline constexpr const char* kGeneratedEnd = "<!-- bench:end -->";
// `doc` with the text between kGeneratedBegin and kGeneratedEnd replaced by
// `content` (markers kept); without markers, both and the content are appended.
// InputError when only one marker is present or they are out of order.
std::string replace_generated_section(const std::string& doc, const std::string& content);

// One line per broken promise: a hit mismatch, an image that differs, an Embree
// disagreement that is not a tie. Empty when all is well.
std::vector<std::string> bench_failures(const BenchRun& run);

// CPU model, cores, memory and OS of this machine, one line.
std::string machine_description();
// "2026-12-13 07:30 UTC"
std::string utc_now();

// A file-name-safe form of a scene name ([A-Za-z0-9._-], others as '_').
std::string file_stem(const std::string& name);

// DIR/heatmaps/STEM-cost-off.png, -cost-on.png (one scale: the 99th percentile of off)
// and -cost-saved.png (off - on, scaled to its own 99th percentile). Returns the paths
// written.
std::vector<std::filesystem::path> write_heatmaps(const SceneBench& scene, const std::filesystem::path& dir);

}  // namespace subcull
