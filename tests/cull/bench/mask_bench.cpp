// mask_bench.cpp: the CPU time of the object-mask builds against the BVH build on one
// thread, for A/B comparisons of the mask builder. A benchmark: it prints, and checks
// only that every repeat of a build gives the same masks.
//
//   subcull_mask_bench SCENE [RES] [REPEATS] [BUILD,BUILD...]
//
// Defaults: R = 4, 7 repeats. The BVH build, the exact, approx1 and approx2 mask builds,
// the exact and approx1 masks with the optimized codebook (1 byte per child, as the
// construction target is stated: build_cull_data()), and the optimized codebook alone
// on the exact masks (its inputs, the build and the encoding, as build_cull_data()
// times them) run interleaved, `threads = 1`;
// the figures are medians of the thread's CPU time (not wall time: this machine is
// shared, and CPU time moves far less).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "common/error.h"
#include "cull/culling.h"
#include "cull/object_masks.h"
#include "scene/scene.h"

using namespace subcull;

namespace {

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: subcull_mask_bench SCENE [RES] [REPEATS] [BUILD,BUILD...]\n");
    return 2;
  }
  try {
    const int res = argc > 2 ? std::atoi(argv[2]) : 4;
    const int repeats = argc > 3 ? std::max(1, std::atoi(argv[3])) : 7;
    const Scene scene = load_scene(argv[1]);
    const BvhBuildOptions bvh_options{.threads = 1};
    const WideBvh bvh = build_wide_bvh(scene, bvh_options);

    struct Build {
      std::string name;
      std::function<void()> run;
      std::vector<double> seconds;
    };
    MaskArray first_masks[3];
    auto mask_build = [&](int k, ObjectMaskOptions options) {
      return [&, k, options] {
        MaskArray masks = build_object_masks(bvh, options);
        if (first_masks[k].empty()) first_masks[k] = std::move(masks);
        else if (masks != first_masks[k]) throw RuntimeError("a repeated mask build gave other masks");
      };
    };
    std::vector<Build> builds;
    builds.push_back({"bvh", [&] { (void)build_wide_bvh(scene, bvh_options); }, {}});
    builds.push_back({"exact", mask_build(0, {.res = res, .threads = 1}), {}});
    for (int depth : {1, 2}) {
      const ObjectMaskOptions approx{.res = res, .build = MaskBuild::approx, .approx_depth = depth, .threads = 1};
      builds.push_back({"approx" + std::to_string(depth), mask_build(depth, approx), {}});
    }
    // The leaves' part of approx1: each leaf triangle in its leaf's grid, voxelized one
    // by one and side by side (voxelize_triangles()).
    std::vector<GridTriangle> leaf_triangles;
    for (const gpu::BvhChild& child : bvh.children) {
      if (!gpu::is_leaf(child.ref)) continue;
      const Aabb g = mask_grid_box(child);
      const std::uint32_t first = gpu::leaf_first(child.ref);
      for (std::uint32_t t = first; t < first + gpu::leaf_count(child.ref); ++t)
        leaf_triangles.push_back({g.lo, g.hi, bvh.triangles[t].v0, bvh.triangles[t].v1, bvh.triangles[t].v2});
    }
    std::vector<VoxelMask> leaf_triangle_masks(leaf_triangles.size());
    builds.push_back({"leaf tris", [&] {
                        for (std::size_t k = 0; k < leaf_triangles.size(); ++k) {
                          const GridTriangle& t = leaf_triangles[k];
                          leaf_triangle_masks[k] = VoxelMask{};
                          add_triangle(leaf_triangle_masks[k], t.lo, t.hi, res, kMaskTolerance, t.v0, t.v1, t.v2);
                        }
                      }, {}});
    builds.push_back({"leaf lanes", [&] {
                        voxelize_triangles(leaf_triangles, res, kMaskTolerance, leaf_triangle_masks);
                      }, {}});
    for (MaskBuild build : {MaskBuild::exact, MaskBuild::approx})
      for (CodebookKind kind : {CodebookKind::optimized, CodebookKind::frequency}) {
        if (build == MaskBuild::exact && kind == CodebookKind::frequency) continue;
        CullConfig config;  // the table
        config.res = res;
        config.build = build;
        config.codebook = kind;
        builds.push_back({std::string(build == MaskBuild::exact ? "exact" : "approx1") +
                              (kind == CodebookKind::optimized ? "+cb" : "+freq"),
                          [&bvh, config] { (void)build_cull_data(bvh, config, 1); }, {}});
      }
    // The codebooks alone, on the masks of "exact" and "approx1" (built once here, so
    // that a list of builds can leave those out).
    builds[1].run();
    builds[2].run();
    builds.push_back({"codebook", [&] {
                        const CodebookData data = codebook_data(bvh, res);
                        const CodebookInput input = data.input(first_masks[0]);
                        const Codebook book = build_codebook(input, res, CodebookKind::optimized, 1);
                        (void)encode_masks(book, input, 1);
                      }, {}});
    // The frequency codebook on approx1's masks, its tables and its encoding apart.
    const CodebookData freq_data = codebook_data(bvh, res, 0, CodebookKind::frequency);
    Codebook freq_book = build_codebook(freq_data.input(first_masks[1]), res, CodebookKind::frequency, 1);
    builds.push_back({"freq table", [&] {
                        freq_book = build_codebook(freq_data.input(first_masks[1]), res, CodebookKind::frequency, 1);
                      }, {}});
    builds.push_back({"freq codes", [&] { (void)encode_masks(freq_book, freq_data.input(first_masks[1]), 1); }, {}});
    builds.push_back({"freq both", [&] {
                        (void)build_coded_masks(freq_data.input(first_masks[1]), res, CodebookKind::frequency, 1);
                      }, {}});
    (void)build_cull_data(bvh, CullConfig{.res = res}, 1);  // builds the process's ray-mask table once
    // A fourth argument keeps the builds whose names it lists (comma separated), e.g. for perf.
    if (argc > 4) {
      const std::string keep = std::string(",") + argv[4] + ",";
      std::erase_if(builds, [&](const Build& b) { return b.name != "bvh" && keep.find("," + b.name + ",") == std::string::npos; });
    }
    for (int r = 0; r < repeats; ++r)
      for (Build& b : builds) {
        const double start = thread_cpu_seconds();
        b.run();
        b.seconds.push_back(thread_cpu_seconds() - start);
      }
    const double bvh_seconds = median(builds[0].seconds);
    std::printf("%s: %zu triangles, %zu child records, R = %d, one thread, median of %d (CPU s)\n", argv[1],
                bvh.triangles.size(), bvh.children.size(), res, repeats);
    for (const Build& b : builds)
      std::printf("  %-10s %8.4f s  %6.1f%% of the BVH build  %6.0f ns per triangle\n", b.name.c_str(),
                  median(b.seconds), 100.0 * median(b.seconds) / bvh_seconds,
                  1e9 * median(b.seconds) / double(bvh.triangles.size()));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "subcull_mask_bench: %s\n", e.what());
    return 1;
  }
}
