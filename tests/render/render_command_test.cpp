// render_command_test.cpp: `subcull render` on the GPU (the default) and with --cpu:
// the EXR (size, RGBA, finite), the stats JSON (counters per ray kind, stages, rays/s,
// build times, memory), the same image with culling on and off, bad options, and no
// Vulkan driver.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <ImfChannelList.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app/app_runner.h"
#include "decode_png.h"
#include "io/image_io.h"
#include "test_support.h"

namespace subcull::test {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> channel_names(const fs::path& exr) {
  Imf::InputFile file(exr.c_str());
  std::vector<std::string> names;
  for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it)
    names.push_back(it.name());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> render_args(const fs::path& dir, const std::string& name, std::vector<std::string> extra) {
  std::vector<std::string> args = {"render", "--size", "64x36", "--spp", "2", "--seed", "3",
                                   "-o", (dir / (name + ".exr")).string(), "--stats", (dir / (name + ".json")).string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

TEST(RenderCommand, GpuWritesTheExrAndTheStats) {
  const fs::path dir = temp_dir("render_cmd_gpu");
  const AppRun r = run_app(render_args(dir, "a", {"--validation", "--png", (dir / "a.png").string(), "--heatmap",
                                                  (dir / "heat.png").string()}),
                           dir);
  if (r.exit_code == 1 && r.err.find("no Vulkan device") != std::string::npos) GTEST_SKIP() << r.err;
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("vulkan error"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("vulkan warning"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "a progress bar although stderr is no terminal";
  EXPECT_EQ(r.err_lines().size(), 1u) << r.err;

  EXPECT_EQ(channel_names(dir / "a.exr"), (std::vector<std::string>{"A", "B", "G", "R"}));
  const Image image = read_exr(dir / "a.exr");
  ASSERT_EQ(image.width, 64u);
  ASSERT_EQ(image.height, 36u);
  std::size_t lit = 0;
  for (const glm::vec4& p : image.pixels) {
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(std::isfinite(p[c]));
      ASSERT_GE(p[c], 0.0f);
    }
    ASSERT_EQ(p.w, 1.0f);
    lit += p.x + p.y + p.z > 0.0f;
  }
  EXPECT_GT(lit, image.pixels.size() / 2);
  EXPECT_GT(fs::file_size(dir / "a.png"), 0u);
  EXPECT_GT(fs::file_size(dir / "heat.png"), 0u);

  const nlohmann::json j = nlohmann::json::parse(read_text_file(dir / "a.json"));
  EXPECT_EQ(j.at("scene"), "default");
  EXPECT_EQ(j.at("renderer"), "gpu");
  EXPECT_FALSE(j.at("device").get<std::string>().empty());
  const nlohmann::json& cfg = j.at("configuration");
  EXPECT_EQ(cfg.at("width"), 64);
  EXPECT_EQ(cfg.at("height"), 36);
  EXPECT_EQ(cfg.at("spp"), 2);
  EXPECT_EQ(cfg.at("cull"), "lut");
  EXPECT_EQ(cfg.at("res"), 4);
  EXPECT_EQ(cfg.at("codebook"), "opt");
  const nlohmann::json& c = j.at("counters");
  EXPECT_EQ(c.at("primary").at("rays").get<std::uint64_t>(), 64u * 36u * 2u);
  EXPECT_GT(c.at("secondary").at("rays").get<std::uint64_t>(), 0u);
  EXPECT_GT(c.at("shadow").at("rays").get<std::uint64_t>(), 0u);
  for (const char* kind : {"primary", "secondary", "shadow"}) {
    EXPECT_GT(c.at(kind).at("box_tests").get<std::uint64_t>(), 0u) << kind;
    EXPECT_GT(c.at(kind).at("children_culled").get<std::uint64_t>(), 0u) << kind;
    EXPECT_GT(j.at("timings").at("rays_per_second").at(kind).get<double>(), 0.0) << kind;
  }
  const nlohmann::json& stages = j.at("timings").at("stages");
  for (const char* s : {"generate", "extend_primary", "extend_secondary", "miss", "shade", "connect", "accumulate"})
    EXPECT_GE(stages.at(s).at("ms").get<double>(), 0.0) << s;
  EXPECT_GT(j.at("timings").at("render_seconds").get<double>(), 0.0);
  EXPECT_GT(j.at("bvh").at("build_seconds").get<double>(), 0.0);
  EXPECT_GT(j.at("masks").at("build_seconds").get<double>(), 0.0);
  EXPECT_GT(j.at("memory").at("gpu_bytes").get<std::uint64_t>(), 0u);
  EXPECT_EQ(j.at("validation").at("errors"), 0);
  EXPECT_EQ(j.at("queues").size(), 5u);  // max depth 4: bounces 0..4
}

TEST(RenderCommand, CullingNoneAndCpuGiveTheSameImage) {
  const fs::path dir = temp_dir("render_cmd_cull");
  const AppRun lut = run_app(render_args(dir, "lut", {}), dir);
  if (lut.exit_code == 1 && lut.err.find("no Vulkan device") != std::string::npos) GTEST_SKIP() << lut.err;
  ASSERT_EQ(lut.exit_code, 0) << lut.err;
  const AppRun none = run_app(render_args(dir, "none", {"--cull", "none", "--paths", "500"}), dir);
  ASSERT_EQ(none.exit_code, 0) << none.err;
  EXPECT_TRUE(read_text_file(dir / "lut.exr") == read_text_file(dir / "none.exr"))
      << "culling or the batch size changed the EXR";
  const nlohmann::json jl = nlohmann::json::parse(read_text_file(dir / "lut.json"));
  const nlohmann::json jn = nlohmann::json::parse(read_text_file(dir / "none.json"));
  for (const char* kind : {"primary", "secondary", "shadow"}) {
    EXPECT_EQ(jl.at("counters").at(kind).at("rays"), jn.at("counters").at(kind).at("rays")) << kind;
    EXPECT_LT(jl.at("counters").at(kind).at("intersections").get<std::uint64_t>(),
              jn.at("counters").at(kind).at("intersections").get<std::uint64_t>())
        << kind;
  }

  const AppRun cpu = run_app(render_args(dir, "cpu", {"--cpu", "--res", "6", "--codebook", "freq"}), dir);
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  const nlohmann::json jc = nlohmann::json::parse(read_text_file(dir / "cpu.json"));
  EXPECT_EQ(jc.at("renderer"), "cpu");
  EXPECT_EQ(jc.at("counters").at("primary").at("rays"), 64 * 36 * 2);
  EXPECT_GT(jc.at("counters").at("primary").at("children_culled").get<std::uint64_t>(), 0u);
  EXPECT_GT(jc.at("counters").at("shadow").at("rays").get<std::uint64_t>(), 0u);
  // On lavapipe the two renderers round alike (RenderGpuTest.DefaultSceneGpuAgreesWithCpu): the
  // same file, whatever the culling; elsewhere the same brightness within the noise.
  if (jl.at("device").get<std::string>().find("llvmpipe") != std::string::npos) {
    EXPECT_TRUE(read_text_file(dir / "lut.exr") == read_text_file(dir / "cpu.exr"))
        << "the CPU renderer wrote another EXR than the GPU's";
    return;
  }
  const Image g = read_exr(dir / "lut.exr"), c = read_exr(dir / "cpu.exr");
  ASSERT_EQ(g.pixels.size(), c.pixels.size());
  double sum_g = 0, sum_c = 0;
  for (std::size_t i = 0; i < g.pixels.size(); ++i) sum_g += g.pixels[i].y, sum_c += c.pixels[i].y;
  EXPECT_NEAR(sum_g / sum_c, 1.0, 0.01) << "GPU and CPU disagree in brightness";
}

// The paper's hierarchical masks (--masks approxN) are conservative too: the image of
// culling off, fewer intersections, and the build named in the stats.
TEST(RenderCommand, HierarchicalMasksKeepTheImage) {
  const fs::path dir = temp_dir("render_cmd_masks");
  const AppRun approx = run_app(render_args(dir, "approx", {"--masks", "approx2", "--codebook", "none"}), dir);
  if (approx.exit_code == 1 && approx.err.find("no Vulkan device") != std::string::npos) GTEST_SKIP() << approx.err;
  ASSERT_EQ(approx.exit_code, 0) << approx.err;
  const AppRun none = run_app(render_args(dir, "none", {"--cull", "none"}), dir);
  ASSERT_EQ(none.exit_code, 0) << none.err;
  EXPECT_TRUE(read_text_file(dir / "approx.exr") == read_text_file(dir / "none.exr"))
      << "hierarchical masks changed the EXR";
  const nlohmann::json ja = nlohmann::json::parse(read_text_file(dir / "approx.json"));
  const nlohmann::json jn = nlohmann::json::parse(read_text_file(dir / "none.json"));
  EXPECT_EQ(ja.at("configuration").at("masks"), "approx2");
  EXPECT_EQ(ja.at("configuration").at("cull_config"), "R4 approx2 raw lut");
  EXPECT_TRUE(jn.at("configuration").at("masks").is_null());
  EXPECT_LT(ja.at("counters").at("total").at("intersections").get<std::uint64_t>(),
            jn.at("counters").at("total").at("intersections").get<std::uint64_t>());
}

// The triangle-mask extension (--triangle-masks): the image of culling off, fewer
// triangle tests than the same culling without it, on the GPU and the CPU, with a
// codebook and with raw masks.
TEST(RenderCommand, TriangleMasksKeepTheImage) {
  const fs::path dir = temp_dir("render_cmd_tri");
  const AppRun tri = run_app(render_args(dir, "tri", {"--triangle-masks"}), dir);
  if (tri.exit_code == 1 && tri.err.find("no Vulkan device") != std::string::npos) GTEST_SKIP() << tri.err;
  ASSERT_EQ(tri.exit_code, 0) << tri.err;
  const AppRun lut = run_app(render_args(dir, "lut", {}), dir);
  ASSERT_EQ(lut.exit_code, 0) << lut.err;
  const AppRun none = run_app(render_args(dir, "none", {"--cull", "none"}), dir);
  ASSERT_EQ(none.exit_code, 0) << none.err;
  const AppRun cpu = run_app(render_args(dir, "cpu", {"--cpu", "--triangle-masks", "--codebook", "none"}), dir);
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  EXPECT_TRUE(read_text_file(dir / "tri.exr") == read_text_file(dir / "none.exr")) << "triangle masks changed the EXR";
  const nlohmann::json jt = nlohmann::json::parse(read_text_file(dir / "tri.json"));
  const nlohmann::json jl = nlohmann::json::parse(read_text_file(dir / "lut.json"));
  const nlohmann::json jc = nlohmann::json::parse(read_text_file(dir / "cpu.json"));
  EXPECT_EQ(jt.at("configuration").at("cull_config"), "R4 exact cb-opt lut +tri");
  EXPECT_EQ(jc.at("configuration").at("cull_config"), "R4 exact raw lut +tri");
  for (const char* kind : {"primary", "secondary", "shadow"}) {
    const nlohmann::json& t = jt.at("counters").at(kind);
    const nlohmann::json& l = jl.at("counters").at(kind);
    EXPECT_EQ(t.at("box_tests"), l.at("box_tests")) << kind;
    EXPECT_LT(t.at("tri_tests").get<std::uint64_t>(), l.at("tri_tests").get<std::uint64_t>()) << kind;
  }
  const AppRun off = run_app(render_args(dir, "off", {"--triangle-masks", "--cull", "none"}), dir);
  EXPECT_EQ(off.exit_code, 2) << off.err;
  EXPECT_NE(off.err.find("--triangle-masks needs --cull lut"), std::string::npos) << off.err;
  // Raw masks on the GPU: each child's and triangle's own mask, a subset of its
  // codebook pattern, so no more tests than with the codebook.
  const AppRun raw = run_app(render_args(dir, "raw", {"--triangle-masks", "--codebook", "none"}), dir);
  ASSERT_EQ(raw.exit_code, 0) << raw.err;
  EXPECT_TRUE(read_text_file(dir / "raw.exr") == read_text_file(dir / "none.exr")) << "raw triangle masks changed the EXR";
  const nlohmann::json jr = nlohmann::json::parse(read_text_file(dir / "raw.json"));
  EXPECT_EQ(jr.at("configuration").at("cull_config"), "R4 exact raw lut +tri");
  for (const char* kind : {"primary", "secondary", "shadow"}) {
    const nlohmann::json& r = jr.at("counters").at(kind);
    const nlohmann::json& t = jt.at("counters").at(kind);
    EXPECT_LE(r.at("box_tests").get<std::uint64_t>(), t.at("box_tests").get<std::uint64_t>()) << kind;
    EXPECT_LE(r.at("tri_tests").get<std::uint64_t>(), t.at("tri_tests").get<std::uint64_t>()) << kind;
  }
}

TEST(RenderCommand, CameraOverrideMovesTheView) {
  const fs::path dir = temp_dir("render_cmd_camera");
  const AppRun a = run_app({"render", "--size", "24x16", "--spp", "1", "-o", (dir / "a.exr").string(),
                            "--camera", "0.5,8,0.5,0,0,0,30", "--stats", (dir / "a.json").string()},
                           dir);
  if (a.exit_code == 1 && a.err.find("no Vulkan device") != std::string::npos) GTEST_SKIP() << a.err;
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const nlohmann::json j = nlohmann::json::parse(read_text_file(dir / "a.json"));
  EXPECT_NEAR(j.at("configuration").at("camera").at("position").at(1).get<double>(), 8.0, 1e-6);
  EXPECT_NEAR(j.at("configuration").at("camera").at("yfov_degrees").get<double>(), 30.0, 1e-4);
  // Looking down from above the light: light, ball and ground fill the view, no camera
  // ray escapes to the sky (the scene camera sees the sky above the horizon).
  EXPECT_EQ(j.at("queues").at(0).at("misses"), 0) << j.at("queues").dump();
  EXPECT_EQ(j.at("queues").at(0).at("hits"), 24 * 16);
  EXPECT_EQ(read_exr(dir / "a.exr").width, 24u);
}

// The pixels of a heatmap PNG near the top of its ramp (yellow-white: green above 200).
std::size_t bright_pixels(const fs::path& png) {
  const Rgb8 image = decode_png(png);
  std::size_t bright = 0;
  for (std::size_t i = 1; i < image.rgb.size(); i += 3) bright += image.rgb[i] > 200;
  return bright;
}

// The heatmap is scaled to the image's own maximum, which the stats record, unless
// --heatmap-max gives the scale (so that two renders compare): four times the maximum
// leaves no pixel bright, a quarter of it many. --cost writes the data behind it.
TEST(RenderCommand, HeatmapScaleAndTheCostExr) {
  const fs::path dir = temp_dir("render_cmd_heatmap");
  auto render = [&](const std::string& name, std::vector<std::string> extra) {
    extra.insert(extra.end(), {"--heatmap", (dir / (name + ".png")).string()});
    const AppRun r = run_app(render_args(dir, name, extra), dir);
    return r;
  };
  const AppRun own = render("own", {"--cost", (dir / "own_cost.exr").string()});
  if (own.exit_code == 1 && own.err.find("no Vulkan device") != std::string::npos) GTEST_SKIP() << own.err;
  ASSERT_EQ(own.exit_code, 0) << own.err;
  const nlohmann::json stats = nlohmann::json::parse(read_text_file(dir / "own.json"));
  const nlohmann::json& j = stats.at("heatmap");
  const float max = j.at("max").get<float>();
  EXPECT_GT(max, 0.0f);
  EXPECT_FALSE(j.at("max_given").get<bool>());
  // --cost: the data behind the heatmap, whose largest value is the scale, and whose
  // values times the samples per pixel add up to the counters' intersections.
  const Image cost = read_exr(dir / "own_cost.exr");
  ASSERT_EQ(cost.width, 64u);
  ASSERT_EQ(cost.height, 36u);
  float cost_max = 0.0f;
  std::uint64_t charged = 0;
  for (const glm::vec4& p : cost.pixels) {
    ASSERT_EQ(p.x, p.y);
    ASSERT_EQ(p.x, p.z);
    cost_max = std::max(cost_max, p.x);
    charged += std::uint64_t(std::llround(double(p.x) * 2.0));  // render_args: 2 spp
  }
  EXPECT_EQ(cost_max, max);
  EXPECT_EQ(charged, stats.at("counters").at("total").at("intersections").get<std::uint64_t>());
  const std::size_t own_bright = bright_pixels(dir / "own.png");
  EXPECT_GE(own_bright, 1u) << "the maximum's pixel is at the top of the ramp";

  char text[32];
  std::snprintf(text, sizeof text, "%.9g", double(4.0f * max));
  ASSERT_EQ(render("dim", {"--heatmap-max", text}).exit_code, 0);
  const nlohmann::json dim = nlohmann::json::parse(read_text_file(dir / "dim.json")).at("heatmap");
  EXPECT_EQ(dim.at("max").get<float>(), 4.0f * max);
  EXPECT_TRUE(dim.at("max_given").get<bool>());
  EXPECT_EQ(bright_pixels(dir / "dim.png"), 0u);

  std::snprintf(text, sizeof text, "%.9g", double(0.25f * max));
  ASSERT_EQ(render("hot", {"--heatmap-max", text}).exit_code, 0);
  EXPECT_GT(bright_pixels(dir / "hot.png"), 4 * own_bright);
}

TEST(RenderCommand, BadOptionsAreUsageErrors) {
  const fs::path dir = temp_dir("render_cmd_usage");
  const std::vector<std::vector<std::string>> cases = {
      {"--cull", "dda"},          {"--res", "99"},           {"--codebook", "best"},
      {"--spp", "0"},             {"--size", "64"},          {"--max-depth", "65"},
      {"--camera", "1,2,3"},      {"--camera", "0,0,0,0,0,0,40"}, {"--camera", "0,0,5,0,0,0,180"},
      {"--paths", "0"},           {"--cpu", "--device", "0"}, {"--frobnicate"},
      {"--seed", "-1"},           {"a.glb", "b.glb"},        {"--masks", "approx0"},
      {"--masks", "fast"},        {"--heatmap-max", "2"},    {"--heatmap", "h.png", "--heatmap-max", "0"},
      {"--heatmap", "h.png", "--heatmap-max", "nan"}};
  for (const auto& extra : cases) {
    std::vector<std::string> args = {"render", "-o", (dir / "x.exr").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const AppRun r = run_app(args, dir);
    std::string joined;
    for (const std::string& e : extra) joined += e + " ";
    EXPECT_EQ(r.exit_code, 2) << joined << r.err;
    EXPECT_NE(r.err.find("subcull help render"), std::string::npos) << joined << r.err;
    EXPECT_EQ(r.err_lines().size(), 1u) << joined << r.err;
  }
  EXPECT_FALSE(fs::exists(dir / "x.exr"));
  const AppRun help = run_app({"help", "render"}, dir);
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--cull", "--res", "--codebook", "--masks", "--camera", "--cpu", "--device", "--validation",
                             "--heatmap", "--stats", "--max-depth", "--seed", "--spp", "--size"})
    EXPECT_NE(help.out.find(option), std::string::npos) << option;
}

TEST(RenderCommand, NoVulkanDriverIsOneLineSuggestingCpu) {
  const fs::path dir = temp_dir("render_cmd_nodriver");
  const std::string command =
      std::string("VK_ICD_FILENAMES=/nonexistent/icd.json VK_DRIVER_FILES=/nonexistent/icd.json ") +
      shell_quote(SUBCULL_APP_PATH) + " render --size 8x8 --spp 1 -o " + shell_quote((dir / "x.exr").string()) +
      " 2>" + shell_quote((dir / "err.txt").string());
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string err = read_text_file(dir / "err.txt");
  EXPECT_NE(err.find("no Vulkan device"), std::string::npos) << err;
  EXPECT_NE(err.find("--cpu"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(dir / "x.exr"));
}

}  // namespace
}  // namespace subcull::test
