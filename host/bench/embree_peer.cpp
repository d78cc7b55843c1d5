#include "bench/embree_peer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include "common/error.h"
#include "common/parallel.h"

#ifdef SUBCULL_HAVE_EMBREE
#include <embree3/rtcore.h>
#endif

namespace subcull {

#ifdef SUBCULL_HAVE_EMBREE

bool embree_available() { return true; }
std::string embree_version() { return RTC_VERSION_STRING; }

struct EmbreeScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::string error;  // the last message of the device's error callback

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
  void check(const char* what) const {
    const RTCError e = rtcGetDeviceError(device);
    if (e != RTC_ERROR_NONE)
      throw RuntimeError(std::string("Embree: ") + what + " failed (error " + std::to_string(int(e)) + ")" +
                         (error.empty() ? "" : ": " + error));
  }
};

EmbreeScene::EmbreeScene(const Scene& scene, std::uint32_t threads) : impl_(std::make_unique<Impl>()) {
  const auto start = std::chrono::steady_clock::now();
  const std::string config = "threads=" + std::to_string(resolve_threads(threads));
  impl_->device = rtcNewDevice(config.c_str());
  if (!impl_->device)
    throw RuntimeError("Embree: cannot create a device (error " + std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
  rtcSetDeviceErrorFunction(
      impl_->device, [](void* user, RTCError, const char* message) { static_cast<Impl*>(user)->error = message; },
      impl_.get());

  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree pads its own buffers so that the last vertex can be read as 16 bytes.
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), scene.positions.size()));
  auto* indices = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), scene.triangles.size()));
  if (!vertices || !indices) {
    rtcReleaseGeometry(geometry);
    impl_->check("allocating the geometry buffers");
    throw RuntimeError("Embree: cannot allocate the geometry buffers");
  }
  for (std::size_t i = 0; i < scene.positions.size(); ++i)
    std::memcpy(vertices + 3 * i, &scene.positions[i], 3 * sizeof(float));
  for (std::size_t i = 0; i < scene.triangles.size(); ++i)
    std::memcpy(indices + 3 * i, &scene.triangles[i], 3 * sizeof(std::uint32_t));
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(impl_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(impl_->scene);
  impl_->check("building the scene");
  build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

EmbreeScene::~EmbreeScene() = default;

void EmbreeScene::trace(std::span<const gpu::Ray> rays, std::span<gpu::Hit> hits, std::uint32_t threads) const {
  if (hits.size() < rays.size()) throw RuntimeError("Embree: hit buffer smaller than the ray batch");
  RTCScene scene = impl_->scene;
  parallel_for(rays.size(), 256, threads, [&](std::size_t begin, std::size_t end, std::uint32_t) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (std::size_t i = begin; i < end; ++i) {
      const gpu::Ray& r = rays[i];
      RTCRayHit rh;
      rh.ray.org_x = r.origin.x;
      rh.ray.org_y = r.origin.y;
      rh.ray.org_z = r.origin.z;
      rh.ray.tnear = r.tmin;
      rh.ray.dir_x = r.dir.x;
      rh.ray.dir_y = r.dir.y;
      rh.ray.dir_z = r.dir.z;
      rh.ray.time = 0.0f;
      rh.ray.tfar = r.tmax;
      rh.ray.mask = 0xFFFFFFFFu;
      rh.ray.id = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(scene, &context, &rh);
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
        hits[i] = {std::numeric_limits<float>::infinity(), gpu::SC_NO_HIT, 0.0f, 0.0f};
      else
        hits[i] = {rh.ray.tfar, rh.hit.primID, rh.hit.u, rh.hit.v};
    }
  });
  impl_->check("tracing");
}

#else  // no Embree

bool embree_available() { return false; }
std::string embree_version() { return ""; }

struct EmbreeScene::Impl {};

EmbreeScene::EmbreeScene(const Scene&, std::uint32_t) {
  throw RuntimeError("subcull was built without Embree (install libembree-dev and reconfigure)");
}
EmbreeScene::~EmbreeScene() = default;
void EmbreeScene::trace(std::span<const gpu::Ray>, std::span<gpu::Hit>, std::uint32_t) const {}

#endif

