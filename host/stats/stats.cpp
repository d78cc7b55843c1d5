#include "stats/stats.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <sstream>

#include "common/error.h"
#include "common/host_memory.h"
#include "common/parallel.h"
#include "common/text.h"
#include "io/stats_json.h"
#include "path_shading.h"
#include "render/camera_rays.h"
#include "render/sampling.h"

namespace subcull {

StatsRays make_stats_rays(const Scene& scene, const WideBvh& bvh, std::uint32_t width,
                          std::uint32_t height, std::uint32_t seed, std::uint32_t threads) {
  // Per pixel: a primary and a diffuse ray, the primary hit here, and both rays' hits in
  // run_stats()'s two hit arrays (baseline and configuration).
  const std::uint64_t pixels = std::uint64_t(width) * height;
  check_host_memory(scene.source,
                    "tracing the stats rays of a " + std::to_string(width) + "x" + std::to_string(height) + " image",
                    pixels * (2 * sizeof(gpu::Ray) + 5 * sizeof(gpu::Hit)));
  StatsRays rays;
  const CameraFrame frame(scene_camera(scene, float(width) / float(height)), width, height);
  rays.primary.resize(std::size_t(width) * height);
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x)
      rays.primary[std::size_t(y) * width + x] = frame.ray(float(x) + 0.5f, float(y) + 0.5f, width, height);

  std::vector<gpu::Hit> hits(rays.primary.size());
  TraceCounters unused;
  closest_hits(bvh, rays.primary, hits, unused, threads);
  for (std::size_t i = 0; i < hits.size(); ++i) {
    if (hits[i].prim == gpu::SC_NO_HIT) continue;
    const glm::uvec3 tri = scene.triangles[hits[i].prim];
    const glm::vec3 p0 = scene.positions[tri.x], p1 = scene.positions[tri.y], p2 = scene.positions[tri.z];
    glm::vec3 n = gpu::shading::triangle_normal(p0, p1, p2);
    if (glm::dot(n, rays.primary[i].dir) > 0.0f) n = -n;
    const glm::vec3 p = (1.0f - hits[i].u - hits[i].v) * p0 + hits[i].u * p1 + hits[i].v * p2;
    Rng rng(seed, std::uint32_t(i), 0);
    const float u1 = rng.next(), u2 = rng.next();
    const glm::vec3 origin = gpu::shading::offset_origin(p, n, gpu::shading::coordinate_scale(p0, p1, p2));
    rays.diffuse.push_back({origin, 0.0f, sample_cosine_hemisphere(n, u1, u2),
                            std::numeric_limits<float>::infinity()});
  }
  return rays;
}

std::vector<gpu::Ray> make_aimed_rays(const Scene& scene, std::size_t count, std::uint32_t seed) {
  std::vector<double> area_sum(scene.triangles.size());  // running sum: the sampling CDF
  double total = 0.0;
  for (std::size_t i = 0; i < scene.triangles.size(); ++i) {
    const glm::uvec3 tri = scene.triangles[i];
    // In double: a float |cross|^2 underflows for triangles of 1e-10 and overflows past 1e9.
    const glm::dvec3 p0 = scene.positions[tri.x], p1 = scene.positions[tri.y], p2 = scene.positions[tri.z];
    total += 0.5 * glm::length(glm::cross(p1 - p0, p2 - p0));
    area_sum[i] = total;
  }
  std::vector<gpu::Ray> rays;
  if (count == 0 || !(total > 0.0)) return rays;
  check_host_memory(scene.source, "tracing " + std::to_string(count) + " aimed rays",
                    count * (sizeof(gpu::Ray) + 2 * sizeof(gpu::Hit)));
  const Aabb bounds = scene.bounds();
  const glm::vec3 centre = bounds.center();
  const float radius = glm::length(bounds.extent());  // twice the bounding sphere's
  rays.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    Rng rng(seed, std::uint32_t(i), 1);  // sample 1: the diffuse bounces use sample 0
    const float z = 1.0f - 2.0f * rng.next(), phi = 6.2831853f * rng.next();
    const float s = std::sqrt(std::max(0.0f, 1.0f - z * z));
    const glm::vec3 origin = centre + radius * glm::vec3(s * std::cos(phi), s * std::sin(phi), z);
    const double pick = double(rng.next()) * total;
    const std::size_t t = std::min<std::size_t>(
        std::size_t(std::upper_bound(area_sum.begin(), area_sum.end(), pick) - area_sum.begin()),
        area_sum.size() - 1);
    const glm::uvec3 tri = scene.triangles[t];
    // Uniform on the triangle: fold the unit square's far half back.
    float a = rng.next(), b = rng.next();
    if (a + b > 1.0f) a = 1.0f - a, b = 1.0f - b;
    const glm::vec3 target = scene.positions[tri.x] + a * (scene.positions[tri.y] - scene.positions[tri.x]) +
                             b * (scene.positions[tri.z] - scene.positions[tri.x]);
    rays.push_back({origin, 0.0f, glm::normalize(target - origin), std::numeric_limits<float>::infinity()});
  }
  return rays;
}

