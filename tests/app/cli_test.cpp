// cli_test.cpp: the subcull executable's usage, help, info and bad-input handling.
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app_runner.h"
#include "common/text.h"
#include "scene/scene.h"
#include "test_support.h"

namespace subcull {
namespace {

namespace fs = std::filesystem;
using test::AppRun;
using test::run_app;

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// A quad of two triangles on z = 0, as a valid .obj.
void write_valid_obj(const fs::path& path) {
  std::ofstream out(path);
  out << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";
}

TEST(AppCli, HelpListsTheCommandsOnStdout) {
  const fs::path dir = test::temp_dir("app_help");
  for (const std::string flag : {"--help", "-h"}) {
    const AppRun r = run_app({flag}, dir);
    EXPECT_EQ(r.exit_code, 0) << flag;
    for (const char* command : {"render", "info", "trace", "stats", "help"})
      EXPECT_TRUE(contains(r.out, std::string("  ") + command + " ")) << flag << ": " << command;
    EXPECT_TRUE(contains(r.out, "usage: subcull COMMAND")) << r.out;
  }
  const AppRun plain_help = run_app({"help"}, dir);
  EXPECT_EQ(plain_help.exit_code, 0);
  EXPECT_TRUE(contains(plain_help.out, "usage: subcull COMMAND"));
}

TEST(AppCli, VersionIsTheProjectVersionOnStdout) {
  const AppRun r = run_app({"--version"}, test::temp_dir("app_version"));
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, std::string("subcull ") + SUBCULL_VERSION + "\n");
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(AppCli, NoArgumentsIsBadUsageWithUsageOnStderr) {
  const fs::path dir = test::temp_dir("app_no_args");
  const AppRun r = run_app({}, dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(contains(r.err, "usage: subcull COMMAND")) << r.err;
}

TEST(AppCli, UnknownCommandIsBadUsage) {
  const fs::path dir = test::temp_dir("app_unknown_command");
  const AppRun r = run_app({"frobnicate"}, dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "frobnicate")) << r.err;
  const AppRun h = run_app({"help", "frobnicate"}, dir);
  EXPECT_EQ(h.exit_code, 2);
}

TEST(AppCli, UnknownOptionIsOneLineNamingIt) {
  const fs::path dir = test::temp_dir("app_unknown_option");
  for (const std::string command : {"info", "render", "stats", "trace"}) {
    const AppRun r = run_app({command, "--no-such-option"}, dir);
    EXPECT_EQ(r.exit_code, 2) << command;
    const auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << command << ": " << r.err;
    EXPECT_TRUE(contains(lines[0], "--no-such-option")) << lines[0];
    EXPECT_TRUE(r.out.empty()) << command << ": " << r.out;
  }
  // An inline value does not hide the option's name.
  const AppRun r = run_app({"info", "--bogus=3"}, dir);
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_TRUE(contains(r.err, "--bogus")) << r.err;
}

TEST(AppCli, HelpOfACommandListsItsOptions) {
  const fs::path dir = test::temp_dir("app_help_render");
  const AppRun r = run_app({"help", "render"}, dir);
  EXPECT_EQ(r.exit_code, 0);
  for (const char* option : {"--spp", "--size", "--output", "--png", "--heatmap", "--stats",
                             "--seed", "--bvh-width"})
    EXPECT_TRUE(contains(r.out, option)) << option << "\n" << r.out;
  // `render --help` is the same text.
  const AppRun r2 = run_app({"render", "--help"}, dir);
  EXPECT_EQ(r2.exit_code, 0);
  EXPECT_EQ(r2.out, r.out);
  const AppRun t = run_app({"help", "trace"}, dir);
  EXPECT_EQ(t.exit_code, 0);
  EXPECT_TRUE(contains(t.out, "--rays"));
  EXPECT_TRUE(contains(t.out, "--hits"));
  EXPECT_TRUE(contains(t.out, "--any"));
  EXPECT_FALSE(contains(t.out, "--spp"));
}

TEST(AppCli, InfoPrintsTheDefaultSceneTriangleCount) {
  const fs::path dir = test::temp_dir("app_info_default");
  const std::size_t expected = make_default_scene().triangle_count();
  ASSERT_GT(expected, 0u);
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"info"}, std::vector<std::string>{"info", "default"}}) {
    const AppRun r = run_app(args, dir);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(r.out, m, std::regex("(^|\\n)triangles +([0-9]+)\\n"))) << r.out;
    EXPECT_EQ(m[2].str(), std::to_string(expected)) << r.out;
  }
}

