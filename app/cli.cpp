#include "cli.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "common/error.h"

namespace subcull::app {

Args::Args(const std::vector<std::string>& argv, const std::vector<OptionSpec>& specs) {
  auto find = [&](const std::string& arg) -> const OptionSpec* {
    for (const OptionSpec& s : specs)
      if (arg == "--" + s.name || (!s.short_name.empty() && arg == "-" + s.short_name)) return &s;
    return nullptr;
  };
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.size() > 1 && a[0] == '-') {
      std::string arg = a, inline_value;
      bool has_inline = false;
      if (auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
        arg = a.substr(0, eq);
        inline_value = a.substr(eq + 1);
        has_inline = true;
      }
      const OptionSpec* spec = find(arg);
      if (!spec) throw UsageError("unknown option " + arg);
      if (spec->value.empty()) {
        if (has_inline) throw UsageError("option --" + spec->name + " takes no value");
        values_[spec->name] = "1";
      } else if (has_inline) {
        values_[spec->name] = inline_value;
      } else {
        if (i + 1 >= argv.size()) throw UsageError("option --" + spec->name + " needs a value");
        values_[spec->name] = argv[++i];
      }
    } else {
      positionals_.push_back(a);
    }
  }
}

std::string Args::get(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

std::uint32_t Args::get_uint(const std::string& name, std::uint32_t fallback, std::uint32_t min,
                             std::uint32_t max) const {
  if (!has(name)) return fallback;
  const std::string s = get(name);
  std::uint64_t v = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || v < min || v > max)
    throw UsageError("--" + name + " wants an integer in [" + std::to_string(min) + ", " +
                     std::to_string(max) + "], got '" + s + "'");
  return std::uint32_t(v);
}

float Args::get_float(const std::string& name, float fallback) const {
  if (!has(name)) return fallback;
  const std::string s = get(name);
  try {
    std::size_t used = 0;
    float v = std::stof(s, &used);
    if (used == s.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw UsageError("--" + name + " wants a number, got '" + s + "'");
}

std::pair<std::uint32_t, std::uint32_t> Args::get_size(const std::string& name, std::uint32_t w,
                                                       std::uint32_t h) const {
  if (!has(name)) return {w, h};
  const std::string s = get(name);
  const auto x = s.find('x');
  std::uint32_t vw = 0, vh = 0;
  bool ok = x != std::string::npos;
  if (ok) {
    auto r1 = std::from_chars(s.data(), s.data() + x, vw);
    auto r2 = std::from_chars(s.data() + x + 1, s.data() + s.size(), vh);
    ok = r1.ec == std::errc() && r1.ptr == s.data() + x && r2.ec == std::errc() &&
         r2.ptr == s.data() + s.size() && vw >= 1 && vh >= 1 && vw <= 16384 && vh <= 16384;
  }
  if (!ok) throw UsageError("--" + name + " wants WIDTHxHEIGHT (1..16384), got '" + s + "'");
  return {vw, vh};
}

std::string Args::get_choice(const std::string& name, const std::string& fallback,
                             const std::vector<std::string>& allowed) const {
  const std::string v = get(name, fallback);
  for (const std::string& a : allowed)
    if (a == v) return v;
  std::string list;
  for (const std::string& a : allowed) list += (list.empty() ? "" : "|") + a;
  throw UsageError("--" + name + " wants one of " + list + ", got '" + v + "'");
}

std::string format_options(const std::vector<OptionSpec>& specs) {
  std::ostringstream out;
  for (const OptionSpec& s : specs) {
    std::string left = "  ";
    if (!s.short_name.empty()) left += "-" + s.short_name + ", ";
    left += "--" + s.name;
    if (!s.value.empty()) left += " " + s.value;
    if (left.size() < 28) left.resize(28, ' ');
    else left += "\n" + std::string(28, ' ');
    out << left << s.help << "\n";
  }
  return out.str();
}

void check_output_folders(const Args& args, const std::vector<std::string>& options, bool stems) {
  for (const std::string& option : options) {
    if (!args.has(option)) continue;
    const std::string file = args.get(option);
    const std::filesystem::path folder = std::filesystem::path(file).parent_path();
    std::error_code error;
    if (!folder.empty() && !std::filesystem::is_directory(folder, error))
      throw InputError(file + ": the folder " + folder.string() + " does not exist");
    if (!stems && std::filesystem::is_directory(file, error)) throw InputError(file + ": is a folder, not a file");
  }
}

}  // namespace subcull::app