namespace {

// True when a hit on `prim` at parameter t is ill-conditioned for a float test:
// its point lies within kTieBarycentric of an edge (barycentrics in double), or the
// ray grazes the plane.
bool ill_conditioned(const Scene& scene, const gpu::Ray& ray, std::uint32_t prim) {
  const glm::uvec3 tri = scene.triangles[prim];
  const glm::dvec3 p0(scene.positions[tri.x]), p1(scene.positions[tri.y]), p2(scene.positions[tri.z]);
  const glm::dvec3 o(ray.origin), d(ray.dir);
  const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0;
  const glm::dvec3 n = glm::cross(e1, e2);
  const double nd = glm::dot(n, d);
  const double scale = glm::length(n) * glm::length(d);
  if (!(scale > 0.0) || std::abs(nd) < HitAgreement::kTieCosine * scale) return true;
  // Barycentrics of the ray's crossing of the plane (Moeller-Trumbore in double).
  const glm::dvec3 s = o - p0;
  const glm::dvec3 q = glm::cross(s, e1);
  const glm::dvec3 pv = glm::cross(d, e2);
  const double det = glm::dot(e1, pv);
  const double b1 = glm::dot(s, pv) / det, b2 = glm::dot(d, q) / det;
  const double b0 = 1.0 - b1 - b2;
  const double nearest_edge = std::min({b0, b1, b2});
  return std::abs(nearest_edge) <= HitAgreement::kTieBarycentric;
}

// The float error of a hit distance on `prim`, in units of t: kTieUlps ulps of the
// farthest vertex's distance from the ray origin (the watertight test works on vertices
// relative to the origin, so its error scales with them, not with t).
double distance_error(const Scene& scene, const gpu::Ray& ray, std::uint32_t prim) {
  const glm::uvec3 tri = scene.triangles[prim];
  const glm::dvec3 o(ray.origin);
  const double reach = std::max({glm::length(glm::dvec3(scene.positions[tri.x]) - o),
                                 glm::length(glm::dvec3(scene.positions[tri.y]) - o),
                                 glm::length(glm::dvec3(scene.positions[tri.z]) - o)});
  const double ulp = 1.0 / 16777216.0;  // 2^-24
  return HitAgreement::kTieUlps * ulp * reach / std::max(1e-30, glm::length(glm::dvec3(ray.dir)));
}

}  // namespace

HitAgreement compare_hits(const Scene& scene, std::span<const gpu::Ray> rays, std::span<const gpu::Hit> ours,
                          std::span<const gpu::Hit> theirs, double rel_tolerance) {
  if (ours.size() != rays.size() || theirs.size() != rays.size())
    throw RuntimeError("compare_hits: ray and hit counts differ");
  HitAgreement a;
  a.rays = rays.size();
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const gpu::Hit& x = ours[i];
    const gpu::Hit& y = theirs[i];
    const bool hx = x.prim != gpu::SC_NO_HIT, hy = y.prim != gpu::SC_NO_HIT;
    if (!hx && !hy) {
      ++a.both_miss;
      ++a.agree;
      continue;
    }
    if (hx && hy) {
      ++a.both_hit;
      const double tx = x.t, ty = y.t;
      const double diff = std::abs(tx - ty) / std::max({std::abs(tx), std::abs(ty), 1e-30});
      if (diff <= rel_tolerance) {
        ++a.agree;
        a.max_relative_difference = std::max(a.max_relative_difference, diff);
        continue;
      }
    }
    // The nearer hit is the one the other side did not report.
    const gpu::Hit& nearer = !hy || (hx && x.t < y.t) ? x : y;
    if (nearer.prim >= scene.triangles.size()) {
      ++a.other;
      if (a.other_examples.size() < 8) a.other_examples.push_back(i);
    } else if (hx && hy && std::abs(double(x.t) - double(y.t)) <= distance_error(scene, rays[i], nearer.prim)) {
      ++a.distance_ties;
    } else if (ill_conditioned(scene, rays[i], nearer.prim)) {
      ++a.edge_ties;
    } else {
      ++a.other;
      if (a.other_examples.size() < 8) a.other_examples.push_back(i);
    }
  }
  return a;
}

}  // namespace subcull
