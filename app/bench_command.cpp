// bench_command.cpp: `subcull bench [MANIFEST]`: every scene of a manifest through the
// baseline and the culling configurations on the CPU, the GPU and Embree; the
// paper's tables, plots, heatmaps, bench.json, and optionally the generated part of
// docs/benchmarks.md (see bench/bench.h and bench/report.h).
#include <charconv>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <sstream>

#include "bench/bench.h"
#include "bench/plots.h"
#include "bench/report.h"
#include "cli.h"
#include "commands.h"
#include "render_options.h"
#include "common/error.h"
#include "common/text.h"
#include "gpu/vulkan_context.h"
#include "io/stats_json.h"
#include "io/write_file.h"
#include "render/render_types.h"
#include "scene/manifest.h"
#include "subcull_layout.h"
#include "wavefront_layout.h"

namespace subcull::app {

namespace {

const std::vector<OptionSpec> kBenchOptions = {
    {"quick", "", "the scenes tagged \"quick\" at 64x64, 1 spp (CI)", ""},
    {"out", "DIR", "output folder (default out/bench, or out/bench-quick with --quick)", ""},
    {"scenes", "LIST", "only these scenes, comma separated (names from the manifest)", ""},
    {"large", "", "include the scenes tagged \"large\" (skipped by default)", ""},
    {"shared", "DIR", "resolve the manifest's shared scenes here instead of its shared_root", ""},
    {"size", "WxH", "stats rays and GPU render size (default 256x256; --quick 64x64)", ""},
    {"spp", "N", "GPU samples per pixel (default 1)", ""},
    {"max-depth", "N", "GPU bounces after the camera ray, 0..64 (default 4)", ""},
    {"seed", "S", "random seed of the diffuse bounces and the renders (default 1)", ""},
    {"reps", "N", "timed pairs (baseline, configuration) per configuration, 1..99 (default 3)", ""},
    {"res", "LIST", "mask resolutions R, comma separated (default 4,6)", ""},
    {"masks", "LIST", "object mask builds, each with every storage: exact,approx1..approx9 (default exact)", ""},
    {"triangle-masks", "", "also run raw and cb-opt with a mask per triangle (an extension of the paper), per R", ""},
    {"no-gpu", "", "skip the GPU renders", ""},
    kDeviceOptionSpec,
    {"validation", "", "enable the Vulkan validation layers (an error fails the bench)", ""},
    {"no-embree", "", "skip the Embree peer", ""},
    {"no-plots", "", "skip the plots (tools/bench_plots.py)", ""},
    {"docs", "FILE", "regenerate FILE's part between <!-- bench:begin --> and <!-- bench:end -->", ""},
    {"bvh-width", "N", "BVH width: 2, 4 or 8 (default 4)", ""},
    {"leaf-size", "N", "at most N triangles per leaf, 1..16 (default 4)", ""},
    {"threads", "N", "CPU and Embree threads (default 2)", ""},
    {"help", "", "show this help", "h"},
};

std::string command_line(const std::vector<std::string>& argv) {
  std::string s = "subcull bench";
  for (const std::string& a : argv)
    s += " " + (a.find_first_of(" \t'\"") == std::string::npos ? a : "'" + a + "'");
  return s;
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot read");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_outputs(const BenchRun& run, const std::filesystem::path& dir) {
  write_file(dir / "intersections.md", intersections_markdown(run));
  write_file(dir / "intersections.csv", intersections_csv(run));
  write_file(dir / "times.md", times_markdown(run));
  write_file(dir / "times.csv", times_csv(run));
  write_file(dir / "scenes.md", scenes_markdown(run));
  write_file(dir / "scenes.csv", scenes_csv(run));
  write_file(dir / "report.md", report_markdown(run));
  write_json(dir / "bench.json", to_json(run));
}

}  // namespace

int run_bench(const std::vector<std::string>& argv) {
  Args args(argv, kBenchOptions);
  if (args.has("help")) {
    std::cout << "usage: subcull bench [MANIFEST] [options]\n\n"
                 "Runs every scene of MANIFEST (default: scenes/manifest.json of the source tree) through the\n"
                 "baseline and the culling configurations (R 4 and 6; raw masks and both codebooks; LUT and DDA\n"
                 "on the CPU, LUT on the GPU), traces the same rays with Embree, and writes the relative\n"
                 "intersections and relative times as Markdown and CSV, plots, heatmaps and bench.json into\n"
                 "the output folder. Scenes whose files are missing are reported and skipped.\n\noptions:\n"
              << format_options(kBenchOptions);
    return 0;
  }
  if (args.positionals().size() > 1) throw UsageError("expected one MANIFEST, got several");
  const bool quick = args.has("quick");
  BenchSettings settings;
  std::tie(settings.width, settings.height) = args.get_size("size", quick ? 64 : 256, quick ? 64 : 256);
  settings.spp = args.get_uint("spp", 1, 1, kMaxSamplesPerPixel);
  settings.max_depth = args.get_uint("max-depth", 4, 0, gpu::SC_WF_MAX_DEPTH);
  settings.seed = args.get_uint("seed", 1, 0, 0xFFFFFFFFu);
  settings.reps = args.get_uint("reps", 3, 1, 99);
  settings.threads = args.get_uint("threads", 2, 0, 1024);
  settings.resolutions = parse_resolutions(args.get("res", "4,6"));
  settings.embree = !args.has("no-embree");
  settings.triangle_masks = args.has("triangle-masks");
  settings.mask_builds.clear();
  for (const std::string& word : split_list(args.get("masks", "exact"))) {
    BenchSettings::MaskBuildChoice m;
    if (!parse_mask_build(word, m.build, m.approx_depth))
      throw UsageError("--masks wants exact or approx1..approx9, separated by commas, got '" + args.get("masks") + "'");
    for (const BenchSettings::MaskBuildChoice& seen : settings.mask_builds)
      if (mask_build_name(seen.build, seen.approx_depth) == mask_build_name(m.build, m.approx_depth))
        throw UsageError("--masks names '" + word + "' twice");
    settings.mask_builds.push_back(m);
  }
  if (settings.mask_builds.empty()) throw UsageError("--masks wants at least one of exact, approx1..approx9");
  settings.bvh.width = args.get_uint("bvh-width", 4, 2, 8);
  if (settings.bvh.width != 2 && settings.bvh.width != 4 && settings.bvh.width != 8)
    throw UsageError("--bvh-width wants 2, 4 or 8");
  settings.bvh.max_leaf_size = args.get_uint("leaf-size", 4, 1, gpu::SC_MAX_LEAF_SIZE);
  settings.log = [](const std::string& line) { std::fprintf(stderr, "bench: %s\n", line.c_str()); };
  const std::uint32_t device = args.get_uint("device", 0, 0, 64);
  if (args.has("no-gpu") && (args.has("device") || args.has("validation")))
    throw UsageError("--device and --validation are for the GPU part, not --no-gpu");
  const std::filesystem::path out_dir = args.get("out", quick ? "out/bench-quick" : "out/bench");
  const std::filesystem::path manifest_path =
      args.positionals().empty() ? default_manifest_path() : std::filesystem::path(args.positionals()[0]);
  // A bad docs file fails before the long run; it is read again at the end (others
  // may edit it meanwhile).
  if (args.has("docs")) replace_generated_section(read_text(args.get("docs")), "");

  const Manifest manifest =
      args.has("shared") ? load_manifest(manifest_path, args.get("shared")) : load_manifest(manifest_path);
  BenchRun run;
  run.command = command_line(argv);
  run.date = utc_now();
  run.machine = machine_description();
  run.quick = quick;
  run.settings = settings;

  // The scenes: --scenes, else the "quick" ones, else all but "large" (unless --large).
  std::vector<const ManifestEntry*> selected;
  if (args.has("scenes")) {
    for (const std::string& name : split_list(args.get("scenes"))) {
      const ManifestEntry* e = manifest.find(name);
      if (!e) {
        std::string known;
        for (const ManifestEntry& m : manifest.scenes) known += (known.empty() ? "" : ", ") + m.name;
        throw InputError(manifest_path.string() + ": no scene named '" + name + "' (" + known + ")");
      }
      selected.push_back(e);
    }
  } else {
    for (const ManifestEntry& e : manifest.scenes) {
      if (quick && !e.has_tag("quick")) continue;
      if (!quick && e.has_tag("large") && !args.has("large")) {
        run.skipped.emplace_back(e.name, "tagged large (--large includes it)");
        continue;
      }
      selected.push_back(&e);
    }
    if (selected.empty())
      throw InputError(manifest_path.string() + ": no scene" + (quick ? " tagged \"quick\"" : ""));
  }

  std::unique_ptr<gpu::VulkanContext> ctx;
  if (!args.has("no-gpu")) {
    gpu::ContextOptions co;
    co.validation = args.has("validation");
    co.device_index = args.has("device") ? int(device) : -1;
    try {
      ctx = std::make_unique<gpu::VulkanContext>(co);
    } catch (const RuntimeError& e) {
      if (std::string(e.what()).find("no Vulkan device/driver") == std::string::npos) throw;
      throw RuntimeError(std::string(e.what()) + "; run the bench without the GPU part with --no-gpu");
    }
  }

  std::error_code made;
  std::filesystem::create_directories(out_dir, made);
  if (made) throw InputError(out_dir.string() + ": cannot create the output folder: " + made.message());
  bool load_failed = false;  // a scene was skipped for what it is, not for a missing file
  // A scene that cannot be loaded, or is too large for the host memory or the device
  // (checked before the work it would need): reported, and the other scenes still run.
  auto skip = [&](const ManifestEntry& entry, const InputError& e) {
    const std::string why = e.what();  // printable already (error.h)
    std::fprintf(stderr, "bench: %s: skipped: %s\n", entry.name.c_str(), why.c_str());
    run.skipped.emplace_back(entry.name, why);
    load_failed = true;
  };
  const auto start = std::chrono::steady_clock::now();
  for (const ManifestEntry* entry : selected) {
    if (!entry->available) {
      std::fprintf(stderr, "bench: %s: skipped: %s\n", entry->name.c_str(), entry->missing.c_str());
      run.skipped.emplace_back(entry->name, entry->missing);
      continue;
    }
    const auto load_start = std::chrono::steady_clock::now();
    Scene scene;
    try {
      scene = load_manifest_scene(*entry);
    } catch (const InputError& e) {
      skip(*entry, e);
      continue;
    }
    if (entry->camera) scene.camera = entry->camera;
    const double load_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - load_start).count();
    SceneBench b;
    try {
      b = bench_scene(scene, entry->name, settings, ctx.get());
    } catch (const InputError& e) {
      skip(*entry, e);
      continue;
    }
    b.tags = entry->tags;
    b.load_seconds = load_seconds;
    write_heatmaps(b, out_dir);
    b.cost_off.clear();
    b.cost_on.clear();
    run.scenes.push_back(std::move(b));
    write_outputs(run, out_dir);  // after every scene, so a long run leaves what it measured
  }
  if (!args.has("no-plots")) {
    write_outputs(run, out_dir);
    run.plots_note = draw_plots(out_dir).note;
  } else {
    run.plots_note = "no plots (--no-plots); heatmaps in " + (out_dir / "heatmaps").string();
  }
  write_outputs(run, out_dir);
  const std::string report = report_markdown(run);
  std::fputs(report.c_str(), stdout);
  std::fprintf(stderr, "bench: %zu scenes in %.0f s, %zu skipped; outputs in %s\n", run.scenes.size(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), run.skipped.size(),
               out_dir.string().c_str());
  if (args.has("docs")) {
    write_file(args.get("docs"), replace_generated_section(read_text(args.get("docs")), report));
    std::fprintf(stderr, "bench: regenerated the bench part of %s\n", args.get("docs").c_str());
  }

  if (ctx && ctx->validation_errors() > 0)
    throw RuntimeError(std::to_string(ctx->validation_errors()) + " Vulkan validation errors during the bench");
  const std::vector<std::string> failures = bench_failures(run);
  for (const std::string& f : failures) std::fprintf(stderr, "subcull: error: %s\n", f.c_str());
  if (!failures.empty()) return 1;
  if (load_failed) {
    std::fprintf(stderr, "subcull: error: some scenes could not be loaded or run (see above)\n");
    return 2;
  }
  return 0;
}

}  // namespace subcull::app
