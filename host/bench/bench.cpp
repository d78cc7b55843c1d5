#include "bench/bench.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>
#include <optional>

#include "bench/process_usage.h"
#include "common/error.h"
#include "common/parallel.h"
#include "render/gpu_render.h"
#include "stats/stats.h"

namespace subcull {

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

std::vector<CullConfig> bench_cpu_configs(int res, const BenchSettings& settings) {
  struct Storage {
    bool compressed;
    CodebookKind codebook;
    bool triangle_masks;
  };
  std::vector<Storage> storages = {{false, CodebookKind::optimized, false},
                                   {true, CodebookKind::frequency, false},
                                   {true, CodebookKind::optimized, false}};
  if (settings.triangle_masks) {
    storages.push_back({false, CodebookKind::optimized, true});
    storages.push_back({true, CodebookKind::optimized, true});
  }
  std::vector<CullConfig> configs;
  for (const BenchSettings::MaskBuildChoice& build : settings.mask_builds)
    for (const Storage& storage : storages)
      for (RayMaskMode ray : {RayMaskMode::lut, RayMaskMode::dda}) {
        CullConfig c;
        c.res = res;
        c.ray_mask = ray;
        c.build = build.build;
        c.approx_depth = build.approx_depth;
        c.compressed = storage.compressed;
        c.codebook = storage.codebook;
        c.triangle_masks = storage.triangle_masks;
        configs.push_back(c);
      }
  return configs;
}

std::string short_label(const CullConfig& c) {
  if (c.ray_mask == RayMaskMode::none) return "baseline";
  std::string s = "R" + std::to_string(c.res);
  if (c.build != MaskBuild::exact) s += " " + mask_build_name(c.build, c.approx_depth);
  s += !c.compressed ? " raw" : c.codebook == CodebookKind::frequency ? " cb-freq" : " cb-opt";
  s += c.ray_mask == RayMaskMode::dda ? " dda" : " lut";
  if (c.triangle_masks) s += " +tri";
  return s;
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The culling data among `built` that `config` is with triangle masks added (the same
// configuration without them), or null.
const CullData* triangle_twin(const CullConfig& config, const std::vector<CullData>& built) {
  if (!config.triangle_masks) return nullptr;
  CullConfig twin = config;
  twin.triangle_masks = false;
  for (const CullData& cull : built)
    if (cull.config.name() == twin.name()) return &cull;
  return nullptr;
}

// The stats rays with their hits, as one traced set.
struct TraceOutput {
  std::vector<gpu::Hit> hits;  // primary then diffuse
  TraceCounters primary, diffuse;
  std::vector<float> ray_cost;  // box + triangle tests per ray (when asked)
};

// Traces one set on `threads` threads; per-ray cost into `cost` when not null.
void trace_set(const WideBvh& bvh, const CullData& cull, std::span<const gpu::Ray> rays, gpu::Hit* hits,
               TraceCounters& total, float* cost, std::uint32_t threads) {
  std::vector<TraceCounters> per_thread(resolve_threads(threads));
  parallel_for(rays.size(), 512, threads, [&](std::size_t b, std::size_t e, std::uint32_t t) {
    TraceCounters& c = per_thread[t];
    for (std::size_t i = b; i < e; ++i) {
      const std::uint64_t before = c.intersections();
      hits[i] = closest_hit_filtered(bvh, rays[i], c, RayCuller(bvh, cull, rays[i]));
      if (cost) cost[i] = float(c.intersections() - before);
    }
  });
  for (const TraceCounters& c : per_thread) total += c;
}

TraceOutput trace_stats_rays(const WideBvh& bvh, const CullData& cull, const StatsRays& rays, bool with_cost,
                             std::uint32_t threads) {
  TraceOutput out;
  const std::size_t np = rays.primary.size();
  out.hits.resize(np + rays.diffuse.size());
  if (with_cost) out.ray_cost.resize(out.hits.size());
  trace_set(bvh, cull, rays.primary, out.hits.data(), out.primary, with_cost ? out.ray_cost.data() : nullptr,
            threads);
  trace_set(bvh, cull, rays.diffuse, out.hits.data() + np, out.diffuse,
            with_cost ? out.ray_cost.data() + np : nullptr, threads);
  return out;
}

// Seconds to trace the whole stats set once.
double time_stats_rays(const WideBvh& bvh, const CullData& cull, const StatsRays& rays, std::vector<gpu::Hit>& hits,
                       std::uint32_t threads) {
  hits.resize(rays.primary.size() + rays.diffuse.size());
  TraceCounters unused;
  const auto start = std::chrono::steady_clock::now();
  trace_set(bvh, cull, rays.primary, hits.data(), unused, nullptr, threads);
  trace_set(bvh, cull, rays.diffuse, hits.data() + rays.primary.size(), unused, nullptr, threads);
  return seconds_since(start);
}

// The median over pairs of config / baseline (pairs with a positive baseline).
double median_ratio(const std::vector<double>& baseline, const std::vector<double>& config) {
  std::vector<double> ratios;
  for (std::size_t i = 0; i < baseline.size(); ++i)
    if (baseline[i] > 0.0) ratios.push_back(config[i] / baseline[i]);
  return median(ratios);
}

// `reps` pairs of (baseline, config) runs, alternating which goes first. Each run
// returns its seconds (device time for a render); the process's CPU time around it is
// kept beside.
template <typename RunBaseline, typename RunConfig>
PairTiming time_pairs(std::uint32_t reps, RunBaseline&& run_baseline, RunConfig&& run_config) {
  PairTiming t;
  auto timed = [](auto&& run, std::vector<double>& seconds, std::vector<double>& cpu_seconds) {
    const double cpu_start = process_cpu_seconds();
    seconds.push_back(run());
    cpu_seconds.push_back(process_cpu_seconds() - cpu_start);
  };
  for (std::uint32_t r = 0; r < reps; ++r) {
    if (r % 2 == 0) {
      timed(run_baseline, t.baseline_seconds, t.baseline_cpu_seconds);
      timed(run_config, t.config_seconds, t.config_cpu_seconds);
    } else {
      timed(run_config, t.config_seconds, t.config_cpu_seconds);
      timed(run_baseline, t.baseline_seconds, t.baseline_cpu_seconds);
    }
  }
  t.baseline_median = median(t.baseline_seconds);
  t.config_median = median(t.config_seconds);
  t.relative = median_ratio(t.baseline_seconds, t.config_seconds);
  t.relative_cpu = median_ratio(t.baseline_cpu_seconds, t.config_cpu_seconds);
  return t;
}

// Per pixel: the primary ray's cost plus its diffuse bounce's (diffuse rays follow
// the primary hits in order).
std::vector<float> pixel_cost(const StatsRays& rays, const std::vector<gpu::Hit>& hits,
                              const std::vector<float>& ray_cost) {
  const std::size_t np = rays.primary.size();
  std::vector<float> cost(ray_cost.begin(), ray_cost.begin() + std::ptrdiff_t(np));
  std::size_t k = np;
  for (std::size_t i = 0; i < np; ++i)
    if (hits[i].prim != gpu::SC_NO_HIT) cost[i] += ray_cost[k++];
  return cost;
}

CpuResult cpu_row(const CullData& cull, const TraceOutput& out, const TraceOutput& base) {
  CpuResult r;
  r.config = cull.config;
  r.name = cull.config.ray_mask == RayMaskMode::none ? "baseline" : cull.config.name();
  r.primary = out.primary;
  r.diffuse = out.diffuse;
  for (std::size_t i = 0; i < out.hits.size(); ++i)
    if (out.hits[i].t != base.hits[i].t || out.hits[i].prim != base.hits[i].prim) ++r.mismatches;
  r.mask_seconds = cull.mask_seconds;
  r.codebook_seconds = cull.codebook_seconds;
  r.lut_seconds = cull.lut_seconds;
  r.triangle_seconds = cull.triangle_seconds;
  r.mask_bytes = cull.mask_bytes();
  r.lut_bytes = cull.lut_bytes();
  r.triangle_mask_bytes = cull.triangle_mask_bytes();
  return r;
}

double render_seconds(const RenderResult& r) {
  double device = 0.0;
  for (const StageTime& s : r.stages) device += s.seconds;
  return device > 0.0 ? device : r.seconds;
}

std::uint64_t count_differing_pixels(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) return std::uint64_t(std::max(a.pixels.size(), b.pixels.size()));
  std::uint64_t n = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    if (std::memcmp(&a.pixels[i], &b.pixels[i], sizeof(glm::vec4)) != 0) ++n;
  return n;
}

GpuResult gpu_row(const CullConfig& config, const RenderResult& first) {
  GpuResult g;
  g.config = config;
  g.name = config.ray_mask == RayMaskMode::none ? "baseline" : config.name();
  g.counters = first.counters;
  for (double s : first.trace_seconds) g.trace_seconds += s;
  g.device_bytes = first.device_bytes;
  g.setup_seconds = first.setup_seconds;
  return g;
}

}  // namespace

SceneBench bench_scene(const Scene& scene, const std::string& name, const BenchSettings& settings,
                       gpu::VulkanContext* ctx) {
  const auto scene_start = std::chrono::steady_clock::now();
  auto log = [&](const std::string& line) {
    if (settings.log) settings.log(name + ": " + line);
  };
  const std::uint32_t threads = settings.threads;
  SceneBench b;
  b.peak_rss_per_scene = reset_peak_rss();
  b.name = name;
  b.source = scene.source;
  b.triangles = scene.triangle_count();
  b.width = settings.width;
  b.height = settings.height;

  BvhBuildOptions bo = settings.bvh;
  bo.threads = threads;
  const WideBvh bvh = build_wide_bvh(scene, bo);
  b.bvh = bvh.stats;
  const StatsRays rays = make_stats_rays(scene, bvh, settings.width, settings.height, settings.seed, threads);
  b.primary_rays = rays.primary.size();
  b.diffuse_rays = rays.diffuse.size();
  log(std::to_string(b.triangles) + " triangles, BVH " + std::to_string(bvh.stats.build_seconds) + " s, " +
      std::to_string(b.primary_rays) + " primary + " + std::to_string(b.diffuse_rays) + " diffuse rays");

  // CPU: the baseline, then each R and storage with the LUT and with the DDA.
  CullConfig none;
  none.ray_mask = RayMaskMode::none;
  const CullData no_cull = build_cull_data(bvh, none, threads);
  const TraceOutput base = trace_stats_rays(bvh, no_cull, rays, true, threads);
  b.cpu_baseline = cpu_row(no_cull, base, base);
  b.cost_off = pixel_cost(rays, base.hits, base.ray_cost);
  std::vector<gpu::Hit> scratch_base, scratch;
  auto run_baseline = [&] { return time_stats_rays(bvh, no_cull, rays, scratch_base, threads); };
  std::vector<CullData> gpu_culls;  // every storage (raw, both codebooks, +tri) with the LUT, for the GPU part
  for (int res : settings.resolutions) {
    const std::vector<CullConfig> configs = bench_cpu_configs(res, settings);
    for (std::size_t i = 0; i + 1 < configs.size(); i += 2) {
      // The LUT row's masks; a "+tri" row adds triangle masks to its twin's, built above.
      const CullData* twin = triangle_twin(configs[i], gpu_culls);
      CullData cull = twin ? add_triangle_masks(*twin, bvh, threads) : build_cull_data(bvh, configs[i], threads);
      std::string storage = short_label(configs[i]);  // "R4 raw lut", "R4 cb-opt lut +tri"
      storage.erase(storage.find(" lut"), 4);
      log(storage + ": masks " + std::to_string(cull.mask_seconds + cull.codebook_seconds) + " s" +
          (twin ? " (its twin's, kept)" : "") +
          (cull.config.triangle_masks ? ", triangle masks " + std::to_string(cull.triangle_seconds) + " s" : ""));
      for (RayMaskMode ray : {RayMaskMode::lut, RayMaskMode::dda}) {
        // The DDA row shares the LUT row's masks and codebook (the build does not
        // depend on the ray mask); only the traversal's ray mask changes.
        cull.config.ray_mask = ray;
        const bool heat = ray == RayMaskMode::lut && res == settings.resolutions.front() &&
                          short_label(cull.config) == "R" + std::to_string(res) + " cb-opt lut";
        const TraceOutput out = trace_stats_rays(bvh, cull, rays, heat, threads);
        CpuResult row = cpu_row(cull, out, base);
        if (ray == RayMaskMode::dda) row.lut_seconds = 0.0;
        if (heat) {
          b.cost_on = pixel_cost(rays, out.hits, out.ray_cost);
          b.cost_on_config = short_label(cull.config);
        }
        row.time = time_pairs(settings.reps, run_baseline,
                              [&] { return time_stats_rays(bvh, cull, rays, scratch, threads); });
        b.cpu_baseline.time.baseline_seconds.insert(b.cpu_baseline.time.baseline_seconds.end(),
                                                    row.time.baseline_seconds.begin(), row.time.baseline_seconds.end());
        b.cpu.push_back(row);
      }
      cull.config.ray_mask = RayMaskMode::lut;
      // The GPU reads codes and tables only (170 MiB of masks each on the 7 M-triangle hair).
      cull.release_encoded_masks();
      gpu_culls.push_back(std::move(cull));
    }
  }
  if (std::find(settings.resolutions.begin(), settings.resolutions.end(), 4) != settings.resolutions.end()) {
    CullConfig approx;  // LUT, optimized codebook
    approx.res = 4;
    approx.build = MaskBuild::approx;
    approx.approx_depth = 1;
    const CullData cull = build_cull_data(bvh, approx, threads);
    b.approx_mask_seconds = cull.mask_seconds + cull.codebook_seconds;
    log("R4 approx1 cb-opt: masks " + std::to_string(b.approx_mask_seconds) + " s");
  }
  b.cpu_baseline.time.baseline_median = median(b.cpu_baseline.time.baseline_seconds);
  std::uint64_t mismatches = 0;
  for (const CpuResult& row : b.cpu) mismatches += row.mismatches;
  log("CPU: " + std::to_string(b.cpu.size()) + " configurations, " + std::to_string(mismatches) +
      " hit mismatches");

  // Embree on the same rays, timed in pairs with our baseline.
  if (!settings.embree) {
    b.embree.note = "not asked (--no-embree)";
  } else if (!embree_available()) {
    b.embree.note = "not built with Embree (libembree-dev)";
  } else {
    const EmbreeScene peer(scene, threads);
    b.embree.build_seconds = peer.build_seconds();
    std::vector<gpu::Ray> all(rays.primary);
    all.insert(all.end(), rays.diffuse.begin(), rays.diffuse.end());
    std::vector<gpu::Hit> theirs(all.size());
    peer.trace(all, theirs, threads);
    b.embree.agreement = compare_hits(scene, all, base.hits, theirs);
    const PairTiming t = time_pairs(
        settings.reps, run_baseline, [&] {
          const auto start = std::chrono::steady_clock::now();
          peer.trace(all, theirs, threads);
          return seconds_since(start);
        });
    b.embree.ran = true;
    b.embree.seconds = t.config_seconds;
    b.embree.ours_seconds = t.baseline_seconds;
    b.embree.median_seconds = t.config_median;
    b.embree.ours_median_seconds = t.baseline_median;
    const HitAgreement& a = b.embree.agreement;
    log("Embree: " + std::to_string(a.agree) + " of " + std::to_string(a.rays) + " hits agree, " +
        std::to_string(a.distance_ties) + " distance ties, " + std::to_string(a.edge_ties) + " edge ties, " +
        std::to_string(a.other) + " other");
  }

  // GPU renders: the baseline, then each R with both codebooks, timed in pairs.
  if (!ctx) {
    b.gpu_note = "not asked (--no-gpu)";
  } else {
    b.gpu_ran = true;
    b.device = ctx->device_info().name;
    b.device_is_cpu = ctx->device_info().type == VK_PHYSICAL_DEVICE_TYPE_CPU;
    b.spp = settings.spp;
    b.max_depth = settings.max_depth;
    RenderSettings rs;
    rs.width = settings.width;
    rs.height = settings.height;
    rs.spp = settings.spp;
    rs.max_depth = settings.max_depth;
    rs.seed = settings.seed;
    GpuRenderer base_renderer(*ctx, scene, bvh, nullptr);
    const RenderResult base_render = base_renderer.render(rs);
    b.gpu_baseline = gpu_row(none, base_render);
    for (const CullData& cull : gpu_culls) {
      GpuRenderer renderer(*ctx, scene, bvh, &cull);
      const RenderResult first = renderer.render(rs);
      GpuResult row = gpu_row(cull.config, first);
      row.differing_pixels = count_differing_pixels(first.image, base_render.image);
      auto run_config = [&] {
        const RenderResult r = renderer.render(rs);
        row.differing_pixels = std::max(row.differing_pixels, count_differing_pixels(r.image, base_render.image));
        return render_seconds(r);
      };
      auto run_base = [&] { return render_seconds(base_renderer.render(rs)); };
      row.time = time_pairs(settings.reps, run_base, run_config);
      row.image_identical = row.differing_pixels == 0;
      PairTiming& base_time = b.gpu_baseline.time;
      base_time.baseline_seconds.insert(base_time.baseline_seconds.end(), row.time.baseline_seconds.begin(),
                                        row.time.baseline_seconds.end());
      base_time.baseline_cpu_seconds.insert(base_time.baseline_cpu_seconds.end(),
                                            row.time.baseline_cpu_seconds.begin(), row.time.baseline_cpu_seconds.end());
      log("GPU " + short_label(cull.config) + ": relative time " + std::to_string(row.time.relative) +
          ", by CPU time " + std::to_string(row.time.relative_cpu));
      b.gpu.push_back(row);
    }
    b.gpu_baseline.time.baseline_median = median(b.gpu_baseline.time.baseline_seconds);
  }

  b.peak_rss_bytes = peak_rss_bytes();
  b.seconds = seconds_since(scene_start);
  return b;
}

}  // namespace subcull
