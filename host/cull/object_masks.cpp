#include "cull/object_masks.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/parallel.h"

namespace subcull {

namespace {

// Added to every tolerance: absorbs the build's own double rounding.
constexpr double kRounding = 1e-9;

using dvec3 = glm::dvec3;

// Grid coordinates of a world point: 0..res across the box on each axis.
struct GridFrame {
  dvec3 lo, scale;
  GridFrame(const glm::vec3& box_lo, const glm::vec3& box_hi, int res)
      : lo(box_lo), scale(double(res) / (dvec3(box_hi) - dvec3(box_lo))) {}
  dvec3 operator()(const glm::vec3& p) const { return (dvec3(p) - lo) * scale; }
};

}  // namespace

bool maskable(const glm::vec3& lo, const glm::vec3& hi) {
  return hi.x > lo.x && hi.y > lo.y && hi.z > lo.z;
}

void add_triangle(VoxelMask& mask, const glm::vec3& lo, const glm::vec3& hi, int res,
                  double tolerance, const glm::vec3& v0, const glm::vec3& v1,
                  const glm::vec3& v2) {
  const GridFrame grid(lo, hi, res);
  const dvec3 p[3] = {grid(v0), grid(v1), grid(v2)};
  const double grow = tolerance + kRounding;
  const double half = 0.5 + grow;

  // Candidate voxels: those the triangle's bounds touch (the three box-axis tests).
  int first[3], last[3];
  for (int a = 0; a < 3; ++a) {
    const double mn = std::min({p[0][a], p[1][a], p[2][a]});
    const double mx = std::max({p[0][a], p[1][a], p[2][a]});
    first[a] = std::max(0, int(std::ceil(mn - grow)) - 1);
    last[a] = std::min(res - 1, int(std::floor(mx + grow)));
    if (first[a] > last[a]) return;
  }

  // The other ten separating axes: the normal and the nine edge x box-axis products.
  // For each, the triangle's projection [tmin, tmax] and the voxel's radius; a voxel
  // with centre c is separated when dot(axis, c) lies outside [tmin - r, tmax + r].
  struct Axis {
    dvec3 n;
    double lo, hi;
  };
  Axis axes[10];
  int count = 0;
  const dvec3 e[3] = {p[1] - p[0], p[2] - p[1], p[0] - p[2]};
  auto add_axis = [&](const dvec3& n) {
    const double r = half * (std::abs(n.x) + std::abs(n.y) + std::abs(n.z));
    if (r == 0.0) return;  // a zero axis separates nothing
    const double d0 = glm::dot(n, p[0]), d1 = glm::dot(n, p[1]), d2 = glm::dot(n, p[2]);
    axes[count++] = {n, std::min({d0, d1, d2}) - r, std::max({d0, d1, d2}) + r};
  };
  add_axis(glm::cross(e[0], e[1]));
  for (const dvec3& edge : e) {
    add_axis(dvec3(0.0, -edge.z, edge.y));  // x cross edge
    add_axis(dvec3(edge.z, 0.0, -edge.x));  // y cross edge
    add_axis(dvec3(-edge.y, edge.x, 0.0));  // z cross edge
  }

  // For a fixed row (y, z) every axis test is linear in x, so the voxels that pass
  // all of them form one run [x0, x1]: solve for it instead of testing each voxel.
  for (int z = first[2]; z <= last[2]; ++z)
    for (int y = first[1]; y <= last[1]; ++y) {
      double x0 = first[0], x1 = last[0];
      for (int k = 0; k < count && x0 <= x1; ++k) {
        const dvec3& n = axes[k].n;
        const double rest = n.y * (y + 0.5) + n.z * (z + 0.5) + n.x * 0.5;
        if (n.x > 0.0) {
          x0 = std::max(x0, std::ceil((axes[k].lo - rest) / n.x));
          x1 = std::min(x1, std::floor((axes[k].hi - rest) / n.x));
        } else if (n.x < 0.0) {
          x0 = std::max(x0, std::ceil((axes[k].hi - rest) / n.x));
          x1 = std::min(x1, std::floor((axes[k].lo - rest) / n.x));
        } else if (rest < axes[k].lo || rest > axes[k].hi) {
          x1 = x0 - 1.0;
        }
      }
      if (!(x0 <= x1)) continue;  // (x0 may be huge: do not convert it)
      for (int x = int(x0); x <= int(x1); ++x) mask.set(voxel_index(res, x, y, z));
    }
}

void add_mapped_mask(VoxelMask& mask, const glm::vec3& lo, const glm::vec3& hi, int res,
                     double tolerance, const VoxelMask& inner, const glm::vec3& inner_lo,
                     const glm::vec3& inner_hi) {
  const double grow = tolerance + kRounding;
  // Per axis, the run of outer voxels that inner voxel i (closed, grown) touches, as
  // a bit set. The mapping is separable: dilate the inner mask along x, then y, then z.
  std::uint8_t span[3][kMaxGridRes];
  const GridFrame grid(lo, hi, res);
  for (int a = 0; a < 3; ++a) {
    const double base = (double(inner_lo[a]) - grid.lo[a]) * grid.scale[a];
    const double step = (double(inner_hi[a]) - double(inner_lo[a])) / res * grid.scale[a];
    for (int i = 0; i < res; ++i) {
      const double g0 = base + step * i, g1 = base + step * (i + 1);
      const int first = std::max(0, int(std::ceil(g0 - grow)) - 1);
      const int last = std::min(res - 1, int(std::floor(g1 + grow)));
      const unsigned run = ((1u << (last + 1)) - 1u) & ~((1u << first) - 1u);
      span[a][i] = first > last ? std::uint8_t(0) : std::uint8_t(run);
    }
  }
  // rows[z][y]: outer x bits; planes[z][oy]; out[oz][oy].
  std::uint8_t rows[kMaxGridRes][kMaxGridRes] = {}, planes[kMaxGridRes][kMaxGridRes] = {},
               out[kMaxGridRes][kMaxGridRes] = {};
  for (int z = 0; z < res; ++z)
    for (int y = 0; y < res; ++y)
      for (int x = 0; x < res; ++x)
        if (inner.test(voxel_index(res, x, y, z))) rows[z][y] |= span[0][x];
  for (int z = 0; z < res; ++z)
    for (int y = 0; y < res; ++y)
      if (rows[z][y])
        for (int oy = 0; oy < res; ++oy)
          if (span[1][y] >> oy & 1u) planes[z][oy] |= rows[z][y];
  for (int z = 0; z < res; ++z)
    for (int oy = 0; oy < res; ++oy)
      if (planes[z][oy])
        for (int oz = 0; oz < res; ++oz)
          if (span[2][z] >> oz & 1u) out[oz][oy] |= planes[z][oy];
  for (int oz = 0; oz < res; ++oz)
    for (int oy = 0; oy < res; ++oy)
      for (int ox = 0; ox < res; ++ox)
        if (out[oz][oy] >> ox & 1u) mask.set(voxel_index(res, ox, oy, oz));
}

namespace {

VoxelMask exact_mask(const WideBvh& bvh, const gpu::BvhChild& child, int res, double tolerance) {
  if (!maskable(child.lo, child.hi)) return VoxelMask::all_set(res);
  VoxelMask mask;
  const TriangleRange range = subtree_triangles(bvh, child.ref);
  for (std::uint32_t t = range.first; t < range.first + range.count; ++t) {
    const gpu::Triangle& tri = bvh.triangles[t];
    add_triangle(mask, child.lo, child.hi, res, tolerance, tri.v0, tri.v1, tri.v2);
  }
  return mask;
}

// Post-order over the tree: a record's descendants are final before it is.
struct ApproxBuilder {
  const WideBvh& bvh;
  int res, depth;
  double tolerance;
  std::vector<VoxelMask>& masks;

