// subcull: command-line entry point. Exit codes: 0 success, 1 runtime failure,
// 2 bad usage or bad input.
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "cli.h"
#include "commands.h"
#include "common/error.h"
#include "common/text.h"

namespace {

constexpr const char* kUsage = R"(subcull: a path tracer with subspace culling for ray-box tests

usage: subcull COMMAND [SCENE] [options]

commands:
  render [SCENE]   render SCENE (default: the built-in procedural scene) to EXR
  view [SCENE]     the interactive viewer: a window, progressive rendering, a camera to fly
  info [SCENE]     print the scene's and its BVH's statistics
  trace SCENE      closest hits for a binary ray file (see README)
  stats [SCENE]    relative intersections of the culling configurations (CPU)
  masks [SCENE]    the object masks of one BVH level as voxel cubes (OBJ), to look at
  bench [MANIFEST] every scene x configuration: the paper's tables, plots, Embree
  devices          list the Vulkan devices
  help COMMAND     options of a command
  --version        print subcull's version

SCENE is a .gltf, .glb, .obj or TressFX .tfx file, a built-in scene ("default",
"hair-straight", "hair-curly") or the name of a scene in scenes/manifest.json.
)";

}  // namespace

int main(int argc, char** argv) {
  using namespace subcull;
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fputs(kUsage, args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "--version") {
    std::printf("subcull %s\n", SUBCULL_VERSION);
    return 0;
  }
  std::string command = args[0];
  args.erase(args.begin());
  if (command == "help") {
    if (args.empty()) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    command = args[0];
    args = {"--help"};
  }
  try {
    if (command == "info") return app::run_info(args);
    if (command == "trace") return app::run_trace(args);
    if (command == "render") return app::run_render(args);
    if (command == "view") return app::run_view(args);
    if (command == "stats") return app::run_stats(args);
    if (command == "bench") return app::run_bench(args);
    if (command == "devices") return app::run_devices(args);
    if (command == "masks") return app::run_masks(args);
    std::cerr << "subcull: unknown command '" << printable_line(command) << "'\n\n" << kUsage;
    return 2;
  } catch (const app::UsageError& e) {
    std::cerr << "subcull " << printable_line(command) << ": " << printable_line(e.what())
              << " (see: subcull help " << printable_line(command) << ")\n";
    return 2;
  } catch (const InputError& e) {
    std::cerr << "subcull: error: " << e.what() << "\n";  // printable already (error.h)
    return 2;
  } catch (const std::bad_alloc&) {
    std::cerr << "subcull: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "subcull: error: " << printable_line(e.what()) << "\n";
    return 1;
  }
}
