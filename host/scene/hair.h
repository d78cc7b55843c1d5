// hair.h: hair as strands (polylines), from TressFX .tfx files or generated, with follow
// hairs, tessellated into triangles (ribbons or tubes).
//
// Entry points: load_tfx() reads the guide strands of a file, add_follow_hairs() grows k
// extra strands around each guide, tessellate_hair() turns strands into triangles, and
// make_hair_scene() builds the procedural "hair-straight" / "hair-curly" scenes.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scene/scene.h"

namespace subcull {

// How strands become triangles. Lengths are in world units (the scene's final units,
// after the manifest's up axis and scale).
struct HairOptions {
  enum class Shape { ribbon, tube };
  Shape shape = Shape::ribbon;
  float width = 0.0f;         // world units; 0: 0.1 x the median segment length
  std::uint32_t sides = 3;    // tube sides (3..64)
  std::uint32_t follow = 0;   // follow hairs per guide strand
  float follow_radius = 0.0f; // world units; 0: a default derived from strand spacing
  std::uint32_t seed = 1;
  // A follow hair's offset from its guide grows from 1x at the root to
  // (1 + tip_separation)x at the tip (TressFX's tipSeparationFactor).
  float tip_separation = 1.0f;
  // Per-vertex random displacement of follow hairs, as a fraction of follow_radius,
  // growing from 0 at the root to this at the tip.
  float jitter = 0.1f;
};

// Strands of equal vertex count, stored strand after strand; the first vertex of each
// is its root.
struct Strands {
  std::uint32_t vertices_per_strand = 0;
  std::vector<glm::vec3> points;

  std::size_t strand_count() const {
    return vertices_per_strand == 0 ? 0 : points.size() / vertices_per_strand;
  }
  std::size_t segment_count() const {
    return strand_count() * (vertices_per_strand > 0 ? vertices_per_strand - 1 : 0);
  }
  const glm::vec3* strand(std::size_t s) const { return points.data() + s * vertices_per_strand; }
};

// Reads a TressFX .tfx file (version 3.0 or 4.0; layout in the README's Scenes section).
// Throws InputError "FILE: problem" on a truncated file, counts that do not fit the
// file, an unknown version or non-finite positions.
Strands load_tfx(const std::filesystem::path& path);

// Appends `more` to `strands`; InputError naming `file` when the vertex counts differ.
void append_strands(Strands& strands, const Strands& more, const std::filesystem::path& file);

// The median segment length over all strands (0 when there is none).
float median_segment_length(const Strands& strands);

// The default follow radius: the median distance from a root to its nearest other root
// (over a deterministic sample of roots), or 0.1 x the median strand length when all
// roots coincide.
float default_follow_radius(const Strands& strands);

// Returns the strands with options.follow follow hairs after each guide: guide 0, its
// follow hairs, guide 1, ... Each follow hair is its guide offset by a random vector in
// the plane perpendicular to the guide's root tangent (uniform in a disc of radius
// follow_radius), scaled from 1 at the root to 1 + tip_separation at the tip, plus a
// small per-vertex jitter. Deterministic for the seed.
Strands add_follow_hairs(const Strands& guides, const HairOptions& options);

// The triangles tessellate_hair() makes: 2 per segment for ribbons, 2 x sides per segment
// for tubes, follow hairs included.
std::size_t hair_triangle_count(std::size_t strands, std::uint32_t vertices_per_strand,
                                const HairOptions& options);

// The width used for `strands` under `options` (options.width, or its default).
float hair_width(const Strands& strands, const HairOptions& options);

// Appends the triangles of every strand (no follow hairs are added here) to the scene
// with `material`, strand after strand, segment after segment (ribbon: 2 triangles per
// segment; tube: 2 per side per segment). Each vertex lies at exactly width/2 from its
// strand point, so every triangle lies within width/2 of its segment.
// Ribbons face away from `center`: a ribbon's width runs along
// cross(tangent, point - center), so its normal points away from the centre (the
// TressFX assets' look from outside). Tubes are open N-gon prisms with a twist-free
// (parallel-transported) frame.
void tessellate_hair(const Strands& strands, float width, HairOptions::Shape shape,
                     std::uint32_t sides, glm::vec3 center, std::uint32_t material, Scene& scene);

// A scene of hair only (one material, a white sky), follow hairs and tessellation from
// `options`; the source is `name`. InputError naming `name` on bad options.
Scene make_strand_scene(const Strands& guides, const HairOptions& options, const std::string& name,
                        const LoadOptions& load_options = {});

// The procedural hair styles of the built-in scenes.
enum class HairStyle { straight, curly };

// Strands on the upper part of a unit head at the origin: straight hair falls down
// under gravity; curly hair winds a helix around such a path. Deterministic for a seed.
Strands make_procedural_strands(HairStyle style, std::uint32_t strands, std::uint32_t seed);

// "hair-straight" or "hair-curly": a head with procedural hair (guides tessellated with
// `options`, ~30-50k triangles without follow hairs), a ground plane, an area light and a
// sky. Deterministic for the seed.
Scene make_hair_scene(HairStyle style, const HairOptions& options = {});

// A built-in scene by name (is_builtin_scene()); `hair` applies to the hair scenes.
// InputError for an unknown name.
Scene make_builtin_scene(const std::string& name, const HairOptions& hair = {});

}  // namespace subcull
