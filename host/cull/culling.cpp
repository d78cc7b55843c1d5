#include "cull/culling.h"

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>

#include "common/error.h"
#include "common/host_memory.h"
#include "common/parallel.h"

namespace subcull {

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// What culling each child saves, in expected tests over uniformly distributed rays:
// the surface-area-weighted work of its subtree (box tests of every node below it,
// triangle tests of every leaf), i.e. area(child) times its SAH cost.
float subtree_work(const WideBvh& bvh, std::uint32_t record, std::vector<float>& work) {
  const gpu::BvhChild& c = bvh.children[record];
  const float area = Aabb{c.lo, c.hi}.half_area();
  if (gpu::is_leaf(c.ref)) return work[record] = area * float(gpu::leaf_count(c.ref));
  float w = area * float(gpu::inner_count(c.ref));
  for (std::uint32_t k = gpu::inner_first(c.ref); k < gpu::inner_first(c.ref) + gpu::inner_count(c.ref); ++k)
    w += subtree_work(bvh, k, work);
  return work[record] = w;
}

// The tables depend only on (R, F): built once per process.
std::shared_ptr<const RayMaskLut> cached_lut(int res, int face_res) {
  static std::mutex mutex;
  static std::map<std::pair<int, int>, std::shared_ptr<const RayMaskLut>> cache;
  std::lock_guard lock(mutex);
  auto& slot = cache[{res, face_res}];
  if (!slot) slot = std::make_shared<const RayMaskLut>(build_ray_mask_lut({res, face_res}));
  return slot;
}

std::vector<float> child_weights(const WideBvh& bvh) {
  std::vector<float> work(bvh.children.size(), 0.0f);
  for (std::uint32_t k = gpu::inner_first(bvh.root); k < gpu::inner_first(bvh.root) + gpu::inner_count(bvh.root); ++k)
    subtree_work(bvh, k, work);
  return work;
}

}  // namespace

CodebookData codebook_data(const WideBvh& bvh, int res, int face_res, CodebookKind kind, std::uint32_t threads) {
  CodebookData data;
  data.context.resize(bvh.children.size());
  parallel_for(bvh.children.size(), 16384, threads, [&](std::size_t b, std::size_t e, std::uint32_t) {
    for (std::size_t i = b; i < e; ++i) data.context[i] = std::uint8_t(mask_context(bvh.children[i]));
  });
  if (kind == CodebookKind::frequency) return data;
  data.weights = child_weights(bvh);
  // The optimized codebook weighs patterns by the rays they cull: the table's rows
  // (also for the DDA, whose ray masks are subsets of them).
  data.rows = sample_row_weights(*cached_lut(res, face_res));
  return data;
}

std::string CullConfig::name() const {
  if (ray_mask == RayMaskMode::none) return "baseline";
  std::string s = "R" + std::to_string(res) + " ";
  s += mask_build_name(build, approx_depth);
  s += !compressed ? " raw" : codebook == CodebookKind::frequency ? " cb-freq" : " cb-opt";
  s += ray_mask == RayMaskMode::dda ? " dda" : " lut";
  if (ray_mask == RayMaskMode::lut && face_res && face_res != res) {
    s += "/F";
    s += std::to_string(face_res);
  }
  if (triangle_masks) s += " +tri";
  return s;
}

std::size_t CullData::mask_bytes() const {
  const std::size_t row = mask_row_bytes(config.res);
  const std::size_t masks_part = config.compressed ? codes.size() + kMaskContexts * kCodebookSize * row
                                                   : masks.size() * row;
  return masks_part;
}

std::size_t CullData::triangle_mask_bytes() const {
  if (!config.triangle_masks) return 0;
  const std::size_t row = mask_row_bytes(config.res);
  return config.compressed ? triangle_codes.size() + std::size_t(kMaskContexts - kFirstLeafContext) * kCodebookSize * row
                           : triangle_masks.size() * row;
}

void CullData::release_encoded_masks() {
  if (!config.compressed) return;
  masks = MaskArray();
  triangle_masks = MaskArray();
}

void CullData::drop_triangle_masks() {
  config.triangle_masks = false;
  triangle_masks = MaskArray();
  std::vector<std::uint8_t>().swap(triangle_context);
  std::vector<std::uint8_t>().swap(triangle_codes);
  triangle_codebook = Codebook{};
  triangle_seconds = 0.0;
}

