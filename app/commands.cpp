#include "commands.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <memory>
#include <cstdio>
#include <iostream>
#include <unistd.h>

#include "bvh/bvh.h"
#include "cli.h"
#include "common/error.h"
#include "common/parallel.h"
#include "cull/culling.h"
#include "cull/object_masks.h"
#include "gpu/gpu_tracer.h"
#include "gpu/vulkan_context.h"
#include "io/image_io.h"
#include "io/ray_files.h"
#include "io/stats_json.h"
#include "io/write_file.h"
#include "render_options.h"
#include "render/camera_rays.h"
#include "render/cpu_render.h"
#include "render/gpu_render.h"
#include "wavefront_layout.h"
#include "scene/scene.h"
#include "stats/stats.h"
#include "trace/cpu_tracer.h"

namespace subcull::app {

namespace {

Scene load(const std::string& path) { return load_scene(path); }

// Runs the GPU work on a scene; its errors (too large for the device, a traversal the
// driver cut short, a lost device) say which scene, as every scene error does.
template <class Work>
void on_device(const Scene& scene, Work&& work) {
  try {
    work();
  } catch (const InputError& e) {
    throw InputError(scene.source + ": " + e.what());
  } catch (const RuntimeError& e) {
    throw RuntimeError(scene.source + ": " + e.what());
  }
}

// closest_hits() with a culling filter, over all threads.
void parallel_trace(const WideBvh& bvh, const CullData& cull, std::span<const gpu::Ray> rays,
                    std::span<gpu::Hit> hits, TraceCounters& counters, std::uint32_t threads) {
  std::vector<TraceCounters> per_thread(resolve_threads(threads));
  parallel_for(rays.size(), 1024, threads, [&](std::size_t b, std::size_t e, std::uint32_t t) {
    for (std::size_t i = b; i < e; ++i)
      hits[i] = closest_hit_filtered(bvh, rays[i], per_thread[t], RayCuller(bvh, cull, rays[i]));
  });
  for (const TraceCounters& c : per_thread) counters += c;
}

}  // namespace

int run_info(const std::vector<std::string>& argv) {
  const auto specs = with_common({});
  Args args(argv, specs);
  if (print_help(args, "usage: subcull info [SCENE] [options]", specs)) return 0;
  const Scene scene = load(scene_argument(args, false));
  const WideBvh bvh = build_wide_bvh(scene, bvh_options(args));
  const Aabb b = scene.bounds();
  const BvhStats& s = bvh.stats;
  std::printf("scene        %s\n", scene.source.c_str());
  std::printf("triangles    %zu\n", scene.triangle_count());
  std::printf("materials    %zu\n", scene.materials.size());
  std::printf("bounds       (%g, %g, %g) .. (%g, %g, %g)\n", b.lo.x, b.lo.y, b.lo.z, b.hi.x,
              b.hi.y, b.hi.z);
  std::printf("camera       %s\n", scene.camera ? "from the file" : "fitted to the bounds");
  std::printf("bvh width    %u, at most %u triangles per leaf\n", bvh.width,
              bvh_options(args).max_leaf_size);
  std::printf("inner nodes  %llu\n", (unsigned long long)s.inner_nodes);
  std::printf("leaves       %llu\n", (unsigned long long)s.leaves);
  std::printf("depth        %u\n", s.depth);
  std::printf("SAH cost     %.3f\n", s.sah_cost);
  std::printf("build time   %.3f s (%.2f M triangles/s)\n", s.build_seconds,
              double(scene.triangle_count()) / s.build_seconds * 1e-6);
  std::printf("memory       %.2f MiB (%.1f bytes per triangle)\n", double(s.bytes) / (1 << 20),
              double(s.bytes) / double(scene.triangle_count()));
  std::size_t thin = 0, thin_leaves = 0;
  for (const gpu::BvhChild& c : bvh.children) {
    if (!has_grown_grid(c)) continue;
    ++thin;
    thin_leaves += gpu::is_leaf(c.ref);
  }
  std::printf("thin boxes   %zu of %zu child records (%zu leaves) get a grown mask grid\n", thin,
              bvh.children.size(), thin_leaves);
  // The levels `subcull masks --level` shows.
  std::printf("by level     child boxes (leaves) below the root:");
  const std::vector<std::vector<std::uint32_t>> levels = records_by_level(bvh);
  for (std::size_t l = 0; l < levels.size(); ++l) {
    std::size_t leaves = 0;
    for (std::uint32_t r : levels[l]) leaves += gpu::is_leaf(bvh.children[r].ref);
    std::printf("%s %zu: %zu (%zu)", l ? "," : "", l, levels[l].size(), leaves);
  }
  std::printf("\n");
  return 0;
}

int run_trace(const std::vector<std::string>& argv) {
  const auto specs = with_common({
      {"rays", "FILE", "input rays: 8 float32 each (origin, tmin, direction, tmax)", ""},
      {"hits", "FILE", "output hits: float32 t, uint32 triangle, float32 u, v", ""},
      {"any", "", "any hit (occlusion) instead of closest hit: occluded t = tmax, triangle 0; a miss t = +inf", ""},
      {"gpu", "", "trace on the Vulkan device (same results as the CPU)", ""},
      kDeviceOptionSpec,
      {"validation", "", "enable the Vulkan validation layers", ""},
      {"cull", "MODE", "none|lut: subspace culling (never changes a hit; default none)", ""},
      {"res", "R", "mask resolution for --cull lut: 2..6 (default 4; the paper measures 4 and 6)", ""},
      kCullOptionSpecs[2],  // --codebook
      kCullOptionSpecs[3],  // --masks
      kTriangleMasksOptionSpec,
  });
  Args args(argv, specs);
  if (print_help(args, "usage: subcull trace SCENE --rays IN --hits OUT [options]", specs))
    return 0;
  if (!args.has("rays") || !args.has("hits")) throw UsageError("needs --rays IN and --hits OUT");
  check_output_folders(args, {"hits"});
  const CullConfig config = with_triangle_masks(args, parse_cull_options(args, "none").config);
  const std::uint32_t device = args.get_uint("device", 0, 0, 64);
  const std::vector<gpu::Ray> rays = read_rays(args.get("rays"));
  const Scene scene = load(scene_argument(args, true));
  const BvhBuildOptions bo = bvh_options(args);
  const WideBvh bvh = build_wide_bvh(scene, bo);
  const CullData cull = build_cull_data(bvh, config, bo.threads);
  const bool any = args.has("any");

  std::vector<gpu::Hit> hits(rays.size());
  TraceCounters counters;
  const auto start = std::chrono::steady_clock::now();
  if (args.has("gpu")) {
    gpu::ContextOptions co;
    co.validation = args.has("validation");
    co.device_index = args.has("device") ? int(device) : -1;
    gpu::VulkanContext ctx(co);
    on_device(scene, [&] {
      gpu::GpuTracer tracer(ctx, bvh, &cull);
      tracer.trace(rays, hits, counters, any);
    });
    if (ctx.validation_errors() > 0)
      throw RuntimeError(std::to_string(ctx.validation_errors()) + " Vulkan validation errors");
  } else if (any) {
    for (std::size_t i = 0; i < rays.size(); ++i)
      hits[i].prim = any_hit_filtered(bvh, rays[i], counters, RayCuller(bvh, cull, rays[i])) ? 0u : gpu::SC_NO_HIT;
  } else {
    parallel_trace(bvh, cull, rays, hits, counters, bo.threads);
  }
  // An any-hit record says only "occluded before tmax": t = tmax, or a miss.
  if (any)
    for (std::size_t i = 0; i < rays.size(); ++i)
      hits[i] = hits[i].prim != gpu::SC_NO_HIT ? gpu::Hit{rays[i].tmax, 0u, 0.0f, 0.0f}
                                               : gpu::Hit{std::numeric_limits<float>::infinity(), gpu::SC_NO_HIT, 0, 0};
  if (!any)
    for (gpu::Hit& h : hits)
      if (h.prim != gpu::SC_NO_HIT) h.prim = scene.source_index[h.prim];
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_hits(args.get("hits"), hits);
  std::fprintf(stderr, "traced %zu rays on the %s in %.3f s (%.2f M rays/s), %.1f box + %.1f triangle tests per ray\n",
               rays.size(), args.has("gpu") ? "GPU" : "CPU", seconds, double(rays.size()) / seconds * 1e-6,
               double(counters.box_tests) / double(std::max<std::size_t>(1, rays.size())),
               double(counters.tri_tests) / double(std::max<std::size_t>(1, rays.size())));
  return 0;
}

int run_devices(const std::vector<std::string>& argv) {
  const std::vector<OptionSpec> specs = {{"help", "", "show this help", "h"}};
  Args args(argv, specs);
  if (print_help(args, "usage: subcull devices", specs)) return 0;
  const std::vector<gpu::DeviceInfo> devices = gpu::list_devices();
  for (const gpu::DeviceInfo& d : devices)
    std::printf("%u: %s (%s)%s%s\n", d.index, d.name.c_str(), d.type_name().c_str(),
                d.suitable ? "" : ", not usable: ", d.suitable ? "" : d.why_not.c_str());
  return 0;
}

namespace {

// A progress line on a terminal: "[=====     ]  3/16 spp   2.1 s   0.42 M rays/s".
class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled) {}
  void operator()(const RenderProgress& p) {
    if (!enabled_) return;
    const int width = 30;
    const int bar = std::clamp(int(p.fraction * width + 1e-9), 0, width);
    std::fprintf(stderr, "\r[%.*s%*s] %3d%%  %u/%u spp  %.1f s  %.3f M rays/s ", bar,
                 "==============================", width - bar, "", int(p.fraction * 100.0 + 1e-9), p.samples_done,
                 p.samples_total, p.seconds, p.seconds > 0.0 ? double(p.rays) / p.seconds * 1e-6 : 0.0);
    std::fflush(stderr);
    shown_ = true;
  }
  void finish() {
    if (shown_) std::fputc('\n', stderr);
  }

