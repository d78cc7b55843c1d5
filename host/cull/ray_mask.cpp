#include "cull/ray_mask.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "common/error.h"
#include "common/parallel.h"

namespace subcull {

using dvec3 = glm::dvec3;

std::size_t RayMaskLut::packed_bytes() const {
  return mask_row_bytes(res) * (face_face.size() + inner_face.size());
}

void face_cell_bounds(int face_res, int cell, dvec3& lo, dvec3& hi) {
  constexpr double kThickness = 1.0 / 1024.0;  // well inside the first voxel layer
  const int j = cell % face_res, i = (cell / face_res) % face_res, face = cell / (face_res * face_res);
  const int axis = face >> 1, side = face & 1;
  const int b = (axis + 1) % 3, c = (axis + 2) % 3;
  const double cs = 1.0 / face_res;
  lo[axis] = side - kThickness;
  hi[axis] = side + kThickness;
  lo[b] = i * cs;
  hi[b] = (i + 1) * cs;
  lo[c] = j * cs;
  hi[c] = (j + 1) * cs;
}

void inner_cell_bounds(int face_res, int cell, dvec3& lo, dvec3& hi) {
  const double cs = 1.0 / face_res;
  const int k[3] = {cell % face_res, (cell / face_res) % face_res, cell / (face_res * face_res)};
  for (int a = 0; a < 3; ++a) {
    lo[a] = k[a] * cs;
    hi[a] = (k[a] + 1) * cs;
  }
}

namespace {

// conv(A u B) = union over s in [0, 1] of the box (1 - s) A + s B. On one axis that box
// overlaps the open interval (vlo, vhi) when lo(s) < vhi and hi(s) > vlo: two linear
// inequalities in s, whose solutions form the open interval returned here.
struct SInterval {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
};

SInterval axis_interval(double alo, double ahi, double blo, double bhi, double vlo, double vhi) {
  SInterval s;
  auto less_than = [&s](double a, double b, double c) {  // a + s * b < c
    if (b > 0.0) s.hi = std::min(s.hi, (c - a) / b);
    else if (b < 0.0) s.lo = std::max(s.lo, (c - a) / b);
    else if (!(a < c)) s.hi = -std::numeric_limits<double>::infinity();
  };
  less_than(alo, blo - alo, vhi);    // lo(s) < vhi
  less_than(-ahi, ahi - bhi, -vlo);  // hi(s) > vlo
  return s;
}

// Some s in [0, 1] lies in all three open intervals.
bool feasible(const SInterval& x, const SInterval& y, const SInterval& z) {
  const double lo = std::max({x.lo, y.lo, z.lo}), hi = std::min({x.hi, y.hi, z.hi});
  return lo < hi && lo < 1.0 && hi > 0.0;
}

}  // namespace

bool hull_meets_open_box(const dvec3& alo, const dvec3& ahi, const dvec3& blo, const dvec3& bhi,
                         const dvec3& vlo, const dvec3& vhi) {
  SInterval s[3];
  for (int k = 0; k < 3; ++k) s[k] = axis_interval(alo[k], ahi[k], blo[k], bhi[k], vlo[k], vhi[k]);
  return feasible(s[0], s[1], s[2]);
}

namespace {

// The row for cells A and B: per axis the s-interval of each voxel slab, then one
// feasibility test per voxel.
VoxelMask hull_row(int res, const dvec3& alo, const dvec3& ahi, const dvec3& blo,
                   const dvec3& bhi) {
  SInterval slab[3][kMaxGridRes];
  const double vs = 1.0 / res;
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < res; ++i)
      slab[k][i] = axis_interval(alo[k], ahi[k], blo[k], bhi[k], i * vs, (i + 1) * vs);
  VoxelMask row;
  for (int z = 0; z < res; ++z)
    for (int y = 0; y < res; ++y)
      for (int x = 0; x < res; ++x)
        if (feasible(slab[0][x], slab[1][y], slab[2][z])) row.set(voxel_index(res, x, y, z));
  return row;
}

}  // namespace

