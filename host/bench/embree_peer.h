// embree_peer.h: the bench's peer: the same rays traced by Intel Embree 3 on the CPU,
// for its speed beside ours and for an independent check of our closest hits.
//
// Built only when CMake finds Embree (SUBCULL_HAVE_EMBREE); without it
// embree_available() is false and EmbreeScene's constructor throws RuntimeError.
// compare_hits() needs no Embree: it classifies any two hit lists for the same rays.
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "scene/scene.h"
#include "subcull_layout.h"

namespace subcull {

bool embree_available();
std::string embree_version();  // "3.13.5", or "" without Embree

// An Embree scene of the Scene's triangles, in Scene order (primID = Scene triangle
// index, as our Hit.prim). Robust mode (RTC_SCENE_FLAG_ROBUST: no optimizations that
// lose accuracy), high build quality, built on `threads` threads.
class EmbreeScene {
 public:
  explicit EmbreeScene(const Scene& scene, std::uint32_t threads = 0);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  double build_seconds() const { return build_seconds_; }
  // Closest hit of every ray (rtcIntersect1 on `threads` threads): t (+inf on a miss),
  // the Scene triangle index (SC_NO_HIT), u, v (barycentrics of the second and third
  // vertices, as ours).
  void trace(std::span<const gpu::Ray> rays, std::span<gpu::Hit> hits, std::uint32_t threads = 0) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double build_seconds_ = 0.0;
};

// How two closest-hit lists for the same rays agree. A ray agrees when both miss, or
// both hit at distances within `rel_tolerance` of each other (relative to the larger;
// the triangles may differ: a ray through a shared edge hits both at the same t).
// The disagreements that two correct float tests can produce are ties:
// - distance ties: both hit, and the distances differ by less than the float error of
//   a ray/triangle test, kTieUlps ulps of the farthest vertex's distance from the
//   origin (a diffuse ray starting just above a large ground triangle: t = 0.01 with
//   vertices 40 units away carries an error above 1e-4 relative);
// - edge ties: the nearer of the two hits, the one the other side did not report, lies
//   within kTieBarycentric of an edge of its triangle (barycentrics in double), or the
//   ray grazes the triangle's plane (|cos| < kTieCosine), so either decision is right.
// Every other disagreement is counted in `other` (expected: none).
struct HitAgreement {
  static constexpr double kTieBarycentric = 1e-5;
  static constexpr double kTieCosine = 1e-4;
  static constexpr double kTieUlps = 16.0;

  std::uint64_t rays = 0;
  std::uint64_t both_miss = 0, both_hit = 0;
  std::uint64_t agree = 0;           // both miss, or t within the tolerance
  std::uint64_t distance_ties = 0;   // t apart by less than the test's float error
  std::uint64_t edge_ties = 0;       // the nearer hit on an edge or grazing
  std::uint64_t other = 0;           // disagreements that are not ties
  double max_relative_difference = 0.0;  // of t over the agreeing hits
  std::vector<std::size_t> other_examples;  // the first few rays in `other`

  double agree_share() const { return rays ? double(agree) / double(rays) : 1.0; }
  std::uint64_t ties() const { return distance_ties + edge_ties; }
};

HitAgreement compare_hits(const Scene& scene, std::span<const gpu::Ray> rays, std::span<const gpu::Hit> ours,
                          std::span<const gpu::Hit> theirs, double rel_tolerance = 1e-4);

}  // namespace subcull