std::vector<CullConfig> default_configs(int res) {
  std::vector<CullConfig> configs;
  auto add = [&](RayMaskMode ray, MaskBuild build, bool compressed, CodebookKind book) {
    CullConfig c;
    c.res = res;
    c.ray_mask = ray;
    c.build = build;
    c.compressed = compressed;
    c.codebook = book;
    configs.push_back(c);
  };
  add(RayMaskMode::dda, MaskBuild::exact, false, CodebookKind::optimized);
  add(RayMaskMode::lut, MaskBuild::exact, false, CodebookKind::optimized);
  for (int depth = 1; depth <= 3; ++depth) {
    add(RayMaskMode::lut, MaskBuild::approx, false, CodebookKind::optimized);
    configs.back().approx_depth = depth;
  }
  add(RayMaskMode::lut, MaskBuild::exact, true, CodebookKind::frequency);
  add(RayMaskMode::lut, MaskBuild::exact, true, CodebookKind::optimized);
  add(RayMaskMode::lut, MaskBuild::approx, true, CodebookKind::optimized);
  return configs;
}


std::vector<CullConfig> selected_configs(int res, int face_res, const std::string& ray_masks,
                                         const std::string& object_masks,
                                         const std::string& storage) {
  std::vector<CullConfig> configs;
  for (const std::string& ray : split_list(ray_masks)) {
    if (ray != "lut" && ray != "dda") throw InputError("unknown ray mask '" + ray + "' (lut, dda)");
    for (const std::string& object : split_list(object_masks)) {
      CullConfig base;
      base.res = res;
      base.face_res = face_res;
      base.ray_mask = ray == "lut" ? RayMaskMode::lut : RayMaskMode::dda;
      if (!parse_mask_build(object, base.build, base.approx_depth))
        throw InputError("unknown object mask '" + object + "' (exact, approx1..approx9)");
      for (const std::string& store : split_list(storage)) {
        CullConfig c = base;
        if (store == "raw") c.compressed = false;
        else if (store == "cb-freq") c.codebook = CodebookKind::frequency;
        else if (store == "cb-opt") c.codebook = CodebookKind::optimized;
        else throw InputError("unknown mask storage '" + store + "' (raw, cb-freq, cb-opt)");
        configs.push_back(c);
      }
    }
  }
  return configs;
}