 private:
  bool enabled_;
  bool shown_ = false;
};

constexpr std::uint32_t kDefaultSpp = 4;

}  // namespace

int run_render(const std::vector<std::string>& argv) {
  const auto specs = with_common({
      {"output", "FILE", "linear float RGBA OpenEXR (default subcull.exr)", "o"},
      {"png", "FILE", "also a tone-mapped sRGB PNG preview", ""},
      {"stats", "FILE", "counters per ray kind, stage timings, rays/s, build times, memory as JSON", ""},
      {"heatmap", "FILE", "per-pixel traversal cost (box + triangle tests of all rays) as PNG", ""},
      {"heatmap-max", "N", "tests per pixel and sample shown brightest (default: the image's maximum; "
                           "give two renders the same N to compare them)", ""},
      {"cost", "FILE", "the heatmap's data: box + triangle tests per pixel and sample as float EXR (R = G = B)", ""},
      {"spp", "N", "samples per pixel (default " + std::to_string(kDefaultSpp) + ")", ""},
      {"size", "WxH", "image size (default 640x360)", ""},
      {"max-depth", "N", "bounces after the camera ray, 0..64 (default 4)", ""},
      {"seed", "S", "random seed (default 1)", ""},
      kCullOptionSpecs[0],
      kCullOptionSpecs[1],
      kCullOptionSpecs[2],
      kCullOptionSpecs[3],
      kTriangleMasksOptionSpec,
      {"camera", "P,T,FOV", "camera \"px,py,pz,tx,ty,tz,fov_degrees\" (default: the scene's)", ""},
      {"cpu", "", "render on the CPU (the reference renderer) instead of the Vulkan device", ""},
      kDeviceOptionSpec,
      {"validation", "", "enable the Vulkan validation layers (errors fail the render)", ""},
      kPathsOptionSpec,
  });
  Args args(argv, specs);
  if (print_help(args, "usage: subcull render [SCENE] [-o out.exr] [options]", specs)) return 0;
  RenderSettings st;
  std::tie(st.width, st.height) = args.get_size("size", 640, 360);
  st.spp = args.get_uint("spp", kDefaultSpp, 1, kMaxSamplesPerPixel);
  st.max_depth = args.get_uint("max-depth", 4, 0, gpu::SC_WF_MAX_DEPTH);
  st.seed = args.get_uint("seed", 1, 0, 0xFFFFFFFFu);
  st.max_paths = args.get_uint("paths", 1u << 20, 1, 1u << 22);
  const BvhBuildOptions bo = bvh_options(args);
  st.threads = bo.threads;
  if (args.has("camera")) st.camera = parse_camera(args.get("camera"));
  const CullOptions cull_options = parse_cull_options(args);
  const std::string& cull_mode = cull_options.mode;
  const std::uint32_t res = cull_options.res;
  const std::string& codebook = cull_options.codebook;
  const std::uint32_t device = args.get_uint("device", 0, 0, 64);
  const bool use_cpu = args.has("cpu");
  if (use_cpu && (args.has("device") || args.has("validation") || args.has("paths")))
    throw UsageError("--device, --validation and --paths are for the GPU renderer, not --cpu");
  const std::string output = args.get("output", "subcull.exr");
  check_output_folders(args, {"output", "png", "stats", "heatmap", "cost"});
  const float heatmap_max = args.get_float("heatmap-max", 0.0f);
  if (args.has("heatmap-max") && !(heatmap_max > 0.0f))
    throw UsageError("--heatmap-max wants a positive number, got '" + args.get("heatmap-max") + "'");
  if (args.has("heatmap-max") && !args.has("heatmap")) throw UsageError("--heatmap-max needs --heatmap FILE");

  const Scene scene = load(scene_argument(args, false));
  const WideBvh bvh = build_wide_bvh(scene, bo);
  const CullConfig config = with_triangle_masks(args, cull_options.config);
  const auto cull_start = std::chrono::steady_clock::now();
  const CullData cull = build_cull_data(bvh, config, bo.threads);
  const double cull_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - cull_start).count();

  ProgressBar bar(isatty(STDERR_FILENO) != 0);
  auto progress = [&](const RenderProgress& p) { bar(p); };
  RenderResult r;
  std::uint32_t validation_errors = 0, validation_warnings = 0;
  if (use_cpu) {
    r = render_cpu(scene, bvh, st, progress, &cull);
  } else {
    gpu::ContextOptions co;
    co.validation = args.has("validation");
    co.device_index = args.has("device") ? int(device) : -1;
    std::unique_ptr<gpu::VulkanContext> ctx;
    try {
      ctx = std::make_unique<gpu::VulkanContext>(co);
    } catch (const RuntimeError& e) {
      if (std::string(e.what()).find("no Vulkan device/driver") == std::string::npos) throw;
      throw RuntimeError(std::string(e.what()) + "; render on the CPU with --cpu");
    }
    on_device(scene, [&] { r = render_gpu(*ctx, scene, bvh, st, progress, &cull); });
    validation_errors = ctx->validation_errors();
    validation_warnings = ctx->validation_warnings();
  }
  bar.finish();
  if (validation_errors > 0)
    throw RuntimeError(std::to_string(validation_errors) + " Vulkan validation errors during the render");

  write_exr(output, r.image);
  if (args.has("png")) write_png(args.get("png"), r.image);
  // The heatmap's scale: given, or the image's own maximum (recorded in the stats).
  const float heatmap_scale =
      heatmap_max > 0.0f || r.cost.empty() ? heatmap_max : *std::max_element(r.cost.begin(), r.cost.end());
  if (args.has("heatmap")) write_png(args.get("heatmap"), heatmap(r.cost, st.width, st.height, heatmap_scale));
  if (args.has("cost")) {
    Image cost(st.width, st.height);
    for (std::size_t i = 0; i < r.cost.size(); ++i) cost.pixels[i] = glm::vec4(glm::vec3(r.cost[i]), 1.0f);
    write_exr(args.get("cost"), cost);
  }
  TraceCounters total;
  for (const TraceCounters& c : r.counters) total += c;
  const char* kinds[gpu::SC_RAY_KIND_COUNT] = {"primary", "secondary", "shadow"};
  if (args.has("stats")) {
    nlohmann::json j;
    j["scene"] = scene.source;
    j["triangles"] = scene.triangle_count();
    j["renderer"] = use_cpu ? "cpu" : "gpu";
    j["device"] = r.device;
    const Camera cam = st.camera ? *st.camera : scene_camera(scene, float(st.width) / float(st.height));
    j["configuration"] = {
        {"width", st.width}, {"height", st.height}, {"spp", st.spp}, {"max_depth", st.max_depth},
        {"seed", st.seed}, {"bvh_width", bvh.width}, {"leaf_size", bo.max_leaf_size}, {"cull", cull_mode},
        {"res", cull_mode == "lut" ? nlohmann::json(res) : nlohmann::json(nullptr)},
        {"codebook", cull_mode == "lut" ? nlohmann::json(codebook) : nlohmann::json(nullptr)},
        {"masks", cull_mode == "lut" ? nlohmann::json(mask_build_name(config.build, config.approx_depth))
                                     : nlohmann::json(nullptr)},
        {"cull_config", cull_mode == "lut" ? nlohmann::json(config.name()) : nlohmann::json("none")},
        {"camera", {{"position", {cam.position.x, cam.position.y, cam.position.z}},
                    {"target", {cam.target.x, cam.target.y, cam.target.z}},
                    {"yfov_degrees", cam.yfov * 180.0f / 3.14159265358979f}}},
        {"paths_in_flight", r.paths_in_flight}, {"batches", r.batches}};
    if (args.has("heatmap"))
      j["heatmap"] = {{"file", args.get("heatmap")},
                      {"max", heatmap_scale},
                      {"max_given", args.has("heatmap-max")},
                      {"unit", "box + triangle tests per pixel and sample, all rays of its paths"}};
    j["bvh"] = to_json(bvh.stats);
    j["masks"] = {{"build_seconds", cull_seconds},     {"mask_seconds", cull.mask_seconds},
                  {"codebook_seconds", cull.codebook_seconds}, {"lut_seconds", cull.lut_seconds},
                  {"mask_bytes", cull.mask_bytes()},    {"lut_bytes", cull.lut_bytes()}};
    nlohmann::json counters = nlohmann::json::object();
    for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) counters[kinds[k]] = to_json(r.counters[k]);
    counters["total"] = to_json(total);
    j["counters"] = counters;
    nlohmann::json timings = {{"render_seconds", r.seconds}, {"setup_seconds", r.setup_seconds},
                              {"rays_per_second_wall", double(total.rays) / r.seconds}};
    if (!use_cpu) {
      nlohmann::json stages = nlohmann::json::object();
      double device_seconds = 0.0;
      for (const StageTime& s : r.stages) {
        stages[s.name] = {{"ms", s.seconds * 1e3}, {"dispatches", s.dispatches}};
        device_seconds += s.seconds;
      }
      timings["stages"] = stages;
      timings["device_seconds"] = device_seconds;
      nlohmann::json rps = nlohmann::json::object();
      for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) rps[kinds[k]] = r.rays_per_second(k);
      timings["rays_per_second"] = rps;
      nlohmann::json queues = nlohmann::json::array();
      for (std::size_t b = 0; b < r.queue_lengths.size(); ++b)
        queues.push_back(nlohmann::json{{"bounce", b},
                                        {"rays", r.queue_lengths[b][gpu::SC_WF_QUEUE_RAY]},
                                        {"misses", r.queue_lengths[b][gpu::SC_WF_QUEUE_MISS]},
                                        {"hits", r.queue_lengths[b][gpu::SC_WF_QUEUE_HIT]},
                                        {"shadow_rays", r.queue_lengths[b][gpu::SC_WF_QUEUE_SHADOW]}});
      j["queues"] = queues;
      j["memory"] = {{"gpu_bytes", r.device_bytes}, {"gpu_mib", double(r.device_bytes) / (1 << 20)}};
      if (args.has("validation"))
        j["validation"] = {{"errors", validation_errors}, {"warnings", validation_warnings}};
    } else {
      timings["rays_per_second"] = {{"total", double(total.rays) / r.seconds}};
    }
    j["timings"] = timings;
    write_json(args.get("stats"), j);
  }
  std::fprintf(stderr, "rendered %s: %ux%u, %u spp, %.2f s, %.3f M rays/s (%s, culling %s)\n", output.c_str(),
               st.width, st.height, st.spp, r.seconds, double(total.rays) / r.seconds * 1e-6,
               use_cpu ? "CPU" : r.device.c_str(), cull_mode == "lut" ? config.name().c_str() : "off");
  return 0;
}

