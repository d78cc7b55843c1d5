// write_file.h: the one way this program writes an output file, so that a failure
// anywhere in it is an error. A write into a buffered stream can fail only when the
// buffer is flushed at close (a full disk, a quota), after the libraries' own checks
// (OpenEXR's, stb's, a stream's state before its destructor) have passed.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace subcull {

// An output file whose every write, seek and close is checked: a failure throws
// RuntimeError "PATH: cannot write: REASON". A regular file (or a new one) is written
// beside its place under a temporary name and renamed over it by close(), so a failed
// or interrupted write leaves the old file as it was, never a part of the new one. A
// symbolic link, a device or a pipe (/dev/null; /dev/stdout, a link to whatever stdout
// is) is written in place, through the link.
class CheckedFile {
 public:
  explicit CheckedFile(const std::filesystem::path& path);
  ~CheckedFile();  // without close(): removes the temporary file, leaves the old one
  CheckedFile(const CheckedFile&) = delete;
  CheckedFile& operator=(const CheckedFile&) = delete;

  void write(const char* data, std::size_t size);
  void seek(std::uint64_t offset);
  std::uint64_t position() const { return position_; }
  // Throws when closing fails, or when a write or seek failed before: a library that
  // swallowed that exception (OpenEXR's OutputFile destructor does) cannot hide it.
  void close();
  const std::string& name() const { return name_; }

 private:
  [[noreturn]] void fail(int error);

  std::string name_;
  std::filesystem::path target_, temporary_;  // temporary_ empty: written in place
  int fd_ = -1;
  int error_ = 0;  // the first failure's errno
  std::uint64_t position_ = 0;
};

// Writes `bytes` to `path`, replacing it, through a CheckedFile.
void write_file(const std::filesystem::path& path, std::string_view bytes);

}  // namespace subcull
