// text.h: small string helpers shared by the command line and the stats stage.
#pragma once
#include <algorithm>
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

}  // namespace subcull
