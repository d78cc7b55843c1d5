#include "render_options.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <iostream>

#include "common/error.h"
#include "common/text.h"
#include "cull/voxel_mask.h"
#include "scene/scene.h"
#include "subcull_layout.h"

namespace subcull::app {

namespace {

const std::vector<OptionSpec> kBvhOptions = {
    {"bvh-width", "N", "BVH width: 2, 4 or 8 (default 4)", ""},
    {"leaf-size", "N", "at most N triangles per leaf, 1..16 (default 4)", ""},
    {"threads", "N", "CPU threads (default: all)", ""},
};

}  // namespace

std::vector<OptionSpec> with_common(std::vector<OptionSpec> specs) {
  specs.insert(specs.end(), kBvhOptions.begin(), kBvhOptions.end());
  specs.push_back({"help", "", "show this help", "h"});
  return specs;
}

bool print_help(const Args& args, const std::string& usage, const std::vector<OptionSpec>& specs) {
  if (!args.has("help")) return false;
  std::cout << usage << "\n\noptions:\n" << format_options(specs);
  return true;
}

BvhBuildOptions bvh_options(const Args& args) {
  BvhBuildOptions o;
  o.width = args.get_uint("bvh-width", 4, 2, 8);
  if (o.width != 2 && o.width != 4 && o.width != 8)
    throw UsageError("--bvh-width wants 2, 4 or 8");
  o.max_leaf_size = args.get_uint("leaf-size", 4, 1, gpu::SC_MAX_LEAF_SIZE);
  o.threads = args.get_uint("threads", 0, 0, 1024);
  return o;
}

std::string scene_argument(const Args& args, bool required) {
  if (args.positionals().size() > 1) throw UsageError("expected one SCENE, got several");
  if (args.positionals().empty()) {
    if (required) throw UsageError("missing SCENE");
    return "default";
  }
  return args.positionals()[0];
}

const std::vector<OptionSpec> kCullOptionSpecs = {
    {"cull", "MODE", "none|lut: subspace culling (never changes the image; default lut)", ""},
    {"res", "R", "mask resolution R for --cull lut: 2..6 (default 4; the paper measures 4 and 6)", ""},
    {"codebook", "KIND", "freq|opt|none: the paper's frequency codebook, the optimized one, or none (raw R^3-bit masks; default opt)", ""},
    {"masks", "BUILD",
     "exact|approx1..approx9: object masks from the triangles, or the paper's hierarchical build from the masks N "
     "levels down (faster, culls less; default exact)",
     ""},
};

Camera parse_camera(const std::string& text) {
  std::vector<float> v;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    float value = 0.0f;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), value);
    if (item.empty() || ec != std::errc() || end != item.data() + item.size() || !std::isfinite(value)) {
      v.clear();
      break;
    }
    v.push_back(value);
    pos = comma + 1;
  }
  const auto within = [](float x) { return std::abs(x) <= kMaxCoordinate; };
  if (v.size() != 7 || !(v[6] > 0.0f && v[6] < 180.0f) ||
      glm::vec3(v[0], v[1], v[2]) == glm::vec3(v[3], v[4], v[5]) || !std::all_of(v.begin(), v.begin() + 6, within))
    throw UsageError("--camera wants \"px,py,pz,tx,ty,tz,fov_degrees\" (7 numbers, position != target, "
                     "|coordinates| <= 2^32, 0 < fov < 180), got '" + text + "'");
  Camera c;
  c.position = {v[0], v[1], v[2]};
  c.target = {v[3], v[4], v[5]};
  const glm::vec3 forward = glm::normalize(c.target - c.position);
  c.up = std::abs(forward.y) > 0.999f ? glm::vec3(0.0f, 0.0f, -1.0f) : glm::vec3(0.0f, 1.0f, 0.0f);
  c.yfov = v[6] * 3.14159265358979f / 180.0f;
  return c;
}

CullOptions parse_cull_options(const Args& args, const std::string& default_mode) {
  CullOptions o;
  o.mode = args.get_choice("cull", default_mode, {"none", "lut"});
  o.res = args.get_uint("res", 4, 2, kMaxGridRes);
  o.codebook = args.get_choice("codebook", "opt", {"freq", "opt", "none"});
  o.config.ray_mask = o.mode == "lut" ? RayMaskMode::lut : RayMaskMode::none;
  o.config.res = int(o.res);
  o.config.codebook = o.codebook == "freq" ? CodebookKind::frequency : CodebookKind::optimized;
  o.config.compressed = o.codebook != "none";
  const std::string masks = args.get("masks", "exact");
  if (!parse_mask_build(masks, o.config.build, o.config.approx_depth))
    throw UsageError("--masks wants exact or approx1..approx9, got '" + masks + "'");
  return o;
}

CullConfig with_triangle_masks(const Args& args, CullConfig config) {
  if (!args.has("triangle-masks")) return config;
  if (config.ray_mask == RayMaskMode::none) throw UsageError("--triangle-masks needs --cull lut");
  config.triangle_masks = true;
  return config;
}

std::vector<int> parse_resolutions(const std::string& list) {
  std::vector<int> out;
  for (const std::string& item : split_list(list)) {
    // from_chars, not stoi: an out-of-range number is bad usage (exit 2), not a
    // std::out_of_range (exit 1).
    int value = 0;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), value);
    if (item.empty() || ec != std::errc() || end != item.data() + item.size() || value < 2 || value > kMaxGridRes)
      throw UsageError("--res wants resolutions in 2.." + std::to_string(kMaxGridRes) +
                       " separated by commas, got '" + list + "'");
    out.push_back(value);
  }
  return out;
}

}  // namespace subcull::app
