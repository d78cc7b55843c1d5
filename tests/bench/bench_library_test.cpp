// Tests of host/bench without the command line: the Embree peer and hit comparison,
// one scene's CPU bench, the report helpers and the peak-RSS probe.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "bench/bench.h"
#include "bench/embree_peer.h"
#include "bench/process_usage.h"
#include "bench/report.h"
#include "bench_test_support.h"
#include "bvh/bvh.h"
#include "common/error.h"
#include "stats/stats.h"
#include "trace/cpu_tracer.h"

namespace subcull {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// One triangle in the z = 0 plane: (0,0,0), (size,0,0), (0,size,0).
Scene one_triangle(float size = 1.0f) {
  Scene s;
  s.source = "one triangle";
  s.positions = {{0, 0, 0}, {size, 0, 0}, {0, size, 0}};
  s.triangles = {{0, 1, 2}};
  s.material_ids = {0};
  s.source_index = {0};
  s.materials.resize(1);
  return s;
}

gpu::Ray down_from(float x, float y) { return {{x, y, 1.0f}, 0.0f, {0.0f, 0.0f, -1.0f}, kInf}; }
gpu::Hit hit_at(float t) { return {t, 0u, 0.0f, 0.0f}; }
const gpu::Hit kMiss{kInf, gpu::SC_NO_HIT, 0.0f, 0.0f};

TEST(CompareHits, ClassifiesAgreementsTiesAndDisagreements) {
  const Scene s = one_triangle();
  const glm::vec3 grazing_dir = glm::normalize(glm::vec3(1.0f, 0.0f, -1e-6f));
  const std::vector<gpu::Ray> rays = {
      down_from(0.25f, 0.25f),                      // 0: same t within 1e-4
      down_from(0.25f, 0.25f),                      // 1: t off by 1%: the nearer hit is interior
      down_from(0.25f, 0.25f),                      // 2: they miss an interior hit
      down_from(0.5f, 0.0f),                        // 3: we miss a hit on an edge
      {{-1.0f, 0.2f, 1e-6f}, 0.0f, grazing_dir, kInf},  // 4: they hit a grazed triangle
      down_from(5.0f, 5.0f),                        // 5: both miss
      down_from(0.5f, 0.5f),                        // 6: on the hypotenuse, far apart in t
  };
  const std::vector<gpu::Hit> ours = {hit_at(1.0f), hit_at(1.0f), hit_at(1.0f), kMiss, kMiss, kMiss, hit_at(1.0f)};
  const std::vector<gpu::Hit> theirs = {hit_at(1.00005f), hit_at(1.01f), kMiss, hit_at(1.0f),
                                        hit_at(1.2f),     kMiss,         hit_at(2.0f)};
  const HitAgreement a = compare_hits(s, rays, ours, theirs);
  EXPECT_EQ(a.rays, 7u);
  EXPECT_EQ(a.both_miss, 1u);
  EXPECT_EQ(a.agree, 2u);      // rays 0 and 5
  EXPECT_EQ(a.edge_ties, 3u);  // rays 3, 4 and 6
  EXPECT_EQ(a.distance_ties, 0u);
  EXPECT_EQ(a.other, 2u);      // rays 1 and 2
  EXPECT_EQ(a.other_examples, (std::vector<std::size_t>{1, 2}));
  EXPECT_NEAR(a.max_relative_difference, 5e-5, 1e-6);
}

// A diffuse ray starting just above a large ground triangle: a tiny t whose float error, set by the
// vertices' distance from the origin (~60 here: 16 ulps = 6e-5), exceeds 1e-4 of t.
TEST(CompareHits, NearOriginHitsOnLargeTrianglesAreDistanceTies) {
  const Scene s = one_triangle(80.0f);
  const gpu::Ray ray{{20.0f, 20.0f, 0.01f}, 0.0f, {0.0f, 0.0f, -1.0f}, kInf};
  const std::vector<gpu::Ray> rays = {ray, ray, ray};
  const std::vector<gpu::Hit> ours = {hit_at(0.01f), hit_at(0.01f), hit_at(0.01f)};
  const std::vector<gpu::Hit> theirs = {hit_at(0.0100005f), hit_at(0.0100015f), hit_at(0.0102f)};
  const HitAgreement a = compare_hits(s, rays, ours, theirs);
  EXPECT_EQ(a.agree, 1u);          // 5e-5 relative
  EXPECT_EQ(a.distance_ties, 1u);  // 1.5e-4 relative, 1.5e-6 absolute: inside the error
  EXPECT_EQ(a.other, 1u);          // 2e-4 absolute: far outside it
  EXPECT_EQ(a.ties(), 1u);
}

TEST(EmbreePeer, SameClosestHitsAsOursOnTheDefaultScene) {
  if (!embree_available()) GTEST_SKIP() << "built without Embree";
  ProceduralOptions po;
  po.strands = 300;
  po.segments_per_strand = 6;
  const Scene scene = make_default_scene(po);
  const WideBvh bvh = build_wide_bvh(scene);
  const StatsRays sr = make_stats_rays(scene, bvh, 48, 48, 7);
  std::vector<gpu::Ray> rays(sr.primary);
  rays.insert(rays.end(), sr.diffuse.begin(), sr.diffuse.end());
  std::vector<gpu::Hit> ours(rays.size()), theirs(rays.size());
  TraceCounters counters;
  closest_hits(bvh, rays, ours, counters, 2);
  const EmbreeScene peer(scene, 2);
  EXPECT_GE(peer.build_seconds(), 0.0);
  peer.trace(rays, theirs, 2);
  const HitAgreement a = compare_hits(scene, rays, ours, theirs);
  EXPECT_EQ(a.other, 0u);
  EXPECT_EQ(a.agree + a.ties(), a.rays);
  EXPECT_GT(a.both_hit, rays.size() / 4);  // the check is not vacuous
  // Embree's triangle indices are the Scene's: where both hit at the same t, almost
  // always the same triangle (a shared edge can pick either).
  std::size_t same_triangle = 0;
  for (std::size_t i = 0; i < rays.size(); ++i)
    if (ours[i].prim != gpu::SC_NO_HIT && ours[i].prim == theirs[i].prim) ++same_triangle;
  EXPECT_GT(double(same_triangle), 0.99 * double(a.both_hit));
}

TEST(EmbreePeer, WithoutEmbreeTheConstructorSaysSo) {
  if (embree_available()) GTEST_SKIP() << "built with Embree " << embree_version();
  const Scene s = one_triangle();
  EXPECT_THROW(EmbreeScene peer(s), RuntimeError);
}

TEST(BenchScene, CpuPartCountersCostsAndPairedTimes) {
  ProceduralOptions po;
  po.strands = 400;
  po.segments_per_strand = 8;
  const Scene scene = make_default_scene(po);
  BenchSettings st;
  st.width = 24;
  st.height = 20;
  st.reps = 2;
  st.resolutions = {4};
  const SceneBench b = bench_scene(scene, "fur", st, nullptr);
  EXPECT_EQ(b.name, "fur");
  EXPECT_FALSE(b.gpu_ran);
  EXPECT_FALSE(b.gpu_note.empty());
  EXPECT_EQ(b.primary_rays, 24u * 20u);
  EXPECT_EQ(b.cpu_baseline.total().rays, b.primary_rays + b.diffuse_rays);

  const std::vector<CullConfig> expected = bench_cpu_configs(4);
  ASSERT_EQ(b.cpu.size(), expected.size());
  const CpuResult* heat = nullptr;
  for (std::size_t i = 0; i < b.cpu.size(); ++i) {
    const CpuResult& r = b.cpu[i];
    EXPECT_EQ(short_label(r.config), short_label(expected[i]));
    EXPECT_EQ(r.mismatches, 0u) << r.name;
    EXPECT_EQ(r.total().rays, b.cpu_baseline.total().rays) << r.name;
    EXPECT_LE(r.total().intersections(), b.cpu_baseline.total().intersections()) << r.name;
    ASSERT_EQ(r.time.config_seconds.size(), 2u);
    ASSERT_EQ(r.time.baseline_seconds.size(), 2u);
    const double r0 = r.time.config_seconds[0] / r.time.baseline_seconds[0];
    const double r1 = r.time.config_seconds[1] / r.time.baseline_seconds[1];
    EXPECT_NEAR(r.time.relative, 0.5 * (r0 + r1), 1e-12) << r.name;
    // The same pairs by CPU time: every run took some.
    ASSERT_EQ(r.time.config_cpu_seconds.size(), 2u);
    ASSERT_EQ(r.time.baseline_cpu_seconds.size(), 2u);
    EXPECT_GT(r.time.config_cpu_seconds[0], 0.0);
    EXPECT_GT(r.time.baseline_cpu_seconds[1], 0.0);
    const double c0 = r.time.config_cpu_seconds[0] / r.time.baseline_cpu_seconds[0];
    const double c1 = r.time.config_cpu_seconds[1] / r.time.baseline_cpu_seconds[1];
    EXPECT_NEAR(r.time.relative_cpu, 0.5 * (c0 + c1), 1e-12) << r.name;
    if (short_label(r.config) == "R4 cb-opt lut") heat = &r;
  }
  // Raw masks with the exact ray mask cull something on fur.
  EXPECT_LT(b.cpu[1].total().intersections(), b.cpu_baseline.total().intersections());

  // The heatmaps' per-pixel costs add up to the traced totals, and culling never adds
  // work to a pixel.
  ASSERT_NE(heat, nullptr);
  EXPECT_EQ(b.cost_on_config, "R4 cb-opt lut");
  ASSERT_EQ(b.cost_off.size(), std::size_t(24 * 20));
  ASSERT_EQ(b.cost_on.size(), b.cost_off.size());
  const double off = std::accumulate(b.cost_off.begin(), b.cost_off.end(), 0.0);
  const double on = std::accumulate(b.cost_on.begin(), b.cost_on.end(), 0.0);
  EXPECT_EQ(off, double(b.cpu_baseline.total().intersections()));
  EXPECT_EQ(on, double(heat->total().intersections()));
  for (std::size_t i = 0; i < b.cost_off.size(); ++i) ASSERT_LE(b.cost_on[i], b.cost_off[i]) << "pixel " << i;

  EXPECT_EQ(b.embree.ran, embree_available());
  if (b.embree.ran) {
    EXPECT_EQ(b.embree.agreement.rays, b.primary_rays + b.diffuse_rays);
    EXPECT_EQ(b.embree.agreement.other, 0u);
    EXPECT_EQ(b.embree.seconds.size(), 2u);
  }
  EXPECT_GT(b.peak_rss_bytes, 0u);
}

TEST(BenchReport, MedianOfOddEvenAndEmptyLists) {
  EXPECT_EQ(median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_EQ(median({}), 0.0);
}

TEST(BenchReport, GeneratedSectionReplacedBetweenMarkersOnly) {
  const std::string doc = "# Title\nhand-written\n<!-- bench:begin -->\nold tables\n<!-- bench:end -->\nafter\n";
  const std::string out = replace_generated_section(doc, "new tables\n");
  EXPECT_EQ(out, "# Title\nhand-written\n<!-- bench:begin -->\nnew tables\n<!-- bench:end -->\nafter\n");
  // Idempotent, and appended with markers when there are none.
  EXPECT_EQ(replace_generated_section(out, "new tables\n"), out);
  const std::string appended = replace_generated_section("# Doc\n", "x");
  EXPECT_EQ(appended, "# Doc\n\n<!-- bench:begin -->\nx\n<!-- bench:end -->\n");
  EXPECT_THROW(replace_generated_section("a <!-- bench:begin --> b", "x"), InputError);
  EXPECT_THROW(replace_generated_section("<!-- bench:end --> <!-- bench:begin -->", "x"), InputError);
  EXPECT_THROW(
      replace_generated_section("<!-- bench:begin --> <!-- bench:begin --> <!-- bench:end -->", "x"), InputError);
}

TEST(BenchReport, CsvQuotesNamesAndFileStemsAreSafe) {
  BenchRun run;
  SceneBench s;
  s.name = "odd, \"name\"";
  s.cpu_baseline.name = "baseline";
  s.cpu_baseline.config.ray_mask = RayMaskMode::none;
  s.cpu_baseline.primary.rays = 10;
  s.cpu_baseline.primary.box_tests = 30;
  run.scenes.push_back(s);
  const auto records = test::csv_records(intersections_csv(run));
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].at("scene"), s.name);
  EXPECT_EQ(records[0].at("box_tests"), "30");
  EXPECT_EQ(file_stem("a b/c:d.e-f_g"), "a_b_c_d.e-f_g");
  EXPECT_EQ(file_stem(""), "scene");
}

TEST(ProcessMemory, PeakRssSeesATouchedAllocation) {
  const bool per_phase = reset_peak_rss();
  const std::uint64_t before = peak_rss_bytes();
  EXPECT_GT(before, 0u);
  constexpr std::size_t kBytes = 96u << 20;
  std::vector<char> block(kBytes);
  for (std::size_t i = 0; i < kBytes; i += 4096) block[i] = char(i >> 12);
  const std::uint64_t after = peak_rss_bytes();
  EXPECT_GE(after, before + (kBytes * 9) / 10) << "reset " << per_phase;
  EXPECT_NE(block[4096], 7);  // keep the block alive and touched
}

}  // namespace
}  // namespace subcull
