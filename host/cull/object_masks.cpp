#include "cull/object_masks.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <type_traits>

#include "common/error.h"
#include "common/parallel.h"

namespace subcull {

namespace {

// Added to every tolerance: absorbs the build's own double rounding.
constexpr double kRounding = 1e-9;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

using dvec3 = glm::dvec3;

// Grid coordinates of a world point: 0..res across the box on each axis.
struct GridFrame {
  dvec3 lo, scale;
  GridFrame(const glm::vec3& box_lo, const glm::vec3& box_hi, int res)
      : lo(box_lo), scale(double(res) / (dvec3(box_hi) - dvec3(box_lo))) {}
  dvec3 operator()(const glm::vec3& p) const { return (dvec3(p) - lo) * scale; }
};

}  // namespace

std::string mask_build_name(MaskBuild build, int approx_depth) {
  return build == MaskBuild::exact ? "exact" : "approx" + std::to_string(approx_depth);
}

bool parse_mask_build(const std::string& word, MaskBuild& build, int& approx_depth) {
  if (word == "exact") {
    build = MaskBuild::exact;
    return true;
  }
  if (word.size() != 7 || word.rfind("approx", 0) != 0 || word[6] < '1' || word[6] > '9') return false;
  build = MaskBuild::approx;
  approx_depth = word[6] - '0';
  return true;
}

bool maskable(const Aabb& grid) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const glm::vec3 e = grid.hi - grid.lo;  // positive forms: NaN is not maskable
  return e.x > 0.0f && e.y > 0.0f && e.z > 0.0f && e.x < kInf && e.y < kInf && e.z < kInf;
}

namespace {

// The cells x of a row (0..res-1) with from <= x <= to, as a bit set: empty when there
// are none, all when a bound is NaN. Branch-free, as the voxelizer and the mapping run
// it for every row; the offset keeps the truncations floors, and its rounding can only
// widen the run.
[[gnu::always_inline]] inline std::uint32_t cells_between(double from, double to, int res) {
  constexpr double kOffset = 16.0;  // > kMaxGridRes + 2
  const double top = res + 2.0;
  from = from > -2.0 ? from : -2.0;  // NaN -> -2
  from = from < top ? from : top;
  to = to < top ? to : top;  // NaN -> res + 2
  to = to > -2.0 ? to : -2.0;
  const int first = std::max(0, int(kOffset) - int(kOffset - from));   // ceil(from)
  const int last = std::min(res - 1, int(to + kOffset) - int(kOffset));  // floor(to)
  // Bits below last + 1 and not below first: empty when first > last.
  return ((1u << std::max(last + 1, 0)) - 1u) & ~((1u << first) - 1u);
}
// The cells that the closed span [from, to] touches (cell c is [c, c + 1]).
[[gnu::always_inline]] inline std::uint32_t touched_cells(double from, double to, int res) {
  return cells_between(from - 1.0, to, res);
}

// The voxelizer works on the rows of a grid plane side by side (and the mapping on the
// cells of an axis): lane i of group g of a row vector is row g * kLanes + i (rows at
// and above R are never read). GCC's vector extensions lower these to the target's
// SIMD: 2 lanes of double in SSE2 (every x86-64), 4 in AVX2 (chosen at run time, see
// run_in_widest_lanes()). They stay inside this file and are always inlined, so no
// vector crosses a function boundary: GCC's note that passing them would change the
// ABI (-Wpsabi) does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"
template <typename T, int kLanes>
struct SimdLanes {
  using Scalar = T;
  using Word = std::conditional_t<sizeof(T) == 8, std::uint64_t, std::uint32_t>;  // T's width
  typedef T Real __attribute__((vector_size(sizeof(T) * kLanes)));
  typedef std::make_signed_t<Word> Mask __attribute__((vector_size(sizeof(T) * kLanes)));  // a comparison: 0 or -1 per lane
  typedef Word Bits __attribute__((vector_size(sizeof(T) * kLanes)));
  typedef std::int32_t Int __attribute__((vector_size(4 * kLanes)));
};
template <int kLanes>
using RowLanes = SimdLanes<double, kLanes>;
// Lanes of float, for the voxelizer across triangles (voxelize_across_lanes()): twice as
// many per vector as of double. A grid of one word has at most 4 bits per row.
template <int kLanes>
using FloatLanes = SimdLanes<float, kLanes>;

// cells_between() in every lane: the cells x of its row (0..res-1) with from <= x <= to,
// as a bit set, with the same arithmetic. (The scalar one stays: taking one lane of
// this instead made the exact build about 20% slower, as the subtree walk calls it for
// every box.)
template <typename Lanes>
[[gnu::always_inline]] inline typename Lanes::Bits cells_in_rows(const typename Lanes::Real& from_bound,
                                                                 const typename Lanes::Real& to_bound, int res) {
  using Real = typename Lanes::Real;
  using Int = typename Lanes::Int;
  using T = typename Lanes::Scalar;
  constexpr T kOffset = 16;  // > kMaxGridRes + 2
  const T top = T(res) + 2, bottom = -2;
  Real from = from_bound > bottom ? from_bound : Real{} + bottom;  // NaN -> -2
  from = from < top ? from : Real{} + top;
  Real to = to_bound < top ? to_bound : Real{} + top;  // NaN -> res + 2
  to = to > bottom ? to : Real{} + bottom;
  Int first = int(kOffset) - __builtin_convertvector(kOffset - from, Int);  // ceil(from)
  first = first > 0 ? first : Int{};
  Int end = __builtin_convertvector(to + kOffset, Int) - (int(kOffset) - 1);  // floor(to) + 1
  end = end < res ? end : Int{} + res;
  end = end > 0 ? end : Int{};
  const Int one = Int{} + 1;
  return __builtin_convertvector(((one << end) - 1) & ~((one << first) - 1), typename Lanes::Bits);
}

// std::min({a, b, c}) and std::max({a, b, c}), the same comparisons in the same order,
// but inlined: the kernels below run in AVX2 code, and a call out of it into the SSE2
// library code costs more than the comparisons (the exact build was 1.4x slower with
// these and AxisTest::edge's projection as calls; perf, ponytail, R = 4). For doubles
// and for vectors of them, lane by lane.
template <typename Real>
[[gnu::always_inline]] inline Real min3(const Real& a, const Real& b, const Real& c) {
  Real r = a;
  r = b < r ? b : r;
  return c < r ? c : r;
}
template <typename Real>
[[gnu::always_inline]] inline Real max3(const Real& a, const Real& b, const Real& c) {
  Real r = a;
  r = r < b ? b : r;
  return r < c ? c : r;
}

// One separating axis n, tested on the rows of cells of a plane: a cell with centre c
// passes when dot(n, c) lies within the triangle's projection grown by the voxel's
// radius.
struct AxisTest {
  double inv = 1.0;  // 1 / n's component along the row
  double from_bound = -kInfinity, to_bound = kInfinity;  // the projection's ends, by inv's sign
  double lo = 0.0, hi = 0.0;  // the projection, for an axis normal to the row
  bool across = false;        // n is normal to the row: a row passes whole or not at all