namespace {

// The triangle-mask extension's data (CullData::triangle_masks and what goes with it).
void build_triangle_cull(CullData& cull, const WideBvh& bvh, std::uint32_t threads, const std::atomic<bool>* cancel) {
  const auto start = std::chrono::steady_clock::now();
  const CullConfig& config = cull.config;
  std::vector<std::uint32_t> leaf_of;
  cull.triangle_masks = build_triangle_masks(bvh, {config.res, config.build, config.approx_depth, config.tolerance,
                                                   threads, cancel},
                                             &leaf_of);
  if (!config.compressed) {
    cull.triangle_seconds = seconds_since(start);
    return;
  }
  check_cancel(cancel);
  const std::size_t n = cull.triangle_masks.size();
  cull.triangle_context.assign(n, std::uint8_t(kFirstLeafContext));  // under a root leaf: any leaf context
  std::vector<float> weights(n, 0.0f);  // what culling one saves: a test, times P(reaching its leaf)
  for (std::size_t t = 0; t < n; ++t) {
    if (leaf_of[t] == kNoRecord) continue;
    const gpu::BvhChild& leaf = bvh.children[leaf_of[t]];
    cull.triangle_context[t] = std::uint8_t(mask_context(leaf));
    weights[t] = Aabb{leaf.lo, leaf.hi}.half_area();
  }
  const WeightedRows rows = sample_row_weights(*cached_lut(config.res, config.face_res));
  const CodebookInput input{cull.triangle_masks, weights, cull.triangle_context, rows.rows, rows.counts, rows.samples};
  CodedMasks coded = build_coded_masks(input, config.res, config.codebook, threads, cancel);
  cull.triangle_codebook = std::move(coded.codebook);
  cull.triangle_codes = std::move(coded.codes);
  cull.triangle_seconds = seconds_since(start);
}

CullData build(const WideBvh& bvh, const CullConfig& config, std::uint32_t threads, const std::atomic<bool>* cancel) {
  CullData cull;
  cull.config = config;
  cull.all_set = VoxelMask::all_set(config.res);
  if (config.ray_mask == RayMaskMode::none) return cull;

  auto start = std::chrono::steady_clock::now();
  cull.masks = build_object_masks(bvh, {config.res, config.build, config.approx_depth,
                                       config.tolerance, threads, cancel});
  cull.mask_seconds = seconds_since(start);
  check_cancel(cancel);

  if (config.ray_mask == RayMaskMode::lut) {
    start = std::chrono::steady_clock::now();
    cull.lut = *cached_lut(config.res, config.face_res);
    cull.lut_seconds = seconds_since(start);
  }
  if (config.compressed) {
    start = std::chrono::steady_clock::now();
    const CodebookData data = codebook_data(bvh, config.res, config.face_res, config.codebook, threads);
    const CodebookInput input = data.input(cull.masks);
    CodedMasks coded = build_coded_masks(input, config.res, config.codebook, threads, cancel);
    cull.codebook = std::move(coded.codebook);
    cull.codes = std::move(coded.codes);
    cull.codebook_seconds = seconds_since(start);
  }
  if (config.triangle_masks) {
    check_cancel(cancel);
    build_triangle_cull(cull, bvh, threads, cancel);
  }
  return cull;
}

// What the memory errors name: the scene, or "culling".
std::string error_name(const WideBvh& bvh) { return bvh.source.empty() ? "culling" : bvh.source; }

}  // namespace

CullData build_cull_data(const WideBvh& bvh, const CullConfig& config, std::uint32_t threads,
                         const std::atomic<bool>* cancel) {
  if (config.ray_mask == RayMaskMode::none) return build(bvh, config, threads, cancel);
  // Every child's raw mask, kept beside its code, and about a whole VoxelMask more
  // while they are built and encoded (measured before the masks were stored in their
  // own words: 75 bytes per child at R = 4 on ponytail-7m, 115 at R = 6 on the
  // mansion). Triangle masks likewise, per triangle.
  const std::string name = error_name(bvh);
  const std::size_t masks = bvh.children.size() + (config.triangle_masks ? bvh.triangles.size() : 0);
  check_host_memory(name, "building the object masks of " + std::to_string(bvh.children.size()) + " child boxes" +
                              (config.triangle_masks ? " and " + std::to_string(bvh.triangles.size()) + " triangles" : ""),
                    masks * (mask_row_bytes(config.res) + sizeof(VoxelMask)));
  return naming_out_of_memory(name, "while building the object masks",
                              [&] { return build(bvh, config, threads, cancel); });
}