int run_stats(const std::vector<std::string>& argv) {
  const auto specs = with_common({
      {"size", "WxH", "primary rays: one per pixel of this image (default 448x448)", ""},
      {"res", "LIST", "mask resolutions R, comma separated (default 4,6)", ""},
      {"seed", "S", "seed of the diffuse bounce directions and the aimed rays (default 1)", ""},
      {"aimed", "N", "also trace N rays aimed at the surface from around the scene (default 0)", ""},
      {"ray-masks", "LIST", "run these ray masks: lut,dda (with the two lists below; default: a fixed set)", ""},
      {"object-masks", "LIST", "exact,approx1,approx2,... (default exact)", ""},
      {"storage", "LIST", "raw,cb-freq,cb-opt (default raw,cb-opt)", ""},
      {"face-res", "F", "ray-mask table cells per face edge (default R)", ""},
      {"triangle-masks", "LIST", "off,on: each configuration also with a mask per triangle (an extension of the paper; default off)", ""},
      {"json", "FILE", "write scene, configurations, counters, build times and memory", ""},
      {"markdown", "FILE", "write the table as Markdown", ""},
  });
  Args args(argv, specs);
  if (print_help(args, "usage: subcull stats [SCENE] [options]\n\n"
                       "Traces primary rays of the scene camera plus one diffuse bounce (and, with\n"
                       "--aimed, rays aimed at random points of the surface from a sphere around\n"
                       "the scene) on the CPU, without culling and with each culling configuration\n"
                       "over the same BVH, and prints the intersections of each relative to the\n"
                       "baseline.", specs))
    return 0;
  const auto [w, h] = args.get_size("size", 448, 448);
  check_output_folders(args, {"json", "markdown"});
  const std::vector<int> resolutions = parse_resolutions(args.get("res", "4,6"));
  const std::uint32_t seed = args.get_uint("seed", 1, 0, 0xFFFFFFFFu);
  const std::uint32_t aimed = args.get_uint("aimed", 0, 0, 100'000'000u);
  const BvhBuildOptions bo = bvh_options(args);
  const Scene scene = load(scene_argument(args, false));
  const WideBvh bvh = build_wide_bvh(scene, bo);
  StatsRays rays = make_stats_rays(scene, bvh, w, h, seed, bo.threads);
  rays.aimed = make_aimed_rays(scene, aimed, seed);
  const std::vector<bool> triangle_masks = parse_triangle_masks(args.get("triangle-masks", "off"));
  std::vector<CullConfig> configs;
  for (int r : resolutions)
    for (CullConfig c : args.has("ray-masks") || args.has("object-masks") || args.has("storage") || args.has("face-res")
                            ? selected_configs(r, int(args.get_uint("face-res", 0, 0, 4 * kMaxGridRes)),
                                               args.get("ray-masks", "lut"), args.get("object-masks", "exact"),
                                               args.get("storage", "raw,cb-opt"))
                            : default_configs(r))
      for (const bool with_triangles : triangle_masks) {
        c.triangle_masks = with_triangles;
        configs.push_back(c);
      }
  const StatsReport report = run_stats(scene, bvh, rays, configs, bo.threads);
  const std::string table = format_table(report);
  std::fputs(table.c_str(), stdout);
  if (args.has("markdown")) {
    write_file(args.get("markdown"), table);
  }
  if (args.has("json")) write_json(args.get("json"), to_json(report));
  std::uint64_t mismatches = 0;
  for (const ConfigStats& c : report.configs) mismatches += c.mismatches;
  if (mismatches) {
    std::fprintf(stderr, "subcull: error: culling changed %llu hits\n", (unsigned long long)mismatches);
    return 1;
  }
  return 0;
}

}  // namespace subcull::app