TEST(AppCli, InfoOfAnObjCountsItsTriangles) {
  const fs::path dir = test::temp_dir("app_info_obj");
  const fs::path obj = dir / "quad.obj";
  write_valid_obj(obj);
  const AppRun r = run_app({"info", obj.string(), "--bvh-width", "2"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("(^|\\n)triangles +2\\n"))) << r.out;
  EXPECT_TRUE(contains(r.out, "bvh width    2")) << r.out;
  // Two triangles in the plane z = 0: one leaf, flat on z.
  EXPECT_TRUE(contains(r.out, "thin boxes   1 of 1 child records (1 leaves)")) << r.out;
}

TEST(AppCli, MissingSceneFileIsExitTwoWithOneLineNamingIt) {
  const fs::path dir = test::temp_dir("app_missing_scene");
  const fs::path missing = dir / "there_is_no_such_scene.obj";
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"info", missing.string()},
        std::vector<std::string>{"render", missing.string(), "--size", "8x8", "--spp", "1"},
        std::vector<std::string>{"stats", missing.string(), "--size", "8x8"}}) {
    const std::string& command = args[0];
    const AppRun r = run_app(args, dir);
    EXPECT_EQ(r.exit_code, 2) << command;
    const auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << command << ": " << r.err;
    EXPECT_TRUE(contains(lines[0], missing.string())) << lines[0];
  }
  // Nothing was rendered.
  EXPECT_FALSE(fs::exists(dir / "subcull.exr"));
}

// A file in a folder that does not exist is found before any work: one line naming
// it, exit code 2, and nothing written (the render would have written its EXR first).
TEST(AppCli, AnOutputFileInAMissingFolderIsExitTwoBeforeAnyWork) {
  const fs::path dir = test::temp_dir("app_missing_output_folder");
  const fs::path missing = dir / "no_such_folder" / "out.png";
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"render", "--size", "8x8", "--spp", "1", "-o", (dir / "image.exr").string(), "--png",
                                 missing.string()},
        std::vector<std::string>{"stats", "--size", "8x8", "--json", missing.string()},
        std::vector<std::string>{"trace", "default", "--rays", (dir / "rays.bin").string(), "--hits",
                                 missing.string()}}) {
    const std::string& command = args[0];
    const AppRun r = run_app(args, dir);
    EXPECT_EQ(r.exit_code, 2) << command;
    const auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << command << ": " << r.err;
    EXPECT_TRUE(contains(lines[0], missing.string()) && contains(lines[0], "does not exist")) << lines[0];
  }
  EXPECT_FALSE(fs::exists(dir / "image.exr"));
}

// An output named by an existing folder is found before any work too. The viewer's
// --screenshot names a stem (STEM.exr, STEM.png), which may be a folder's name.
TEST(AppCli, AnOutputFileThatIsAFolderIsExitTwoBeforeAnyWork) {
  const fs::path dir = test::temp_dir("app_output_is_a_folder");
  const fs::path folder = dir / "a_folder";
  fs::create_directories(folder);
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"render", "--size", "8x8", "--spp", "1", "-o", folder.string()},
        std::vector<std::string>{"render", "--size", "8x8", "--spp", "1", "-o", (dir / "image.exr").string(),
                                 "--stats", folder.string()},
        std::vector<std::string>{"stats", "--size", "8x8", "--markdown", folder.string()},
        std::vector<std::string>{"trace", "default", "--rays", (dir / "rays.bin").string(), "--hits",
                                 folder.string()}}) {
    const AppRun r = run_app(args, dir);
    EXPECT_EQ(r.exit_code, 2) << args[0];
    ASSERT_EQ(r.err_lines().size(), 1u) << args[0] << ": " << r.err;
    EXPECT_EQ(r.err_lines()[0], "subcull: error: " + folder.string() + ": is a folder, not a file");
  }
  EXPECT_FALSE(fs::exists(dir / "image.exr"));
}

