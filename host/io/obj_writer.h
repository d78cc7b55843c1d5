// obj_writer.h: a Scene as Wavefront OBJ with its materials in an MTL file beside it,
// the form `subcull masks` writes and every 3D tool (and load_scene()) reads.
#pragma once
#include <filesystem>

#include "scene/scene.h"

namespace subcull {

// The MTL file written beside `obj`: its name with the extension .mtl.
std::filesystem::path obj_material_path(const std::filesystem::path& obj);

// Writes `obj` (vertices, and triangles grouped by material) and obj_material_path(obj)
// (one material per Scene::materials entry, named m0, m1, ...: Kd the base colour, Ke
// the emission; not metallic and roughness, which the OBJ loader does not read). Coordinates
// are written with 9 significant digits, so they read back as the same floats. Throws
// RuntimeError "PATH: cannot write: REASON" (io/write_file.h).
void write_obj(const Scene& scene, const std::filesystem::path& obj);

}  // namespace subcull
