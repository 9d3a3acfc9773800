#pragma once

#include <filesystem>
#include <string>

#include "dloplan/render/render.hpp"

namespace dloplan {

struct Plan;

struct ConvergenceOptions {
  int width = 1200;  // px (PNG, SVG) or pt (PDF)
  int height = 800;
};

// A plan whose optimizer records are drawn: `name` is shown in the legend (its file name),
// `path` names it in errors (empty: `name`).
struct ConvergenceSource {
  const Plan* plan = nullptr;
  std::string name;
  std::string path;
};

// The cost per iteration from the records the planner wrote into the plan's stats
// (docs/render.md): MPPI of every searched sequence (the chosen one highlighted), then the
// Gauss–Newton refinement of the chosen one; with `compare`, that plan's Gauss–Newton curve
// from the same start. Log-scaled cost. Deterministic bytes. InputError naming the source and
// "stats.sequences" when a plan has no records (a `compare` plan: no Gauss–Newton record), or
// for a size outside 16 … 16384 ("--width", "--height").
std::string renderConvergence(const ConvergenceSource& plan, const ConvergenceSource* compare,
                              const ConvergenceOptions& options, RenderFormat format);

// renderConvergence to `path` (format from its extension), written atomically.
void renderConvergenceToFile(const ConvergenceSource& plan, const ConvergenceSource* compare,
                             const ConvergenceOptions& options, const std::filesystem::path& path);

}  // namespace dloplan
