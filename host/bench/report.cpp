#include "bench/report.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "common/error.h"
#include "io/image_io.h"
#include "io/stats_json.h"

namespace subcull {

namespace {

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// Full precision for CSV (a reader recomputes ratios from the raw counters).
std::string exact(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string csv_row(const std::vector<std::string>& fields) {
  std::string line;
  for (std::size_t i = 0; i < fields.size(); ++i) line += (i ? "," : "") + csv_field(fields[i]);
  return line + "\n";
}

std::string md_row(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const std::string& c : cells) line += " " + c + " |";
  return line + "\n";
}

std::string md_rule(std::size_t columns) {
  std::string line = "|";
  for (std::size_t i = 0; i < columns; ++i) line += "---|";
  return line + "\n";
}

double ratio(std::uint64_t a, std::uint64_t b) { return b ? double(a) / double(b) : 0.0; }

const char* ray_mask_name(RayMaskMode m) {
  return m == RayMaskMode::none ? "none" : m == RayMaskMode::lut ? "lut" : "dda";
}

std::string storage_name(const CullConfig& c) {
  if (c.ray_mask == RayMaskMode::none) return "none";
  return !c.compressed ? "raw" : c.codebook == CodebookKind::frequency ? "cb-freq" : "cb-opt";
}

// Column labels in order of first appearance over the scenes.
template <typename Rows>
std::vector<std::string> labels(const BenchRun& run, Rows rows) {
  std::vector<std::string> out;
  for (const SceneBench& s : run.scenes)
    for (const auto& r : rows(s)) {
      const std::string l = short_label(r.config);
      if (std::find(out.begin(), out.end(), l) == out.end()) out.push_back(l);
    }
  return out;
}

template <typename Row>
const Row* find_row(const std::vector<Row>& rows, const std::string& label) {
  for (const Row& r : rows)
    if (short_label(r.config) == label) return &r;
  return nullptr;
}

// "87.7 / 89.5 / 66.9": (box + triangle) / box / triangle tests, % of the baseline.
std::string relative_tests(const TraceCounters& c, const TraceCounters& base) {
  return fixed(100.0 * ratio(c.intersections(), base.intersections()), 1) + " / " +
         fixed(100.0 * ratio(c.box_tests, base.box_tests), 1) + " / " +
         fixed(100.0 * ratio(c.tri_tests, base.tri_tests), 1);
}

std::string per_ray(const TraceCounters& c) {
  const double rays = double(std::max<std::uint64_t>(1, c.rays));
  return fixed(double(c.box_tests) / rays, 1) + " + " + fixed(double(c.tri_tests) / rays, 1);
}

std::string mib(std::uint64_t bytes) { return fixed(double(bytes) / double(1 << 20), 1); }

std::string mrays(double rays, double seconds) { return seconds > 0.0 ? fixed(rays / seconds * 1e-6, 2) : "-"; }

std::size_t stats_rays(const SceneBench& s) { return s.primary_rays + s.diffuse_rays; }

std::string agreement_text(const EmbreeResult& e) {
  const HitAgreement& a = e.agreement;
  return fixed(100.0 * a.agree_share(), 3) + "% (" + std::to_string(a.distance_ties) + " distance ties, " +
         std::to_string(a.edge_ties) + " edge ties, " + std::to_string(a.other) + " other)";
}

}  // namespace

std::string intersections_markdown(const BenchRun& run) {
  std::ostringstream out;
  out << "Relative intersections, CPU: the stats rays (primary rays at the pixel centres of a "
      << run.settings.width << "x" << run.settings.height
      << " image of the scene camera plus one diffuse bounce from each primary hit), each cell "
         "(box + triangle) / box / triangle tests in % of the baseline in the same run; exact "
         "object masks, or approxN = the paper's hierarchical build of depth N; raw = R^3 bits per child, cb-freq / cb-opt = 1 byte per child through "
         "the paper's frequency codebook / the optimized codebook; lut / dda = the ray mask by "
         "table / by the exact voxel walk"
      << (run.settings.triangle_masks ? "; +tri = also a mask per triangle (raw, or 1 byte per triangle "
                                        "through its own optimized codebook), an extension of the paper"
                                      : "")
      << ".\n";
  for (int res : run.settings.resolutions) {
    std::vector<std::string> cols;
    for (const CullConfig& c : bench_cpu_configs(res, run.settings)) cols.push_back(short_label(c));
    out << "\n| scene | triangles | baseline tests/ray (box + triangle) |";
    for (const std::string& c : cols) out << " " << c << " |";
    out << "\n" << md_rule(cols.size() + 3);
    for (const SceneBench& s : run.scenes) {
      std::vector<std::string> cells = {s.name, std::to_string(s.triangles), per_ray(s.cpu_baseline.total())};
      for (const std::string& c : cols) {
        const CpuResult* r = find_row(s.cpu, c);
        cells.push_back(r ? relative_tests(r->total(), s.cpu_baseline.total()) : "-");
      }
      out << md_row(cells);
    }
  }
  const std::vector<std::string> gcols = labels(run, [](const SceneBench& s) { return s.gpu; });
  if (!gcols.empty()) {
    out << "\nRelative intersections, GPU render: every ray of the rendered paths (primary, "
           "secondary and shadow rays; "
        << run.settings.spp << " spp, max depth " << run.settings.max_depth
        << "), % of the baseline render in the same run, LUT ray masks.\n\n";
    out << "| scene | rays | baseline tests/ray (box + triangle) |";
    for (const std::string& c : gcols) out << " " << c << " |";
    out << "\n" << md_rule(gcols.size() + 3);
    for (const SceneBench& s : run.scenes) {
      if (!s.gpu_ran) continue;
      std::vector<std::string> cells = {s.name, std::to_string(s.gpu_baseline.total().rays),
                                        per_ray(s.gpu_baseline.total())};
      for (const std::string& c : gcols) {
        const GpuResult* r = find_row(s.gpu, c);
        cells.push_back(r ? relative_tests(r->total(), s.gpu_baseline.total()) : "-");
      }
      out << md_row(cells);
    }
  }
  return out.str();
}

std::string intersections_csv(const BenchRun& run) {
  std::string out = csv_row({"scene", "device", "configuration", "res", "ray_mask", "storage", "rays", "box_tests",
                             "tri_tests", "intersections", "baseline_rays", "baseline_box_tests",
                             "baseline_tri_tests", "baseline_intersections", "relative_intersections",
                             "relative_box_tests", "relative_tri_tests", "children_culled", "hit_mismatches",
                             "image_identical", "triangle_masks", "masks"});
  auto row = [&](const SceneBench& s, const char* device, const CullConfig& config, const std::string& name,
                 const TraceCounters& c, const TraceCounters& base, const std::string& mismatches,
                 const std::string& identical) {
    out += csv_row({s.name, device, name, config.ray_mask == RayMaskMode::none ? "" : std::to_string(config.res),
                    ray_mask_name(config.ray_mask), storage_name(config), std::to_string(c.rays),
                    std::to_string(c.box_tests), std::to_string(c.tri_tests), std::to_string(c.intersections()),
                    std::to_string(base.rays), std::to_string(base.box_tests), std::to_string(base.tri_tests),
                    std::to_string(base.intersections()), exact(ratio(c.intersections(), base.intersections())),
                    exact(ratio(c.box_tests, base.box_tests)), exact(ratio(c.tri_tests, base.tri_tests)),
                    std::to_string(c.children_culled), mismatches, identical,
                    config.triangle_masks ? "true" : "false",
                    config.ray_mask == RayMaskMode::none ? "" : mask_build_name(config.build, config.approx_depth)});
  };
  for (const SceneBench& s : run.scenes) {
    const TraceCounters base = s.cpu_baseline.total();
    row(s, "cpu", s.cpu_baseline.config, s.cpu_baseline.name, base, base, "0", "");
    for (const CpuResult& r : s.cpu)
      row(s, "cpu", r.config, r.name, r.total(), base, std::to_string(r.mismatches), "");
    if (!s.gpu_ran) continue;
    const TraceCounters gbase = s.gpu_baseline.total();
    row(s, "gpu", s.gpu_baseline.config, s.gpu_baseline.name, gbase, gbase, "", "true");
    for (const GpuResult& g : s.gpu)
      row(s, "gpu", g.config, g.name, g.total(), gbase, "", g.image_identical ? "true" : "false");
  }
  return out;
}

std::string times_markdown(const BenchRun& run) {
  std::ostringstream out;
  const std::vector<std::string> gcols = labels(run, [](const SceneBench& s) { return s.gpu; });
  if (!gcols.empty()) {
    out << "Relative rendering time, GPU: device time of a whole render (" << run.settings.width << "x"
        << run.settings.height << ", " << run.settings.spp << " spp, max depth " << run.settings.max_depth
        << "), culling over the baseline, the median of " << run.settings.reps
        << " back-to-back pairs in the same run; \"images\": every culling render bit-identical to the baseline's.\n\n";
    // Each scene's row by the device's clock and, on a CPU driver, by the process's CPU
    // time: there the clock runs on a machine shared with other work, and the CPU time
    // counts the device's work alone.
    std::string clock_rows, cpu_rows;
    for (const SceneBench& s : run.scenes) {
      if (!s.gpu_ran) continue;
      std::vector<std::string> clock = {s.name, s.device, fixed(s.gpu_baseline.time.baseline_median * 1e3, 1)};
      std::vector<std::string> cpu = {s.name, s.device, fixed(median(s.gpu_baseline.time.baseline_cpu_seconds) * 1e3, 1)};
      bool identical = true;
      for (const std::string& c : gcols) {
        const GpuResult* r = find_row(s.gpu, c);
        clock.push_back(r ? fixed(r->time.relative, 2) : "-");
        cpu.push_back(r ? fixed(r->time.relative_cpu, 2) : "-");
        if (r && !r->image_identical) identical = false;
      }
      clock.push_back(identical ? "identical" : "**DIFFER**");
      clock_rows += md_row(clock);
      if (s.device_is_cpu) cpu_rows += md_row(cpu);
    }
    out << "| scene | device | baseline ms |";
    for (const std::string& c : gcols) out << " " << c << " |";
    out << " images |\n" << md_rule(gcols.size() + 4) << clock_rows << "\n";
    if (!cpu_rows.empty()) {
      out << "The same renders by the process's CPU time (the device is a CPU driver, whose work runs on this "
             "process's threads; CPU time leaves out the time the machine gave to other work), culling over the "
             "baseline, the median of the same pairs.\n\n";
      out << "| scene | device | baseline CPU ms |";
      for (const std::string& c : gcols) out << " " << c << " |";
      out << "\n" << md_rule(gcols.size() + 3) << cpu_rows << "\n";
    }
  }
  std::vector<std::string> cols;
  for (int res : run.settings.resolutions)
    for (const CullConfig& c : bench_cpu_configs(res, run.settings)) cols.push_back(short_label(c));
  out << "Relative trace time, CPU: the stats rays on " << run.settings.threads
      << " threads, culling over the baseline, the median of " << run.settings.reps
      << " back-to-back pairs in the same run.\n\n";
  out << "| scene | baseline ms | baseline M rays/s |";
  for (const std::string& c : cols) out << " " << c << " |";
  out << "\n" << md_rule(cols.size() + 3);
  for (const SceneBench& s : run.scenes) {
    const double base = s.cpu_baseline.time.baseline_median;
    std::vector<std::string> cells = {s.name, fixed(base * 1e3, 1), mrays(double(stats_rays(s)), base)};
    for (const std::string& c : cols) {
      const CpuResult* r = find_row(s.cpu, c);
      cells.push_back(r ? fixed(r->time.relative, 2) : "-");
    }
    out << md_row(cells);
  }
  return out.str();
}

std::string times_csv(const BenchRun& run) {
  std::string out = csv_row({"scene", "device", "configuration", "pairs", "baseline_median_s", "config_median_s",
                             "relative_time", "baseline_s", "config_s", "relative_cpu_time", "baseline_cpu_s",
                             "config_cpu_s"});
  auto join = [](const std::vector<double>& v) {
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? " " : "") + exact(v[i]);
    return s;
  };
  auto row = [&](const SceneBench& s, const char* device, const std::string& name, const PairTiming& t) {
    out += csv_row({s.name, device, name, std::to_string(t.config_seconds.size()), exact(t.baseline_median),
                    exact(t.config_median), exact(t.relative), join(t.baseline_seconds), join(t.config_seconds),
                    exact(t.relative_cpu), join(t.baseline_cpu_seconds), join(t.config_cpu_seconds)});
  };
  for (const SceneBench& s : run.scenes) {
    for (const CpuResult& r : s.cpu) row(s, "cpu", r.name, r.time);
    for (const GpuResult& g : s.gpu) row(s, "gpu", g.name, g.time);
  }
  return out;
}

