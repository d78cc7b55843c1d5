// text.h: small string helpers shared by the command line, the errors and the stats stage.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace subcull {

// "a,b,,c" -> {"a", "b", "", "c"}; "" -> {""}.
inline std::vector<std::string> split_list(const std::string& list) {
  std::vector<std::string> words;
  std::size_t pos = 0;
  while (pos <= list.size()) {
    const std::size_t comma = std::min(list.find(',', pos), list.size());
    words.push_back(list.substr(pos, comma - pos));
    pos = comma + 1;
  }
  return words;
}

// Bytes in MiB with one decimal, without the unit: "3.4".
inline std::string mib_string(std::uint64_t bytes) {
  char text[64];
  std::snprintf(text, sizeof text, "%.1f", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return text;
}

// `text` safe to print as one terminal line: control characters (line breaks
// included) and bytes that are not well-formed UTF-8 become \xNN; well-formed UTF-8
// (e.g. a file name with accents) stays as it is. Error messages quote file contents
// (a JSON parser's "last read: ..."), which may be anything.
inline std::string printable_line(const std::string& text) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  auto escape = [&](unsigned char c) { out += {'\\', 'x', kHex[c >> 4], kHex[c & 15]}; };
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      if (c < 0x20 || c == 0x7F) escape(c);
      else out += char(c);
      ++i;
      continue;
    }
    // A multi-byte sequence: its length from the lead byte, then continuation bytes
    // (10xxxxxx), no overlong forms, no surrogates, nothing above U+10FFFF.
    const std::size_t length = c >= 0xC2 && c <= 0xDF ? 2 : c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
    bool valid = length > 0 && i + length <= text.size();
    for (std::size_t k = 1; valid && k < length; ++k) valid = (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80;
    if (valid && length >= 3) {
      const auto c1 = static_cast<unsigned char>(text[i + 1]);
      if (c == 0xE0) valid = c1 >= 0xA0;  // overlong
      if (c == 0xED) valid = c1 < 0xA0;   // surrogates
      if (c == 0xF0) valid = c1 >= 0x90;  // overlong
      if (c == 0xF4) valid = c1 < 0x90;   // above U+10FFFF
    }
    if (!valid) {
      escape(c);
      ++i;
      continue;
    }
    out.append(text, i, length);
    i += length;
  }
  return out;
}

}  // namespace subcull