std::vector<bool> parse_triangle_masks(const std::string& list) {
  std::vector<bool> out;
  for (const std::string& word : split_list(list)) {
    if (word != "off" && word != "on") throw InputError("unknown triangle-mask choice '" + word + "' (off, on)");
    out.push_back(word == "on");
  }
  if (out.empty()) throw InputError("--triangle-masks needs off, on or both");
  return out;
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// ConfigStats::voxels_set: the set voxels of every child record's mask as the traversal
// sees it, over all voxels; 0 without culling.
double voxels_set(const WideBvh& bvh, const CullData& cull) {
  if (cull.config.ray_mask == RayMaskMode::none || bvh.children.empty()) return 0.0;
  std::uint64_t set = 0;
  for (std::uint32_t i = 0; i < bvh.children.size(); ++i)
    set += std::uint64_t(cull.child_mask(i, bvh.children[i]).count());
  const double voxels = double(cull.config.res * cull.config.res * cull.config.res);
  return double(set) / (double(bvh.children.size()) * voxels);
}

// Traces both ray sets with one configuration; hits in ray order.
ConfigStats trace_config(const WideBvh& bvh, const StatsRays& rays, const CullData& cull,
                         std::vector<gpu::Hit>& hits, std::uint32_t threads) {
  ConfigStats st;
  st.config = cull.config;
  const std::size_t np = rays.primary.size();
  const std::size_t nd = rays.diffuse.size();
  hits.resize(np + nd + rays.aimed.size());
  const std::uint32_t nthreads = resolve_threads(threads);
  // The culler's decisions, counted by the level of the child (a leaf or not), and the
  // triangles its masks skip.
  struct CountingFilter {
    const WideBvh& bvh;
    const RayCuller& culler;
    CullingByLevel& level;
    bool operator()(std::uint32_t record, float t_entry, float t_exit) const {
      const bool keep = culler(record, t_entry, t_exit);
      if (gpu::is_leaf(bvh.children[record].ref)) ++level.leaf_turns, level.leaf_culled += !keep;
      else ++level.inner_turns, level.inner_culled += !keep;
      return keep;
    }
    bool keep_triangle(std::uint32_t record, std::uint32_t triangle) const {
      const bool keep = culler.keep_triangle(record, triangle);
      level.triangles_culled += !keep;
      return keep;
    }
  };
  // Each set on its own, timed: primary rays are coherent, diffuse ones are not.
  auto trace_set = [&](const std::vector<gpu::Ray>& set, gpu::Hit* out, TraceCounters& total) {
    std::vector<TraceCounters> per_thread(nthreads);
    std::vector<CullingByLevel> levels(nthreads);
    const auto start = std::chrono::steady_clock::now();
    parallel_for(set.size(), 1024, threads, [&](std::size_t b, std::size_t e, std::uint32_t t) {
      CullingByLevel& level = levels[t];
      for (std::size_t i = b; i < e; ++i) {
        const RayCuller culler(bvh, cull, set[i]);
        out[i] = closest_hit_filtered(bvh, set[i], per_thread[t], CountingFilter{bvh, culler, level});
      }
    });
    const double seconds = seconds_since(start);
    for (const TraceCounters& c : per_thread) total += c;
    for (const CullingByLevel& l : levels) st.levels += l;
    return seconds;
  };
  st.primary_seconds = trace_set(rays.primary, hits.data(), st.primary);
  st.diffuse_seconds = trace_set(rays.diffuse, hits.data() + np, st.diffuse);
  st.aimed_seconds = trace_set(rays.aimed, hits.data() + np + nd, st.aimed);
  st.mask_seconds = cull.mask_seconds;
  st.codebook_seconds = cull.codebook_seconds;
  st.lut_seconds = cull.lut_seconds;
  st.triangle_seconds = cull.triangle_seconds;
  st.build_seconds = cull.mask_seconds + cull.codebook_seconds + cull.lut_seconds + cull.triangle_seconds;
  st.mask_bytes = cull.mask_bytes();
  st.triangle_mask_bytes = cull.triangle_mask_bytes();
  st.lut_bytes = cull.lut_bytes();
  st.children = bvh.children.size();
  st.voxels_set = voxels_set(bvh, cull);
  return st;
}

}  // namespace

StatsReport run_stats(const Scene& scene, const WideBvh& bvh, const StatsRays& rays,
                      const std::vector<CullConfig>& configs, std::uint32_t threads) {
  StatsReport report;
  report.scene = scene.source;
  report.triangles = scene.triangle_count();
  report.bvh = bvh.stats;
  report.primary_rays = rays.primary.size();
  report.diffuse_rays = rays.diffuse.size();
  report.aimed_rays = rays.aimed.size();

  CullConfig none;
  none.ray_mask = RayMaskMode::none;
  std::vector<gpu::Hit> base_hits, hits;
  report.baseline = trace_config(bvh, rays, build_cull_data(bvh, none, threads), base_hits, threads);
  for (const CullConfig& config : configs) {
    const CullData cull = build_cull_data(bvh, config, threads);
    ConfigStats st = trace_config(bvh, rays, cull, hits, threads);
    for (std::size_t i = 0; i < hits.size(); ++i)
      if (hits[i].t != base_hits[i].t || hits[i].prim != base_hits[i].prim) ++st.mismatches;
    report.configs.push_back(st);
  }
  return report;
}