std::string scenes_markdown(const BenchRun& run) {
  std::ostringstream out;
  out << "Per scene: BVH build; mask build (object masks + codebook) of R4 cb-opt, exact and with the paper's "
         "hierarchical build of depth 1 (approx1), also as shares of the BVH build"
      << (run.settings.triangle_masks ? ", and what the triangle masks add (their masks and codebook)" : "")
      << "; host peak RSS during the "
         "scene's bench; GPU memory of the baseline render and the largest culling one; rays per second of the "
         "baselines (CPU and Embree: the stats rays on "
      << run.settings.threads
      << " threads, medians; GPU: the render's tracing stages); Embree's closest hits against ours "
         "(t within 1e-4 relative; ties as in README, subcull bench).\n\n";
  const bool tri = run.settings.triangle_masks;
  std::vector<std::string> header = {"scene", "triangles", "BVH build s", "R4 cb-opt masks s (of BVH)",
                                     "R4 approx1 cb-opt masks s (of BVH)"};
  if (tri) header.push_back("R4 triangle masks s (of BVH)");
  for (const char* h : {"peak RSS MiB", "GPU MiB (baseline / culling)", "CPU M rays/s", "GPU M rays/s",
                        "Embree M rays/s", "Embree hits agree"})
    header.push_back(h);
  out << md_row(header) << md_rule(header.size());
  for (const SceneBench& s : run.scenes) {
    auto of_bvh = [&](double m) {
      return fixed(m, 3) + " (" + fixed(100.0 * m / std::max(1e-9, s.bvh.build_seconds), 0) + "%)";
    };
    const CpuResult* opt = find_row(s.cpu, "R4 cb-opt lut");
    const CpuResult* opt_tri = find_row(s.cpu, "R4 cb-opt lut +tri");
    std::uint64_t gpu_max = 0;
    for (const GpuResult& g : s.gpu) gpu_max = std::max(gpu_max, g.device_bytes);
    std::vector<std::string> cells = {s.name, std::to_string(s.triangles), fixed(s.bvh.build_seconds, 3),
                                      opt ? of_bvh(opt->mask_seconds + opt->codebook_seconds) : "-",
                                      s.approx_mask_seconds > 0.0 ? of_bvh(s.approx_mask_seconds) : "-"};
    if (tri) cells.push_back(opt_tri ? of_bvh(opt_tri->triangle_seconds) : "-");
    for (std::string cell : {mib(s.peak_rss_bytes) + (s.peak_rss_per_scene ? "" : " (process)"),
                             s.gpu_ran ? mib(s.gpu_baseline.device_bytes) + " / " + mib(gpu_max) : "-",
                             mrays(double(stats_rays(s)), s.cpu_baseline.time.baseline_median),
                             s.gpu_ran ? mrays(double(s.gpu_baseline.total().rays), s.gpu_baseline.trace_seconds) : "-",
                             s.embree.ran ? mrays(double(stats_rays(s)), s.embree.median_seconds) : "-",
                             s.embree.ran ? agreement_text(s.embree) : s.embree.note})
      cells.push_back(cell);
    out << md_row(cells);
  }
  return out.str();
}

