// render_options.h: command-line options that `render` and `view` share, parsed once.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "cli.h"
#include "cull/culling.h"
#include "scene/scene.h"

namespace subcull::app {

// --camera "px,py,pz,tx,ty,tz,fov_degrees": position, target, vertical field of view.
// UsageError on anything else.
Camera parse_camera(const std::string& text);

// --cull none|lut, --res R, --codebook freq|opt (defaults lut, 4, opt).
struct CullOptions {
  std::string mode;      // "none" or "lut"
  std::uint32_t res = 4;
  std::string codebook;  // "freq" or "opt"
  CullConfig config;     // ray_mask none or lut, res and codebook set
};
extern const std::vector<OptionSpec> kCullOptionSpecs;  // the three options' help lines
CullOptions parse_cull_options(const Args& args);

}  // namespace subcull::app