  AxisTest() = default;  // separates nothing
  // The shadow's edge axis of edge k (from p[k] to p[k + 1]): components n_along on box
  // axis `row_dir` (along the row) and n_other on box axis `other`, zero along the
  // projection. The edge's two ends project alike (up to rounding, far inside the
  // rounding margin), so only p[k] and the opposite vertex are projected.
  // Inlined, as min3() explains.
  [[gnu::always_inline]] static AxisTest edge(int k, double n_along, double n_other, const dvec3 (&p)[3], double half,
                                              int row_dir, int other) {
    auto project = [&](const dvec3& v) __attribute__((always_inline)) { return n_along * v[row_dir] + n_other * v[other]; };
    const double on_edge = project(p[k]), opposite = project(p[(k + 2) % 3]);
    return AxisTest(half * (std::abs(n_along) + std::abs(n_other)), n_along, on_edge, on_edge, opposite);
  }
  [[gnu::always_inline]] AxisTest(const dvec3& n, const dvec3 (&p)[3], double half, int row_dir)
      : AxisTest(half * (std::abs(n.x) + std::abs(n.y) + std::abs(n.z)), n[row_dir], glm::dot(n, p[0]),
                 glm::dot(n, p[1]), glm::dot(n, p[2])) {}
  // From the voxel's radius r on the axis and the vertices' projections d0..d2. A zero
  // axis (r == 0) separates nothing and keeps the defaults.
  [[gnu::always_inline]] AxisTest(double r, double along_row, double d0, double d1, double d2) {
    if (r == 0.0) return;
    lo = min3(d0, d1, d2) - r;
    hi = max3(d0, d1, d2) + r;
    across = along_row == 0.0;
    if (across) return;
    inv = 1.0 / along_row;
    from_bound = along_row > 0.0 ? lo : hi;
    to_bound = along_row > 0.0 ? hi : lo;
  }
  // Narrows [from, to], per lane the cell coordinates along its row that pass (a cell
  // x passes when from <= x <= to), by this axis; `rest` is dot(n, c) without the
  // component along the row. A NaN bound (from a huge inv) narrows nothing.
  template <typename Real>
  [[gnu::always_inline]] void narrow(const Real& rest, Real& from, Real& to) const {
    if (across) {
      from = (rest < lo) | (rest > hi) ? Real{} + kInfinity : from;
      return;
    }
    const Real lower = (from_bound - rest) * inv - 0.5, upper = (to_bound - rest) * inv - 0.5;
    from = from < lower ? lower : from;  // max, keeping `from` where lower is NaN
    to = upper < to ? upper : to;
  }
};

// Bits offset..offset + count - 1 of the mask (count <= 64) as one word: read, and ORed in.
[[gnu::always_inline]] inline std::uint64_t get_bits(const VoxelMask& mask, int offset, int count) {
  const int word = offset >> 6, shift = offset & 63;
  std::uint64_t bits = mask.words[word] >> shift;
  if (shift + count > 64) bits |= mask.words[word + 1] << (64 - shift);
  return count == 64 ? bits : bits & ((1ull << count) - 1);
}
[[gnu::always_inline]] inline void or_bits(VoxelMask& mask, int offset, int count, std::uint64_t bits) {
  const int word = offset >> 6, shift = offset & 63;
  mask.words[word] |= bits << shift;
  if (shift + count > 64) mask.words[word + 1] |= bits >> (64 - shift);
}

// add_triangle in a given grid, `grow` the tolerance plus the rounding margin, with
// the rows of a plane in kGroups vectors of kLanes lanes (kGroups * kLanes >= res).
template <int kLanes, int kGroups>
[[gnu::always_inline]] inline void voxelize_triangle_rows(VoxelMask& mask, const GridFrame& grid, int res,
                                                          double grow, const glm::vec3& v0, const glm::vec3& v1,
                                                          const glm::vec3& v2) {
  using Lanes = RowLanes<kLanes>;
  using Real = typename Lanes::Real;
  using Mask = typename Lanes::Mask;
  using Bits = typename Lanes::Bits;
  const dvec3 p[3] = {grid(v0), grid(v1), grid(v2)};
  const double half = 0.5 + grow;

  // The three box axes: the cells the triangle's bounds touch.
  std::uint32_t bound_cells[3];
  int first[3], last[3];
  bool in_one_cell[3];  // the triangle lies within one grown cell on this axis
  int inside = 0;
  for (int a = 0; a < 3; ++a) {
    const double mn = min3(p[0][a], p[1][a], p[2][a]);
    const double mx = max3(p[0][a], p[1][a], p[2][a]);
    bound_cells[a] = touched_cells(mn - grow, mx + grow, res);
    if (!bound_cells[a]) return;
    first[a] = std::countr_zero(bound_cells[a]);
    last[a] = std::bit_width(bound_cells[a]) - 1;
    in_one_cell[a] = first[a] == last[a] && mn >= first[a] - grow && mx <= first[a] + 1 + grow;
    inside += in_one_cell[a];
  }

  Real centre[kGroups];  // row r's lane: r + 0.5, the centre of row r
  Mask row[kGroups];     // row r's lane: r
  for (int g = 0; g < kGroups; ++g)
    for (int i = 0; i < kLanes; ++i) centre[g][i] = g * kLanes + i + 0.5, row[g][i] = g * kLanes + i;

  // The other ten axes are the normal and u x e for each box axis u and edge e. u x e
  // is normal to u: it tests the triangle's shadow along u against the voxel's square,
  // and per row of that shadow the cells passing the three edge axes form one run.
  // Only the normal needs a run per (y, z) row. When the triangle lies within one
  // grown cell along u, its shadow along u decides alone (each cell the shadow meets
  // holds a point of the triangle); within one cell on two axes, so do the bounds.
  Bits x_by_y[kGroups], x_by_z[kGroups], y_by_z[kGroups];
  for (int g = 0; g < kGroups; ++g) {
    x_by_y[g] = x_by_z[g] = Bits{} + bound_cells[0];
    y_by_z[g] = Bits{} + bound_cells[1];
  }
  const dvec3 e[3] = {p[1] - p[0], p[2] - p[1], p[0] - p[2]};
  // The runs along `run_axis` of every row along `row_axis`, of the shadow along the
  // third axis u: its edge axes u x e are (-e[row], e[run]) in the (run, row) plane,
  // up to a sign that does not change the test.
  auto shadow_runs = [&](int run_axis, int row_axis, Bits (&runs)[kGroups]) __attribute__((always_inline)) {
    AxisTest tests[3];
    for (int k = 0; k < 3; ++k)
      tests[k] = AxisTest::edge(k, -e[k][row_axis], e[k][run_axis], p, half, run_axis, row_axis);
    for (int g = 0; g < kGroups; ++g) {
      // The three bounds first, then one rounding: ceil(max) = max(ceil).
      Real from = Real{} - kInfinity, to = Real{} + kInfinity;
      for (int k = 0; k < 3; ++k) tests[k].narrow(e[k][run_axis] * centre[g], from, to);
      runs[g] = cells_in_rows<Lanes>(from, to, res) & bound_cells[run_axis];
    }
  };
  if (inside < 2) {
    if (inside == 0 || in_one_cell[2]) shadow_runs(0, 1, x_by_y);  // along z
    if (inside == 0 || in_one_cell[1]) shadow_runs(0, 2, x_by_z);  // along y
    if (inside == 0 || in_one_cell[0]) shadow_runs(1, 2, y_by_z);  // along x
  }
  const dvec3 normal = glm::cross(e[0], e[1]);
  const AxisTest plane = inside == 0 ? AxisTest(normal, p, half, 0) : AxisTest();
  // One z plane of the grid (R^2 <= 64 bits) at a time: row y's cells shifted to bit
  // R * y. Rows outside the bounds, or that the shadows along x and y leave out, take
  // no cells.
  const int plane_bits = res * res;
  Mask in_bounds[kGroups];  // rows first[1]..last[1]
  Bits shift[kGroups];      // row y to bit R * y (rows outside the bounds: 0)
  for (int g = 0; g < kGroups; ++g) {
    in_bounds[g] = (row[g] >= first[1]) & (row[g] <= last[1]);
    for (int i = 0; i < kLanes; ++i) shift[g][i] = std::uint64_t(res * (g * kLanes + i));
    shift[g] &= Bits(in_bounds[g]);
  }
  for (int z = first[2]; z <= last[2]; ++z) {
    const std::uint64_t x_cells = x_by_z[z / kLanes][z % kLanes], y_rows = y_by_z[z / kLanes][z % kLanes];
    std::uint64_t word = 0;
    for (int g = 0; g < kGroups; ++g) {
      const Mask rows = in_bounds[g] & (((Bits{} + y_rows) >> Bits(row[g]) & 1u) != 0);
      Real from = Real{} - kInfinity, to = Real{} + kInfinity;
      plane.narrow(normal.y * centre[g] + normal.z * (z + 0.5), from, to);
      const Bits cells = x_by_y[g] & x_cells & cells_in_rows<Lanes>(from, to, res) & Bits(rows);
      const Bits placed = cells << shift[g];
      for (int i = 0; i < kLanes; ++i) word |= placed[i];
    }
    or_bits(mask, plane_bits * z, plane_bits, word);
  }
}

// Runs kernel.operator()<kLanes>() in the widest lanes the CPU has: AVX2 code with 4
// lanes where it has AVX2 (and `code` allows), SSE2 code with 2 otherwise. The kernel
// must be always inlined, so that it is compiled for the caller's target. Both versions
// do the same arithmetic (AVX2 alone does not enable fused multiply-add), so results
// do not depend on the CPU.
#if defined(__x86_64__)
template <typename Kernel>
[[gnu::target("avx2")]] void run_in_avx2_lanes(const Kernel& kernel) {
  kernel.template operator()<4>();
}
#endif
template <typename Kernel>
[[gnu::always_inline]] inline void run_in_widest_lanes(MaskCode code, const Kernel& kernel) {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2 && code == MaskCode::fastest) return run_in_avx2_lanes(kernel);
#endif
  kernel.template operator()<2>();
}
// The same with kernel.operator()<kLanes, kGroups>(), kGroups vectors of kLanes lanes
// enough for `res` rows.
template <typename Kernel>
[[gnu::always_inline]] inline void run_in_widest_lanes(MaskCode code, int res, const Kernel& kernel) {
  run_in_widest_lanes(code, [&]<int kLanes>() __attribute__((always_inline)) {
    static_assert(kMaxGridRes <= 3 * kLanes, "at most three groups of rows");
    if (res <= kLanes) kernel.template operator()<kLanes, 1>();
    else if (res <= 2 * kLanes) kernel.template operator()<kLanes, 2>();
    else kernel.template operator()<kLanes, 3>();
  });
}

