// bench.h: one scene through the baseline and every culling configuration, measured
// for `subcull bench` (app/bench_command.cpp), which runs it over a manifest and
// writes the tables (bench/tables.h).
//
// Per scene, in one run, so every figure has its baseline beside it:
// - CPU, the stats ray set (make_stats_rays: primary rays at pixel centres plus one
//   diffuse bounce per primary hit): the baseline and, for each R, exact object masks
//   stored raw, through the paper's frequency codebook and through the optimized one,
//   each with the LUT and with the DDA ray masks; with `triangle_masks`, also raw masks
//   and the optimized codebook with a mask per triangle (the extension of
//   `--triangle-masks`).
//   Counters, hit mismatches against the baseline (must be 0), mask build times and
//   bytes, and times.
// - GPU (when a context is given): wavefront renders of the scene camera, the
//   baseline and each R with raw masks and both codebooks (and the triangle masks'
//   row; the GPU kernels take the LUT ray masks only), same seed; counters per ray kind, device time, GPU bytes, and
//   whether each image is bit-identical to the baseline's.
// - Embree (when built with it and asked): the same stats rays, closest hit, on the
//   same threads; rays/s beside ours and hit agreement (compare_hits()).
// - Per-pixel traversal cost (box + triangle tests of a pixel's primary ray and its
//   diffuse bounce) with culling off and with cb-opt lut at the first R (R4 by
//   default), for the heatmaps.
// - Host peak RSS during the scene, BVH and mask build times.
//
// Times: each configuration is timed in pairs with the baseline, back to back,
// alternating which goes first, `reps` pairs; the relative time is the median of the
// pairs' ratios, so drift of a shared machine cancels.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "bench/embree_peer.h"
#include "cull/culling.h"
#include "gpu/vulkan_context.h"
#include "scene/scene.h"
#include "subcull_layout.h"
#include "trace/cpu_tracer.h"

namespace subcull {

struct BenchSettings {
  std::uint32_t width = 256, height = 256;  // stats rays and GPU renders
  std::uint32_t spp = 1;                    // GPU renders
  std::uint32_t max_depth = 4;              // GPU renders
  std::uint32_t seed = 1;
  std::uint32_t reps = 3;                   // timed pairs per configuration
  std::uint32_t threads = 2;                // CPU and Embree threads (0: all)
  std::vector<int> resolutions = {4, 6};
  bool embree = true;                       // run the peer when built with Embree
  bool triangle_masks = false;              // also raw and cb-opt with a mask per triangle, per R
  // The object masks' builds, each with every storage: exact, and the paper's
  // hierarchical build (approx_depth levels) with `--masks`.
  struct MaskBuildChoice {
    MaskBuild build = MaskBuild::exact;
    int approx_depth = 1;
  };
  std::vector<MaskBuildChoice> mask_builds = {MaskBuildChoice{}};
  BvhBuildOptions bvh;
  // Status lines ("scene: step"); empty: silent.
  std::function<void(const std::string&)> log;
};

// Timings of a configuration paired with the baseline.
struct PairTiming {
  std::vector<double> baseline_seconds, config_seconds;  // per pair
  double baseline_median = 0.0, config_median = 0.0;
  double relative = 0.0;  // median over pairs of config / baseline
  // The same runs by this process's CPU time (process_cpu_seconds()): on a CPU driver
  // the device's work, steadier than its clock on a machine shared with others.
  std::vector<double> baseline_cpu_seconds, config_cpu_seconds;  // per pair
  double relative_cpu = 0.0;  // median over pairs of config / baseline
};

struct CpuResult {
  CullConfig config;  // ray_mask none: the baseline
  std::string name;   // config.name()
  TraceCounters primary, diffuse;
  std::uint64_t mismatches = 0;  // hits (t or triangle) that differ from the baseline's
  // Shared by a storage's LUT and DDA rows (the same masks and codebook).
  double mask_seconds = 0.0, codebook_seconds = 0.0, lut_seconds = 0.0;
  double triangle_seconds = 0.0;  // triangle masks and their codebook (config.triangle_masks)
  std::size_t mask_bytes = 0, lut_bytes = 0, triangle_mask_bytes = 0;
  PairTiming time;  // the baseline row: empty

