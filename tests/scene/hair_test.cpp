// hair_test.cpp: the strand tessellator (ribbons, tubes), follow hairs, the width
// defaults and the procedural hair scenes.
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "scene/hair.h"
#include "scene_test_util.h"

namespace subcull::test {
namespace {

// Wavy strands along +y over a small grid of roots; segment lengths vary per strand.
Strands wavy_strands(std::uint32_t count, std::uint32_t vertices) {
  Strands s;
  s.vertices_per_strand = vertices;
  for (std::uint32_t k = 0; k < count; ++k) {
    const glm::vec3 root(float(k % 4) * 0.3f, 0.0f, float(k / 4) * 0.3f);
    const float step = 0.1f + 0.02f * float(k);
    for (std::uint32_t i = 0; i < vertices; ++i) {
      const float t = float(i) * step;
      s.points.push_back(root + glm::vec3(0.2f * std::sin(3.0f * t + float(k)), t, 0.15f * std::cos(2.0f * t)));
    }
  }
  return s;
}

// Distance from p to the segment [a, b], in double.
double segment_distance(glm::vec3 p, glm::vec3 a, glm::vec3 b) {
  const glm::dvec3 pa = glm::dvec3(p) - glm::dvec3(a), ba = glm::dvec3(b) - glm::dvec3(a);
  const double len2 = glm::dot(ba, ba);
  const double t = len2 > 0.0 ? std::clamp(glm::dot(pa, ba) / len2, 0.0, 1.0) : 0.0;
  return glm::length(pa - t * ba);
}

// Tessellates `strands` into a fresh scene.
Scene tessellate(const Strands& strands, float width, HairOptions::Shape shape, std::uint32_t sides = 3,
                 glm::vec3 center = glm::vec3(0.0f)) {
  Scene scene;
  scene.materials = {Material{}};
  tessellate_hair(strands, width, shape, sides, center, 0, scene);
  return scene;
}

// Every triangle's corners lie within width/2 of its own segment (strand after strand,
// segment after segment, `per_segment` triangles each); the capsule around a segment is
// convex, so the whole triangle lies in it.
void expect_within_strand(const Scene& scene, const Strands& strands, float width, std::uint32_t per_segment) {
  const std::uint32_t segments = strands.vertices_per_strand - 1;
  ASSERT_EQ(scene.triangle_count(), strands.strand_count() * segments * per_segment);
  const double limit = 0.5 * double(width) * (1.0 + 1e-5) + 1e-6;
  double worst = 0.0;
  for (std::size_t t = 0; t < scene.triangle_count(); ++t) {
    const std::size_t segment = t / per_segment;
    const glm::vec3* p = strands.strand(segment / segments);
    const std::size_t i = segment % segments;
    for (int k = 0; k < 3; ++k) {
      worst = std::max(worst, segment_distance(scene.positions[scene.triangles[t][k]], p[i], p[i + 1]));
    }
  }
  EXPECT_LE(worst, limit);
  // And the tessellation has its width: not a degenerate sliver along the strand.
  EXPECT_GE(worst, 0.45 * double(width));
}

TEST(Hair, RibbonAndTubeTriangleCounts) {
  const Strands s = wavy_strands(6, 9);
  ASSERT_EQ(s.strand_count(), 6u);
  ASSERT_EQ(s.segment_count(), 48u);
  const Scene ribbon = tessellate(s, 0.01f, HairOptions::Shape::ribbon);
  EXPECT_EQ(ribbon.triangle_count(), 6u * 8u * 2u);
  EXPECT_EQ(ribbon.positions.size(), 6u * 9u * 2u);
  const Scene tube = tessellate(s, 0.01f, HairOptions::Shape::tube, 5);
  EXPECT_EQ(tube.triangle_count(), 6u * 8u * 5u * 2u);
  EXPECT_EQ(tube.positions.size(), 6u * 9u * 5u);
  ASSERT_EQ(tube.material_ids.size(), tube.triangle_count());

  HairOptions o;
  EXPECT_EQ(hair_triangle_count(6, 9, o), ribbon.triangle_count());
  o.shape = HairOptions::Shape::tube;
  o.sides = 5;
  EXPECT_EQ(hair_triangle_count(6, 9, o), tube.triangle_count());
  o.follow = 3;
  EXPECT_EQ(make_strand_scene(s, o, "wavy").triangle_count(), 6u * 4u * 8u * 10u);
  EXPECT_EQ(hair_triangle_count(6, 9, o), 6u * 4u * 8u * 10u);
}

TEST(Hair, EveryTriangleLiesWithinTheStrandWidth) {
  const Strands s = wavy_strands(8, 12);
  for (float width : {0.002f, 0.05f}) {
    expect_within_strand(tessellate(s, width, HairOptions::Shape::ribbon, 3, glm::vec3(0.5f, 0.5f, 0.3f)), s,
                         width, 2);
    for (std::uint32_t sides : {3u, 4u, 7u}) {
      expect_within_strand(tessellate(s, width, HairOptions::Shape::tube, sides), s, width, 2 * sides);
    }
  }
  // Follow hairs too: each triangle against its own (follow) strand.
  HairOptions o;
  o.follow = 5;
  o.follow_radius = 0.05f;
  const Strands all = add_follow_hairs(s, o);
  expect_within_strand(tessellate(all, 0.01f, HairOptions::Shape::ribbon), all, 0.01f, 2);
}

TEST(Hair, RibbonsSpanTheirWidthAndFaceAwayFromTheCentre) {
  const Strands s = wavy_strands(8, 12);
  const glm::vec3 center(0.45f, 0.6f, 0.3f);
  const Scene r = tessellate(s, 0.02f, HairOptions::Shape::ribbon, 3, center);
  // The two vertices of each strand point are `width` apart, perpendicular to the strand.
  for (std::size_t v = 0; v < s.points.size(); ++v) {
    const glm::vec3 a = r.positions[2 * v], b = r.positions[2 * v + 1];
    EXPECT_NEAR(glm::length(b - a), 0.02f, 1e-6f);
    EXPECT_NEAR(glm::length(0.5f * (a + b) - s.points[v]), 0.0f, 1e-6f);
  }
  std::size_t away = 0;
  for (const auto& c : triangle_corners(r)) {
    const glm::vec3 n = glm::cross(c[1] - c[0], c[2] - c[0]);
    if (glm::dot(n, (c[0] + c[1] + c[2]) / 3.0f - center) > 0.0f) ++away;
  }
  EXPECT_GE(away, r.triangle_count() * 99 / 100);
}

TEST(Hair, DefaultWidthIsATenthOfTheMedianSegment) {
  // Three strands with segments of 1, 2 and 3 units: median 2, width 0.2.
  Strands s;
  s.vertices_per_strand = 3;
  for (float len : {1.0f, 2.0f, 3.0f}) {
    const glm::vec3 root(10.0f * len, 0.0f, 0.0f);
    s.points.insert(s.points.end(), {root, root + glm::vec3(0, len, 0), root + glm::vec3(0, 2 * len, 0)});
  }
  EXPECT_FLOAT_EQ(median_segment_length(s), 2.0f);
  HairOptions o;
  EXPECT_FLOAT_EQ(hair_width(s, o), 0.2f);
  const Scene scene = make_strand_scene(s, o, "three");
  EXPECT_NEAR(glm::length(scene.positions[1] - scene.positions[0]), 0.2f, 1e-6f);
  o.width = 0.5f;
  EXPECT_FLOAT_EQ(hair_width(s, o), 0.5f);
}

TEST(Hair, FollowHairsCountPlacementAndDeterminism) {
  const Strands guides = wavy_strands(5, 10);
  HairOptions o;
  o.follow = 4;
  o.follow_radius = 0.1f;
  o.tip_separation = 1.0f;
  o.jitter = 0.1f;
  const Strands all = add_follow_hairs(guides, o);
  ASSERT_EQ(all.vertices_per_strand, 10u);
  ASSERT_EQ(all.strand_count(), 5u * 5u);
  double mean_offset = 0.0;
  for (std::size_t g = 0; g < 5; ++g) {
    const glm::vec3* guide = guides.strand(g);
    // The guide itself comes first, unchanged.
    const glm::vec3* copy = all.strand(g * 5);
    for (std::uint32_t i = 0; i < 10; ++i) ASSERT_EQ(copy[i], guide[i]);
    const glm::vec3 tangent = glm::normalize(guide[1] - guide[0]);
    for (std::size_t f = 1; f <= 4; ++f) {
      const glm::vec3* follow = all.strand(g * 5 + f);
      const glm::vec3 root_offset = follow[0] - guide[0];
      // Roots: within the radius, in the plane perpendicular to the root tangent.
      EXPECT_LE(glm::length(root_offset), 0.1f * 1.0001f);
      EXPECT_NEAR(glm::dot(root_offset, tangent), 0.0f, 1e-6f);
      mean_offset += glm::length(root_offset) / 20.0;
      for (std::uint32_t i = 0; i < 10; ++i) {
        const float along = float(i) / 9.0f;
        // Offset times (1 + tip x along), plus jitter of at most 0.1 x radius x along per axis.
        const float bound = 0.1f * (1.0f + along) + std::sqrt(3.0f) * 0.01f * along + 1e-6f;
        EXPECT_LE(glm::length(follow[i] - guide[i]), bound);
      }
      // The tip separates: further from the guide than the root (up to the jitter).
      EXPECT_GE(glm::length(follow[9] - guide[9]), 2.0f * glm::length(root_offset) - 0.018f);
    }
  }
  EXPECT_GT(mean_offset, 0.03);  // the offsets are spread over the disc, not all zero
  EXPECT_EQ(add_follow_hairs(guides, o).points, all.points);
  HairOptions other = o;
  other.seed = 7;
  EXPECT_NE(add_follow_hairs(guides, other).points, all.points);
  o.follow = 0;
  EXPECT_EQ(add_follow_hairs(guides, o).points, guides.points);
}

TEST(Hair, DefaultFollowRadiusIsTheRootSpacing) {
  // Straight strands rooted on a 4 x 3 grid of spacing 0.3: the nearest other root is 0.3 away.
  Strands s;
  s.vertices_per_strand = 4;
  for (int k = 0; k < 12; ++k) {
    const glm::vec3 root(float(k % 4) * 0.3f, 0.0f, float(k / 4) * 0.3f);
    for (int i = 0; i < 4; ++i) s.points.push_back(root + glm::vec3(0.0f, 0.1f * float(i), 0.0f));
  }
  EXPECT_NEAR(default_follow_radius(s), 0.3f, 1e-5f);
  HairOptions o;
  o.follow = 3;
  const Strands all = add_follow_hairs(s, o);
  for (std::size_t g = 0; g < 12; ++g) {
    for (std::size_t f = 1; f <= 3; ++f) {
      EXPECT_LE(glm::length(all.strand(g * 4 + f)[0] - s.strand(g)[0]), 0.3f * 1.0001f);
    }
  }
}

TEST(Hair, BadHairOptionsAndTooManyTrianglesFail) {
  const Strands s = wavy_strands(2, 4);
  HairOptions o;
  o.sides = 2;
  EXPECT_THROW(make_strand_scene(s, o, "x"), InputError);
  o = {};
  o.width = std::nanf("");
  EXPECT_THROW(make_strand_scene(s, o, "x"), InputError);
  // 100 strands x 1000 points x 10001 x 128 triangles per segment: refused before allocating.
  Strands big;
  big.vertices_per_strand = 1000;
  big.points.assign(100u * 1000u, glm::vec3(0.0f));
  for (std::size_t v = 0; v < big.points.size(); ++v) big.points[v].y = float(v % 1000);
  o = {};
  o.follow = 10000;
  o.shape = HairOptions::Shape::tube;
  o.sides = 64;
  try {
    make_strand_scene(big, o, "big");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("big: ", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("too many"), std::string::npos) << e.what();
  }
}

// Past the BVH layout's 2^27 - 1 triangles (but within 32-bit indices) is refused
// before tessellating too, for what it is: the budget keeps a regression from
// allocating the 11 GB this would take.
TEST(Hair, FollowHairsPastTheBvhLayoutAreRefusedBeforeTessellating) {
  const Strands guides = wavy_strands(16, 1000);
  HairOptions o;
  o.follow = 10000;  // 16 x 10001 x 999 x 2 = 319.7 M triangles
  ASSERT_EQ(setenv("SUBCULL_HOST_MEMORY", std::to_string(64u << 20).c_str(), 1), 0);
  try {
    make_strand_scene(guides, o, "guides.tfx");
    ADD_FAILURE() << "no refusal";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "guides.tfx: 319711968 hair triangles are too many (the BVH layout holds at most 134217727)");
  }
  unsetenv("SUBCULL_HOST_MEMORY");
}

// Follow hairs multiply the triangles before anything is allocated: a count within
// 2^32 but beyond the host's memory is refused with the estimate, not met by the
// kernel's OOM killer. A budget of 64 MiB stands in for a small machine.
TEST(Hair, FollowHairsBeyondTheHostMemoryAreRefusedBeforeTessellating) {
  const Strands guides = wavy_strands(16, 32);
  HairOptions o;
  o.follow = 10000;  // 16 x 10001 x 31 x 2 = 9.9 M ribbon triangles, about 340 MB
  ASSERT_EQ(setenv("SUBCULL_HOST_MEMORY", std::to_string(64u << 20).c_str(), 1), 0);
  try {
    make_strand_scene(guides, o, "guides.tfx");
    ADD_FAILURE() << "no refusal";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("guides.tfx: too large for the host memory: tessellating 9920992 hair triangles needs about ", 0), 0u) << m;
  }
  // The same guides with a few follow hairs fit.
  o.follow = 3;
  EXPECT_EQ(make_strand_scene(guides, o, "guides.tfx").triangle_count(), 16u * 4u * 31u * 2u);
  unsetenv("SUBCULL_HOST_MEMORY");
}