void voxelize_triangle(VoxelMask& mask, const GridFrame& grid, int res, double grow, const glm::vec3& v0,
                       const glm::vec3& v1, const glm::vec3& v2, MaskCode code = MaskCode::fastest) {
  run_in_widest_lanes(code, res, [&]<int kLanes, int kGroups>() __attribute__((always_inline)) {
    voxelize_triangle_rows<kLanes, kGroups>(mask, grid, res, grow, v0, v1, v2);
  });
}

// std::abs in every lane (clears the sign bit, as std::abs does).
template <typename Lanes>
[[gnu::always_inline]] inline typename Lanes::Real abs_lanes(const typename Lanes::Real& x) {
  using Bits = typename Lanes::Bits;
  return (typename Lanes::Real)((Bits)x & (Bits{} + (~typename Lanes::Word(0) >> 1)));
}

// AxisTest in lanes: built from the same values, narrowing with both of its branches
// and a select.
template <typename Lanes>
struct AxisTestLanes {
  using Real = typename Lanes::Real;
  using Mask = typename Lanes::Mask;
  using T = typename Lanes::Scalar;
  static constexpr T kInf = std::numeric_limits<T>::infinity();
  Real inv, from_bound, to_bound, lo, hi;
  Mask across;

  // AxisTest(r, along_row, d0, d1, d2) in every lane where `use` is set; elsewhere the
  // default test, which separates nothing.
  [[gnu::always_inline]] AxisTestLanes(const Real& r, const Real& along_row, const Real& d0, const Real& d1,
                                       const Real& d2, const Mask& use) {
    const Mask real_axis = use & (r != T(0));
    lo = min3(d0, d1, d2) - r;
    hi = max3(d0, d1, d2) + r;
    across = real_axis & (along_row == T(0));
    const Mask plain = real_axis & ~across;
    const Real inverse = T(1) / along_row;
    inv = plain ? inverse : Real{} + T(1);
    from_bound = plain ? (along_row > T(0) ? lo : hi) : Real{} - kInf;
    to_bound = plain ? (along_row > T(0) ? hi : lo) : Real{} + kInf;
  }
  [[gnu::always_inline]] void narrow(const Real& rest, Real& from, Real& to) const {
    const Real from_across = (rest < lo) | (rest > hi) ? Real{} + kInf : from;
    const Real lower = (from_bound - rest) * inv - T(0.5), upper = (to_bound - rest) * inv - T(0.5);
    const Real from_plain = from < lower ? lower : from;
    const Real to_plain = upper < to ? upper : to;
    from = across ? from_across : from_plain;
    to = across ? to : to_plain;
  }
};

