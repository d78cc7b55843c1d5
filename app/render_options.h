// render_options.h: command-line options that several commands share, parsed once:
// SCENE, --help and the BVH options of every command; the camera and culling options
// of `render` and `view`.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "cli.h"
#include "cull/culling.h"
#include "scene/scene.h"

namespace subcull::app {

// `specs` plus --bvh-width, --leaf-size, --threads and --help.
std::vector<OptionSpec> with_common(std::vector<OptionSpec> specs);
// With --help: prints the usage and the options, and returns true.
bool print_help(const Args& args, const std::string& usage, const std::vector<OptionSpec>& specs);
BvhBuildOptions bvh_options(const Args& args);
// The one positional SCENE ("default" when it is optional and absent).
std::string scene_argument(const Args& args, bool required);

// --camera "px,py,pz,tx,ty,tz,fov_degrees": position, target, vertical field of view.
// UsageError on anything else.
Camera parse_camera(const std::string& text);

// --cull none|lut, --res R, --codebook freq|opt|none, --masks exact|approxN (defaults
// `default_mode` (lut for render and view, none for trace), 4, opt, exact).
struct CullOptions {
  std::string mode;      // "none" or "lut"
  std::uint32_t res = 4;
  std::string codebook;  // "freq", "opt" or "none"
  CullConfig config;     // ray_mask none or lut, res, codebook and mask build set
};
extern const std::vector<OptionSpec> kCullOptionSpecs;  // the four options' help lines
// Inline (not extern): other translation units' global option tables use them.
inline const OptionSpec kDeviceOptionSpec = {
    "device", "N", "Vulkan device index (see subcull devices; default: a discrete GPU if any)", ""};
inline const OptionSpec kTriangleMasksOptionSpec = {
    "triangle-masks", "", "an extension of the paper: a mask per triangle as well, tested before each triangle test "
                          "(with --cull lut)", ""};
// --triangle-masks on top of the culling options: UsageError without culling.
CullConfig with_triangle_masks(const Args& args, CullConfig config);
inline const OptionSpec kPathsOptionSpec = {
    "paths", "N", "GPU paths in flight, at most 2^22 (default 2^20 or the pixel count)", ""};
CullOptions parse_cull_options(const Args& args, const std::string& default_mode = "lut");

// --res LIST of `stats` and `bench`: mask resolutions separated by commas, each in
// 2..kMaxGridRes. UsageError on anything else.
std::vector<int> parse_resolutions(const std::string& list);

}  // namespace subcull::app