nlohmann::json to_json(const StatsReport& r) {
  auto config_json = [](const ConfigStats& c) {
    return nlohmann::json{{"name", c.config.name()},
                          {"res", c.config.res},
                          {"ray_mask", c.config.ray_mask == RayMaskMode::none  ? "none"
                                       : c.config.ray_mask == RayMaskMode::lut ? "lut"
                                                                               : "dda"},
                          {"object_mask", c.config.build == MaskBuild::exact ? "exact" : "approx"},
                          {"approx_depth", c.config.approx_depth},
                          {"compressed", c.config.compressed},
                          {"codebook", c.config.codebook == CodebookKind::frequency ? "frequency" : "optimized"},
                          // What the masks and the table were built with, to reproduce them.
                          {"face_res", c.config.face_res ? c.config.face_res : c.config.res},
                          {"tolerance", c.config.tolerance},
                          {"mask_grid_pad", double(gpu::SC_MASK_GRID_PAD)},
                          {"primary", to_json(c.primary)},
                          {"diffuse", to_json(c.diffuse)},
                          {"aimed", to_json(c.aimed)},
                          {"total", to_json(c.total())},
                          {"culling_by_level", {{"inner_turns", c.levels.inner_turns},
                                                {"inner_culled", c.levels.inner_culled},
                                                {"leaf_turns", c.levels.leaf_turns},
                                                {"leaf_culled", c.levels.leaf_culled},
                                                {"triangles_culled", c.levels.triangles_culled}}},
                          {"primary_seconds", c.primary_seconds},
                          {"diffuse_seconds", c.diffuse_seconds},
                          {"aimed_seconds", c.aimed_seconds},
                          {"mask_seconds", c.mask_seconds},
                          {"codebook_seconds", c.codebook_seconds},
                          {"lut_seconds", c.lut_seconds},
                          {"mask_bytes", c.mask_bytes},
                          {"triangle_masks", c.config.triangle_masks},
                          {"triangle_seconds", c.triangle_seconds},
                          {"triangle_mask_bytes", c.triangle_mask_bytes},
                          {"lut_bytes", c.lut_bytes},
                          {"voxels_set", c.voxels_set},
                          {"hit_mismatches", c.mismatches}};
  };
  nlohmann::json j{{"scene", r.scene},
                   {"triangles", r.triangles},
                   {"bvh", to_json(r.bvh)},
                   {"primary_rays", r.primary_rays},
                   {"diffuse_rays", r.diffuse_rays},
                   {"aimed_rays", r.aimed_rays},
                   {"baseline", config_json(r.baseline)}};
  j["configurations"] = nlohmann::json::array();
  for (const ConfigStats& c : r.configs) j["configurations"].push_back(config_json(c));
  return j;
}

std::string format_table(const StatsReport& r) {
  std::ostringstream out;
  const TraceCounters base = r.baseline.total();
  const double rays = double(std::max<std::uint64_t>(1, base.rays));
  char line[512];
  std::string aimed;
  if (r.aimed_rays) {
    std::snprintf(line, sizeof line, " + %zu aimed", r.aimed_rays);
    aimed = line;
  }
  std::snprintf(line, sizeof line,
                "%s: %zu triangles, %zu primary + %zu diffuse%s rays; baseline %.1f box + %.1f "
                "triangle tests per ray; CPU baseline %.2f M primary, %.2f M diffuse rays/s; BVH "
                "build %.3f s\n\n",
                r.scene.c_str(), r.triangles, r.primary_rays, r.diffuse_rays, aimed.c_str(),
                double(base.box_tests) / rays, double(base.tri_tests) / rays,
                double(r.primary_rays) / r.baseline.primary_seconds * 1e-6,
                double(r.diffuse_rays) / r.baseline.diffuse_seconds * 1e-6, r.bvh.build_seconds);
  out << line;
  out << "| configuration | relative intersections | relative box tests | relative triangle tests | "
         "children culled / box hits | inner / leaf children culled at their turn | voxels set | "
         "mask build / BVH build | mask bytes per child | LUT KiB | hit mismatches |\n";
  out << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto share = [](std::uint64_t part, std::uint64_t whole) {
    return 100.0 * double(part) / double(std::max<std::uint64_t>(1, whole));
  };
  for (const ConfigStats& c : r.configs) {
    const TraceCounters t = c.total();
    std::snprintf(line, sizeof line,
                  "| %s | %.1f%% | %.1f%% | %.1f%% | %.1f%% | %.1f%% / %.1f%% | %.1f%% | %.0f%% | %.2f | %.0f | %llu |\n",
                  c.config.name().c_str(), 100.0 * double(t.intersections()) / double(base.intersections()),
                  100.0 * double(t.box_tests) / double(base.box_tests),
                  100.0 * double(t.tri_tests) / double(base.tri_tests), share(t.children_culled, t.box_hits),
                  share(c.levels.inner_culled, c.levels.inner_turns), share(c.levels.leaf_culled, c.levels.leaf_turns),
                  100.0 * c.voxels_set, 100.0 * (c.mask_seconds + c.codebook_seconds + c.triangle_seconds) / r.bvh.build_seconds,
                  double(c.mask_bytes) / double(std::max<std::size_t>(1, c.children)),
                  double(c.lut_bytes) / 1024.0, (unsigned long long)c.mismatches);
    out << line;
  }
  // The extension's own figures: the table's bytes are the children's.
  bool first = true;
  for (const ConfigStats& c : r.configs) {
    if (!c.config.triangle_masks) continue;
    if (first) out << "\n+tri (triangle masks, an extension of the paper): triangle tests skipped, and what the masks add\n";
    first = false;
    std::snprintf(line, sizeof line, "- %s: %llu triangle tests skipped, %.2f bytes per triangle\n",
                  c.config.name().c_str(), (unsigned long long)c.levels.triangles_culled,
                  double(c.triangle_mask_bytes) / double(std::max<std::size_t>(1, r.triangles)));
    out << line;
  }
  return out.str();
}

}  // namespace subcull