// AxisTest::edge() in lanes.
template <typename Lanes>
[[gnu::always_inline]] inline AxisTestLanes<Lanes> edge_test(int k, int run_axis, int row_axis,
                                                             const typename Lanes::Real (&p)[3][3],
                                                             const typename Lanes::Real (&e)[3][3],
                                                             typename Lanes::Scalar half,
                                                             const typename Lanes::Mask& use) {
  using Real = typename Lanes::Real;
  const Real n_along = -e[k][row_axis], n_other = e[k][run_axis];
  auto project = [&](int v) __attribute__((always_inline)) {
    return n_along * p[v][run_axis] + n_other * p[v][row_axis];
  };
  const Real on_edge = project(k), opposite = project((k + 2) % 3);
  return AxisTestLanes<Lanes>(half * (abs_lanes<Lanes>(n_along) + abs_lanes<Lanes>(n_other)), n_along, on_edge,
                              on_edge, opposite, use);
}

// The voxelizer across triangles, for grids of one word (R <= 4): lane i holds
// triangle i of a group, each in its own grid, and the rows of the grid are walked in
// turn. It is voxelize_triangle_rows() lane by lane, with its branches made selects,
// and in float, twice as many lanes as double: the leaves take a triangle or two that
// span their box, where the per-triangle setup, scalar in the rows kernel, was most of
// the time.
//
// Float rounds where double did not, so every triangle is grown by kLaneMargin more.
// Within kLaneReach voxels of the grid every rounded value here (a grid coordinate, a
// projection, a bound of a run) is off by less than 300 float epsilons (2e-5) of a
// voxel, relative to the axis: a voxel that double keeps, float keeps too. A triangle
// reaching farther is returned in `far` for the rows kernel.
template <int kLanes, int kRes>
[[gnu::always_inline]] inline void voxelize_across_lanes(const GridTriangle* tris, std::size_t count, double grow_double,
                                                         VoxelMask* out, std::uint32_t& far) {
  using Lanes = FloatLanes<kLanes>;
  using Real = typename Lanes::Real;
  using Mask = typename Lanes::Mask;
  using Bits = typename Lanes::Bits;
  static_assert(kRes * kRes * kRes <= 64, "one word per mask");
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // p[k][a]: coordinate a of vertex k in its grid, as GridFrame computes it, rounded
  // to float (0 in a far lane). Lanes past `count` repeat the last triangle.
  Real p[3][3];
  far = 0;
  for (int i = 0; i < kLanes; ++i) {
    const GridTriangle& t = tris[std::min<std::size_t>(std::size_t(i), count - 1)];
    for (int a = 0; a < 3; ++a) {
      const double lo = t.lo[a], scale = double(kRes) / (double(t.hi[a]) - lo);
      const double q[3] = {(double(t.v0[a]) - lo) * scale, (double(t.v1[a]) - lo) * scale,
                           (double(t.v2[a]) - lo) * scale};
      for (int k = 0; k < 3; ++k) {
        const bool near = std::abs(q[k]) <= kLaneReach;  // false for NaN
        far |= std::uint32_t(!near) << i;
        p[k][a][i] = near ? float(q[k]) : 0.0f;
      }
    }
  }
  if (count < kLanes) far &= (1u << count) - 1u;
  const float grow = float(grow_double + kLaneMargin);
  const float half = 0.5f + grow;

  Bits bound_cells[3];
  Real first[3] = {}, last[3] = {};
  Mask in_one_cell[3], empty{};
  for (int a = 0; a < 3; ++a) {
    const Real mn = min3(p[0][a], p[1][a], p[2][a]);
    const Real mx = max3(p[0][a], p[1][a], p[2][a]);
    bound_cells[a] = cells_in_rows<Lanes>(mn - grow - 1.0f, mx + grow, kRes);
    for (int i = 0; i < kLanes; ++i) {
      const auto cells = std::uint32_t(bound_cells[a][i]);
      empty[i] |= cells == 0 ? -1 : 0;
      first[a][i] = cells ? float(std::countr_zero(cells)) : 0.0f;
      last[a][i] = cells ? float(std::bit_width(cells) - 1) : 0.0f;
    }
    in_one_cell[a] = (first[a] == last[a]) & (mn >= first[a] - grow) & (mx <= first[a] + 1.0f + grow);
  }
  const Mask none_inside = ~(in_one_cell[0] | in_one_cell[1] | in_one_cell[2]);
  const Mask two_inside = (in_one_cell[0] & in_one_cell[1]) | (in_one_cell[0] & in_one_cell[2]) |
                          (in_one_cell[1] & in_one_cell[2]);

  Bits x_by_y[kRes], x_by_z[kRes], y_by_z[kRes];
  Real e[3][3];
  for (int a = 0; a < 3; ++a) {
    e[0][a] = p[1][a] - p[0][a];
    e[1][a] = p[2][a] - p[1][a];
    e[2][a] = p[0][a] - p[2][a];
  }
  auto shadow_runs = [&](int run_axis, int row_axis, const Mask& need, Bits (&runs)[kRes])
                         __attribute__((always_inline)) {
    const AxisTestLanes<Lanes> tests[3] = {
        edge_test<Lanes>(0, run_axis, row_axis, p, e, half, need), edge_test<Lanes>(1, run_axis, row_axis, p, e, half, need),
        edge_test<Lanes>(2, run_axis, row_axis, p, e, half, need)};
    for (int row = 0; row < kRes; ++row) {
      Real from = Real{} - kInf, to = Real{} + kInf;
      for (int k = 0; k < 3; ++k) tests[k].narrow(e[k][run_axis] * (float(row) + 0.5f), from, to);
      runs[row] = need ? cells_in_rows<Lanes>(from, to, kRes) & bound_cells[run_axis] : bound_cells[run_axis];
    }
  };
  shadow_runs(0, 1, ~two_inside & (none_inside | in_one_cell[2]), x_by_y);  // along z
  shadow_runs(0, 2, ~two_inside & (none_inside | in_one_cell[1]), x_by_z);  // along y
  shadow_runs(1, 2, ~two_inside & (none_inside | in_one_cell[0]), y_by_z);  // along x

  const Real n[3] = {e[0][1] * e[1][2] - e[1][1] * e[0][2], e[0][2] * e[1][0] - e[1][2] * e[0][0],
                     e[0][0] * e[1][1] - e[1][0] * e[0][1]};
  auto dot_n = [&](int k) __attribute__((always_inline)) { return n[0] * p[k][0] + n[1] * p[k][1] + n[2] * p[k][2]; };
  const AxisTestLanes<Lanes> plane(half * (abs_lanes<Lanes>(n[0]) + abs_lanes<Lanes>(n[1]) + abs_lanes<Lanes>(n[2])),
                                   n[0], dot_n(0), dot_n(1), dot_n(2), none_inside);
  // Bits 0..31 of the mask in `low`, 32..63 in `high`: a row of R <= 4 cells at bit
  // R * y + R^2 * z never straddles the two.
  Bits low{}, high{};
  for (int z = 0; z < kRes; ++z) {
    const Mask z_rows = (first[2] <= float(z)) & (float(z) <= last[2]);
    for (int y = 0; y < kRes; ++y) {
      const Mask rows = z_rows & (first[1] <= float(y)) & (float(y) <= last[1]) & (((y_by_z[z] >> y) & 1u) != 0);
      Real from = Real{} - kInf, to = Real{} + kInf;
      plane.narrow(n[1] * (float(y) + 0.5f) + n[2] * (float(z) + 0.5f), from, to);
      const Bits cells = x_by_y[y] & x_by_z[z] & cells_in_rows<Lanes>(from, to, kRes) & Bits(rows);
      const int bit = kRes * y + kRes * kRes * z;
      if (bit < 32) low |= cells << bit;
      else high |= cells << (bit - 32);
    }
  }
  low &= ~Bits(empty);
  high &= ~Bits(empty);
  for (std::size_t i = 0; i < std::min<std::size_t>(count, kLanes); ++i) {
    out[i] = VoxelMask{};
    out[i].words[0] = std::uint64_t(low[i]) | std::uint64_t(high[i]) << 32;
  }
}

