// stats.h: the paper's "relative intersections" experiment on the CPU.
//
// A deterministic ray set (primary rays of the scene camera at pixel centres, plus
// one cosine-weighted diffuse bounce from every primary hit, plus optionally rays
// aimed at the surface from around the scene) is traced once without culling and
// once per configuration over the same BVH; every configuration's hits are compared
// with the baseline's and its counters reported relative to it.
// Entry point: run_stats().
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include <nlohmann/json.hpp>

#include "cull/culling.h"
#include "scene/scene.h"
#include "trace/cpu_tracer.h"

namespace subcull {

struct StatsRays {
  std::vector<gpu::Ray> primary;  // width x height, row-major from the top-left
  std::vector<gpu::Ray> diffuse;  // one per primary hit
  std::vector<gpu::Ray> aimed;    // make_aimed_rays(), empty unless asked for
};

// Primary rays through pixel centres of a width x height image of the scene camera;
// diffuse rays leave each primary hit (offset off the surface) in a cosine-weighted
// direction drawn from (seed, pixel).
StatsRays make_stats_rays(const Scene& scene, const WideBvh& bvh, std::uint32_t width,
                          std::uint32_t height, std::uint32_t seed, std::uint32_t threads = 0);

// `count` rays from uniform points on a sphere around the scene (centred on its
// bounds, radius the bounds' diagonal) to area-weighted uniform points on its
// triangles, drawn from (seed, ray): ../shared/REFERENCE-COUNTS.md's "aimed" set,
// nearly all of which hit, where most camera rays of a hair scene pass between the
// strands.
std::vector<gpu::Ray> make_aimed_rays(const Scene& scene, std::size_t count, std::uint32_t seed);

// The children the culling test was offered when their turn came (their box hit, and
// no closer hit since), inner children and leaves apart, and how many of each it
// culled, over every ray of a configuration. Culling an inner child saves its
// subtree, a leaf only its triangles, and the codebook keeps the two unequally.
struct CullingByLevel {
  std::uint64_t inner_turns = 0, inner_culled = 0;
  std::uint64_t leaf_turns = 0, leaf_culled = 0;
  std::uint64_t triangles_culled = 0;  // triangle masks: tests skipped in kept leaves

  CullingByLevel& operator+=(const CullingByLevel& o) {
    inner_turns += o.inner_turns, inner_culled += o.inner_culled;
    leaf_turns += o.leaf_turns, leaf_culled += o.leaf_culled;
    triangles_culled += o.triangles_culled;
    return *this;
  }
};

struct ConfigStats {
  CullConfig config;
  TraceCounters primary, diffuse, aimed;
  CullingByLevel levels;  // all three sets
  double primary_seconds = 0.0, diffuse_seconds = 0.0, aimed_seconds = 0.0;  // CPU trace time, all threads
  double build_seconds = 0.0;   // masks + codebook + LUT (+ triangle masks)
  double mask_seconds = 0.0, codebook_seconds = 0.0, lut_seconds = 0.0;
  double triangle_seconds = 0.0;  // triangle masks (and their codebook)
  std::size_t mask_bytes = 0, lut_bytes = 0, children = 0;
  std::size_t triangle_mask_bytes = 0;
  // Tightness: the share of set voxels in the masks the traversal sees (the codebook's
  // patterns when compressed), over all child records; 0 without culling.
  double voxels_set = 0.0;
  std::uint64_t mismatches = 0;  // hits that differ from the baseline (t or triangle)

  TraceCounters total() const {
    TraceCounters t = primary;
    t += diffuse;
    t += aimed;
    return t;
  }
};

struct StatsReport {
  std::string scene;
  std::size_t triangles = 0;
  BvhStats bvh;
  std::size_t primary_rays = 0, diffuse_rays = 0, aimed_rays = 0;
  ConfigStats baseline;
  std::vector<ConfigStats> configs;
};

// The configurations `subcull stats` runs by default for one R.
std::vector<CullConfig> default_configs(int res);

// A cross product of choices, each a comma-separated list: ray masks "lut,dda",
// object masks "exact,approx1,approx2,...", storage "raw,cb-freq,cb-opt". Throws
// InputError naming the bad word.
std::vector<CullConfig> selected_configs(int res, int face_res, const std::string& ray_masks,
                                         const std::string& object_masks,
                                         const std::string& storage);

// "off", "on" or "off,on" (--triangle-masks): whether to run each configuration
// without and with triangle masks, in that order. Throws InputError on other words.
std::vector<bool> parse_triangle_masks(const std::string& list);

StatsReport run_stats(const Scene& scene, const WideBvh& bvh, const StatsRays& rays,
                      const std::vector<CullConfig>& configs, std::uint32_t threads = 0);

nlohmann::json to_json(const StatsReport& report);

// The relative-intersections table as Markdown.
std::string format_table(const StatsReport& report);

}  // namespace subcull
