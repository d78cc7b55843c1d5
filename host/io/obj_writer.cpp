#include "io/obj_writer.h"

#include <cstdio>
#include <string>

#include "io/write_file.h"

namespace subcull {

namespace {

void append(std::string& out, const char* format, auto... values) {
  char line[160];
  const int n = std::snprintf(line, sizeof line, format, values...);
  out.append(line, std::size_t(n));
}

}  // namespace

std::filesystem::path obj_material_path(const std::filesystem::path& obj) {
  return std::filesystem::path(obj).replace_extension(".mtl");
}

void write_obj(const Scene& scene, const std::filesystem::path& obj) {
  const std::filesystem::path mtl = obj_material_path(obj);
  std::string materials;
  for (std::size_t m = 0; m < scene.materials.size(); ++m) {
    const Material& mat = scene.materials[m];
    append(materials, "newmtl m%zu\n", m);
    append(materials, "Kd %.9g %.9g %.9g\n", double(mat.base_color.x), double(mat.base_color.y), double(mat.base_color.z));
    append(materials, "Ke %.9g %.9g %.9g\n", double(mat.emission.x), double(mat.emission.y), double(mat.emission.z));
    materials += "\n";
  }

  write_file(mtl, materials);

  // Streamed in pieces: a level of a large scene's masks makes gigabytes of text.
  CheckedFile out(obj);
  std::string text = "# " + scene.source + "\nmtllib " + mtl.filename().string() + "\n";
  auto flush_full = [&] {
    if (text.size() < (1u << 20)) return;
    out.write(text.data(), text.size());
    text.clear();
  };
  for (const glm::vec3& p : scene.positions) {
    append(text, "v %.9g %.9g %.9g\n", double(p.x), double(p.y), double(p.z));
    flush_full();
  }
  // Triangles by material, each run under its usemtl.
  for (std::size_t m = 0; m < scene.materials.size(); ++m) {
    bool named = false;
    for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
      if (scene.material_ids[t] != m) continue;
      if (!named) append(text, "usemtl m%zu\n", m);
      named = true;
      const glm::uvec3& f = scene.triangles[t];
      append(text, "f %u %u %u\n", f.x + 1, f.y + 1, f.z + 1);
      flush_full();
    }
  }
  out.write(text.data(), text.size());
  out.close();
}

}  // namespace subcull