// One triangle alone in its grid, in double (the rows kernel).
void voxelize_alone(const GridTriangle& t, int res, double grow, MaskCode code, VoxelMask& out) {
  out = VoxelMask{};
  voxelize_triangle(out, GridFrame(t.lo, t.hi, res), res, grow, t.v0, t.v1, t.v2, code);
}

// The groups of triangles in float lanes; the far ones again in double, one by one.
template <int kLanes, int kRes>
[[gnu::always_inline]] inline void voxelize_groups(std::span<const GridTriangle> triangles, double grow,
                                                   std::span<VoxelMask> out, MaskCode code) {
  for (std::size_t b = 0; b < triangles.size(); b += kLanes) {
    std::uint32_t far = 0;
    voxelize_across_lanes<kLanes, kRes>(&triangles[b], triangles.size() - b, grow, &out[b], far);
    for (; far; far &= far - 1) {
      const std::size_t i = b + std::size_t(std::countr_zero(far));
      voxelize_alone(triangles[i], kRes, grow, code, out[i]);
    }
  }
}
template <int kLanes>
[[gnu::always_inline]] inline void voxelize_groups(std::span<const GridTriangle> triangles, int res, double grow,
                                                   std::span<VoxelMask> out, MaskCode code) {
  switch (res) {
    case 2: return voxelize_groups<kLanes, 2>(triangles, grow, out, code);
    case 3: return voxelize_groups<kLanes, 3>(triangles, grow, out, code);
    default: return voxelize_groups<kLanes, 4>(triangles, grow, out, code);
  }
}

}  // namespace

