#pragma once

// What the benchmarks share: the machine they report, and their comma-separated options.

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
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

// The 95 % Wilson score interval of a share of k successes in n trials: {low, high}. Unlike
// k/n ± 1.96 sigma it stays inside [0, 1] and is not empty at 0 or n (16 of 16 gives 0.81-1).
inline std::pair<double, double> wilsonInterval(int k, int n) {
  if (n <= 0) return {0.0, 1.0};
  constexpr double z = 1.959963984540054;
  const double p = static_cast<double>(k) / n;
  const double denominator = 1.0 + z * z / n;
  const double centre = (p + z * z / (2.0 * n)) / denominator;
  const double half = z * std::sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denominator;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

}  // namespace dloplan::bench