std::string scenes_csv(const BenchRun& run) {
  std::string out = csv_row({"scene", "triangles", "bvh_build_s", "r4_cb_opt_mask_build_s",
                             "r4_approx1_cb_opt_mask_build_s", "r4_triangle_mask_build_s", "peak_rss_bytes",
                             "peak_rss_per_scene", "gpu_bytes_baseline", "gpu_bytes_max", "cpu_rays_per_s",
                             "gpu_rays_per_s", "embree_rays_per_s", "embree_rays", "embree_agree",
                             "embree_distance_ties", "embree_edge_ties", "embree_other", "seconds"});
  for (const SceneBench& s : run.scenes) {
    const CpuResult* opt = find_row(s.cpu, "R4 cb-opt lut");
    const CpuResult* opt_tri = find_row(s.cpu, "R4 cb-opt lut +tri");
    std::uint64_t gpu_max = 0;
    for (const GpuResult& g : s.gpu) gpu_max = std::max(gpu_max, g.device_bytes);
    const double cpu_base = s.cpu_baseline.time.baseline_median;
    out += csv_row(
        {s.name, std::to_string(s.triangles), exact(s.bvh.build_seconds),
         opt ? exact(opt->mask_seconds + opt->codebook_seconds) : "",
         s.approx_mask_seconds > 0.0 ? exact(s.approx_mask_seconds) : "",
         opt_tri ? exact(opt_tri->triangle_seconds) : "", std::to_string(s.peak_rss_bytes),
         s.peak_rss_per_scene ? "true" : "false", s.gpu_ran ? std::to_string(s.gpu_baseline.device_bytes) : "",
         s.gpu_ran ? std::to_string(gpu_max) : "", cpu_base > 0 ? exact(double(stats_rays(s)) / cpu_base) : "",
         s.gpu_ran ? exact(s.gpu_baseline.rays_per_second()) : "",
         s.embree.ran ? exact(double(stats_rays(s)) / s.embree.median_seconds) : "",
         s.embree.ran ? std::to_string(s.embree.agreement.rays) : "",
         s.embree.ran ? std::to_string(s.embree.agreement.agree) : "",
         s.embree.ran ? std::to_string(s.embree.agreement.distance_ties) : "",
         s.embree.ran ? std::to_string(s.embree.agreement.edge_ties) : "",
         s.embree.ran ? std::to_string(s.embree.agreement.other) : "", exact(s.seconds)});
  }
  return out;
}