void add_triangle(VoxelMask& mask, const glm::vec3& lo, const glm::vec3& hi, int res,
                  double tolerance, const glm::vec3& v0, const glm::vec3& v1,
                  const glm::vec3& v2, MaskCode code) {
  voxelize_triangle(mask, GridFrame(lo, hi, res), res, tolerance + kRounding, v0, v1, v2, code);
}

void voxelize_triangles(std::span<const GridTriangle> triangles, int res, double tolerance, std::span<VoxelMask> out,
                        MaskCode code) {
  if (out.size() < triangles.size()) throw InputError("voxelize_triangles: fewer masks than triangles");
  const double grow = tolerance + kRounding;
  if (res > kMaxLaneGridRes) {
    for (std::size_t i = 0; i < triangles.size(); ++i) voxelize_alone(triangles[i], res, grow, code, out[i]);
    return;
  }
  run_in_widest_lanes(code, [&]<int kLanes>() __attribute__((always_inline)) {
    voxelize_groups<2 * kLanes>(triangles, res, grow, out, code);  // twice the lanes in float
  });
}

namespace {

// The mapping of a grid of one word (R <= 4) from the outer cells each inner cell
// touches, per axis (`x`, `y`, `z`: at most R bits each), each axis in one pass over
// the whole word.
template <int kRes>
[[gnu::always_inline]] inline std::uint64_t map_one_word(std::uint64_t inner, const std::uint32_t* x,
                                                         const std::uint32_t* y, const std::uint32_t* z) {
  constexpr int kPlane = kRes * kRes;
  // For a set of outer rows (planes), bit 0 of each of them: a row (plane) times it is
  // copied onto all of them, and the copies do not overlap, so nothing carries.
  constexpr auto starts_of = [](int stride) {
    std::array<std::uint64_t, 16> starts{};
    for (unsigned cells = 0; cells < 16; ++cells)
      for (int o = 0; o < kRes; ++o) starts[cells] |= std::uint64_t(cells >> o & 1u) << (stride * o);
    return starts;
  };
  static constexpr std::array<std::uint64_t, 16> kOntoRows = starts_of(kRes), kOntoPlanes = starts_of(kPlane);
  constexpr std::uint64_t kRowStarts = kOntoRows[(1u << kRes) - 1] * kOntoPlanes[(1u << kRes) - 1];  // bit 0 of every row
  constexpr std::uint64_t kPlaneRows = kOntoPlanes[(1u << kRes) - 1] * ((1u << kRes) - 1);  // row 0 of every plane
  constexpr std::uint64_t kFirstPlane = (1ull << kPlane) - 1;
  std::uint64_t by_x = 0, by_y = 0, by_z = 0;
  for (int i = 0; i < kRes; ++i) by_x |= (inner >> i & kRowStarts) * x[i];
  for (int i = 0; i < kRes; ++i) by_y |= (by_x >> (kRes * i) & kPlaneRows) * kOntoRows[y[i]];
  for (int i = 0; i < kRes; ++i) by_z |= (by_y >> (kPlane * i) & kFirstPlane) * kOntoPlanes[z[i]];
  return by_z;
}

// add_mapped_mask in a given grid, `grow` the tolerance plus the rounding margin, with
// the inner cells of an axis in kGroups vectors of kLanes lanes.
template <int kLanes, int kGroups>
[[gnu::always_inline]] inline void map_mask_rows(VoxelMask& mask, const GridFrame& grid, int res, double grow,
                                                 const VoxelMask& inner, const glm::vec3& inner_lo,
                                                 const glm::vec3& inner_hi) {
  using Lanes = RowLanes<kLanes>;
  // Per axis and inner cell i, the outer cells its closed, grown span touches (as
  // touched_cells() counts them). The mapping is separable: an outer voxel is set when
  // some set inner voxel reaches it on all three axes.
  std::uint32_t span[3][kGroups * kLanes];
  for (int a = 0; a < 3; ++a) {
    const double base = (double(inner_lo[a]) - grid.lo[a]) * grid.scale[a];
    const double step = (double(inner_hi[a]) - double(inner_lo[a])) / res * grid.scale[a];
    for (int g = 0; g < kGroups; ++g) {
      typename Lanes::Real cell;
      for (int i = 0; i < kLanes; ++i) cell[i] = g * kLanes + i;
      const typename Lanes::Bits cells =
          cells_in_rows<Lanes>(base + step * cell - grow - 1.0, base + step * (cell + 1.0) + grow, res);
      for (int i = 0; i < kLanes; ++i) span[a][g * kLanes + i] = std::uint32_t(cells[i]);
    }
  }
  // Spreading a row (or a column, or a plane) onto a set of rows (columns, planes) is
  // one multiplication: the copies do not overlap, so nothing carries.
  const int plane_bits = res * res;
  if (plane_bits * res <= 64) {
    // The whole grid is one word (R <= 4): each axis in one pass over all of it.
    const std::uint32_t *x = span[0], *y = span[1], *z = span[2];
    const std::uint64_t m = inner.words[0];
    mask.words[0] |= res == 2 ? map_one_word<2>(m, x, y, z) : res == 3 ? map_one_word<3>(m, x, y, z)
                                                                : map_one_word<4>(m, x, y, z);
    return;
  }
  const std::uint64_t row = (1ull << res) - 1;
  std::uint64_t column = 0;  // bit 0 of every row
  std::uint64_t onto_rows[kMaxGridRes];  // bit R * oy for each outer row oy of span y
  for (int y = 0; y < res; ++y) column |= 1ull << (res * y);
  for (int y = 0; y < res; ++y) {
    onto_rows[y] = 0;
    for (int oy = 0; oy < res; ++oy) onto_rows[y] |= std::uint64_t(span[1][y] >> oy & 1u) << (res * oy);
  }
  std::uint64_t out[kMaxGridRes] = {};
  for (int z = 0; z < res; ++z) {
    const std::uint64_t p = get_bits(inner, plane_bits * z, plane_bits);
    std::uint64_t rows = 0;
    for (int y = 0; y < res; ++y) rows |= (p >> (res * y) & row) * onto_rows[y];
    std::uint64_t cells = 0;
    for (int x = 0; x < res; ++x) cells |= (rows >> x & column) * span[0][x];
    for (int oz = 0; oz < res; ++oz) out[oz] |= cells & (0 - std::uint64_t(span[2][z] >> oz & 1u));
  }
  for (int oz = 0; oz < res; ++oz) or_bits(mask, plane_bits * oz, plane_bits, out[oz]);
}

void map_mask(VoxelMask& mask, const GridFrame& grid, int res, double grow, const VoxelMask& inner,
              const glm::vec3& inner_lo, const glm::vec3& inner_hi, MaskCode code = MaskCode::fastest) {
  run_in_widest_lanes(code, res, [&]<int kLanes, int kGroups>() __attribute__((always_inline)) {
    map_mask_rows<kLanes, kGroups>(mask, grid, res, grow, inner, inner_lo, inner_hi);
  });
}

}  // namespace

