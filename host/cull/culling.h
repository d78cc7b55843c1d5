// culling.h: subspace culling on the CPU: build everything a traversal needs, and the
// per-child test the traversal calls before it visits a child whose box the ray hit.
//
// Entry points: build_cull_data() once per BVH and configuration; RayCuller as the
// ChildFilter of closest_hit_filtered() / any_hit_filtered() (trace/traversal.h).
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "cull/codebook.h"
#include "cull/object_masks.h"
#include "cull/ray_mask.h"
#include "cull/voxel_mask.h"
#include "trace/traversal.h"

namespace subcull {

enum class RayMaskMode { none, lut, dda };

struct CullConfig {
  RayMaskMode ray_mask = RayMaskMode::lut;
  int res = 4;                                   // R
  MaskBuild build = MaskBuild::exact;
  int approx_depth = 1;
  bool compressed = true;                        // 1-byte codebook index per child
  CodebookKind codebook = CodebookKind::optimized;
  int face_res = 0;                              // LUT face cells per edge, 0: R
  double tolerance = kMaskTolerance;             // object-mask growth, voxel units
  // An extension of the paper (`--triangle-masks`): a mask per triangle in its leaf's
  // grid, stored like the children's (raw, or a code into tables of their own), tested
  // before each triangle of a leaf the ray visits.
  bool triangle_masks = false;

  // A short name, e.g. "R4 exact cb-opt lut" (" +tri" with triangle masks).
  std::string name() const;
};

struct CullData {
  CullConfig config;
  MaskArray masks;                  // object mask per child record (uncompressed)
  Codebook codebook;                // when compressed
  std::vector<std::uint8_t> codes;  // codebook index per child record
  RayMaskLut lut;                   // when ray_mask == lut
  double mask_seconds = 0.0, codebook_seconds = 0.0, lut_seconds = 0.0;

  // The mask the traversal sees: the codebook pattern when compressed.
  VoxelMask child_mask(std::uint32_t record, const gpu::BvhChild& child) const {
    return config.compressed ? codebook.pattern(codes[record], mask_context(child)) : masks[record];
  }
  bool child_all_set(std::uint32_t record) const {
    return config.compressed ? codes[record] == kAllSetIndex : masks[record] == all_set;
  }
  VoxelMask all_set;

  // With config.triangle_masks, per triangle (bvh.triangles order): its mask in its
  // leaf's grid (build_triangle_masks()), and when compressed its leaf's context and
  // its code into triangle_codebook (a table per leaf context, built like the
  // children's from the triangles' masks, each weighted by its leaf's area).
  MaskArray triangle_masks;
  std::vector<std::uint8_t> triangle_context;
  Codebook triangle_codebook;
  std::vector<std::uint8_t> triangle_codes;
  double triangle_seconds = 0.0;  // triangle masks and their codebook
  VoxelMask triangle_mask(std::uint32_t triangle) const {
    return config.compressed ? triangle_codebook.pattern(triangle_codes[triangle], triangle_context[triangle])
                             : triangle_masks[triangle];
  }
  // Bytes the triangle masks add: 1 code per triangle plus the leaf contexts' tables, or the
  // raw masks (each mask_row_bytes()); 0 without them.
  std::size_t triangle_mask_bytes() const;
  // With a codebook, frees the raw masks its codes encode (mask_row_bytes() per child
  // and triangle): culling reads codes and patterns only (child_mask(), triangle_mask()),
  // on the CPU and the GPU. Nothing without a codebook, whose masks are the data.
  void release_encoded_masks();
  // The same culling without the triangle-mask extension (config.triangle_masks off,
  // its data freed): what build_cull_data() gives for that configuration.
  void drop_triangle_masks();
  // Bytes of mask data: codes (1 per child; on the device they fill unused bits of the
  // child records) + codebook tables, or the raw masks; each pattern or mask
  // mask_row_bytes(). The LUT apart. The device's buffers hold exactly this
  // (DeviceBvh::mask_bytes() plus the codes).
  std::size_t mask_bytes() const;
  std::size_t lut_bytes() const { return config.ray_mask == RayMaskMode::lut ? lut.packed_bytes() : 0; }
};

// `cancel`: when another thread sets it, the build throws BuildCancelled (common/error.h)
// within a few hundred masks, or a round of the optimized codebook.
CullData build_cull_data(const WideBvh& bvh, const CullConfig& config, std::uint32_t threads = 0,
                         const std::atomic<bool>* cancel = nullptr);

// The triangle-mask extension added to culling data built without it (config.
// triangle_masks off): its object masks, codebook and table are kept and only the
// triangles' masks are built, so the result is what build_cull_data() gives with
// triangle masks on, in the time of their part alone. The bench's and the viewer's
// "+tri" configurations come from their twins so. `cancel` as above.
CullData add_triangle_masks(CullData cull, const WideBvh& bvh, std::uint32_t threads = 0,
                            const std::atomic<bool>* cancel = nullptr);

// What a codebook builder takes besides the masks (codebook.h): per child record its
// weight (the work culling it saves: its subtree's tests, times its surface area) and
// its mask context, and the ray-mask table's rows with how often random rays look each
// up. build_cull_data() builds it; the mask bench times the codebook on it. The
// frequency builder counts masks and needs neither weights nor rows: for it there
// are none.
struct CodebookData {
  std::vector<float> weights;
  std::vector<std::uint8_t> context;
  WeightedRows rows;