RayMaskLut build_ray_mask_lut(const RayMaskLutOptions& options) {
  RayMaskLut lut;
  lut.res = options.res;
  lut.face_res = options.face_res ? options.face_res : options.res;
  if (lut.res < 2 || lut.res > kMaxGridRes || lut.face_res < 1 || lut.face_res > 4 * kMaxGridRes)
    throw InputError("ray-mask table: resolution R must be 2.." + std::to_string(kMaxGridRes) +
                     " and face cells 1.." + std::to_string(4 * kMaxGridRes));

  const int fc = lut.face_cells(), ic = lut.inner_cells();
  lut.face_face.resize(std::size_t(fc) * fc);
  lut.inner_face.resize(std::size_t(ic) * fc);
  auto cell_bounds = [&](bool inner, int cell, dvec3& lo, dvec3& hi) {
    if (inner) inner_cell_bounds(lut.face_res, cell, lo, hi);
    else face_cell_bounds(lut.face_res, cell, lo, hi);
  };
  // One task per (table, first cell): fills that row block.
  struct Block {
    std::vector<VoxelMask>* table;
    bool first_inner, second_inner;
    int first, seconds;
  };
  std::vector<Block> blocks;
  for (int c = 0; c < fc; ++c) blocks.push_back({&lut.face_face, false, false, c, fc});
  for (int c = 0; c < ic; ++c) blocks.push_back({&lut.inner_face, true, false, c, fc});
  parallel_for(blocks.size(), 4, 0, [&](std::size_t b, std::size_t e, std::uint32_t) {
    for (std::size_t k = b; k < e; ++k) {
      const Block& blk = blocks[k];
      dvec3 alo, ahi, blo, bhi;
      cell_bounds(blk.first_inner, blk.first, alo, ahi);
      VoxelMask* rows = blk.table->data() + std::size_t(blk.first) * blk.seconds;
      for (int second = 0; second < blk.seconds; ++second) {
        cell_bounds(blk.second_inner, second, blo, bhi);
        rows[second] = hull_row(lut.res, alo, ahi, blo, bhi);
      }
    }
  });
  return lut;
}

WeightedRows sample_row_weights(const RayMaskLut& lut, int samples) {
  std::unordered_map<VoxelMask, std::size_t, VoxelMaskHash> index;
  WeightedRows out;
  std::uint64_t state = 0x2545F4914F6CDD1Dull;
  auto uniform = [&state]() {  // xorshift64*, in [0, 1)
    state ^= state >> 12, state ^= state << 25, state ^= state >> 27;
    return double((state * 0x2545F4914F6CDD1Dull) >> 11) * (1.0 / 9007199254740992.0);
  };
  const int fc = lut.face_cells();
  int taken = 0;
  while (taken < samples) {
    // An isotropic direction.
    const double z = 2.0 * uniform() - 1.0, phi = 6.283185307179586 * uniform();
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const dvec3 d(r * std::cos(phi), r * std::sin(phi), z);
    const bool inner = taken % 4 == 3;
    dvec3 o;
    if (inner) {
      o = dvec3(uniform(), uniform(), uniform());
    } else {
      // A point on the plane through the centre normal to d, uniform over a square
      // that covers the cube's shadow: uniform line measure once misses are dropped.
      dvec3 t = std::abs(d.x) < 0.9 ? glm::normalize(glm::cross(d, dvec3(1, 0, 0)))
                                    : glm::normalize(glm::cross(d, dvec3(0, 1, 0)));
      const dvec3 b = glm::cross(d, t);
      o = dvec3(0.5) + (uniform() - 0.5) * 2.0 * t + (uniform() - 0.5) * 2.0 * b - 2.0 * d;
    }
    double t0 = inner ? 0.0 : -1e30, t1 = 1e30;
    int entry_axis = 0, exit_axis = 0;
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) continue;
      double n = (0.0 - o[a]) / d[a], f = (1.0 - o[a]) / d[a];
      if (n > f) std::swap(n, f);
      if (n > t0) t0 = n, entry_axis = a;
      if (f < t1) t1 = f, exit_axis = a;
    }
    if (!(t0 < t1)) continue;
    const glm::vec3 p0(o + t0 * d), p1(o + t1 * d);
    const int exit_cell = face_cell(lut.face_res, exit_axis * 2 + (d[exit_axis] > 0.0 ? 1 : 0), p1);
    const VoxelMask& row =
        inner ? lut.inner_face[std::size_t(inner_cell(lut.face_res, p0)) * fc + exit_cell]
              : lut.face_face[std::size_t(face_cell(lut.face_res, entry_axis * 2 + (d[entry_axis] > 0.0 ? 0 : 1), p0)) * fc +
                              exit_cell];
    auto [it, fresh] = index.try_emplace(row, out.rows.size());
    if (fresh) out.rows.push_back(row), out.counts.push_back(0);
    ++out.counts[it->second];
    ++taken;
  }
  out.samples = std::uint32_t(samples);
  return out;
}