void add_mapped_mask(VoxelMask& mask, const glm::vec3& lo, const glm::vec3& hi, int res,
                     double tolerance, const VoxelMask& inner, const glm::vec3& inner_lo,
                     const glm::vec3& inner_hi, MaskCode code) {
  map_mask(mask, GridFrame(lo, hi, res), res, tolerance + kRounding, inner, inner_lo, inner_hi, code);
}

namespace {

// ORs into `mask` (the grid of `box`) the voxels the triangles below `ref` overlap.
// A descendant whose box (grown) touches one voxel sets just that voxel, as each of its
// triangles would; one whose voxels are all set already can add nothing. Either way
// most of the tree below a large box needs no triangle tests.
void add_subtree(VoxelMask& mask, const GridFrame& grid, int res, double grow, const WideBvh& bvh,
                 std::uint32_t ref, const VoxelMask& reach) {
  if (gpu::is_leaf(ref)) {
    // `reach`: the voxels this leaf's box touches; once all are set, the leaf's other
    // triangles can add nothing.
    const std::uint32_t first = gpu::leaf_first(ref);
    for (std::uint32_t t = first; t < first + gpu::leaf_count(ref) && !reach.subset_of(mask); ++t) {
      const gpu::Triangle& tri = bvh.triangles[t];
      voxelize_triangle(mask, grid, res, grow, tri.v0, tri.v1, tri.v2);
    }
    return;
  }
  const std::uint32_t first = gpu::inner_first(ref);
  for (std::uint32_t c = first; c < first + gpu::inner_count(ref); ++c) {
    const gpu::BvhChild& child = bvh.children[c];
    const dvec3 g0 = grid(child.lo), g1 = grid(child.hi);
    // The voxels the box's grown bounds touch, as the voxelizer counts them.
    std::uint32_t cells[3];
    for (int a = 0; a < 3; ++a) cells[a] = touched_cells(g0[a] - grow, g1[a] + grow, res);
    std::uint64_t plane = 0;  // the box's cells in one z plane
    for (int y = 0; y < res; ++y) plane |= std::uint64_t(cells[0] & (0u - (cells[1] >> y & 1u))) << (res * y);
    VoxelMask touched;
    for (int z = 0; z < res; ++z)
      or_bits(touched, res * res * z, res * res, plane & (0 - std::uint64_t(cells[2] >> z & 1u)));
    if (touched.subset_of(mask)) continue;
    if (std::has_single_bit(cells[0]) && std::has_single_bit(cells[1]) && std::has_single_bit(cells[2]))
      mask |= touched;
    else
      add_subtree(mask, grid, res, grow, bvh, child.ref, touched);
  }
}

VoxelMask exact_mask(const WideBvh& bvh, const gpu::BvhChild& child, int res, double tolerance) {
  const Aabb g = mask_grid_box(child);
  if (!maskable(g)) return VoxelMask::all_set(res);
  VoxelMask mask;
  add_subtree(mask, GridFrame(g.lo, g.hi, res), res, tolerance + kRounding, bvh, child.ref,
              VoxelMask::all_set(res));
  return mask;
}

// The triangles of the leaf records among [begin, end) whose grids can carry a mask
// (maskable()), each with its leaf's grid box, its index in bvh.triangles and its
// leaf's record, and their masks in those grids (voxelize_triangles()): for the
// leaves' masks and for the triangles' own. on_leaf(record, maskable) is called for
// every leaf record.
struct LeafTriangles {
  std::vector<GridTriangle> triangles;
  std::vector<std::uint32_t> index, record;
  std::vector<VoxelMask> masks;  // per triangle

  template <typename OnLeaf>
  void voxelize(const WideBvh& bvh, std::size_t begin, std::size_t end, int res, double tolerance, OnLeaf&& on_leaf) {
    gather(bvh, begin, end, on_leaf);
    masks.resize(triangles.size());
    voxelize_triangles(triangles, res, tolerance, masks);
  }

