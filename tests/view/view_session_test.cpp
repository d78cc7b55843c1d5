// view_session_test.cpp: the viewer's progressive rendering on lavapipe with
// validation: one-sample frames add up to a render of all the samples bit for bit (on
// the GPU through GpuRenderer and the Accumulator, and on the CPU twin); synthetic
// mouse events and the C / R / H switches restart the accumulation exactly when the
// view changes, and culling never changes the picture.
#include <cstring>
#include <future>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "render/camera_rays.h"
#include "render/render_test_support.h"
#include "view/accumulator.h"
#include "view/view_session.h"

namespace subcull::view {
namespace {

using test::RenderGpuTest;

// The built-in scene and its BVH, built once for all GPU tests (gpu_rays.h).
const Scene& default_scene() { return test::default_scene().scene; }
const WideBvh& default_bvh() { return test::default_scene().bvh; }

// A sphere over a ground quad under a sky: small, and with enough boxes to cull.
const Scene& ball_scene() {
  static const Scene scene = [] {
    Scene s;
    s.source = "ball";
    Material grey;
    grey.base_color = glm::vec3(0.6f);
    s.materials = {grey};
    test::add_sphere(s, glm::vec3(0.0f, 0.5f, 0.0f), 0.5f, 0, 16, 32);
    const std::uint32_t a = test::add_vertex(s, {-3, 0, -3}), b = test::add_vertex(s, {3, 0, -3}),
                        c = test::add_vertex(s, {3, 0, 3}), d = test::add_vertex(s, {-3, 0, 3});
    test::add_triangle(s, a, c, b, 0);
    test::add_triangle(s, a, d, c, 0);
    s.environment = glm::vec3(1.0f);
    s.camera = test::look_at({0.5f, 1.2f, 2.5f}, {0.0f, 0.4f, 0.0f}, 0.8f);
    return s;
  }();
  return scene;
}
const WideBvh& ball_bvh() {
  static const WideBvh bvh = build_wide_bvh(ball_scene());
  return bvh;
}

bool same_costs(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

RenderSettings settings(std::uint32_t w, std::uint32_t h, std::uint32_t spp) {
  RenderSettings st;
  st.width = w;
  st.height = h;
  st.spp = spp;
  st.max_depth = 3;
  st.seed = 9;
  return st;
}

TEST_F(RenderGpuTest, OneSampleFramesAddUpToOneRenderBitForBit) {
  GpuRenderer renderer(ctx(), default_scene(), default_bvh());
  const RenderResult whole = renderer.render(settings(40, 24, 3));
  Accumulator acc;
  acc.restart(40, 24);
  std::vector<Image> frames;
  for (std::uint32_t s = 0; s < 3; ++s) {
    RenderSettings st = settings(40, 24, 1);
    st.first_sample = s;
    const RenderResult r = renderer.render(st);
    frames.push_back(r.image);
    acc.add(r);
  }
  EXPECT_EQ(acc.samples(), 3u);
  EXPECT_TRUE(test::bit_identical(acc.average(), whole.image)) << "the accumulation differs from the render";
  EXPECT_TRUE(same_costs(acc.cost(), whole.cost));
  // The sample index matters: each frame is another sample.
  EXPECT_FALSE(test::bit_identical(frames[0], frames[1]));
  EXPECT_FALSE(test::bit_identical(frames[1], frames[2]));
  // A frame of another size is refused.
  EXPECT_THROW(acc.add(renderer.render(settings(8, 8, 1))), RuntimeError);
  RenderSettings bad = settings(8, 8, 2);
  bad.first_sample = 0xFFFFFFFFu;
  EXPECT_THROW(renderer.render(bad), InputError);
}

TEST(ViewAccumulation, CpuFramesAddUpToOneCpuRender) {
  RenderSettings st = settings(24, 16, 2);
  st.threads = 2;
  const RenderResult whole = render_cpu(ball_scene(), ball_bvh(), st);
  Accumulator acc;
  acc.restart(24, 16);
  for (std::uint32_t s = 0; s < 2; ++s) {
    RenderSettings one = st;
    one.spp = 1;
    one.first_sample = s;
    acc.add(render_cpu(ball_scene(), ball_bvh(), one));
  }
  EXPECT_TRUE(test::bit_identical(acc.average(), whole.image));
  EXPECT_TRUE(same_costs(acc.cost(), whole.cost));
}

// A session of the ball scene with culling off at the start.
SessionSettings session_settings(std::uint32_t w, std::uint32_t h, std::uint32_t max_depth) {
  SessionSettings ss;
  ss.width = w;
  ss.height = h;
  ss.max_depth = max_depth;
  ss.seed = 9;
  ss.cull.ray_mask = RayMaskMode::none;
  return ss;
}

TEST_F(RenderGpuTest, SessionRestartsWhenTheViewChangesAndOnlyThen) {
  const SessionSettings ss = session_settings(32, 24, 3);
  ViewSession session(ctx(), ball_scene(), ball_bvh(), ss);
  const Camera start = session.camera();
  EXPECT_TRUE(same_camera(start, *ball_scene().camera));
  EXPECT_EQ(session.culling_name(), "off");

  FrameStats f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(f.samples, 1u);
  EXPECT_EQ(f.counters.rays > 0, true);
  f = session.render_frame();
  EXPECT_FALSE(f.restarted);
  EXPECT_EQ(f.samples, 2u);
  {
    GpuRenderer reference(ctx(), ball_scene(), ball_bvh());
    RenderSettings st = settings(32, 24, 2);
    st.camera = start;
    EXPECT_TRUE(test::bit_identical(session.average(), reference.render(st).image))
        << "two viewer frames differ from a 2-sample render";
  }

  // H and R (while culling is off) change nothing that is traced: no restart.
  session.toggle_heatmap();
  EXPECT_FALSE(test::bit_identical(session.display(), session.average()));
  session.toggle_res();
  EXPECT_EQ(session.culling_name(), "off");
  f = session.render_frame();
  EXPECT_FALSE(f.restarted);
  EXPECT_EQ(f.samples, 3u);
  session.toggle_heatmap();
  EXPECT_TRUE(test::bit_identical(session.display(), session.average()));
  EXPECT_EQ(session.restarts(), 0u);

  // A left drag, as the window's callbacks deliver it: the camera orbits, and the
  // accumulation starts again.
  CameraController& cam = session.controller();
  cam.cursor(10.0, 10.0);
  cam.button(MouseButton::left, true, false);
  cam.cursor(30.0, 14.0);
  cam.button(MouseButton::left, false, false);
  EXPECT_FALSE(same_camera(session.camera(), start));
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(f.samples, 1u);
  EXPECT_EQ(session.restarts(), 1u);
  EXPECT_EQ(f.counters.children_culled, 0u);
  const Image moved = session.average();

  // C: culling on (R 6, as toggled above): a restart, children culled, and the very
  // same picture.
  session.cycle_culling();
  EXPECT_EQ(session.culling_name(), "R6 exact cb-opt lut");
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(session.restarts(), 2u);
  EXPECT_GT(f.counters.children_culled, 0u);
  EXPECT_GT(f.culled_share(), 0.0);
  EXPECT_TRUE(test::bit_identical(session.average(), moved)) << "culling changed the image";
  session.toggle_res();  // now R 4: another configuration
  EXPECT_EQ(session.culling_name(), "R4 exact cb-opt lut");
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  session.cycle_culling();
  EXPECT_EQ(session.culling_name(), "R4 exact cb-freq lut");
  session.cycle_culling();
  EXPECT_EQ(session.culling_name(), "R4 exact raw lut");
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_GT(f.counters.children_culled, 0u);
  EXPECT_TRUE(test::bit_identical(session.average(), moved)) << "raw masks changed the image";
  session.cycle_culling();
  EXPECT_EQ(session.culling_name(), "off");
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_TRUE(test::bit_identical(session.average(), moved));
  EXPECT_EQ(session.restarts(), 5u);

  // A new window size: a restart at that size.
  session.resize(20, 10);
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(session.average().width, 20u);
  EXPECT_EQ(session.average().height, 10u);
  EXPECT_EQ(session.frames(), 9u);
}

// At max_samples an unchanged view traces no more (its float sums would stop
// converging, kMaxSamplesPerPixel); a changed view starts again.
TEST_F(RenderGpuTest, SessionStopsTracingAtMaxSamplesUntilTheViewChanges) {
  SessionSettings ss = session_settings(16, 12, 2);
  ss.max_samples = 2;
  ViewSession session(ctx(), ball_scene(), ball_bvh(), ss);
  EXPECT_FALSE(session.render_frame().converged);
  FrameStats f = session.render_frame();
  EXPECT_FALSE(f.converged);
  EXPECT_EQ(f.samples, 2u);
  const Image two = session.average();
  for (int i = 0; i < 2; ++i) {
    f = session.render_frame();
    EXPECT_TRUE(f.converged);
    EXPECT_FALSE(f.restarted);
    EXPECT_EQ(f.samples, 2u);
    EXPECT_EQ(f.counters.rays, 0u) << "a converged frame traced rays";
    EXPECT_TRUE(test::bit_identical(session.average(), two));
  }
  session.controller().orbit(0.3f, 0.0f);
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_FALSE(f.converged);
  EXPECT_EQ(f.samples, 1u);
  EXPECT_GT(f.counters.rays, 0u);
  EXPECT_EQ(session.frames(), 5u);
}

// T: the triangle-mask extension: a restart, the same picture, the same box work and
// fewer triangle tests, with a codebook and with raw masks (C three times).
TEST_F(RenderGpuTest, SessionTogglesTriangleMasks) {
  ViewSession session(ctx(), ball_scene(), ball_bvh(), session_settings(24, 16, 2));
  session.cycle_culling();
  const FrameStats plain = session.render_frame();
  const Image image = session.average();
  session.toggle_triangle_masks();
  EXPECT_EQ(session.culling_name(), "R4 exact cb-opt lut +tri");
  const FrameStats with = session.render_frame();
  EXPECT_TRUE(with.restarted);
  EXPECT_TRUE(test::bit_identical(session.average(), image)) << "triangle masks changed the image";
  EXPECT_EQ(with.counters.box_tests, plain.counters.box_tests);
  EXPECT_EQ(with.counters.children_culled, plain.counters.children_culled);
  EXPECT_LT(with.counters.tri_tests, plain.counters.tri_tests);
  session.cycle_culling();
  session.cycle_culling();
  EXPECT_EQ(session.culling_name(), "R4 exact raw lut +tri");
  const FrameStats raw_with = session.render_frame();
  EXPECT_TRUE(raw_with.restarted);
  EXPECT_TRUE(test::bit_identical(session.average(), image)) << "raw triangle masks changed the image";
  session.toggle_triangle_masks();
  EXPECT_EQ(session.culling_name(), "R4 exact raw lut");
  const FrameStats raw = session.render_frame();
  EXPECT_TRUE(test::bit_identical(session.average(), image));
  EXPECT_EQ(raw_with.counters.box_tests, raw.counters.box_tests);
  EXPECT_LT(raw_with.counters.tri_tests, raw.counters.tri_tests);
}

// With background builds, masks not built yet build on a worker thread: the frames go
// on with the configuration shown before, without a restart, and the first frame after
// the build switches (and restarts), to the same picture. A build the keys have left
// meanwhile is cancelled for the one asked for; masks once built stay; the first frame
// of a session builds at once; a session that ends cancels its build.
TEST_F(RenderGpuTest, SessionBuildsMasksInTheBackground) {
  SessionSettings ss = session_settings(24, 16, 2);
  ss.background_builds = true;
  std::promise<void> gate;
  ss.build_gate = gate.get_future().share();
  ViewSession session(ctx(), ball_scene(), ball_bvh(), ss);
  FrameStats f = session.render_frame();
  EXPECT_EQ(f.culling, "off");
  const Image first = session.average();
  session.cycle_culling();
  f = session.render_frame();
  EXPECT_FALSE(f.restarted);
  EXPECT_EQ(f.samples, 2u);
  EXPECT_EQ(f.culling, "off");
  EXPECT_EQ(f.building, "R4 exact cb-opt lut");
  EXPECT_EQ(f.counters.children_culled, 0u);
  EXPECT_EQ(session.shown_culling_name(), "off");
  session.cycle_culling();  // the frequency codebook, asked for before the first build began
  f = session.render_frame();  // cancels the optimized codebook's build
  EXPECT_EQ(f.culling, "off");
  EXPECT_EQ(f.building, "R4 exact cb-freq lut");
  gate.set_value();
  session.wait_for_build();
  f = session.render_frame();  // the cancelled build dropped, the one asked for begun
  EXPECT_FALSE(f.restarted);
  EXPECT_EQ(f.culling, "off");
  EXPECT_EQ(f.building, "R4 exact cb-freq lut");
  session.wait_for_build();
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(f.samples, 1u);
  EXPECT_EQ(f.culling, "R4 exact cb-freq lut");
  EXPECT_TRUE(f.building.empty());
  EXPECT_GT(f.counters.children_culled, 0u);
  EXPECT_TRUE(test::bit_identical(session.average(), first)) << "the switch changed the picture";
  session.cycle_culling();
  session.cycle_culling();  // off: nothing to build
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(f.culling, "off");
  session.cycle_culling();
  session.cycle_culling();  // the frequency codebook again, built already: at once
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(f.culling, "R4 exact cb-freq lut");
  EXPECT_TRUE(f.building.empty());
  session.toggle_res();  // R6: a build the session's end cancels
  f = session.render_frame();
  EXPECT_EQ(f.building, "R6 exact cb-freq lut");

  // The masks of the four latest configurations are kept, no more: after four others,
  // the first needs a build again.
  ViewSession lru(ctx(), ball_scene(), ball_bvh(), ss);
  lru.render_frame();
  auto show = [&](auto&& change, const std::string& name, bool needs_build) {
    change();
    FrameStats g = lru.render_frame();
    EXPECT_EQ(!g.building.empty(), needs_build) << name;
    lru.wait_for_build();
    g = lru.render_frame();
    EXPECT_EQ(g.culling, name);
  };
  auto c = [&] { lru.cycle_culling(); };
  auto r = [&] { lru.toggle_res(); };
  auto t = [&] { lru.toggle_triangle_masks(); };
  show(c, "R4 exact cb-opt lut", true);
  show(t, "R4 exact cb-opt lut +tri", true);
  show(r, "R6 exact cb-opt lut +tri", true);
  show(t, "R6 exact cb-opt lut", false);  // its "+tri" twin kept: the triangle masks dropped at once
  show(r, "R4 exact cb-opt lut", false);  // kept: shown at once
  show(t, "R4 exact cb-opt lut +tri", false);
  show(c, "R4 exact cb-freq lut +tri", true);  // the fifth: R6 cb-opt +tri, the oldest, goes
  show(r, "R6 exact cb-freq lut +tri", true);  // the sixth: R6 cb-opt goes
  c();
  c();
  c();
  show(r, "R4 exact cb-opt lut +tri", false);
  show(r, "R6 exact cb-opt lut +tri", true);  // built again

  // A session that starts with culling builds its masks before its first frame.
  SessionSettings with_culling = ss;
  with_culling.cull.ray_mask = RayMaskMode::lut;
  ViewSession started(ctx(), ball_scene(), ball_bvh(), with_culling);
  f = started.render_frame();
  EXPECT_EQ(f.culling, "R4 exact cb-opt lut");
  EXPECT_TRUE(f.building.empty());
}

// The window's image of a downscaled view: each pixel a block, the last ones cut.
TEST(ViewDownscale, EachRenderedPixelFillsItsBlockOfTheWindow) {
  Image small(9, 6);
  for (std::uint32_t y = 0; y < 6; ++y)
    for (std::uint32_t x = 0; x < 9; ++x) small.at(x, y) = glm::vec4(float(x), float(y), 0.5f, 1.0f);
  const Image big = upscale_nearest(small, 3, 25, 17);  // 25 = 8 * 3 + 1: a last column of width 1
  ASSERT_EQ(big.width, 25u);
  ASSERT_EQ(big.height, 17u);
  for (std::uint32_t y = 0; y < 17; ++y)
    for (std::uint32_t x = 0; x < 25; ++x) ASSERT_EQ(big.at(x, y), small.at(x / 3, y / 3)) << x << "," << y;
  EXPECT_TRUE(test::bit_identical(upscale_nearest(small, 1, 9, 6), small));
}

// - and =: the render's size follows the window's divided by the downscale, rounded up;
// each change is a restart, and the window image keeps the window's size.
TEST_F(RenderGpuTest, SessionRendersAtTheDownscaledSize) {
  SessionSettings ss = session_settings(25, 17, 2);
  ss.downscale = 3;
  ViewSession session(ctx(), ball_scene(), ball_bvh(), ss);
  EXPECT_EQ(session.width(), 9u);
  EXPECT_EQ(session.height(), 6u);
  session.render_frame();
  FrameStats f = session.render_frame();
  EXPECT_FALSE(f.restarted);
  {
    GpuRenderer reference(ctx(), ball_scene(), ball_bvh());
    RenderSettings st = settings(9, 6, 2);
    st.max_depth = 2;
    st.camera = session.camera();
    EXPECT_TRUE(test::bit_identical(session.average(), reference.render(st).image));
  }
  const Image window = session.window_image();
  EXPECT_EQ(window.width, 25u);
  EXPECT_EQ(window.height, 17u);
  EXPECT_TRUE(test::bit_identical(window, upscale_nearest(session.average(), 3, 25, 17)));
  session.finer();
  EXPECT_EQ(session.downscale(), 2u);
  EXPECT_EQ(session.width(), 13u);
  EXPECT_EQ(session.height(), 9u);
  f = session.render_frame();
  EXPECT_TRUE(f.restarted);
  EXPECT_EQ(f.samples, 1u);
  session.finer();
  session.finer();  // no finer than the window
  EXPECT_EQ(session.downscale(), 1u);
  EXPECT_EQ(session.width(), 25u);
  for (int i = 0; i < 10; ++i) session.coarser();
  EXPECT_EQ(session.downscale(), kMaxDownscale);
  EXPECT_EQ(session.width(), 4u);  // 25 / 8, rounded up
  EXPECT_EQ(session.height(), 3u);
  session.resize(7, 1);  // a window smaller than a block: one pixel
  EXPECT_EQ(session.width(), 1u);
  EXPECT_EQ(session.height(), 1u);
}

// X: the culling of the ray through a pixel, with the culling shown: what
// ray_cull_scene() gives for the session's camera ray there.
TEST_F(RenderGpuTest, SessionWritesTheCullingOfTheRayThroughAPixel) {
  SessionSettings ss = session_settings(24, 16, 2);
  ViewSession session(ctx(), ball_scene(), ball_bvh(), ss);
  session.render_frame();
  EXPECT_THROW(session.ray_culling(3, 3), InputError) << "culling is off";
  session.cycle_culling();
  session.render_frame();
  const CullData cull = build_cull_data(ball_bvh(), session.culling(), 2);
  const CameraFrame frame(session.camera(), 24, 16);
  std::uint64_t culled = 0;
  for (std::uint32_t py = 0; py < 16; py += 3)
    for (std::uint32_t px = 0; px < 24; px += 3) {
      RayCullSummary got, expected;
      const Scene scene = session.ray_culling(px, py, &got);
      const Scene direct =
          ray_cull_scene(ball_bvh(), cull, frame.ray(float(px) + 0.5f, float(py) + 0.5f, 24, 16), {}, &expected);
      EXPECT_EQ(scene.positions, direct.positions) << px << "," << py;
      EXPECT_EQ(got.culled, expected.culled) << px << "," << py;
      EXPECT_EQ(got.hit.prim, expected.hit.prim) << px << "," << py;
      culled += got.culled;
    }
  EXPECT_GT(culled, 0u) << "no ray culled: nothing compared";
  EXPECT_THROW(session.ray_culling(24, 0), InputError);
}

// M: the paper's hierarchical masks, depth 1 to 3, then exact again; each a restart to
// the same picture. A mapped mask holds the exact one, so with raw masks no
// approximation culls more than the exact masks.
TEST_F(RenderGpuTest, SessionCyclesTheMaskBuild) {
  SessionSettings ss = session_settings(24, 16, 2);
  ss.cull.ray_mask = RayMaskMode::lut;
  ss.cull.compressed = false;
  ViewSession session(ctx(), ball_scene(), ball_bvh(), ss);
  const FrameStats exact = session.render_frame();
  EXPECT_EQ(exact.culling, "R4 exact raw lut");
  const Image image = session.average();
  for (const char* name : {"R4 approx1 raw lut", "R4 approx2 raw lut", "R4 approx3 raw lut"}) {
    session.cycle_mask_build();
    const FrameStats f = session.render_frame();
    EXPECT_TRUE(f.restarted) << name;
    EXPECT_EQ(f.culling, name);
    EXPECT_TRUE(test::bit_identical(session.average(), image)) << name;
    EXPECT_EQ(f.counters.rays, exact.counters.rays) << name;
    EXPECT_GE(f.counters.intersections(), exact.counters.intersections()) << name;
    EXPECT_GT(f.counters.children_culled, 0u) << name;
  }
  session.cycle_mask_build();
  const FrameStats again = session.render_frame();
  EXPECT_EQ(again.culling, "R4 exact raw lut");
  EXPECT_EQ(again.counters, exact.counters);
}

TEST(RenderLimits, TheViewerStopsWhereRenderSppStops) {
  EXPECT_EQ(SessionSettings{}.max_samples, kMaxSamplesPerPixel);
}

}  // namespace
}  // namespace subcull::view
