// Property tests: culling never removes a child whose box holds a triangle the ray
// hits. Random boxes (thin, flat, huge, tiny), triangles (on faces, axis-aligned,
// slivers) and rays (grazing, axis-aligned, starting inside, aimed at edges and
// vertices), with the traversal's own float slab and triangle tests deciding the hit.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "cull/culling.h"
#include "cull/object_masks.h"
#include "scene/scene.h"
#include "trace/traversal.h"
#include "trace/triangle_test.h"

namespace subcull {
namespace {

struct Trial {
  gpu::BvhChild box;     // the child that holds the triangle
  gpu::BvhChild parent;  // a box around it, for the approximated (mapped) mask
  glm::vec3 v[3];
  gpu::Ray ray;
};

class TrialGenerator {
 public:
  explicit TrialGenerator(std::uint64_t seed) : rng_(seed) {}

  Trial next() {
    Trial t;
    const float scale = std::pow(10.0f, uniform(-3.0f, 3.0f));
    const float offset_scale = chance(0.2) ? 1e5f : chance(0.5) ? 100.0f : 0.0f;
    const glm::vec3 base(uniform(-1, 1) * offset_scale, uniform(-1, 1) * offset_scale,
                         uniform(-1, 1) * offset_scale);
    // A triangle in a unit cube, then placed; special shapes half of the time.
    glm::vec3 u[3];
    for (auto& p : u) p = {uniform(0, 1), uniform(0, 1), uniform(0, 1)};
    const double shape = uniform(0, 1);
    if (shape < 0.15) {  // vertices snapped onto faces, edges and corners
      for (auto& p : u)
        for (int a = 0; a < 3; ++a)
          if (chance(0.4)) p[a] = chance(0.5) ? 0.0f : 1.0f;
    } else if (shape < 0.25) {  // axis-aligned: all on one plane
      const int a = int(uniform(0, 3)) % 3;
      const float c = chance(0.5) ? uniform(0, 1) : float(int(uniform(0, 5))) / 4.0f;
      for (auto& p : u) p[a] = c;
    } else if (shape < 0.35) {  // sliver
      u[2] = u[0] + (u[1] - u[0]) * uniform(0, 1) + glm::vec3(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)) * 1e-4f;
      u[2] = glm::clamp(u[2], 0.0f, 1.0f);
    }
    glm::vec3 extent(scale);
    for (int a = 0; a < 3; ++a)
      if (chance(0.2)) extent[a] *= chance(0.5) ? 1e-3f : 0.05f;  // thin boxes
    for (int k = 0; k < 3; ++k) t.v[k] = base + u[k] * extent;

    // The child box: the triangle's own bounds (as the BVH makes them), or larger.
    Aabb b;
    for (const auto& p : t.v) b.grow(p);
    if (chance(0.5)) {
      for (int a = 0; a < 3; ++a) {
        b.lo[a] -= chance(0.5) ? uniform(0, 1) * scale : 0.0f;
        b.hi[a] += chance(0.5) ? uniform(0, 1) * scale : 0.0f;
      }
    }
    t.box = {b.lo, 0u, b.hi, 0u};
    Aabb p = b;
    for (int a = 0; a < 3; ++a) {
      p.lo[a] -= chance(0.5) ? uniform(0, 2) * scale : 0.0f;
      p.hi[a] += chance(0.5) ? uniform(0, 2) * scale : 0.0f;
    }
    t.parent = {p.lo, 0u, p.hi, 0u};

    // A ray aimed at a point of the triangle: inside, on an edge or at a vertex.
    float w1 = uniform(0, 1), w2 = uniform(0, 1);
    if (w1 + w2 > 1.0f) w1 = 1.0f - w1, w2 = 1.0f - w2;
    const double where = uniform(0, 1);
    if (where < 0.15) w2 = 0.0f;
    else if (where < 0.22) w1 = 0.0f, w2 = 0.0f;
    const glm::vec3 target = t.v[0] + w1 * (t.v[1] - t.v[0]) + w2 * (t.v[2] - t.v[0]);
    glm::vec3 dir(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    const double kind = uniform(0, 1);
    if (kind < 0.1) {  // axis-aligned
      dir = glm::vec3(0.0f);
      dir[int(uniform(0, 3)) % 3] = chance(0.5) ? 1.0f : -1.0f;
    } else if (kind < 0.3) {  // grazing a face
      dir[int(uniform(0, 3)) % 3] *= chance(0.5) ? 1e-4f : 0.0f;
    }
    if (glm::length(dir) == 0.0f) dir = {1, 0, 0};
    dir = glm::normalize(dir);
    const float dist = chance(0.3) ? uniform(0, 1) * scale : std::pow(10.0f, uniform(0, 3)) * scale;
    // Sometimes the segment starts on the way (tmin > 0): past the entry of a box, or
    // inside a thin box's grown mask grid.
    const float tmin = chance(0.2) ? uniform(0, 1) * dist : 0.0f;
    t.ray = {target - dir * dist, tmin, dir, std::numeric_limits<float>::infinity()};
    return t;
  }