namespace {

nlohmann::json config_json(const CullConfig& c, const std::string& name) {
  return {{"name", name},
          {"label", short_label(c)},
          {"res", c.ray_mask == RayMaskMode::none ? nlohmann::json(nullptr) : nlohmann::json(c.res)},
          {"ray_mask", ray_mask_name(c.ray_mask)},
          {"storage", storage_name(c)},
          {"masks", c.ray_mask == RayMaskMode::none ? nlohmann::json(nullptr)
                                                    : nlohmann::json(mask_build_name(c.build, c.approx_depth))},
          {"triangle_masks", c.triangle_masks}};
}

nlohmann::json timing_json(const PairTiming& t) {
  return {{"baseline_seconds", t.baseline_seconds}, {"config_seconds", t.config_seconds},
          {"baseline_median", t.baseline_median},   {"config_median", t.config_median},
          {"relative", t.relative},
          {"baseline_cpu_seconds", t.baseline_cpu_seconds},
          {"config_cpu_seconds", t.config_cpu_seconds},
          {"relative_cpu", t.relative_cpu}};
}

nlohmann::json cpu_json(const CpuResult& r) {
  nlohmann::json j = config_json(r.config, r.name);
  j["primary"] = to_json(r.primary);
  j["diffuse"] = to_json(r.diffuse);
  j["total"] = to_json(r.total());
  j["hit_mismatches"] = r.mismatches;
  j["mask_seconds"] = r.mask_seconds;
  j["codebook_seconds"] = r.codebook_seconds;
  j["lut_seconds"] = r.lut_seconds;
  j["mask_bytes"] = r.mask_bytes;
  j["lut_bytes"] = r.lut_bytes;
  j["triangle_seconds"] = r.triangle_seconds;
  j["triangle_mask_bytes"] = r.triangle_mask_bytes;
  j["time"] = timing_json(r.time);
  return j;
}

nlohmann::json gpu_json(const GpuResult& g) {
  static const char* kinds[gpu::SC_RAY_KIND_COUNT] = {"primary", "secondary", "shadow"};
  nlohmann::json j = config_json(g.config, g.name);
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) j[kinds[k]] = to_json(g.counters[k]);
  j["total"] = to_json(g.total());
  j["time"] = timing_json(g.time);
  j["trace_seconds"] = g.trace_seconds;
  j["rays_per_second"] = g.rays_per_second();
  j["device_bytes"] = g.device_bytes;
  j["setup_seconds"] = g.setup_seconds;
  j["image_identical"] = g.image_identical;
  j["differing_pixels"] = g.differing_pixels;
  return j;
}

}  // namespace

