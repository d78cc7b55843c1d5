// cpu_render_test.cpp: the CPU renderer's image depends on the scene and the settings
// alone: not on how many threads share its rows, nor on culling.
#include <gtest/gtest.h>

#include "render_test_support.h"

namespace subcull {
namespace {

TEST(CpuRender, TheImageAndCountersDoNotDependOnTheThreadCountNorOnCulling) {
  ProceduralOptions small;
  small.strands = 800;
  const Scene scene = make_default_scene(small);
  const WideBvh bvh = build_wide_bvh(scene);
  CullConfig config;
  config.res = 4;
  const CullData cull = build_cull_data(bvh, config);
  RenderSettings st;
  st.width = 37;  // rows and threads that do not divide evenly
  st.height = 23;
  st.spp = 2;
  st.max_depth = 4;
  st.seed = 9;
  st.threads = 1;
  const RenderResult one = render_cpu(scene, bvh, st);
  const RenderResult one_culled = render_cpu(scene, bvh, st, {}, &cull);
  ASSERT_GT(one.counters[gpu::SC_RAY_KIND_SHADOW].rays, 0u);
  EXPECT_TRUE(test::bit_identical(one.image, one_culled.image)) << "culling changed the image";
  EXPECT_GT(one_culled.counters[gpu::SC_RAY_KIND_PRIMARY].children_culled, 0u);
  EXPECT_LT(one_culled.counters[gpu::SC_RAY_KIND_PRIMARY].intersections(),
            one.counters[gpu::SC_RAY_KIND_PRIMARY].intersections());
  for (std::uint32_t threads : {2u, 3u, 7u}) {
    SCOPED_TRACE(std::to_string(threads) + " threads");
    st.threads = threads;
    const RenderResult r = render_cpu(scene, bvh, st);
    const RenderResult c = render_cpu(scene, bvh, st, {}, &cull);
    EXPECT_TRUE(test::bit_identical(r.image, one.image));
    EXPECT_TRUE(test::bit_identical(c.image, one.image));
    EXPECT_EQ(r.cost, one.cost);
    EXPECT_EQ(c.cost, one_culled.cost);
    for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) {
      EXPECT_EQ(r.counters[k], one.counters[k]) << "ray kind " << k;
      EXPECT_EQ(c.counters[k], one_culled.counters[k]) << "ray kind " << k;
    }
  }
}

}  // namespace
}  // namespace subcull
