// stats_json.h: counters and build figures as JSON, for --stats files.
#pragma once
#include <filesystem>

#include <nlohmann/json.hpp>

#include "bvh/bvh.h"
#include "trace/cpu_tracer.h"

namespace subcull {

nlohmann::json to_json(const TraceCounters& c);
nlohmann::json to_json(const BvhStats& s);
// Writes pretty-printed JSON; throws RuntimeError naming the file on failure.
void write_json(const std::filesystem::path& path, const nlohmann::json& j);

}  // namespace subcull