nlohmann::json to_json(const BenchRun& run) {
  nlohmann::json j;
  j["command"] = run.command;
  j["date"] = run.date;
  j["machine"] = run.machine;
  j["quick"] = run.quick;
  j["settings"] = {{"width", run.settings.width},     {"height", run.settings.height},
                   {"spp", run.settings.spp},         {"max_depth", run.settings.max_depth},
                   {"seed", run.settings.seed},       {"reps", run.settings.reps},
                   {"threads", run.settings.threads}, {"resolutions", run.settings.resolutions},
                   {"embree", run.settings.embree},   {"bvh_width", run.settings.bvh.width},
                   {"leaf_size", run.settings.bvh.max_leaf_size}, {"triangle_masks", run.settings.triangle_masks}};
  j["settings"]["masks"] = nlohmann::json::array();
  for (const BenchSettings::MaskBuildChoice& m : run.settings.mask_builds)
    j["settings"]["masks"].push_back(mask_build_name(m.build, m.approx_depth));
  j["embree_version"] = embree_version();
  j["plots"] = run.plots_note;
  j["skipped"] = nlohmann::json::array();
  for (const auto& [name, why] : run.skipped) j["skipped"].push_back({{"scene", name}, {"reason", why}});
  j["scenes"] = nlohmann::json::array();
  for (const SceneBench& s : run.scenes) {
    nlohmann::json sj{{"name", s.name},
                      {"source", s.source},
                      {"tags", s.tags},
                      {"triangles", s.triangles},
                      {"load_seconds", s.load_seconds},
                      {"bvh", to_json(s.bvh)},
                      {"width", s.width},
                      {"height", s.height},
                      {"primary_rays", s.primary_rays},
                      {"diffuse_rays", s.diffuse_rays},
                      {"approx1_mask_seconds", s.approx_mask_seconds},
                      {"peak_rss_bytes", s.peak_rss_bytes},
                      {"peak_rss_per_scene", s.peak_rss_per_scene},
                      {"seconds", s.seconds},
                      {"heatmap_config", s.cost_on_config}};
    sj["cpu"] = {{"threads", run.settings.threads}, {"baseline", cpu_json(s.cpu_baseline)}};
    sj["cpu"]["configurations"] = nlohmann::json::array();
    for (const CpuResult& r : s.cpu) sj["cpu"]["configurations"].push_back(cpu_json(r));
    if (s.gpu_ran) {
      sj["gpu"] = {{"device", s.device}, {"device_is_cpu", s.device_is_cpu}, {"spp", s.spp}, {"max_depth", s.max_depth},
                   {"baseline", gpu_json(s.gpu_baseline)}};
      sj["gpu"]["configurations"] = nlohmann::json::array();
      for (const GpuResult& g : s.gpu) sj["gpu"]["configurations"].push_back(gpu_json(g));
    } else {
      sj["gpu"] = {{"skipped", s.gpu_note}};
    }
    if (s.embree.ran) {
      const HitAgreement& a = s.embree.agreement;
      sj["embree"] = {{"version", embree_version()},
                      {"build_seconds", s.embree.build_seconds},
                      {"seconds", s.embree.seconds},
                      {"ours_seconds", s.embree.ours_seconds},
                      {"median_seconds", s.embree.median_seconds},
                      {"ours_median_seconds", s.embree.ours_median_seconds},
                      {"rays", a.rays},
                      {"both_miss", a.both_miss},
                      {"both_hit", a.both_hit},
                      {"agree", a.agree},
                      {"distance_ties", a.distance_ties},
                      {"edge_ties", a.edge_ties},
                      {"other", a.other},
                      {"other_examples", a.other_examples},
                      {"max_relative_difference", a.max_relative_difference}};
    } else {
      sj["embree"] = {{"skipped", s.embree.note}};
    }
    j["scenes"].push_back(sj);
  }
  return j;
}

