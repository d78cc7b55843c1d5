// write_file.h: the one way this program writes an output file, so that a failure
// anywhere in it is an error. A write into a buffered stream can fail only when the
// buffer is flushed at close (a full disk, a quota), after the libraries' own checks
// (OpenEXR's, stb's, a stream's state before its destructor) have passed.
#pragma once
#include <filesystem>
#include <string_view>

namespace subcull {

// Writes `bytes` to `path`, replacing it. Throws RuntimeError "PATH: cannot write: REASON"
// when the file cannot be opened, a write comes short, or closing it fails.
void write_file(const std::filesystem::path& path, std::string_view bytes);

}  // namespace subcull
