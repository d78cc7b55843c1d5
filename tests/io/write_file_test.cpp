// write_file_test.cpp: every output file goes through write_file(), which reports a
// write that fails only when the file is closed. /dev/full stands in for a full disk:
// it takes the open and fails every write with ENOSPC. Before write_file(), the EXR and
// PNG writers returned without an error on it (the libraries' buffered streams failed
// after their own checks), and the render exited 0 with no image.
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "io/image_io.h"
#include "io/ray_files.h"
#include "io/stats_json.h"
#include "io/write_file.h"
#include "test_support.h"

namespace subcull {
namespace {

namespace fs = std::filesystem;

const fs::path kFullDisk = "/dev/full";

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs write() and expects RuntimeError "/dev/full: cannot write: <strerror(ENOSPC)>".
template <class Write>
void expect_full_disk_error(const char* what, Write&& write) {
  try {
    write();
    ADD_FAILURE() << what << ": no error on a full disk";
  } catch (const RuntimeError& e) {
    EXPECT_EQ(std::string(e.what()), "/dev/full: cannot write: " + std::string(std::strerror(ENOSPC))) << what;
  }
}

TEST(WriteFile, WritesEveryByteAndReplacesTheFile) {
  const fs::path path = test::temp_dir("write_file") / "bytes.bin";
  const std::string bytes("a\0b\xff\n", 5);
  write_file(path, std::string(100000, 'x'));
  write_file(path, bytes);  // shorter: the old contents go
  EXPECT_EQ(read_all(path), bytes);
  write_file(path, "");
  EXPECT_TRUE(fs::exists(path));
  EXPECT_EQ(fs::file_size(path), 0u);
}

TEST(WriteFile, AFolderThatIsNotThereIsAnErrorNamingTheFile) {
  const fs::path path = test::temp_dir("write_file") / "no_such_folder" / "x.txt";
  try {
    write_file(path, "x");
    FAIL() << "no error";
  } catch (const RuntimeError& e) {
    EXPECT_EQ(std::string(e.what()), path.string() + ": cannot write: " + std::strerror(ENOENT));
  }
}

TEST(WriteFile, AFullDiskIsAnErrorForEveryKindOfOutput) {
  if (!fs::exists(kFullDisk)) GTEST_SKIP() << "no /dev/full here";
  Image image(4, 3);
  expect_full_disk_error("bytes", [] { write_file(kFullDisk, "x"); });
  expect_full_disk_error("EXR", [&] { write_exr(kFullDisk, image); });
  expect_full_disk_error("PNG", [&] { write_png(kFullDisk, image); });
  expect_full_disk_error("heatmap", [&] { write_png(kFullDisk, heatmap({1.0f, 2.0f}, 2, 1)); });
  const std::vector<std::uint8_t> rgb(2 * 2 * 3, 7);
  expect_full_disk_error("RGB PNG", [&] { write_png_rgb(kFullDisk, 2, 2, rgb); });
  expect_full_disk_error("JSON", [] { write_json(kFullDisk, nlohmann::json{{"a", 1}}); });
  const std::vector<gpu::Hit> hits(3);
  expect_full_disk_error("hits", [&] { write_hits(kFullDisk, hits); });
}

// A library may swallow the exception of a failed write (OpenEXR's OutputFile writes
// its offset table in its destructor and catches what that throws): close() reports it.
TEST(WriteFile, CloseReportsAWriteFailureSomeoneSwallowed) {
  if (!fs::exists(kFullDisk)) GTEST_SKIP() << "no /dev/full here";
  CheckedFile file(kFullDisk);
  try {
    file.write("x", 1);
  } catch (const RuntimeError&) {
  }
  expect_full_disk_error("close", [&] { file.close(); });
}

TEST(WriteFile, SeeksAndWritesLikeAStream) {
  const fs::path path = test::temp_dir("write_file") / "seek.bin";
  CheckedFile file(path);
  file.write("abcdef", 6);
  EXPECT_EQ(file.position(), 6u);
  file.seek(1);
  file.write("XY", 2);
  EXPECT_EQ(file.position(), 3u);
  file.close();
  EXPECT_EQ(read_all(path), "aXYdef");
}

// The files in `dir` whose name starts with `stem` (temporary files left behind).
std::vector<std::string> files_starting(const fs::path& dir, const std::string& stem) {
  std::vector<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(stem, 0) == 0) names.push_back(e.path().filename().string());
  return names;
}

TEST(WriteFile, AWriteThatDoesNotFinishLeavesTheOldFileAsItWas) {
  const fs::path dir = test::temp_dir("write_file_atomic");
  const fs::path path = dir / "image.exr";
  write_file(path, "the old image");
  {
    CheckedFile file(path);
    file.write("the first half of a new one", 27);
    // No close(): as when an exception (a full disk, a failed encoder) leaves the scope.
  }
  EXPECT_EQ(read_all(path), "the old image");
  EXPECT_EQ(files_starting(dir, "image.exr"), std::vector<std::string>{"image.exr"});  // no temporary left
  write_file(path, "the new image");
  EXPECT_EQ(read_all(path), "the new image");
  EXPECT_EQ(files_starting(dir, "image.exr"), std::vector<std::string>{"image.exr"});
}

// Written in place, through the link (/dev/stdout is one: its output must reach stdout).
TEST(WriteFile, ThroughASymbolicLinkTheFileItPointsToIsWritten) {
  const fs::path dir = test::temp_dir("write_file_link");
  fs::remove(dir / "latest.png");
  write_file(dir / "run1.png", "old");
  fs::create_symlink(dir / "run1.png", dir / "latest.png");
  write_file(dir / "latest.png", "new");
  EXPECT_TRUE(fs::is_symlink(dir / "latest.png"));
  EXPECT_EQ(read_all(dir / "run1.png"), "new");
}

TEST(WriteFile, ADeviceIsWrittenInPlace) {
  if (!fs::exists("/dev/null")) GTEST_SKIP() << "no /dev/null here";
  EXPECT_NO_THROW(write_file("/dev/null", "discarded"));
  EXPECT_TRUE(fs::is_character_file("/dev/null"));  // not replaced by a regular file
  EXPECT_TRUE(files_starting("/dev", "null.subcull-").empty());
}

}  // namespace
}  // namespace subcull