  TraceCounters total() const {
    TraceCounters t = primary;
    t += diffuse;
    return t;
  }
};

struct GpuResult {
  CullConfig config;  // ray_mask none: the baseline
  std::string name;
  std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT> counters{};
  PairTiming time;                 // device time of a render (wall time without timestamps)
  double trace_seconds = 0.0;      // device time of the tracing stages, first render
  std::uint64_t device_bytes = 0;  // scene, masks, path state, queues, image
  double setup_seconds = 0.0;      // buffers, pipelines, warm-up
  bool image_identical = true;     // every render bit-identical to the baseline's first
  std::uint64_t differing_pixels = 0;

  TraceCounters total() const {
    TraceCounters t;
    for (const TraceCounters& c : counters) t += c;
    return t;
  }
  double rays_per_second() const {
    return trace_seconds > 0.0 ? double(total().rays) / trace_seconds : 0.0;
  }
};

struct EmbreeResult {
  bool ran = false;
  std::string note;  // why not, when not
  double build_seconds = 0.0;
  std::vector<double> seconds;        // per timed trace of all stats rays
  std::vector<double> ours_seconds;   // our baseline on the same rays, interleaved
  double median_seconds = 0.0, ours_median_seconds = 0.0;
  HitAgreement agreement;
};

struct SceneBench {
  std::string name;    // the manifest's
  std::string source;  // Scene::source
  std::vector<std::string> tags;
  std::size_t triangles = 0;
  double load_seconds = 0.0;
  BvhStats bvh;
  std::uint32_t width = 0, height = 0;
  std::size_t primary_rays = 0, diffuse_rays = 0;

  CpuResult cpu_baseline;
  std::vector<CpuResult> cpu;

  bool gpu_ran = false;
  std::string gpu_note;  // why not, when not
  std::string device;
  bool device_is_cpu = false;  // a CPU driver (lavapipe): its work is this process's CPU time
  std::uint32_t spp = 0, max_depth = 0;
  GpuResult gpu_baseline;
  std::vector<GpuResult> gpu;

  EmbreeResult embree;

  // The paper's hierarchical build (R4 approx1, optimized codebook): masks + codebook
  // seconds, built for its time only (0 when R = 4 is not run).
  double approx_mask_seconds = 0.0;

  std::uint64_t peak_rss_bytes = 0;
  bool peak_rss_per_scene = false;  // false: the process's peak so far

  // Per pixel (width x height, row-major from the top): box + triangle tests of the
  // pixel's primary ray and of its diffuse bounce.
  std::vector<float> cost_off, cost_on;
  std::string cost_on_config;  // the configuration of cost_on

  double seconds = 0.0;  // the whole scene's bench
};

// Runs the scene's bench. `ctx`: the Vulkan context for the GPU part, or nullptr to
// skip it (gpu_note says so). A configuration that changes a hit or an image is
// recorded (mismatches, image_identical), not thrown: the caller fails after
// writing what was measured (bench_failures()).
SceneBench bench_scene(const Scene& scene, const std::string& name, const BenchSettings& settings,
                       gpu::VulkanContext* ctx);

// Median of a non-empty list (the mean of the middle two for an even count); 0 when empty.
double median(std::vector<double> values);

// The culling configurations of the CPU part for one R, in table order: per mask build
// of settings.mask_builds raw, cb-freq and cb-opt, each with the LUT and the DDA, then
// (with settings.triangle_masks) raw and cb-opt with triangle masks, LUT and DDA.
std::vector<CullConfig> bench_cpu_configs(int res, const BenchSettings& settings = {});
// A short column label: "R4 cb-opt lut", "R4 cb-opt lut +tri", "R4 approx1 raw dda"
// (exact masks go unnamed).
std::string short_label(const CullConfig& config);

}  // namespace subcull