  template <typename OnLeaf>
  void gather(const WideBvh& bvh, std::size_t begin, std::size_t end, OnLeaf&& on_leaf) {
    triangles.clear(), index.clear(), record.clear();
    for (std::size_t i = begin; i < end; ++i) {
      const gpu::BvhChild& child = bvh.children[i];
      if (!gpu::is_leaf(child.ref)) continue;
      const Aabb g = mask_grid_box(child);
      const bool has_grid = maskable(g);
      on_leaf(i, has_grid);
      if (!has_grid) continue;
      const std::uint32_t first = gpu::leaf_first(child.ref);
      for (std::uint32_t t = first; t < first + gpu::leaf_count(child.ref); ++t) {
        const gpu::Triangle& tri = bvh.triangles[t];
        triangles.push_back({g.lo, g.hi, tri.v0, tri.v1, tri.v2});
        index.push_back(t);
        record.push_back(std::uint32_t(i));
      }
    }
  }
};

// The exact masks of the leaf records among records [begin, end), the others left as
// they are. Up to R = 4 every triangle of these leaves is voxelized side by side
// (voxelize_triangles(): exact_mask()'s voxels, and perhaps some within kLaneMargin
// more); above, exact_mask() stops at a leaf's first all-set mask.
void build_leaf_masks(const WideBvh& bvh, int res, double tolerance, std::size_t begin, std::size_t end,
                      MaskArray& masks) {
  if (res > kMaxLaneGridRes) {
    for (std::size_t i = begin; i < end; ++i)
      if (gpu::is_leaf(bvh.children[i].ref)) masks.set(i, exact_mask(bvh, bvh.children[i], res, tolerance));
    return;
  }
  thread_local LeafTriangles leaf;
  leaf.voxelize(bvh, begin, end, res, tolerance, [&](std::size_t i, bool has_grid) {
    masks.set(i, has_grid ? VoxelMask{} : VoxelMask::all_set(res));
  });
  for (std::size_t k = 0; k < leaf.triangles.size(); ++k) masks.merge(leaf.record[k], leaf.masks[k]);
}

// Post-order over the tree: a record's descendants are final before it is. The
// leaves' masks are built before (build_leaf_masks()).
struct ApproxBuilder {
  const WideBvh& bvh;
  int res, depth;
  double tolerance;
  MaskArray& masks;

  // ORs into `mask` (in `grid`) the masks `levels` node levels below `ref`.
  void gather(VoxelMask& mask, const GridFrame& grid, std::uint32_t ref, int levels) {
    const std::uint32_t first = gpu::inner_first(ref), n = gpu::inner_count(ref);
    for (std::uint32_t c = first; c < first + n; ++c) {
      const gpu::BvhChild& child = bvh.children[c];
      if (levels > 1 && !gpu::is_leaf(child.ref))
        gather(mask, grid, child.ref, levels - 1);
      else {
        const Aabb g = mask_grid_box(child);  // where masks[c] lies
        map_mask(mask, grid, res, tolerance + kRounding, masks[c], g.lo, g.hi);
      }
    }
  }

  void build(std::uint32_t record) {
    const gpu::BvhChild& child = bvh.children[record];
    if (gpu::is_leaf(child.ref)) return;
    const std::uint32_t first = gpu::inner_first(child.ref), n = gpu::inner_count(child.ref);
    for (std::uint32_t c = first; c < first + n; ++c) build(c);
    build_inner(record);
  }

  // An inner child's mask from its descendants' (which must be final).
  void build_inner(std::uint32_t record) {
    const gpu::BvhChild& child = bvh.children[record];
    const Aabb g = mask_grid_box(child);
    if (!maskable(g)) {
      masks.set(record, VoxelMask::all_set(res));
      return;
    }
    VoxelMask mask;
    gather(mask, GridFrame(g.lo, g.hi, res), child.ref, depth);
    masks.set(record, mask);
  }
};

void check_resolution(int res) {
  if (res < 2 || res > kMaxGridRes)
    throw InputError("mask resolution must be 2.." + std::to_string(kMaxGridRes) + ", got " + std::to_string(res));
}

}  // namespace

MaskArray build_triangle_masks(const WideBvh& bvh, const ObjectMaskOptions& options,
                               std::vector<std::uint32_t>* leaf_record) {
  check_resolution(options.res);
  MaskArray masks(bvh.triangles.size(), options.res, VoxelMask::all_set(options.res));
  if (leaf_record) leaf_record->assign(bvh.triangles.size(), kNoRecord);
  // A leaf reference names one contiguous run of triangles, and every triangle is in one leaf.
  // The chunk's triangles are voxelized side by side (voxelize_triangles()).
  parallel_for(bvh.children.size(), 256, options.threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    check_cancel(options.cancel);
    thread_local LeafTriangles leaf;
    leaf.voxelize(bvh, b, e, options.res, options.tolerance, [&](std::size_t i, bool) {
      if (!leaf_record) return;
      const std::uint32_t first = gpu::leaf_first(bvh.children[i].ref);
      for (std::uint32_t t = first; t < first + gpu::leaf_count(bvh.children[i].ref); ++t)
        (*leaf_record)[t] = std::uint32_t(i);
    });
    for (std::size_t k = 0; k < leaf.triangles.size(); ++k) masks.set(leaf.index[k], leaf.masks[k]);
  });
  return masks;
}

MaskArray build_object_masks(const WideBvh& bvh, const ObjectMaskOptions& options) {
  check_resolution(options.res);
  if (options.build == MaskBuild::approx && options.approx_depth < 1)
    throw InputError("approximation depth must be at least 1");
  MaskArray masks(bvh.children.size(), options.res);
  if (options.build == MaskBuild::exact) {
    parallel_for(masks.size(), 256, options.threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
      check_cancel(options.cancel);
      build_leaf_masks(bvh, options.res, options.tolerance, b, e, masks);
      for (std::size_t i = b; i < e; ++i)
        if (!gpu::is_leaf(bvh.children[i].ref)) masks.set(i, exact_mask(bvh, bvh.children[i], options.res, options.tolerance));
    });
    return masks;
  }
  parallel_for(masks.size(), 1024, options.threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    check_cancel(options.cancel);
    build_leaf_masks(bvh, options.res, options.tolerance, b, e, masks);
  });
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
    for (std::size_t i = b; i < e; ++i) {
      check_cancel(options.cancel);
      builder.build(tasks[i]);
    }
  });
  // The root's children last: their descendants are now final.
  for (std::uint32_t c = first; c < first + n; ++c)
    if (!gpu::is_leaf(bvh.children[c].ref)) builder.build_inner(c);
  return masks;
}

}  // namespace subcull
