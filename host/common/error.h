// error.h: the two kinds of failure the command line distinguishes, and the
// cancellation of a long build.
#pragma once
#include <atomic>
#include <stdexcept>
#include <string>

#include "common/text.h"

namespace subcull {

// Bad input: a scene file, option or ray file we cannot use. The app exits with 2.
// The message is one line that names the file and the problem. Messages quote file
// contents, so they are made printable here: what() is a C string, and a NUL byte
// quoted from a file would cut the message short.
struct InputError : std::runtime_error {
  explicit InputError(const std::string& message) : std::runtime_error(printable_line(message)) {}
};

// A failure while doing valid work (out of memory, a device fault). Exit code 1.
struct RuntimeError : std::runtime_error {
  explicit RuntimeError(const std::string& message) : std::runtime_error(printable_line(message)) {}
};

// A mask or codebook build stopped through its cancel flag (the viewer drops builds
// the keys have moved on from).
struct BuildCancelled : std::runtime_error {
  BuildCancelled() : std::runtime_error("mask build cancelled") {}
};
// Throws BuildCancelled when `cancel` is set.
inline void check_cancel(const std::atomic<bool>* cancel) {
  if (cancel && cancel->load(std::memory_order_relaxed)) throw BuildCancelled();
}

}  // namespace subcull