CullData add_triangle_masks(CullData cull, const WideBvh& bvh, std::uint32_t threads, const std::atomic<bool>* cancel) {
  if (cull.config.ray_mask == RayMaskMode::none || cull.config.triangle_masks)
    throw RuntimeError("add_triangle_masks: needs culling data without triangle masks");
  cull.config.triangle_masks = true;
  const std::string name = error_name(bvh);
  check_host_memory(name, "building the masks of " + std::to_string(bvh.triangles.size()) + " triangles",
                    bvh.triangles.size() * (mask_row_bytes(cull.config.res) + sizeof(VoxelMask)));
  naming_out_of_memory(name, "while building the triangle masks", [&] {
    build_triangle_cull(cull, bvh, threads, cancel);
  });
  return cull;
}

bool RayCuller::ray_mask(const gpu::BvhChild& child, VoxelMask& out) const {
  const Aabb box = mask_grid_box(child);
  if (!maskable(box)) return false;
  const int res = cull_.config.res;

  // Which slab planes bound the grid box's interval: the entry axis has the largest
  // near distance, the exit axis the smallest far distance (NaN slabs never win).
  float box_entry = -std::numeric_limits<float>::infinity();
  float box_exit = std::numeric_limits<float>::infinity();
  int entry_axis = 0, exit_axis = 0;
  for (int a = 0; a < 3; ++a) {
    const float near_plane = slab_.near_is_hi[a] ? box.hi[a] : box.lo[a];
    const float far_plane = slab_.near_is_hi[a] ? box.lo[a] : box.hi[a];
    const float tn = (near_plane - ray_.origin[a]) * slab_.inv_dir[a];
    const float tf = (far_plane - ray_.origin[a]) * slab_.inv_dir[a];
    if (tn > box_entry) box_entry = tn, entry_axis = a;
    if (tf < box_exit) box_exit = tf, exit_axis = a;
  }
  // The segment runs to the box exit, not to the current tmax: a float hit distance
  // can be far off for a sliver triangle, so a closer bound could exclude the point
  // where the ray truly meets it. It starts at the entry face, or inside the box when
  // the ray starts there (tmin > box_entry): every reported hit is truly beyond tmin,
  // which the triangle test's error bound guarantees. (Where the grid is the child's
  // box, the start is the box test's entry distance max(tmin, box_entry).)
  const bool start_inner = ray_.tmin > box_entry;
  const float t_start = start_inner ? ray_.tmin : box_entry;
  // The guard: a voxel the float math may wrongly leave out lies within the error of
  // the triangle, so the object mask has it while the error is below its tolerance.
  const float error = segment_error(ray_, box, box_exit) * float(res);  // voxel units
  if (!(double(error) < cull_.config.tolerance)) return false;

  if (cull_.config.ray_mask == RayMaskMode::dda) {
    const glm::dvec3 o(ray_.origin), d(ray_.dir);
    out = dda_ray_mask(box.lo, box.hi, res, o + double(t_start) * d, o + double(box_exit) * d,
                       double(error));
    return true;
  }

  const RayMaskLut& lut = cull_.lut;
  const glm::vec3 inv_extent = 1.0f / (box.hi - box.lo);
  auto normalized = [&](float t) { return (ray_.origin + t * ray_.dir - box.lo) * inv_extent; };
  const int exit_cell = face_cell(lut.face_res, exit_axis * 2 + 1 - slab_.near_is_hi[exit_axis],
                                  normalized(box_exit));
  const std::size_t fc = std::size_t(lut.face_cells());
  if (start_inner) {
    out = lut.inner_face[inner_cell(lut.face_res, normalized(t_start)) * fc + exit_cell];
  } else {
    const int entry_face = entry_axis * 2 + slab_.near_is_hi[entry_axis];
    out = lut.face_face[face_cell(lut.face_res, entry_face, normalized(t_start)) * fc + exit_cell];
  }
  return true;
}

bool RayCuller::keep_masked_triangle(std::uint32_t record, std::uint32_t triangle) const {
  if (cull_.config.ray_mask == RayMaskMode::none || record == kNoRecord) return true;
  if (record != row_record_) {
    row_record_ = record;
    row_usable_ = ray_mask(bvh_.children[record], row_);
  }
  return !row_usable_ || row_.intersects(cull_.triangle_mask(triangle));
}

bool RayCuller::operator()(std::uint32_t record, float /*t_entry*/, float /*t_exit*/) const {
  if (cull_.config.ray_mask == RayMaskMode::none) return true;
  const gpu::BvhChild& child = bvh_.children[record];
  if (cull_.child_all_set(record)) return true;  // nothing to cull: skip the lookup
  VoxelMask ray;
  const bool usable = ray_mask(child, ray);
  if (cull_.config.triangle_masks && gpu::is_leaf(child.ref)) row_record_ = record, row_usable_ = usable, row_ = ray;
  if (!usable) return true;
  return ray.intersects(cull_.child_mask(record, child));
}

}  // namespace subcull
