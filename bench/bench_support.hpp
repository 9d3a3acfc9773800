#pragma once

// What the benchmarks share: the machine they report, and their comma-separated options.

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace dloplan::bench {

// The CPU's model name from /proc/cpuinfo ("unknown" where there is none).
inline std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

// "a,b,,c" → {"a", "b", "c"}.
inline std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace dloplan::bench
