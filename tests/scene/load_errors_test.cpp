// load_errors_test.cpp: every fatal input problem is one InputError line "FILE: ...",
// and hostile files (truncated, corrupted) never crash the loader.
#include "scene_test_util.h"

namespace subcull::test {
namespace {

const std::vector<glm::vec3> kTriangle = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};

GltfBuilder one_triangle() {
  GltfBuilder b;
  b.single_mesh_scene({GltfBuilder::primitive(b.add_positions(kTriangle))});
  return b;
}

TEST(LoadErrors, MissingFile) {
  expect_input_error(temp_dir("err_missing") / "nothing_here.gltf", "no such file");
}

TEST(LoadErrors, UnknownExtension) {
  const fs::path file = temp_dir("err_extension") / "mesh.ply";
  write_file(file, std::string("ply\n"));
  expect_input_error(file, "unknown scene file extension");
}

TEST(LoadErrors, TruncatedGlb) {
  const fs::path dir = temp_dir("err_truncated");
  const std::vector<std::uint8_t> glb = one_triangle().glb_bytes();
  write_file(dir / "whole.glb", glb);
  ASSERT_EQ(load_scene(dir / "whole.glb").triangle_count(), 1u);
  const fs::path cut = dir / "cut.glb";
  write_file(cut, std::vector<std::uint8_t>(glb.begin(), glb.end() - 8));
  expect_input_error(cut, "truncated");
  write_file(cut, std::vector<std::uint8_t>(glb.begin(), glb.begin() + 10));
  expect_input_error(cut, "truncated");
}

TEST(LoadErrors, MalformedJson) {
  const fs::path file = temp_dir("err_json") / "bad.gltf";
  write_file(file, std::string("{\n  \"asset\": {\"version\": \"2.0\"},\n  \"meshes\": [\n"));
  expect_input_error(file, "malformed");
  write_file(file, std::string("[1, 2, 3]"));
  expect_input_error(file, "malformed");
}

TEST(LoadErrors, AccessorOutOfRangeOfItsBufferView) {
  GltfBuilder b = one_triangle();
  b.doc["accessors"][0]["count"] = 4;  // the view holds 3 vec3
  expect_input_error(b.write_gltf(temp_dir("err_accessor") / "a.gltf"), "out of range");
  b.doc["accessors"][0]["count"] = 3;
  b.doc["accessors"][0]["byteOffset"] = 4;
  expect_input_error(b.write_gltf(temp_dir("err_accessor_offset") / "a.gltf"), "out of range");
}

TEST(LoadErrors, BufferViewOutOfRangeOfItsBuffer) {
  GltfBuilder b = one_triangle();
  b.doc["bufferViews"][0]["byteOffset"] = 4;  // 36-byte view in a 36-byte buffer
  expect_input_error(b.write_glb(temp_dir("err_view") / "v.glb"), "out of range");
}

TEST(LoadErrors, BadReferenceIndices) {
  const fs::path dir = temp_dir("err_refs");
  GltfBuilder b = one_triangle();
  b.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 7;
  expect_input_error(b.write_gltf(dir / "accessor_index.gltf"), "out of range");
  b = one_triangle();
  b.doc["nodes"][0]["mesh"] = 3;
  expect_input_error(b.write_gltf(dir / "mesh_index.gltf"), "out of range");
  b = one_triangle();
  b.doc["meshes"][0]["primitives"][0]["material"] = 2;
  expect_input_error(b.write_gltf(dir / "material_index.gltf"), "out of range");
}

TEST(LoadErrors, VertexIndexOutOfRange) {
  GltfBuilder b;
  const int pos = b.add_positions(kTriangle);
  b.single_mesh_scene({GltfBuilder::primitive(pos, b.add_indices<std::uint16_t>({0, 1, 7}))});
  expect_input_error(b.write_gltf(temp_dir("err_index") / "i.gltf"), "index 7 out of range");
}

TEST(LoadErrors, UnsupportedRequiredExtension) {
  const fs::path dir = temp_dir("err_draco");
  for (const char* extension : {"KHR_draco_mesh_compression", "EXT_meshopt_compression"}) {
    GltfBuilder b = one_triangle();
    b.doc["extensionsUsed"] = {extension};
    b.doc["extensionsRequired"] = {extension};
    expect_input_error(b.write_gltf(dir / (std::string(extension) + ".gltf")),
                       std::string("unsupported required extension ") + extension);
  }
  // Only used, not required: fine.
  GltfBuilder b = one_triangle();
  b.doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  EXPECT_EQ(load_scene(b.write_gltf(dir / "used_only.gltf")).triangle_count(), 1u);
}

TEST(LoadErrors, EmptyScene) {
  const fs::path dir = temp_dir("err_empty");
  GltfBuilder b;
  b.set_scene({b.add_node({{"name", "lonely"}})});
  expect_input_error(b.write_gltf(dir / "no_meshes.gltf"), "no triangles");
  write_file(dir / "empty.obj", std::string("# nothing\n"));
  expect_input_error(dir / "empty.obj", "no triangles");
}

TEST(LoadErrors, AllTrianglesInvalid) {
  GltfBuilder b;
  b.single_mesh_scene({GltfBuilder::primitive(b.add_positions({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}))});
  expect_input_error(b.write_gltf(temp_dir("err_all_invalid") / "flat.gltf"), "no valid triangles");
}

TEST(LoadErrors, NodeCycle) {
  GltfBuilder b = one_triangle();
  b.doc["nodes"][0]["children"] = {1};
  b.doc["nodes"].push_back(json{{"children", {0}}});
  expect_input_error(b.write_gltf(temp_dir("err_cycle") / "cycle.gltf"), "more than once");
}

TEST(LoadErrors, SparseAccessorIsRejectedClearly) {
  GltfBuilder b = one_triangle();
  const std::vector<std::uint8_t> sparse_indices = {0, 0, 0, 0};
  const int view = b.add_view(sparse_indices.data(), sparse_indices.size());
  b.doc["accessors"][0]["sparse"] = {
      {"count", 1},
      {"indices", {{"bufferView", view}, {"componentType", kUnsignedByte}}},
      {"values", {{"bufferView", 0}}}};
  expect_input_error(b.write_gltf(temp_dir("err_sparse") / "sparse.gltf"), "sparse");
}

TEST(LoadErrors, MissingExternalBuffer) {
  const fs::path dir = temp_dir("err_bin");
  const fs::path file = one_triangle().write_gltf_with_bin(dir / "scene.gltf");
  fs::remove(dir / "scene.bin");
  expect_input_error(file, "malformed");
}

TEST(LoadErrors, ObjMalformedLines) {
  const fs::path dir = temp_dir("err_obj");
  const std::string vertices = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  struct Case {
    const char* name;
    std::string text;
    const char* fragment;
  };
  const std::vector<Case> cases = {
      {"short_vertex", "v 0 0\n", "line 1: malformed vertex"},
      {"junk_vertex", "v 0 zero 0\n", "line 1: malformed vertex"},
      {"short_face", vertices + "f 1 2\n", "line 4"},
      {"junk_face", vertices + "f 1 2 three\n", "line 4"},
      {"zero_index", vertices + "f 0 1 2\n", "out of range"},
      {"index_past_end", vertices + "f 1 2 4\n", "out of range"},
      {"relative_past_start", vertices + "f -1 -2 -4\n", "out of range"},
      {"forward_reference", "v 0 0 0\nf 1 2 3\nv 1 0 0\nv 0 1 0\n", "line 2"},
      {"bad_normal_index", vertices + "vn 0 0 1\nf 1//1 2//2 3//1\n", "normal index"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path file = dir / (std::string(c.name) + ".obj");
    write_file(file, c.text);
    expect_input_error(file, c.fragment);
  }
}

// An error quotes the bad token whatever its bytes: a NUL inside it must not cut the
// message short (what() is a C string), so the message says where and why in full.
TEST(LoadErrors, QuotedNulByteKeepsTheWholeMessage) {
  const fs::path file = temp_dir("err_nul") / "nul.obj";
  write_file(file, std::string("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \0\n", 32));
  expect_input_error(file, "line 4: face vertex index '\\x00' out of range or malformed (3 vertices so far)");
}

// Every prefix of a valid GLB, and copies with single corrupted bytes, either load or
// fail with an InputError; nothing else may escape and nothing may crash.
TEST(LoadErrors, HostileGlbNeverCrashes) {
  const fs::path dir = temp_dir("err_hostile");
  GltfBuilder b;
  const int pos = b.add_positions({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}});
  const int indices = b.add_indices<std::uint16_t>({0, 1, 2, 2, 1, 3});
  b.single_mesh_scene({GltfBuilder::primitive(pos, indices)});
  const std::vector<std::uint8_t> glb = b.glb_bytes();
  const fs::path file = dir / "hostile.glb";
  std::size_t failures = 0;
  auto attempt = [&](const std::vector<std::uint8_t>& bytes) {
    write_file(file, bytes);
    WarningLog log;
    try {
      load_scene(file, log.options());
    } catch (const InputError& e) {
      ++failures;
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
  };
  for (std::size_t n = 0; n < glb.size(); n += 3) {
    attempt(std::vector<std::uint8_t>(glb.begin(), glb.begin() + static_cast<std::ptrdiff_t>(n)));
  }
  for (std::size_t i = 0; i < glb.size(); i += 2) {
    for (std::uint8_t value : {std::uint8_t{0x00}, std::uint8_t{0xFF}, std::uint8_t{'9'}}) {
      std::vector<std::uint8_t> bytes = glb;
      bytes[i] = value;
      attempt(bytes);
    }
  }
  EXPECT_GT(failures, glb.size() / 3);  // at least every truncated copy failed
}

}  // namespace
}  // namespace subcull::test
