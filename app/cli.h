// cli.h: a small command-line parser: subcommand, positionals and --options.
#pragma once
#include <cstdint>
#include <map>
#include <stdexcept>
#include <optional>
#include <string>
#include <vector>

namespace subcull::app {

struct OptionSpec {
  std::string name;       // without the leading dashes, e.g. "spp"
  std::string value;      // placeholder for the help text, empty for a flag
  std::string help;
  std::string short_name; // e.g. "o" for -o, optional
};

// Thrown for bad usage: the app prints the message and the command's usage, exit 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Args {
 public:
  Args(const std::vector<std::string>& argv, const std::vector<OptionSpec>& specs);

  const std::vector<std::string>& positionals() const { return positionals_; }
  bool has(const std::string& name) const { return values_.count(name) != 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  std::uint32_t get_uint(const std::string& name, std::uint32_t fallback, std::uint32_t min,
                         std::uint32_t max) const;
  float get_float(const std::string& name, float fallback) const;
  // "WxH"
  std::pair<std::uint32_t, std::uint32_t> get_size(const std::string& name, std::uint32_t w,
                                                   std::uint32_t h) const;
  // A choice among allowed words.
  std::string get_choice(const std::string& name, const std::string& fallback,
                         const std::vector<std::string>& allowed) const;

 private:
  std::vector<std::string> positionals_;
  std::map<std::string, std::string> values_;
};

std::string format_options(const std::vector<OptionSpec>& specs);

// Checks, before any work, the files that these options name (those given): each one's
// folder must exist and the file must not be a folder, so that a long run never ends
// in "cannot write". InputError "FILE: the folder DIR does not exist" or "FILE: is a
// folder, not a file". With `stems`, the options name stems (FILE.exr and FILE.png are
// written), which may share a folder's name.
void check_output_folders(const Args& args, const std::vector<std::string>& options, bool stems = false);

}  // namespace subcull::app