TEST(AppCli, MalformedObjIsExitTwoWithOneLine) {
  const fs::path dir = test::temp_dir("app_malformed_obj");
  struct Case {
    const char* name;
    const char* text;
  };
  const Case cases[] = {
      {"short_vertex.obj", "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n"},
      {"bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"},
      {"words.obj", "v zero one two\n"},
      {"no_faces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"},
  };
  for (const Case& c : cases) {
    const fs::path obj = dir / c.name;
    {
      std::ofstream out(obj);
      out << c.text;
    }
    const AppRun r = run_app({"info", obj.string()}, dir);
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.err;
    const auto lines = r.err_lines();
    ASSERT_EQ(lines.size(), 1u) << c.name << ": " << r.err;
    EXPECT_TRUE(contains(lines[0], obj.string())) << lines[0];
    EXPECT_TRUE(r.out.empty()) << c.name << ": " << r.out;
  }
}

TEST(AppCli, PrintableLineEscapesControlsAndBrokenUtf8Only) {
  EXPECT_EQ(printable_line("plain text: 1.5, [x]"), "plain text: 1.5, [x]");
  EXPECT_EQ(printable_line("two\nlines\r\t"), "two\\x0Alines\\x0D\\x09");
  EXPECT_EQ(printable_line(std::string("nul\0!", 5)), "nul\\x00!");
  // Well-formed UTF-8 of 2, 3 and 4 bytes stays: a file name may hold it.
  EXPECT_EQ(printable_line("caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x98\x80"), "caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x98\x80");
  // A stray continuation byte, an overlong '/', a surrogate, a sequence cut short,
  // a lead byte beyond U+10FFFF.
  EXPECT_EQ(printable_line("a\x82" "b"), "a\\x82b");
  EXPECT_EQ(printable_line("\xC0\xAF"), "\\xC0\\xAF");
  EXPECT_EQ(printable_line("\xED\xA0\x80"), "\\xED\\xA0\\x80");
  EXPECT_EQ(printable_line("end\xE2\x82"), "end\\xE2\\x82");
  EXPECT_EQ(printable_line("\xF5\x80\x80\x80"), "\\xF5\\x80\\x80\\x80");
}

// A JSON parser's message quotes what it read last, whatever bytes those are: the
// error is still one line of printable text.
TEST(AppCli, AGltfWithBinaryGarbageIsOnePrintableLine) {
  const fs::path dir = test::temp_dir("app_garbage_gltf");
  const fs::path gltf = dir / "garbage.gltf";
  {
    std::ofstream out(gltf, std::ios::binary);
    out << "{\"asset\": {\"version\": \"2.0\"},\n \"meshes\": [\x82\x01\x1B[31m\n";
  }
  const AppRun r = run_app({"info", gltf.string()}, dir);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const auto lines = r.err_lines();
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_TRUE(contains(lines[0], gltf.string())) << lines[0];
  for (char c : lines[0]) {
    const auto byte = static_cast<unsigned char>(c);
    EXPECT_TRUE(byte >= 0x20 && byte < 0x7F) << "byte " << int(byte) << " in: " << lines[0];
  }
  EXPECT_TRUE(contains(lines[0], "\\x82")) << lines[0];
}

TEST(AppCli, BadOptionValuesAreExitTwo) {
  const fs::path dir = test::temp_dir("app_bad_values");
  const std::vector<std::vector<std::string>> cases = {
      {"render", "--size", "0x10"},       {"render", "--size", "10x0"},
      {"render", "--size", "64"},         {"render", "--size", "64x48x2"},
      {"render", "--size", "-4x4"},       {"render", "--spp", "0"},
      {"render", "--spp", "two"},         {"render", "--spp"},
      {"info", "--bvh-width", "3"},       {"info", "--bvh-width", "16"},
      {"info", "--bvh-width", "1"},       {"info", "--leaf-size", "0"},
      {"info", "--leaf-size", "17"},      {"stats", "--size", "0x10"},
      {"stats", "--res", "1"},            {"stats", "--res", "4,"},
      {"stats", "--res", "99999999999"},  {"stats", "--res", "-4"},
      {"stats", "--aimed", "many"},       {"stats", "--aimed", "-1"},
      {"render", "--bvh-width", "3"},     {"info", "--help=yes"},
      {"info", "default", "default"},     {"trace", "default"},
      {"render", "--camera", "1e10,0,0,0,0,0,40"},  // beyond kMaxCoordinate
  };
  for (const auto& args : cases) {
    const AppRun r = run_app(args, dir);
    std::string joined;
    for (const std::string& a : args) joined += a + " ";
    EXPECT_EQ(r.exit_code, 2) << joined << "\n" << r.err;
    EXPECT_EQ(r.err_lines().size(), 1u) << joined << "\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(dir / "subcull.exr"));
}

}  // namespace
}  // namespace subcull
