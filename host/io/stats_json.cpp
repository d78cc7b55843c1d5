#include "io/stats_json.h"

#include "common/error.h"
#include "io/write_file.h"

namespace subcull {

nlohmann::json to_json(const TraceCounters& c) {
  const double rays = double(std::max<std::uint64_t>(1, c.rays));
  return {{"rays", c.rays},
          {"nodes_visited", c.nodes_visited},
          {"box_tests", c.box_tests},
          {"box_hits", c.box_hits},
          {"children_culled", c.children_culled},
          {"tri_tests", c.tri_tests},
          {"tri_hits", c.tri_hits},
          {"intersections", c.intersections()},
          {"box_tests_per_ray", double(c.box_tests) / rays},
          {"tri_tests_per_ray", double(c.tri_tests) / rays}};
}

nlohmann::json to_json(const BvhStats& s) {
  return {{"inner_nodes", s.inner_nodes}, {"leaves", s.leaves},
          {"depth", s.depth},             {"sah_cost", s.sah_cost},
          {"build_seconds", s.build_seconds}, {"bytes", s.bytes}};
}

void write_json(const std::filesystem::path& path, const nlohmann::json& j) {
  write_file(path, j.dump(2) + "\n");
}

}  // namespace subcull
