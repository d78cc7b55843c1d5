// app_runner.h: runs the built `subcull` executable and captures what it prints.
#pragma once
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "test_support.h"

namespace subcull::test {

struct AppRun {
  int exit_code = -1;  // -1: did not exit normally (signal)
  std::string out, err;

  // The stderr lines, without their line breaks (a last unterminated line counts).
  std::vector<std::string> err_lines() const {
    std::vector<std::string> lines;
    std::size_t pos = 0;
    while (pos < err.size()) {
      std::size_t end = err.find('\n', pos);
      if (end == std::string::npos) end = err.size();
      lines.push_back(err.substr(pos, end - pos));
      pos = end + 1;
    }
    return lines;
  }
};

inline std::string read_text_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs SUBCULL_APP_PATH with the arguments; stdout and stderr go to files in `dir`.
// `shell_prefix` runs in the same shell first (e.g. "ulimit -v 100000; ").
inline AppRun run_app(const std::vector<std::string>& args, const std::filesystem::path& dir,
                      const std::string& shell_prefix = "") {
  const std::filesystem::path out = dir / "app_stdout.txt", err = dir / "app_stderr.txt";
  std::string command = shell_prefix + "exec " + shell_quote(SUBCULL_APP_PATH);
  for (const std::string& a : args) command += " " + shell_quote(a);
  command += " </dev/null >" + shell_quote(out.string()) + " 2>" + shell_quote(err.string());
  const int status = std::system(command.c_str());
  AppRun run;
  if (status != -1 && WIFEXITED(status)) run.exit_code = WEXITSTATUS(status);
  run.out = read_text_file(out);
  run.err = read_text_file(err);
  return run;
}

}  // namespace subcull::test