std::string report_markdown(const BenchRun& run) {
  std::ostringstream out;
  out << "Generated by `" << run.command << "` on " << run.date << ".\n\n";
  out << "Machine: " << run.machine;
  for (const SceneBench& s : run.scenes)
    if (s.gpu_ran) {
      out << "; Vulkan device: " << s.device;
      break;
    }
  out << "; Embree " << (embree_available() ? embree_version() : std::string("not built in")) << ".\n\n";
  out << "### Relative intersections\n\n" << intersections_markdown(run) << "\n";
  out << "### Relative time\n\n" << times_markdown(run) << "\n";
  out << "### Build time, memory, rays per second, Embree\n\n" << scenes_markdown(run);
  if (!run.skipped.empty()) {
    out << "\nSkipped:\n";
    for (const auto& [name, why] : run.skipped) out << "- " << name << ": " << why << "\n";
  }
  if (!run.plots_note.empty()) out << "\nPlots and heatmaps: " << run.plots_note << "\n";
  return out.str();
}

std::string replace_generated_section(const std::string& doc, const std::string& content) {
  const std::size_t begin = doc.find(kGeneratedBegin);
  const std::size_t end = doc.find(kGeneratedEnd);
  const std::string body = std::string(kGeneratedBegin) + "\n" + content + (content.empty() || content.back() == '\n' ? "" : "\n") +
                           kGeneratedEnd;
  if (begin == std::string::npos && end == std::string::npos)
    return doc + (doc.empty() || doc.back() == '\n' ? "" : "\n") + "\n" + body + "\n";
  if (begin == std::string::npos || end == std::string::npos || end < begin ||
      doc.find(kGeneratedBegin, begin + 1) != std::string::npos)
    throw InputError(std::string("the generated part must be one ") + kGeneratedBegin + " ... " + kGeneratedEnd +
                     " pair");
  return doc.substr(0, begin) + body + doc.substr(end + std::string(kGeneratedEnd).size());
}