TEST(ProceduralHair, BuiltInScenesLoadByName) {
  for (const char* name : {"hair-straight", "hair-curly"}) {
    EXPECT_TRUE(is_builtin_scene(name));
    const Scene a = load_scene(name);
    EXPECT_EQ(a.source, name);
    // Small enough for CI, large enough to be hair.
    EXPECT_GE(a.triangle_count(), 20000u) << name;
    EXPECT_LE(a.triangle_count(), 60000u) << name;
    EXPECT_EQ(a.dropped_triangles, 0u) << name;
    ASSERT_TRUE(a.camera.has_value());
    bool emits = false;
    for (std::uint32_t id : a.material_ids) emits = emits || a.materials.at(id).emission.x > 0.0f;
    EXPECT_TRUE(emits) << name;
    const Scene b = load_scene(name);
    EXPECT_EQ(a.positions, b.positions) << name;
    EXPECT_EQ(a.triangles, b.triangles) << name;
  }
  EXPECT_FALSE(is_builtin_scene("hair-wavy"));
}

TEST(ProceduralHair, StrandsStayOutsideTheHeadAndAreSeedDependent) {
  for (HairStyle style : {HairStyle::straight, HairStyle::curly}) {
    const Strands s = make_procedural_strands(style, 300, 1);
    ASSERT_EQ(s.strand_count(), 300u);
    float lowest = 1e9f, reach = 0.0f;
    for (const glm::vec3& p : s.points) {
      EXPECT_GE(glm::length(p), 0.999f);  // on or outside the unit head
      lowest = std::min(lowest, p.y);
      reach = std::max(reach, glm::length(p));
    }
    EXPECT_GT(lowest, -2.4f);  // above the ground
    EXPECT_GT(reach, 1.5f);    // the strands have length
    for (std::size_t k = 0; k < s.strand_count(); ++k) {
      EXPECT_NEAR(glm::length(s.strand(k)[0]), 1.0f, 1e-5f);  // rooted on the scalp
      for (std::uint32_t i = 0; i + 1 < s.vertices_per_strand; ++i) {
        ASSERT_GT(glm::length(s.strand(k)[i + 1] - s.strand(k)[i]), 1e-4f);
      }
    }
    EXPECT_NE(make_procedural_strands(style, 300, 2).points, s.points);
  }
  // Curly strands wind: their path is much longer than the root-to-tip distance.
  const Strands curly = make_procedural_strands(HairStyle::curly, 50, 1);
  const Strands straight = make_procedural_strands(HairStyle::straight, 50, 1);
  auto winding = [](const Strands& s) {
    double ratio = 0.0;
    for (std::size_t k = 0; k < s.strand_count(); ++k) {
      double path = 0.0;
      for (std::uint32_t i = 0; i + 1 < s.vertices_per_strand; ++i) path += glm::length(s.strand(k)[i + 1] - s.strand(k)[i]);
      ratio += path / glm::length(s.strand(k)[s.vertices_per_strand - 1] - s.strand(k)[0]);
    }
    return ratio / double(s.strand_count());
  };
  EXPECT_GT(winding(curly), 1.5 * winding(straight));
}

TEST(ProceduralHair, HairOptionsApply) {
  // The hair is the most used material; tubes of 4 sides make 4x the ribbons' triangles,
  // one follow hair doubles them.
  auto hair_triangles = [](const Scene& s) {
    std::vector<std::size_t> per_material(s.materials.size());
    for (std::uint32_t id : s.material_ids) ++per_material[id];
    return *std::max_element(per_material.begin(), per_material.end());
  };
  HairOptions o;
  const std::size_t ribbons = hair_triangles(make_hair_scene(HairStyle::curly, o));
  EXPECT_GT(ribbons, 20000u);
  o.shape = HairOptions::Shape::tube;
  o.sides = 4;
  EXPECT_EQ(hair_triangles(make_hair_scene(HairStyle::curly, o)), 4 * ribbons);
  o = {};
  o.follow = 1;
  EXPECT_EQ(hair_triangles(make_hair_scene(HairStyle::curly, o)), 2 * ribbons);
}

}  // namespace
}  // namespace subcull::test