VoxelMask dda_ray_mask(const glm::vec3& lo, const glm::vec3& hi, int res, const dvec3& p0,
                       const dvec3& p1, double tolerance) {
  // Grid coordinates 0..res; the segment is clamped into the grid.
  const dvec3 scale = double(res) / (dvec3(hi) - dvec3(lo));
  const dvec3 g0 = glm::clamp((p0 - dvec3(lo)) * scale, 0.0, double(res));
  const dvec3 g1 = glm::clamp((p1 - dvec3(lo)) * scale, 0.0, double(res));
  const dvec3 d = g1 - g0;

  // The walk: from the voxel of g0, step across whichever boundary comes first.
  VoxelMask walked;
  int cell[3], step[3];
  double t_max[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    cell[a] = std::clamp(int(std::floor(g0[a])), 0, res - 1);
    if (d[a] > 0.0) {
      step[a] = 1;
      t_delta[a] = 1.0 / d[a];
      t_max[a] = (cell[a] + 1 - g0[a]) / d[a];
    } else if (d[a] < 0.0) {
      step[a] = -1;
      t_delta[a] = -1.0 / d[a];
      t_max[a] = (cell[a] - g0[a]) / d[a];
    } else {
      step[a] = 0;
      t_delta[a] = t_max[a] = std::numeric_limits<double>::infinity();
    }
  }
  for (;;) {
    walked.set(voxel_index(res, cell[0], cell[1], cell[2]));
    const int a = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    if (t_max[a] > 1.0) break;
    cell[a] += step[a];
    t_max[a] += t_delta[a];
    if (cell[a] < 0 || cell[a] >= res) break;
  }

  // Where the walk passes a boundary at an edge or corner, or within the tolerance of
  // one, it skips voxels the segment touches: add every neighbour of a walked voxel
  // whose closed box, grown by the tolerance (and a hair for rounding), meets it.
  const double grow = tolerance + 1e-9;
  VoxelMask mask = walked;
  for (int z = 0; z < res; ++z)
    for (int y = 0; y < res; ++y)
      for (int x = 0; x < res; ++x) {
        if (!walked.test(voxel_index(res, x, y, z))) continue;
        for (int nz = std::max(0, z - 1); nz <= std::min(res - 1, z + 1); ++nz)
          for (int ny = std::max(0, y - 1); ny <= std::min(res - 1, y + 1); ++ny)
            for (int nx = std::max(0, x - 1); nx <= std::min(res - 1, x + 1); ++nx) {
              const int v = voxel_index(res, nx, ny, nz);
              if (mask.test(v)) continue;
              const dvec3 vlo(nx - grow, ny - grow, nz - grow), vhi(nx + 1 + grow, ny + 1 + grow, nz + 1 + grow);
              if (hull_meets_open_box(g0, g0, g1, g1, vlo, vhi)) mask.set(v);
            }
      }
  return mask;
}

}  // namespace subcull
