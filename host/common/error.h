// error.h: the two kinds of failure the command line distinguishes.
#pragma once
#include <stdexcept>
#include <string>

namespace subcull {

// Bad input: a scene file, option or ray file we cannot use. The app exits with 2.
// The message is one line that names the file and the problem.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A failure while doing valid work (out of memory, a device fault). Exit code 1.
struct RuntimeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace subcull
