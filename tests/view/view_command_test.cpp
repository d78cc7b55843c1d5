// view_command_test.cpp: `subcull view` end to end on a private Xvfb, with validation:
// N frames then a screenshot that is bit for bit a headless `subcull render` of the
// same camera, size, samples and seed (the EXR and the PNG files); a scripted orbit
// that moves the camera and restarts the accumulation every frame; no display, bad
// options and --help.
#include <cstdlib>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app/app_runner.h"
#include "io/image_io.h"
#include "render/render_test_support.h"
#include "test_support.h"
#include "view/view_session.h"
#include "xvfb_server.h"

namespace subcull::test {
namespace {

namespace fs = std::filesystem;

bool no_vulkan(const AppRun& r) { return r.exit_code == 1 && r.err.find("no Vulkan device") != std::string::npos; }

// The summary line's "NAME VALUE" field (the camera, the last one, has commas).
std::string field(const std::string& out, const std::string& name) {
  const std::regex re(name + (name == "camera" ? " ([^\\n]+)" : " ([^,\\n]+)"));
  std::smatch m;
  return std::regex_search(out, m, re) ? m[1].str() : std::string();
}

void expect_no_validation_messages(const AppRun& r) {
  EXPECT_EQ(r.err.find("vulkan error"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("vulkan warning"), std::string::npos) << r.err;
  EXPECT_EQ(field(r.out, "validation errors"), "0") << r.out;
  EXPECT_EQ(field(r.out, "warnings"), "0") << r.out;
}

const std::string kCamera = "0.4,1.1,4.6,0,0.2,0,42";

TEST(ViewCommand, ScreenshotAfterNFramesIsTheHeadlessRenderBitForBit) {
  SUBCULL_REQUIRE_XVFB();
  const fs::path dir = temp_dir("view_screenshot");
  const AppRun v = run_app({"view", "--size", "72x48", "--frames", "3", "--seed", "4", "--max-depth", "3", "--camera",
                            kCamera, "--validation", "--screenshot", (dir / "shot.exr").string()},
                           dir);
  if (no_vulkan(v)) GTEST_SKIP() << v.err;
  ASSERT_EQ(v.exit_code, 0) << v.err << v.out;
  expect_no_validation_messages(v);
  EXPECT_EQ(field(v.out, "view: frames"), "3") << v.out;
  EXPECT_EQ(field(v.out, "samples"), "3") << v.out;
  EXPECT_EQ(field(v.out, "restarts"), "0") << v.out;
  EXPECT_EQ(field(v.out, "size"), "72x48") << v.out;

  const AppRun r = run_app({"render", "--size", "72x48", "--spp", "3", "--seed", "4", "--max-depth", "3", "--camera",
                            kCamera, "-o", (dir / "ref.exr").string(), "--png", (dir / "ref.png").string()},
                           dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image shot = read_exr(dir / "shot.exr"), ref = read_exr(dir / "ref.exr");
  ASSERT_EQ(shot.width, 72u);
  ASSERT_EQ(shot.height, 48u);
  EXPECT_TRUE(bit_identical(shot, ref)) << "the viewer's 3 frames differ from a 3-sample render";
  EXPECT_GT(channel_stats(ref).mean[0], 0.02) << "a black image proves little";
  // The PNG holds the bytes read back from the swapchain image: the same file as
  // render's preview.
  EXPECT_FALSE(read_file_bytes(dir / "shot.png").empty());
  EXPECT_TRUE(read_file_bytes(dir / "shot.png") == read_file_bytes(dir / "ref.png"))
      << "what the window showed is not render's PNG";
}

// --downscale 3: the frames are a render at a third of the window's size, each pixel
// shown as 3 x 3 window pixels.
TEST(ViewCommand, ADownscaledViewIsTheSmallerRenderWithLargerPixels) {
  SUBCULL_REQUIRE_XVFB();
  const fs::path dir = temp_dir("view_downscale");
  const AppRun v = run_app({"view", "--size", "72x48", "--downscale", "3", "--frames", "2", "--seed", "4", "--max-depth",
                            "2", "--camera", kCamera, "--screenshot", (dir / "shot").string()},
                           dir);
  if (no_vulkan(v)) GTEST_SKIP() << v.err;
  ASSERT_EQ(v.exit_code, 0) << v.err << v.out;
  EXPECT_NE(v.out.find("size 24x16 (1/3 of the window)"), std::string::npos) << v.out;
  const AppRun r = run_app({"render", "--size", "24x16", "--spp", "2", "--seed", "4", "--max-depth", "2", "--camera",
                            kCamera, "-o", (dir / "ref.exr").string()},
                           dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image shot = read_exr(dir / "shot.exr"), ref = read_exr(dir / "ref.exr");
  ASSERT_EQ(shot.width, 72u);
  ASSERT_EQ(shot.height, 48u);
  EXPECT_TRUE(bit_identical(shot, view::upscale_nearest(ref, 3, 72, 48)));
  EXPECT_GT(channel_stats(ref).mean[0], 0.02) << "a black image proves little";
}

TEST(ViewCommand, ScriptedOrbitMovesTheCameraAndRestartsEveryFrame) {
  SUBCULL_REQUIRE_XVFB();
  const fs::path dir = temp_dir("view_orbit");
  const AppRun v = run_app({"view", "--size", "48x32", "--frames", "3", "--orbit", "15", "--camera", kCamera,
                            "--max-depth", "2", "--cull", "none", "--validation"},
                           dir);
  if (no_vulkan(v)) GTEST_SKIP() << v.err;
  ASSERT_EQ(v.exit_code, 0) << v.err << v.out;
  expect_no_validation_messages(v);
  EXPECT_EQ(field(v.out, "view: frames"), "3") << v.out;
  EXPECT_EQ(field(v.out, "samples"), "1") << v.out;
  EXPECT_EQ(field(v.out, "restarts"), "2") << v.out;
  EXPECT_EQ(field(v.out, "culling"), "off") << v.out;
  // Two orbits of 15 degrees about the target: the same distance, 30 degrees around.
  const std::string cam = field(v.out, "camera");
  std::vector<float> c;
  for (std::size_t pos = 0; pos < cam.size();) {
    const std::size_t comma = std::min(cam.find(',', pos), cam.size());
    c.push_back(std::stof(cam.substr(pos, comma - pos)));
    pos = comma + 1;
  }
  ASSERT_EQ(c.size(), 7u) << cam;
  const glm::vec3 p0(0.4f, 1.1f, 4.6f), t0(0.0f, 0.2f, 0.0f), p1(c[0], c[1], c[2]), t1(c[3], c[4], c[5]);
  EXPECT_EQ(t1, t0);
  EXPECT_NEAR(c[6], 42.0f, 1e-4f);
  EXPECT_NEAR(glm::length(p1 - t1), glm::length(p0 - t0), 1e-4f);
  EXPECT_NEAR(p1.y, p0.y, 1e-4f);
  const glm::vec2 h0(p0.x, p0.z), h1(p1.x, p1.z);
  EXPECT_NEAR(std::acos(glm::dot(h0, h1) / (glm::length(h0) * glm::length(h1))) * 180.0f / 3.14159265f, 30.0f, 1e-2f);
}

TEST(ViewCommand, NoDisplayIsOneLineThatNamesXvfb) {
  const fs::path dir = temp_dir("view_no_display");
  const char* display = std::getenv("DISPLAY");
  const std::string saved = display ? display : "";
  unsetenv("DISPLAY");
  const AppRun r = run_app({"view", "--frames", "1"}, dir);
  if (!saved.empty()) setenv("DISPLAY", saved.c_str(), 1);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_NE(r.err.find("no display (DISPLAY is not set)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("xvfb-run -a subcull view"), std::string::npos) << r.err;

  setenv("DISPLAY", ":9876", 1);  // nobody serves it
  const AppRun d = run_app({"view", "--frames", "1"}, dir);
  if (!saved.empty()) setenv("DISPLAY", saved.c_str(), 1); else unsetenv("DISPLAY");
  EXPECT_EQ(d.exit_code, 1) << d.err;
  ASSERT_EQ(d.err_lines().size(), 1u) << d.err;
  EXPECT_NE(d.err.find("cannot open the display DISPLAY=:9876"), std::string::npos) << d.err;
  EXPECT_NE(d.err.find("xvfb-run"), std::string::npos) << d.err;
}

TEST(ViewCommand, BadOptionsAreUsageErrorsBeforeAnyWindow) {
  const fs::path dir = temp_dir("view_bad_options");
  const std::vector<std::vector<std::string>> bad = {
      {"view", "--screenshot", "x.exr"},           // without --frames
      {"view", "--frames", "0"},
      {"view", "--frames", "2", "--orbit", "left"},
      {"view", "--size", "0x10"},
      {"view", "--cull", "sometimes"},
      {"view", "--masks", "approx"},
      {"view", "--camera", "1,2,3"},
      {"view", "--frames", "1", "--screenshot", "dir/"},
      {"view", "a.obj", "b.obj"},
      {"view", "--triangle-masks", "--cull", "none"},
      {"view", "--downscale", "9"},
      {"view", "--downscale", "0"},
  };
  for (const auto& args : bad) {
    const AppRun r = run_app(args, dir);
    EXPECT_EQ(r.exit_code, 2) << args.back() << ": " << r.err;
    EXPECT_EQ(r.err_lines().size(), 1u) << r.err;
    EXPECT_NE(r.err.find("subcull view:"), std::string::npos) << r.err;
  }
}

TEST(ViewCommand, HelpListsTheControls) {
  const fs::path dir = temp_dir("view_help");
  const AppRun r = run_app({"help", "view"}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* word : {"orbit", "pan", "zoom", "W A S D", "frame the scene", "culling", "mask resolution 4 <-> 6",
                           "heatmap", "triangle masks", "approx3", "screenshot", "Esc", "--frames", "--screenshot", "--camera",
                           "--masks", "--triangle-masks", "xvfb-run"})
    EXPECT_NE(r.out.find(word), std::string::npos) << word;
  const AppRun top = run_app({"--help"}, dir);
  EXPECT_NE(top.out.find("view [SCENE]"), std::string::npos) << top.out;
}

}  // namespace
}  // namespace subcull::test