  CodebookInput input(MaskView masks) const {
    return {masks, weights, context, rows.rows, rows.counts, rows.samples};
  }
};
CodebookData codebook_data(const WideBvh& bvh, int res, int face_res = 0,
                           CodebookKind kind = CodebookKind::optimized, std::uint32_t threads = 1);

// Float error bound, in box-normalized units, of the segment ends and triangle hits
// on this child; a ray mask is used only while it is below the object masks'
// tolerance. Errors of o + t d grow with t |d|, not with the box, hence the check
// per ray and box.
inline float segment_error(const gpu::Ray& ray, const Aabb& box, float t_exit) {
  // Points o + t d carry about 3 ulps of t |d| (the slab distance and the product)
  // plus 2 of their own magnitude; the watertight test decides a hit with about 4
  // ulps of the vertices' distance from the origin. Doubled for safety.
  constexpr float kUlp = 5.96e-8f;
  const glm::vec3 ad = glm::abs(ray.dir);
  const glm::vec3 ab = glm::max(glm::abs(box.lo), glm::abs(box.hi));
  const float distance = std::abs(t_exit) * std::max({ad.x, ad.y, ad.z});
  const float error = kUlp * (14.0f * distance + 4.0f * std::max({ab.x, ab.y, ab.z}));
  const glm::vec3 e = box.hi - box.lo;
  return error / std::min({e.x, e.y, e.z});
}

// The ChildFilter for one ray: false when the child's mask and the ray's mask share
// no voxel.
class RayCuller {
 public:
  RayCuller(const WideBvh& bvh, const CullData& cull, const gpu::Ray& ray)
      : bvh_(bvh), cull_(cull), ray_(ray), slab_(ray) {}

  bool operator()(std::uint32_t record, float t_entry, float t_exit) const;

  // The ray mask of the child's segment on its mask grid (mask_grid_box()): from where
  // the ray enters the grid box, or from its origin inside it, to where it leaves.
  // False when this ray/box pair is not culled (a box with no grid, float error above
  // the mask tolerance).
  bool ray_mask(const gpu::BvhChild& child, VoxelMask& out) const;

  // The traversal's triangle hook (trace/traversal.h), for triangle masks: false when
  // the ray's row in the grid of leaf `record` misses the mask of its triangle
  // `triangle`. Always true without triangle masks, and for a root that is a leaf.
  bool keep_triangle(std::uint32_t record, std::uint32_t triangle) const {
    return !cull_.config.triangle_masks || keep_masked_triangle(record, triangle);  // inline: every test asks
  }

 private:
  bool keep_masked_triangle(std::uint32_t record, std::uint32_t triangle) const;

  const WideBvh& bvh_;
  const CullData& cull_;
  const gpu::Ray& ray_;
  SlabRay slab_;
  // The row of the last leaf keep_triangle() was asked about, computed once per leaf.
  mutable std::uint32_t row_record_ = kNoRecord;
  mutable bool row_usable_ = false;
  mutable VoxelMask row_;
};

}  // namespace subcull
