// render_stats_command_test.cpp: `subcull render` outputs and `subcull stats` JSON.
#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app_runner.h"
#include "io/image_io.h"
#include "test_support.h"

namespace subcull {
namespace {

namespace fs = std::filesystem;
using test::AppRun;
using test::read_text_file;
using test::run_app;

// Width and height from a PNG's IHDR, {0, 0} when the file is no PNG.
std::pair<std::uint32_t, std::uint32_t> png_size(const fs::path& path) {
  const std::string b = read_text_file(path);
  if (b.size() < 24 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR") != 0)
    return {0, 0};
  auto be32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | std::uint8_t(b[at + i]);
    return v;
  };
  return {be32(16), be32(20)};
}

std::vector<std::string> render_args(const fs::path& dir, const std::string& name,
                                     const std::string& seed) {
  return {"render", "--size", "64x48", "--spp", "1", "--seed", seed,
          "-o", (dir / (name + ".exr")).string(), "--png", (dir / (name + ".png")).string(),
          "--heatmap", (dir / (name + "_heat.png")).string(),
          "--stats", (dir / (name + ".json")).string()};
}

TEST(AppRender, WritesTheImageStatsAndPreviews) {
  const fs::path dir = test::temp_dir("app_render");
  const AppRun r = run_app(render_args(dir, "a", "1"), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;

  const Image image = read_exr(dir / "a.exr");
  ASSERT_EQ(image.width, 64u);
  ASSERT_EQ(image.height, 48u);
  ASSERT_EQ(image.pixels.size(), 64u * 48u);
  std::size_t lit = 0;
  for (std::size_t i = 0; i < image.pixels.size(); ++i) {
    const glm::vec4 p = image.pixels[i];
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(std::isfinite(p[c])) << "pixel " << i << " channel " << c;
      ASSERT_GE(p[c], 0.0f) << "pixel " << i << " channel " << c;
    }
    ASSERT_EQ(p.w, 1.0f) << "pixel " << i;
    if (p.x + p.y + p.z > 0.0f) ++lit;
  }
  EXPECT_GT(lit, image.pixels.size() / 10) << "almost all black";

  const nlohmann::json j = nlohmann::json::parse(read_text_file(dir / "a.json"));
  EXPECT_EQ(j.at("counters").at("primary").at("rays").get<std::uint64_t>(), 64u * 48u);
  EXPECT_GT(j.at("counters").at("primary").at("box_tests").get<std::uint64_t>(), 0u);
  EXPECT_GT(j.at("counters").at("primary").at("tri_tests").get<std::uint64_t>(), 0u);
  // Culling (the default, --cull lut) removes children; never the image's content.
  EXPECT_GT(j.at("counters").at("primary").at("children_culled").get<std::uint64_t>(), 0u);
  EXPECT_EQ(j.at("configuration").at("width").get<int>(), 64);
  EXPECT_EQ(j.at("configuration").at("height").get<int>(), 48);
  EXPECT_EQ(j.at("configuration").at("spp").get<int>(), 1);
  EXPECT_EQ(j.at("scene").get<std::string>(), "default");
  EXPECT_GT(j.at("triangles").get<std::uint64_t>(), 0u);

  EXPECT_EQ(png_size(dir / "a.png"), std::make_pair(64u, 48u));
  EXPECT_EQ(png_size(dir / "a_heat.png"), std::make_pair(64u, 48u));
}

// A scene whose one camera ray needs more loop steps than lavapipe runs (the box maze
// of tests/gpu/gpu_rays.h, as an OBJ file): one line naming the file and the limit,
// exit 1; a device without such a limit renders it.
TEST(AppRender, ARayBeyondTheDriversLoopLimitIsOneLineNamingTheScene) {
  const fs::path dir = test::temp_dir("app_render_maze");
  const fs::path obj = dir / "maze.obj";
  {
    std::ofstream out(obj);
    for (int i = 0; i < 80000; ++i) {
      const float z = 1.0f + 1e-3f * float(i);
      out << "v -0.8 1 " << z << "\nv 1 1 " << z << "\nv 1 -0.8 " << z << "\nf -3 -2 -1\n";
    }
    out << "v -1 -1 82\nv 1 -1 82\nv 0 1 82\nf -3 -2 -1\n";
  }
  const AppRun r = run_app({"render", obj.string(), "--size", "2x2", "--spp", "1", "--max-depth", "0", "--camera",
                            "0,0,0,0,0,1,0.01", "-o", (dir / "maze.exr").string()},
                           dir);
  if (r.exit_code == 0) {
    EXPECT_TRUE(fs::exists(dir / "maze.exr"));
    return;
  }
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find(obj.string() + ": "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("65535 iterations"), std::string::npos) << r.err;
}

// A full disk (/dev/full) behind any one output is one line naming it and exit code 1:
// the EXR and the PNGs used to fail silently there, after their libraries' checks.
TEST(AppRender, AFullDiskBehindAnyOutputIsAnError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full here";
  const fs::path dir = test::temp_dir("app_render_full_disk");
  for (const char* option : {"-o", "--png", "--heatmap", "--cost", "--stats"}) {
    std::vector<std::string> args = {"render", "--size", "16x8", "--spp", "1", "--cpu", "-o", (dir / "x.exr").string()};
    if (std::string(option) == "-o") args.back() = "/dev/full";
    else args.insert(args.end(), {option, "/dev/full"});
    const AppRun r = run_app(args, dir);
    EXPECT_EQ(r.exit_code, 1) << option;
    ASSERT_EQ(r.err_lines().size(), 1u) << option << ": " << r.err;
    EXPECT_EQ(r.err_lines()[0].rfind("subcull: error: /dev/full: cannot write: ", 0), 0u) << option << ": " << r.err;
  }
}

TEST(AppRender, SameSeedIsTheSameImageAndAnotherSeedIsNot) {
  const fs::path dir = test::temp_dir("app_render_seeds");
  ASSERT_EQ(run_app(render_args(dir, "first", "7"), dir).exit_code, 0);
  ASSERT_EQ(run_app(render_args(dir, "again", "7"), dir).exit_code, 0);
  ASSERT_EQ(run_app(render_args(dir, "other", "8"), dir).exit_code, 0);
  const std::string first = read_text_file(dir / "first.exr");
  ASSERT_FALSE(first.empty());
  EXPECT_TRUE(first == read_text_file(dir / "again.exr")) << "same seed, different EXR bytes";

  const Image a = read_exr(dir / "first.exr"), b = read_exr(dir / "other.exr");
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) differing += a.pixels[i] != b.pixels[i];
  EXPECT_GT(differing, a.pixels.size() / 20) << "another seed barely changes the image";
}

TEST(AppStats, CullingKeepsTheHitsAndSavesTriangleTests) {
  const fs::path dir = test::temp_dir("app_stats");
  const fs::path json_file = dir / "stats.json", md_file = dir / "stats.md";
  const AppRun r = run_app({"stats", "--size", "32x32", "--res", "4", "--aimed", "300", "--json",
                            json_file.string(), "--markdown", md_file.string()},
                           dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text_file(json_file));
  EXPECT_EQ(j.at("primary_rays").get<std::uint64_t>(), 32u * 32u);
  EXPECT_GT(j.at("diffuse_rays").get<std::uint64_t>(), 0u);
  EXPECT_EQ(j.at("aimed_rays").get<std::uint64_t>(), 300u);

  const nlohmann::json& base = j.at("baseline");
  EXPECT_EQ(base.at("total").at("children_culled").get<std::uint64_t>(), 0u);
  EXPECT_EQ(base.at("voxels_set").get<double>(), 0.0);
  EXPECT_EQ(base.at("primary").at("children_culled").get<std::uint64_t>(), 0u);
  EXPECT_EQ(base.at("diffuse").at("children_culled").get<std::uint64_t>(), 0u);
  EXPECT_EQ(base.at("aimed").at("rays").get<std::uint64_t>(), 300u);
  const std::uint64_t base_tri = base.at("total").at("tri_tests").get<std::uint64_t>();
  const std::uint64_t base_rays = base.at("total").at("rays").get<std::uint64_t>();
  EXPECT_GT(base_tri, 0u);
  EXPECT_EQ(base_rays, j.at("primary_rays").get<std::uint64_t>() + j.at("diffuse_rays").get<std::uint64_t>() +
                           j.at("aimed_rays").get<std::uint64_t>());

  const nlohmann::json& configs = j.at("configurations");
  ASSERT_TRUE(configs.is_array());
  ASSERT_FALSE(configs.empty());
  bool some_saves = false;
  for (const nlohmann::json& c : configs) {
    SCOPED_TRACE(c.at("name").get<std::string>());
    EXPECT_EQ(c.at("res").get<int>(), 4);
    EXPECT_EQ(c.at("face_res").get<int>(), 4);  // F = R by default
    EXPECT_EQ(c.at("tolerance").get<double>(), 1.0 / 64.0);
    EXPECT_EQ(c.at("mask_grid_pad").get<double>(), 1.0 / 256.0);
    EXPECT_EQ(c.at("hit_mismatches").get<std::uint64_t>(), 0u);
    EXPECT_EQ(c.at("total").at("rays").get<std::uint64_t>(), base_rays);
    EXPECT_GT(c.at("voxels_set").get<double>(), 0.0);  // tightness: some voxel set, not all
    EXPECT_LT(c.at("voxels_set").get<double>(), 1.0);
    // Culling only removes work: never more triangle tests than the baseline.
    EXPECT_LE(c.at("total").at("tri_tests").get<std::uint64_t>(), base_tri);
    // The culled children by level add up to the culled counter.
    const nlohmann::json& levels = c.at("culling_by_level");
    EXPECT_EQ(levels.at("inner_culled").get<std::uint64_t>() + levels.at("leaf_culled").get<std::uint64_t>(),
              c.at("total").at("children_culled").get<std::uint64_t>());
    EXPECT_GT(levels.at("leaf_turns").get<std::uint64_t>(), 0u);
    if (c.at("total").at("tri_tests").get<std::uint64_t>() < base_tri) some_saves = true;
  }
  EXPECT_TRUE(some_saves) << "no configuration tested fewer triangles than the baseline";

  // The table on stdout is the Markdown file, one row per configuration.
  const std::string md = read_text_file(md_file);
  EXPECT_EQ(md, r.out);
  EXPECT_NE(md.find(" + 300 aimed rays"), std::string::npos) << md;
  std::size_t rows = 0;
  for (std::size_t p = md.find("\n| R"); p != std::string::npos; p = md.find("\n| R", p + 1)) ++rows;
  EXPECT_EQ(rows, configs.size());
}

// --triangle-masks off,on runs each configuration twice, the second with the
// extension, and says what it skipped; a bad word is a usage error.
TEST(AppStats, TriangleMasksRunEachConfigurationAlsoWithThem) {
  const fs::path dir = test::temp_dir("app_stats_tri");
  const fs::path json_file = dir / "stats.json";
  const AppRun r = run_app({"stats", "--size", "32x32", "--res", "4", "--storage", "raw,cb-opt", "--triangle-masks",
                            "off,on", "--json", json_file.string()},
                           dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json configs = nlohmann::json::parse(read_text_file(json_file)).at("configurations");
  ASSERT_EQ(configs.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    const nlohmann::json& c = configs[i];
    SCOPED_TRACE(c.at("name").get<std::string>());
    const bool with = i % 2 == 1;
    EXPECT_EQ(c.at("triangle_masks").get<bool>(), with);
    EXPECT_EQ(c.at("hit_mismatches").get<std::uint64_t>(), 0u);
    const std::uint64_t skipped = c.at("culling_by_level").at("triangles_culled").get<std::uint64_t>();
    if (with) {
      EXPECT_GT(skipped, 0u);
      EXPECT_EQ(c.at("total").at("tri_tests").get<std::uint64_t>() + skipped,
                configs[i - 1].at("total").at("tri_tests").get<std::uint64_t>());
      EXPECT_GT(c.at("triangle_mask_bytes").get<std::uint64_t>(), 0u);
      EXPECT_NE(r.out.find("- " + c.at("name").get<std::string>() + ": " + std::to_string(skipped) +
                           " triangle tests skipped"),
                std::string::npos)
          << r.out;
    } else {
      EXPECT_EQ(skipped, 0u);
      EXPECT_EQ(c.at("triangle_mask_bytes").get<std::uint64_t>(), 0u);
    }
  }
  const AppRun bad = run_app({"stats", "--size", "8x8", "--triangle-masks", "maybe"}, dir);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("maybe"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace subcull