  // ORs into `mask` (grid of `target`) the masks `levels` node levels below `ref`.
  void gather(VoxelMask& mask, const gpu::BvhChild& target, std::uint32_t ref, int levels) {
    const std::uint32_t first = gpu::inner_first(ref), n = gpu::inner_count(ref);
    for (std::uint32_t c = first; c < first + n; ++c) {
      const gpu::BvhChild& child = bvh.children[c];
      if (levels > 1 && !gpu::is_leaf(child.ref))
        gather(mask, target, child.ref, levels - 1);
      else
        add_mapped_mask(mask, target.lo, target.hi, res, tolerance, masks[c], child.lo, child.hi);
    }
  }

  void build(std::uint32_t record) {
    const gpu::BvhChild& child = bvh.children[record];
    if (gpu::is_leaf(child.ref)) {
      masks[record] = exact_mask(bvh, child, res, tolerance);
      return;
    }
    const std::uint32_t first = gpu::inner_first(child.ref), n = gpu::inner_count(child.ref);
    for (std::uint32_t c = first; c < first + n; ++c) build(c);
    if (!maskable(child.lo, child.hi)) {
      masks[record] = VoxelMask::all_set(res);
      return;
    }
    VoxelMask mask;
    gather(mask, child, child.ref, depth);
    masks[record] = mask;
  }
};

}  // namespace

std::vector<VoxelMask> build_object_masks(const WideBvh& bvh, const ObjectMaskOptions& options) {
  if (options.res < 2 || options.res > kMaxGridRes)
    throw InputError("mask resolution must be 2.." + std::to_string(kMaxGridRes) + ", got " +
                     std::to_string(options.res));
  if (options.build == MaskBuild::approx && options.approx_depth < 1)
    throw InputError("approximation depth must be at least 1");
  std::vector<VoxelMask> masks(bvh.children.size());
  if (options.build == MaskBuild::exact) {
    parallel_for(masks.size(), 256, options.threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
      for (std::size_t i = b; i < e; ++i)
        masks[i] = exact_mask(bvh, bvh.children[i], options.res, options.tolerance);
    });
    return masks;
  }
  // Approximated: each root child's subtree is independent; build them in parallel.
  const std::uint32_t first = gpu::inner_first(bvh.root), n = gpu::inner_count(bvh.root);
  ApproxBuilder builder{bvh, options.res, options.approx_depth, options.tolerance, masks};
  // Split the work below the root's grandchildren so two threads have enough tasks.
  std::vector<std::uint32_t> tasks;
  for (std::uint32_t c = first; c < first + n; ++c) {
    const gpu::BvhChild& child = bvh.children[c];
    if (gpu::is_leaf(child.ref)) {
      tasks.push_back(c);
      continue;
    }
    for (std::uint32_t g = gpu::inner_first(child.ref); g < gpu::inner_first(child.ref) + gpu::inner_count(child.ref); ++g)
      tasks.push_back(g);
  }
  parallel_for(tasks.size(), 1, options.threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    for (std::size_t i = b; i < e; ++i) builder.build(tasks[i]);
  });
  // The root's children last: their descendants are now final.
  for (std::uint32_t c = first; c < first + n; ++c) {
    const gpu::BvhChild& child = bvh.children[c];
    if (gpu::is_leaf(child.ref) || !maskable(child.lo, child.hi)) {
      if (!gpu::is_leaf(child.ref)) masks[c] = VoxelMask::all_set(options.res);
      continue;
    }
    VoxelMask mask;
    builder.gather(mask, child, child.ref, options.approx_depth);
    masks[c] = mask;
  }
  return masks;
}

}  // namespace subcull
