// `subcull bench`: the --quick run that CI does, checked through its own outputs, and
// the command's input errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include "app/app_runner.h"
#include "bench/embree_peer.h"
#include "bench_test_support.h"
#include "common/error.h"
#include "gpu/vulkan_context.h"
#include "scene/manifest.h"
#include "test_support.h"

namespace subcull::test {
namespace {

// The documented markers of the generated part (README, docs/benchmarks.md).
constexpr const char* kGeneratedBeginForTest = "<!-- bench:begin -->";
constexpr const char* kGeneratedEndForTest = "<!-- bench:end -->";

bool has_vulkan_device() {
  try {
    for (const gpu::DeviceInfo& d : gpu::list_devices())
      if (d.suitable) return true;
  } catch (const RuntimeError&) {
  }
  return false;
}

bool has_matplotlib() {
  return std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
}

bool is_png(const std::filesystem::path& p) {
  const std::string bytes = slurp(p);
  return bytes.size() > 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

double number(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  EXPECT_TRUE(!s.empty() && end == s.c_str() + s.size()) << "not a number: '" << s << "'";
  return v;
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

std::vector<double> numbers(const std::string& list) {
  std::vector<double> out;
  std::size_t pos = 0;
  while (pos < list.size()) {
    std::size_t sp = list.find(' ', pos);
    if (sp == std::string::npos) sp = list.size();
    out.push_back(number(list.substr(pos, sp - pos)));
    pos = sp + 1;
  }
  return out;
}

// The CPU configurations the bench promises per scene: R 4 and 6, raw masks and both
// codebooks, the table and the voxel walk; on the GPU both codebooks with the table.
const std::vector<std::string> kCpuConfigs = {
    "R4 exact raw lut", "R4 exact raw dda", "R4 exact cb-freq lut", "R4 exact cb-freq dda",
    "R4 exact cb-opt lut", "R4 exact cb-opt dda", "R6 exact raw lut", "R6 exact raw dda",
    "R6 exact cb-freq lut", "R6 exact cb-freq dda", "R6 exact cb-opt lut", "R6 exact cb-opt dda"};
const std::vector<std::string> kGpuConfigs = {"R4 exact raw lut", "R4 exact cb-freq lut", "R4 exact cb-opt lut",
                                              "R6 exact raw lut", "R6 exact cb-freq lut", "R6 exact cb-opt lut"};

// One run of the CI bench: both quick scenes, validation on, the docs part
// regenerated into a copy of a small hand-written file. All checks read its files.
TEST(BenchQuick, TablesParseEveryRowHasItsBaselineAndPeersAgree) {
  const std::filesystem::path dir = temp_dir("bench_quick");
  const std::filesystem::path out = dir / "out";
  const std::filesystem::path doc = dir / "benchmarks.md";
  const std::string hand_written = "# Benchmarks\n\nHand-written analysis.\n\n";
  {
    std::ofstream f(doc);
    f << hand_written << kGeneratedBeginForTest << "\nstale\n" << kGeneratedEndForTest << "\n\nTrailing notes.\n";
  }
  const bool gpu = has_vulkan_device();
  std::vector<std::string> args = {"bench", default_manifest_path().string(), "--quick", "--out", out.string(),
                                   "--docs", doc.string()};
  if (gpu) args.push_back("--validation");
  else args.push_back("--no-gpu");
  const AppRun run = run_app(args, dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;

  // The manifest's "quick" scenes, all of them benched.
  const Manifest manifest = load_manifest(default_manifest_path());
  std::set<std::string> quick;
  for (const ManifestEntry& e : manifest.scenes)
    if (e.has_tag("quick")) quick.insert(e.name);
  ASSERT_EQ(quick.size(), 2u);

  const nlohmann::json j = nlohmann::json::parse(slurp(out / "bench.json"));
  EXPECT_TRUE(j["quick"].get<bool>());
  std::set<std::string> benched;
  std::map<std::string, nlohmann::json> scenes;
  for (const auto& s : j["scenes"]) {
    benched.insert(s["name"].get<std::string>());
    scenes[s["name"].get<std::string>()] = s;
  }
  EXPECT_EQ(benched, quick);
  EXPECT_TRUE(j["skipped"].empty());

  // intersections.csv: one baseline row per scene and device, every configuration
  // present once, each row carrying its baseline's counters, ratios that follow from
  // the raw counters, and the counters the same as bench.json's.
  const auto rows = csv_records(slurp(out / "intersections.csv"));
  ASSERT_FALSE(rows.empty()) << "intersections.csv does not parse";
  std::map<std::string, std::map<std::string, std::map<std::string, std::string>>> by;  // device/scene -> config
  for (const auto& r : rows) {
    const std::string key = r.at("device") + "/" + r.at("scene");
    EXPECT_EQ(by[key].count(r.at("configuration")), 0u) << "duplicate row " << key << " " << r.at("configuration");
    by[key][r.at("configuration")] = r;
  }
  for (const std::string& name : quick) {
    for (const std::string device : {"cpu", "gpu"}) {
      if (device == "gpu" && !gpu) {
        EXPECT_EQ(by.count("gpu/" + name), 0u);
        continue;
      }
      const auto& configs = by["" + device + "/" + name];
      ASSERT_EQ(configs.count("baseline"), 1u) << device << " " << name << " has no baseline row";
      const auto& base = configs.at("baseline");
      const std::vector<std::string>& expected = device == "cpu" ? kCpuConfigs : kGpuConfigs;
      EXPECT_EQ(configs.size(), expected.size() + 1) << device << " " << name;
      const nlohmann::json& sj = scenes[name][device];
      for (const std::string& c : expected) {
        ASSERT_EQ(configs.count(c), 1u) << device << " " << name << " lacks " << c;
        const auto& r = configs.at(c);
        for (const char* k : {"rays", "box_tests", "tri_tests", "intersections"})
          EXPECT_EQ(r.at(std::string("baseline_") + k), base.at(k)) << name << " " << c << " " << k;
        EXPECT_EQ(r.at("rays"), base.at("rays"));
        const double rel = number(r.at("intersections")) / number(base.at("intersections"));
        EXPECT_NEAR(number(r.at("relative_intersections")), rel, 1e-8);
        EXPECT_NEAR(number(r.at("relative_box_tests")), number(r.at("box_tests")) / number(base.at("box_tests")), 1e-8);
        EXPECT_NEAR(number(r.at("relative_tri_tests")), number(r.at("tri_tests")) / number(base.at("tri_tests")), 1e-8);
        EXPECT_LE(rel, 1.0) << "culling added work: " << name << " " << c;
        if (device == "cpu") {
          EXPECT_EQ(r.at("hit_mismatches"), "0") << name << " " << c;
        } else {
          EXPECT_EQ(r.at("image_identical"), "true") << name << " " << c;
        }
        const auto it = std::find_if(sj["configurations"].begin(), sj["configurations"].end(),
                                     [&](const nlohmann::json& x) { return x["name"] == c; });
        ASSERT_NE(it, sj["configurations"].end()) << c;
        EXPECT_EQ(std::to_string((*it)["total"]["intersections"].get<std::uint64_t>()), r.at("intersections"));
        EXPECT_EQ(std::to_string((*it)["total"]["box_tests"].get<std::uint64_t>()), r.at("box_tests"));
      }
      EXPECT_EQ(std::to_string(sj["baseline"]["total"]["intersections"].get<std::uint64_t>()), base.at("intersections"));
      // A codebook pattern holds its child's raw mask: raw masks never cull less.
      for (const char* r : {"R4", "R6"})
        EXPECT_LE(number(configs.at(std::string(r) + " exact raw lut").at("intersections")),
                  number(configs.at(std::string(r) + " exact cb-opt lut").at("intersections")))
            << device << " " << name << " " << r;
      // Raw masks with the voxel walk are the tightest: they must cull on hair.
      if (device == "cpu") {
        EXPECT_LT(number(configs.at("R4 exact raw dda").at("relative_intersections")), 0.97);
      }
    }
  }

  // intersections.md: the paper's layout; each cell is the CSV's ratios in %, rounded.
  const std::vector<MdTable> md = parse_markdown_tables(slurp(out / "intersections.md"));
  ASSERT_EQ(md.size(), gpu ? 3u : 2u);
  for (std::size_t t = 0; t < md.size(); ++t) {
    const std::string device = t < 2 ? "cpu" : "gpu";
    ASSERT_EQ(md[t].rows.size(), quick.size());
    for (const auto& cells : md[t].rows) {
      ASSERT_EQ(cells.size(), md[t].header.size());
      const auto& configs = by[device + "/" + cells[0]];
      for (std::size_t c = 3; c < cells.size(); ++c) {
        const std::string label = md[t].header[c];  // "R4 cb-opt lut"
        const std::string name = label.substr(0, 3) + "exact " + label.substr(3);
        ASSERT_EQ(configs.count(name), 1u) << label;
        double a = 0, bx = 0, tr = 0;
        ASSERT_EQ(std::sscanf(cells[c].c_str(), "%lf / %lf / %lf", &a, &bx, &tr), 3) << cells[c];
        EXPECT_NEAR(a, 100.0 * number(configs.at(name).at("relative_intersections")), 0.051) << label;
        EXPECT_NEAR(bx, 100.0 * number(configs.at(name).at("relative_box_tests")), 0.051) << label;
        EXPECT_NEAR(tr, 100.0 * number(configs.at(name).at("relative_tri_tests")), 0.051) << label;
      }
    }
  }

  // times.csv: every configuration timed in pairs with its baseline; the relative
  // time is the median of the pairs' ratios, by the run's clock and by the process's
  // CPU time.
  const auto times = csv_records(slurp(out / "times.csv"));
  ASSERT_EQ(times.size(), quick.size() * (kCpuConfigs.size() + (gpu ? kGpuConfigs.size() : 0)));
  std::map<std::string, double> relative_time, relative_cpu_time;
  for (const auto& r : times) {
    const std::size_t pairs = std::size_t(number(r.at("pairs")));
    ASSERT_GE(pairs, 1u);
    auto check_ratios = [&](const char* baseline_column, const char* config_column, const char* relative_column) {
      const std::vector<double> b = numbers(r.at(baseline_column)), c = numbers(r.at(config_column));
      ASSERT_EQ(b.size(), pairs) << baseline_column;
      ASSERT_EQ(c.size(), pairs) << config_column;
      std::vector<double> ratios;
      for (std::size_t i = 0; i < b.size(); ++i) {
        ASSERT_GT(b[i], 0.0) << baseline_column;
        ASSERT_GT(c[i], 0.0) << config_column;
        ratios.push_back(c[i] / b[i]);
      }
      EXPECT_NEAR(number(r.at(relative_column)), median_of(ratios), 1e-6 * median_of(ratios)) << relative_column;
    };
    check_ratios("baseline_s", "config_s", "relative_time");
    check_ratios("baseline_cpu_s", "config_cpu_s", "relative_cpu_time");
    const std::vector<double> b = numbers(r.at("baseline_s"));
    EXPECT_NEAR(number(r.at("baseline_median_s")), median_of(b), 1e-6 * median_of(b));
    const std::string key = r.at("device") + "/" + r.at("scene") + "/" + r.at("configuration");
    relative_time[key] = number(r.at("relative_time"));
    relative_cpu_time[key] = number(r.at("relative_cpu_time"));
  }
  // times.md: the GPU table (by device time), on a CPU driver the same renders by CPU
  // time, then the CPU table; every cell is its CSV figure.
  const bool cpu_device = gpu && j["scenes"][0]["gpu"]["device_is_cpu"].get<bool>();
  const std::vector<MdTable> tmd = parse_markdown_tables(slurp(out / "times.md"));
  ASSERT_EQ(tmd.size(), std::size_t(1 + (gpu ? 1 : 0) + (cpu_device ? 1 : 0)));
  for (std::size_t t = 0; t < tmd.size(); ++t) {
    const bool gpu_table = gpu && t == 0;
    const bool gpu_cpu_time_table = cpu_device && t == 1;
    for (const auto& cells : tmd[t].rows) {
      ASSERT_EQ(cells.size(), tmd[t].header.size());
      const std::size_t first = 3, last = gpu_table ? cells.size() - 1 : cells.size();
      if (gpu_table) {
        EXPECT_EQ(cells.back(), "identical");
      }
      for (std::size_t c = first; c < last; ++c) {
        const std::string label = tmd[t].header[c];
        const std::string key = std::string(gpu_table || gpu_cpu_time_table ? "gpu/" : "cpu/") + cells[0] + "/" +
                                label.substr(0, 3) + "exact " + label.substr(3);
        const std::map<std::string, double>& figures = gpu_cpu_time_table ? relative_cpu_time : relative_time;
        ASSERT_EQ(figures.count(key), 1u) << key;
        EXPECT_NEAR(number(cells[c]), figures.at(key), 0.0051) << key;
      }
    }
  }

  // The Embree peer: the same rays, every closest hit within 1e-4 relative of ours
  // save documented ties (distance and edge ties); none disagree otherwise.
  const auto per_scene = csv_records(slurp(out / "scenes.csv"));
  ASSERT_EQ(per_scene.size(), quick.size());
  for (const auto& r : per_scene) {
    const nlohmann::json& s = scenes[r.at("scene")];
    EXPECT_GT(number(r.at("peak_rss_bytes")), 0.0);
    EXPECT_GT(number(r.at("cpu_rays_per_s")), 0.0);
    EXPECT_GT(number(r.at("bvh_build_s")), 0.0);
    EXPECT_GT(number(r.at("r4_approx1_cb_opt_mask_build_s")), 0.0);
    EXPECT_NEAR(number(r.at("r4_approx1_cb_opt_mask_build_s")), s["approx1_mask_seconds"].get<double>(), 1e-6);
    if (gpu) {
      EXPECT_GT(number(r.at("gpu_bytes_baseline")), 0.0);
    }
    if (embree_available()) {
      const std::uint64_t rays = s["primary_rays"].get<std::uint64_t>() + s["diffuse_rays"].get<std::uint64_t>();
      EXPECT_EQ(r.at("embree_rays"), std::to_string(rays));
      EXPECT_EQ(r.at("embree_other"), "0") << "Embree disagrees: " << s["embree"].dump();
      EXPECT_EQ(number(r.at("embree_agree")) + number(r.at("embree_distance_ties")) +
                    number(r.at("embree_edge_ties")),
                double(rays));
      EXPECT_GT(number(r.at("embree_rays_per_s")), 0.0);
    } else {
      EXPECT_EQ(r.at("embree_rays"), "");
      EXPECT_TRUE(s["embree"].contains("skipped"));
    }
  }

  // Heatmaps per scene (off, on, saved), plots when matplotlib is there.
  for (const std::string& name : quick) {
    for (const char* kind : {"off", "on", "saved"})
      EXPECT_TRUE(is_png(out / "heatmaps" / (name + "-cost-" + kind + ".png"))) << name << " " << kind;
    if (has_matplotlib()) {
      for (const char* plot : {"-intersections.png", "-times.png"})
        EXPECT_TRUE(is_png(out / "plots" / (name + plot))) << name << plot;
    }
  }
  if (!has_matplotlib()) {
    EXPECT_NE(j["plots"].get<std::string>().find("no plots"), std::string::npos);
  }

  // The docs file: the hand-written parts kept, the generated part replaced by the
  // report (command, machine, date, tables) that the run also wrote as report.md.
  const std::string regenerated = slurp(doc);
  const std::string report = slurp(out / "report.md");
  EXPECT_EQ(regenerated, hand_written + kGeneratedBeginForTest + "\n" + report + kGeneratedEndForTest +
                             "\n\nTrailing notes.\n");
  EXPECT_NE(report.find("Generated by `subcull bench"), std::string::npos);
  EXPECT_NE(report.find("Machine: "), std::string::npos);
  EXPECT_EQ(report.find("stale"), std::string::npos);
}

// --triangle-masks: each R gains raw masks and cb-opt with triangle masks (LUT and DDA
// on the CPU, the LUT on the GPU), beside the same masks without them. Triangle masks skip only
// triangle tests that miss, so box tests equal the twin's, triangle tests do not
// exceed them, hits and images stay the baseline's, and on hair they skip some.
// One small bench run on hair-curly (--reps 1, no Embree, no plots; the GPU part with
// validation when there is a device) with `extra` options: its output folder and its
// intersections.csv rows by "device/configuration".
struct SmallBench {
  bool gpu = false;
  std::filesystem::path out;
  std::map<std::string, std::map<std::string, std::string>> rows;
};

void run_small_bench(const std::string& name, const std::vector<std::string>& extra, SmallBench& b) {
  const std::filesystem::path dir = temp_dir(name);
  b.out = dir / "out";
  b.gpu = has_vulkan_device();
  std::vector<std::string> args = {"bench", default_manifest_path().string(), "--scenes", "hair-curly", "--reps", "1",
                                   "--no-embree", "--no-plots", "--out", b.out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  args.push_back(b.gpu ? "--validation" : "--no-gpu");
  const AppRun run = run_app(args, dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const auto& r : csv_records(slurp(b.out / "intersections.csv")))
    b.rows[r.at("device") + "/" + r.at("configuration")] = r;
}

TEST(BenchTriangleMasks, EachRGainsItsTriangleMaskRowsBesideTheirTwins) {
  SmallBench b;
  ASSERT_NO_FATAL_FAILURE(run_small_bench("bench_triangle_masks", {"--size", "48x48", "--triangle-masks"}, b));
  const bool gpu = b.gpu;
  const std::filesystem::path& out = b.out;
  const auto& rows = b.rows;
  std::vector<std::string> checked;
  for (const std::string device : {"cpu", "gpu"}) {
    if (device == "gpu" && !gpu) continue;
    for (const char* res : {"R4", "R6"})
      for (const char* storage : {"raw", "cb-opt"})
        for (const char* ray : {"lut", "dda"}) {
          if (device == "gpu" && std::string(ray) == "dda") continue;
          const std::string twin = device + "/" + res + " exact " + storage + " " + ray;
          ASSERT_EQ(rows.count(twin), 1u) << twin;
          ASSERT_EQ(rows.count(twin + " +tri"), 1u) << twin << " +tri";
          const auto& with = rows.at(twin + " +tri");
          const auto& without = rows.at(twin);
          EXPECT_EQ(with.at("triangle_masks"), "true");
          EXPECT_EQ(without.at("triangle_masks"), "false");
          EXPECT_EQ(with.at("box_tests"), without.at("box_tests")) << twin;
          EXPECT_LT(number(with.at("tri_tests")), number(without.at("tri_tests"))) << twin;
          EXPECT_EQ(with.at(device == "cpu" ? "hit_mismatches" : "image_identical"), device == "cpu" ? "0" : "true")
              << twin;
          checked.push_back(twin);
        }
  }
  EXPECT_EQ(checked.size(), gpu ? 12u : 8u);

  // The tables' columns and the build time of the triangle masks.
  const std::vector<MdTable> md = parse_markdown_tables(slurp(out / "intersections.md"));
  ASSERT_GE(md.size(), 2u);
  for (std::size_t t = 0; t < 2; ++t) {
    const std::string r = t == 0 ? "R4" : "R6";
    const std::vector<std::string> last(md[t].header.end() - 4, md[t].header.end());
    EXPECT_EQ(last, (std::vector<std::string>{r + " raw lut +tri", r + " raw dda +tri", r + " cb-opt lut +tri",
                                              r + " cb-opt dda +tri"}));
  }
  const auto scenes = csv_records(slurp(out / "scenes.csv"));
  ASSERT_EQ(scenes.size(), 1u);
  EXPECT_GT(number(scenes[0].at("r4_triangle_mask_build_s")), 0.0);
  const nlohmann::json j = nlohmann::json::parse(slurp(out / "bench.json"));
  EXPECT_TRUE(j["settings"]["triangle_masks"].get<bool>());
  for (const auto& c : j["scenes"][0]["cpu"]["configurations"]) {
    // One code per triangle (and the leaf contexts' tables) when on, nothing when off.
    if (c["triangle_masks"].get<bool>()) {
      EXPECT_GT(c["triangle_mask_bytes"].get<std::uint64_t>(), j["scenes"][0]["triangles"].get<std::uint64_t>());
    } else {
      EXPECT_EQ(c["triangle_mask_bytes"].get<std::uint64_t>(), 0u);
    }
  }
}

// --masks exact,approx1: the paper's hierarchical masks with every storage beside the
// exact ones, on the CPU (LUT and DDA) and the GPU (LUT). A mapped mask holds the exact
// one, so raw approx1 masks never cull more than raw exact masks; hits and images stay.
TEST(BenchMasks, EachBuildRunsEveryStorage) {
  SmallBench b;
  ASSERT_NO_FATAL_FAILURE(
      run_small_bench("bench_masks", {"--size", "32x32", "--res", "4", "--masks", "exact,approx1"}, b));
  const bool gpu = b.gpu;
  const std::filesystem::path& out = b.out;
  const auto& rows = b.rows;
  std::size_t checked = 0;
  for (const std::string device : {"cpu", "gpu"}) {
    if (device == "gpu" && !gpu) continue;
    for (const char* storage : {"raw", "cb-freq", "cb-opt"})
      for (const char* ray : {"lut", "dda"}) {
        if (device == "gpu" && std::string(ray) == "dda") continue;
        const std::string exact = device + "/R4 exact " + storage + " " + ray;
        const std::string approx = device + "/R4 approx1 " + storage + " " + ray;
        ASSERT_EQ(rows.count(exact), 1u) << exact;
        ASSERT_EQ(rows.count(approx), 1u) << approx;
        EXPECT_EQ(rows.at(exact).at("masks"), "exact");
        EXPECT_EQ(rows.at(approx).at("masks"), "approx1");
        EXPECT_EQ(rows.at(approx).at(device == "cpu" ? "hit_mismatches" : "image_identical"),
                  device == "cpu" ? "0" : "true")
            << approx;
        EXPECT_LE(number(rows.at(approx).at("relative_intersections")), 1.0) << approx;
        if (std::string(storage) == "raw") {
          EXPECT_GE(number(rows.at(approx).at("intersections")), number(rows.at(exact).at("intersections"))) << approx;
        }
        ++checked;
      }
  }
  EXPECT_EQ(checked, gpu ? 9u : 6u);
  const std::vector<MdTable> md = parse_markdown_tables(slurp(out / "intersections.md"));
  ASSERT_GE(md.size(), 1u);
  ASSERT_EQ(md[0].header.size(), 3u + 12u);
  EXPECT_EQ(md[0].header[3 + 6], "R4 approx1 raw lut");
  EXPECT_EQ(md[0].header.back(), "R4 approx1 cb-opt dda");
  const nlohmann::json j = nlohmann::json::parse(slurp(out / "bench.json"));
  EXPECT_EQ(j["settings"]["masks"], nlohmann::json::array({"exact", "approx1"}));
  EXPECT_EQ(j["scenes"][0]["heatmap_config"], "R4 cb-opt lut");
}

class BenchErrors : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = temp_dir("bench_errors"); }
  AppRun bench(std::vector<std::string> args) {
    args.insert(args.begin(), "bench");
    return run_app(args, dir_);
  }
  std::filesystem::path dir_;
};

TEST_F(BenchErrors, MissingManifestIsOneLineAndExitTwo) {
  const AppRun r = bench({(dir_ / "none.json").string(), "--no-gpu"});
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find("none.json"), std::string::npos) << r.err;
}

TEST_F(BenchErrors, UnknownSceneNamesTheManifestAndTheScene) {
  const AppRun r = bench({default_manifest_path().string(), "--scenes", "hair-straight,no-such-scene", "--no-gpu"});
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find("no-such-scene"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("manifest.json"), std::string::npos) << r.err;
}

TEST_F(BenchErrors, BadOptionsAreUsageErrors) {
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{"--size", "0x4"}, {"--res", "4,x"}, {"--reps", "0"}, {"--bvh-width", "3"},
        {"--no-gpu", "--validation"}, {"--masks", "approx0"}, {"--masks", "exact,exact"}, {"--masks", ""},
        {"--bogus"}}) {
    std::vector<std::string> args = {default_manifest_path().string(), "--quick"};
    args.insert(args.end(), extra.begin(), extra.end());
    const AppRun r = bench(args);
    EXPECT_EQ(r.exit_code, 2) << extra[0] << ": " << r.err;
    EXPECT_EQ(r.err_lines().size(), 1u) << extra[0] << ": " << r.err;
  }
}

TEST_F(BenchErrors, DocsWithOneMarkerFailsBeforeTheRun) {
  const std::filesystem::path doc = dir_ / "doc.md";
  std::ofstream(doc) << "text\n" << kGeneratedBeginForTest << "\nno end\n";
  const AppRun r = bench({default_manifest_path().string(), "--quick", "--no-gpu", "--docs", doc.string(), "--out",
                          (dir_ / "out").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "out" / "bench.json"));
}

TEST_F(BenchErrors, AnOutputFolderThatCannotBeMadeFailsBeforeTheRun) {
  const std::filesystem::path file = dir_ / "a_file";
  std::ofstream(file) << "x";
  const std::filesystem::path out = file / "out";  // below a file
  const AppRun r = bench({default_manifest_path().string(), "--quick", "--no-gpu", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_EQ(r.err_lines()[0].rfind("subcull: error: " + out.string() + ": cannot create the output folder: ", 0), 0u)
      << r.err;
}

// A scene too large for the host memory (checked before the work it needs) is skipped
// and reported like a missing file, and the other scenes still run. The budget stands
// in for a small machine: 'big' (4.5 M triangles of follow hairs) loads within it, but
// its BVH does not fit beside it.
TEST_F(BenchErrors, AScenePastTheHostMemoryIsSkippedAndTheOthersRun) {
  const std::filesystem::path manifest = dir_ / "mixed.json";
  std::ofstream(manifest) << R"({"scenes": [
    {"name": "big", "builtin": "hair-straight", "hair": {"follow": 100}, "tags": ["quick"]},
    {"name": "small", "builtin": "hair-curly", "tags": ["quick"]}]})";
  const std::filesystem::path out = dir_ / "mixed_out";
  const AppRun r = run_app({"bench", manifest.string(), "--quick", "--no-gpu", "--no-embree", "--no-plots", "--size",
                            "16x16", "--out", out.string()},
                           dir_, "SUBCULL_HOST_MEMORY=400000000 ");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("bench: big: skipped: big: too large for the host memory: building the BVH of "),
            std::string::npos)
      << r.err;
  const nlohmann::json bench = nlohmann::json::parse(std::ifstream(out / "bench.json"));
  ASSERT_EQ(bench["scenes"].size(), 1u);
  EXPECT_EQ(bench["scenes"][0]["name"], "small");
  ASSERT_EQ(bench["skipped"].size(), 1u);
  EXPECT_EQ(bench["skipped"][0]["scene"], "big");
}

TEST_F(BenchErrors, MissingSceneFilesAreReportedAndSkipped) {
  const std::filesystem::path manifest = dir_ / "manifest.json";
  std::ofstream(manifest) << R"({"scenes": [{"name": "gone", "files": ["gone.obj"], "tags": ["quick"]}]})";
  const std::filesystem::path out = dir_ / "out";
  const AppRun r = bench({manifest.string(), "--quick", "--no-gpu", "--out", out.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("gone: skipped: "), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(slurp(out / "bench.json"));
  EXPECT_TRUE(j["scenes"].empty());
  ASSERT_EQ(j["skipped"].size(), 1u);
  EXPECT_EQ(j["skipped"][0]["scene"], "gone");
  EXPECT_NE(j["skipped"][0]["reason"].get<std::string>().find("gone.obj: not found"), std::string::npos);
  EXPECT_NE(slurp(out / "report.md").find("- gone: "), std::string::npos);
}

}  // namespace
}  // namespace subcull::test
