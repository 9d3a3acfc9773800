#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "dloplan/problem/evaluation.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan {

struct SweepPlotOptions {
  int width = 1200;  // px (PNG, SVG) or pt (PDF)
  int height = 800;
};

// One plan's sweep, named in the legend.
struct SweepCurve {
  std::string name;
  std::vector<SweepPoint> points;
};

// How a plan degrades with the perturbation of the initial shape (`dloplan evaluate --sweep`):
// the success rate (within the tolerance) above, the mean terminal cost (log scale) below,
// against σ_ξ on a log axis, one colour per curve. Deterministic bytes.
std::string renderSweep(std::span<const SweepCurve> curves, const SweepPlotOptions& options,
                        RenderFormat format);
void renderSweepToFile(std::span<const SweepCurve> curves, const SweepPlotOptions& options,
                       const std::filesystem::path& path);

}  // namespace dloplan