 private:
  float uniform(float a, float b) { return std::uniform_real_distribution<float>(a, b)(rng_); }
  bool chance(double p) { return std::uniform_real_distribution<double>(0, 1)(rng_) < p; }
  std::mt19937_64 rng_;
};

std::string describe(const Trial& t, float th) {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "\nbox (%.9g %.9g %.9g)-(%.9g %.9g %.9g)\ntri (%.9g %.9g %.9g) (%.9g %.9g %.9g) "
                "(%.9g %.9g %.9g)\nray o (%.9g %.9g %.9g) d (%.9g %.9g %.9g) tmin %.9g hit %.9g\n",
                t.box.lo.x, t.box.lo.y, t.box.lo.z, t.box.hi.x, t.box.hi.y, t.box.hi.z, t.v[0].x,
                t.v[0].y, t.v[0].z, t.v[1].x, t.v[1].y, t.v[1].z, t.v[2].x, t.v[2].y, t.v[2].z,
                t.ray.origin.x, t.ray.origin.y, t.ray.origin.z, t.ray.dir.x, t.ray.dir.y, t.ray.dir.z,
                t.ray.tmin, th);
  return buf;
}

struct Tally {
  std::uint64_t hits = 0, lut_checked = 0, dda_checked = 0, approx_checked = 0;
  std::uint64_t grown_checked = 0;  // LUT checks on a mask grid grown from a thin box
};

void run_trials(int res, std::uint64_t trials, Tally& tally) {
  CullData cull;
  cull.config.res = res;
  cull.lut = build_ray_mask_lut({res, 0});
  const double tol = cull.config.tolerance;
  CullData dda = cull;
  dda.config.ray_mask = RayMaskMode::dda;
  const WideBvh no_bvh;
  TrialGenerator gen(0x5eed0000u + std::uint64_t(res));

  for (std::uint64_t n = 0; n < trials; ++n) {
    const Trial t = gen.next();
    // Loading drops triangles of no area, which the triangle test may still report hit
    // (the float shear can part collinear vertices): the traversal never meets them.
    if (zero_area(t.v[0], t.v[1], t.v[2])) continue;
    const WatertightRay wray(t.ray.origin, t.ray.dir);
    float th, u, v;
    if (!intersect_triangle(wray, t.v[0], t.v[1], t.v[2], t.ray.tmin, t.ray.tmax, th, u, v))
      continue;
    ++tally.hits;
    const SlabRay slab(t.ray);
    float t0, t1;
    ASSERT_TRUE(intersect_box(slab, t.box, t.ray.tmin, t.ray.tmax, t0, t1))
        << "box test lost a hit, trial " << n;
    // The object mask lies in the child's mask grid, the box itself unless it is thin.
    const Aabb grid = mask_grid_box(t.box);
    ASSERT_TRUE(grid.contains(Aabb{t.box.lo, t.box.hi})) << "trial " << n;
    if (!maskable(grid)) continue;

    VoxelMask object;
    add_triangle(object, grid.lo, grid.hi, res, tol, t.v[0], t.v[1], t.v[2]);
    ASSERT_TRUE(object.any()) << "triangle set no voxel, trial " << n;
    // A leaf's triangles are voxelized side by side, in float up to R = 4: that mask
    // must hold every voxel of this one, so the checks below hold for it too.
    const GridTriangle side_by_side{grid.lo, grid.hi, t.v[0], t.v[1], t.v[2]};
    VoxelMask leaf;
    voxelize_triangles(std::span(&side_by_side, 1), res, tol, std::span(&leaf, 1));
    ASSERT_TRUE(object.subset_of(leaf)) << "float voxelizer dropped a voxel, R=" << res << " trial " << n
                                        << describe(t, th);

    // The ray mask is the segment's from the grid's entry (or tmin) to its exit: it
    // does not depend on a closer bound found before (tmax), which a float hit
    // distance of a sliver could put before the true hit.
    VoxelMask lut_mask, dda_mask;
    const bool lut_ok = RayCuller(no_bvh, cull, t.ray).ray_mask(t.box, lut_mask);
    const bool dda_ok = RayCuller(no_bvh, dda, t.ray).ray_mask(t.box, dda_mask);
    if (lut_ok) {
      ++tally.lut_checked;
      tally.grown_checked += has_grown_grid(t.box);
      ASSERT_TRUE(lut_mask.intersects(object)) << "LUT culled a hit, R=" << res << " trial " << n << describe(t, th);
    }
    if (dda_ok) {
      ++tally.dda_checked;
      ASSERT_TRUE(dda_mask.intersects(object))
          << "DDA culled a hit, R=" << res << " trial " << n << describe(t, th) << " dda " << std::hex
          << dda_mask.words[0] << " obj " << object.words[0];
    }

    // The approximated mask of the parent box (the child's mask mapped onto it).
    const Aabb parent_grid = mask_grid_box(t.parent);
    if (!maskable(parent_grid)) continue;
    VoxelMask mapped;
    add_mapped_mask(mapped, parent_grid.lo, parent_grid.hi, res, tol, object, grid.lo, grid.hi);
    VoxelMask direct;
    add_triangle(direct, parent_grid.lo, parent_grid.hi, res, tol, t.v[0], t.v[1], t.v[2]);
    ASSERT_TRUE(direct.subset_of(mapped)) << "mapped mask misses an exact voxel, trial " << n;
    float p0, p1;
    ASSERT_TRUE(intersect_box(slab, t.parent, t.ray.tmin, t.ray.tmax, p0, p1));
    VoxelMask ray_mask;
    if (RayCuller(no_bvh, cull, t.ray).ray_mask(t.parent, ray_mask)) {
      ++tally.approx_checked;
      ASSERT_TRUE(ray_mask.intersects(mapped)) << "approximated mask culled a hit, trial " << n;
    }
  }
}

class Conservative : public ::testing::TestWithParam<int> {};

TEST_P(Conservative, MillionRandomHitsAreNeverCulled) {
  Tally tally;
  run_trials(GetParam(), 1'000'000, tally);
  std::printf("R=%d: %llu hits, %llu LUT checks (%llu on grown grids), %llu DDA, %llu mapped\n", GetParam(),
              (unsigned long long)tally.hits, (unsigned long long)tally.lut_checked,
              (unsigned long long)tally.grown_checked, (unsigned long long)tally.dda_checked,
              (unsigned long long)tally.approx_checked);
  // The trials must mostly exercise the tables, not fall to the precision guard, and
  // many must be on the grids of thin and flat boxes.
  EXPECT_GT(tally.hits, 700'000u);
  EXPECT_GT(tally.lut_checked, tally.hits * 2 / 3);
  EXPECT_GT(tally.dda_checked, tally.hits * 2 / 3);
  EXPECT_GT(tally.grown_checked, tally.hits / 20);
  EXPECT_GT(tally.approx_checked, tally.hits / 2);
}

INSTANTIATE_TEST_SUITE_P(Res, Conservative, ::testing::Values(4, 6));

// The table's promise, checked against the exact walk: every voxel that a segment
// between a point of one cell and a point of another touches is in their row.
// (On real rays the two can differ where float rounding moves an end across a cell
// boundary; the tolerance argument covers that, and the trials above test it.)
class LutContainsDda : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(LutContainsDda, EverySegmentBetweenTwoCells) {
  const auto [res, face_res] = GetParam();
  const RayMaskLut lut = build_ray_mask_lut({res, face_res});
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const glm::vec3 lo(0.0f), hi(1.0f);
  auto point_in = [&](bool inner, int cell) {
    glm::dvec3 clo, chi;
    if (inner) inner_cell_bounds(lut.face_res, cell, clo, chi);
    else face_cell_bounds(lut.face_res, cell, clo, chi);
    glm::dvec3 p;
    for (int a = 0; a < 3; ++a)
      p[a] = glm::clamp(clo[a] + (chi[a] - clo[a]) * unit(rng), 0.0, 1.0);
    return p;
  };
  const int fc = lut.face_cells(), ic = lut.inner_cells();
  std::uint64_t nonempty = 0;
  for (int n = 0; n < 500'000; ++n) {
    const bool inner = n % 4 == 0;
    const int a = int(unit(rng) * (inner ? ic : fc)) % (inner ? ic : fc);
    const int b = int(unit(rng) * fc) % fc;
    const VoxelMask& row = inner ? lut.inner_face[std::size_t(a) * fc + b] : lut.face_face[std::size_t(a) * fc + b];
    const VoxelMask walk = dda_ray_mask(lo, hi, res, point_in(inner, a), point_in(false, b));
    ASSERT_TRUE(walk.subset_of(row)) << "R=" << res << " cells " << a << " -> " << b;
    nonempty += walk.any();
  }
  EXPECT_EQ(nonempty, 500'000u);
}

INSTANTIATE_TEST_SUITE_P(ResAndFaceCells, LutContainsDda,
                         ::testing::Values(std::pair{4, 4}, std::pair{4, 8}, std::pair{6, 6}));

}  // namespace
}  // namespace subcull