std::vector<std::string> bench_failures(const BenchRun& run) {
  std::vector<std::string> failures;
  for (const SceneBench& s : run.scenes) {
    for (const CpuResult& r : s.cpu)
      if (r.mismatches)
        failures.push_back(s.name + ": " + r.name + " changed " + std::to_string(r.mismatches) +
                           " hits of the stats rays");
    for (const GpuResult& g : s.gpu)
      if (!g.image_identical)
        failures.push_back(s.name + ": the GPU render with " + g.name + " differs from the baseline's in " +
                           std::to_string(g.differing_pixels) + " pixels");
    if (s.embree.ran && s.embree.agreement.other)
      failures.push_back(s.name + ": Embree disagrees with us on " + std::to_string(s.embree.agreement.other) +
                         " rays that are not edge ties");
  }
  return failures;
}

std::string machine_description() {
  std::string cpu = "unknown CPU";
  {
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);)
      if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
        cpu = line.substr(line.find(':') + 2);
        break;
      }
  }
  std::string memory;
  {
    std::ifstream in("/proc/meminfo");
    std::string key;
    std::uint64_t kib = 0;
    if (in >> key >> kib && key == "MemTotal:") memory = fixed(double(kib) / double(1 << 20), 1) + " GiB";
  }
  std::string os;
  {
    std::ifstream in("/etc/os-release");
    for (std::string line; std::getline(in, line);)
      if (line.rfind("PRETTY_NAME=", 0) == 0) {
        os = line.substr(12);
        os.erase(std::remove(os.begin(), os.end(), '"'), os.end());
      }
  }
  std::string d = cpu + ", " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads";
  if (!memory.empty()) d += ", " + memory;
  if (!os.empty()) d += ", " + os;
  return d;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", &tm);
  return buf;
}

std::string file_stem(const std::string& name) {
  std::string s = name;
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) c = '_';
  return s.empty() ? "scene" : s;
}

std::vector<std::filesystem::path> write_heatmaps(const SceneBench& s, const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> written;
  if (s.cost_off.empty() || s.cost_on.size() != s.cost_off.size()) return written;
  std::filesystem::create_directories(dir / "heatmaps");
  const std::string stem = file_stem(s.name);
  // Scaled to the 99th percentile (a few pixels cost many times the rest and would
  // leave everything else dark); off and on share the scale of off.
  auto percentile99 = [](std::vector<float> v) {
    if (v.empty()) return 0.0f;
    const std::size_t k = (v.size() * 99) / 100;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
  };
  std::vector<float> saved(s.cost_off.size());
  for (std::size_t i = 0; i < saved.size(); ++i) saved[i] = std::max(0.0f, s.cost_off[i] - s.cost_on[i]);
  const float top = percentile99(s.cost_off), saved_top = percentile99(saved);
  const std::pair<const char*, const std::vector<float>*> maps[] = {
      {"-cost-off.png", &s.cost_off}, {"-cost-on.png", &s.cost_on}, {"-cost-saved.png", &saved}};
  for (const auto& [suffix, values] : maps) {
    const std::filesystem::path p = dir / "heatmaps" / (stem + suffix);
    // heatmap() maps max_value <= 0 to the image's own maximum.
    write_png(p, heatmap(*values, s.width, s.height, values == &saved ? saved_top : top));
    written.push_back(p);
  }
  return written;
}

}  // namespace subcull
