#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "dloplan/problem/evaluation.hpp"

namespace dloplan {

// What `dloplan evaluate` writes (docs/files.md, "Evaluation file"): the systems it used, the
// statistics at the task's (or the given) perturbation, and optionally a sweep over σ_ξ.
struct EvaluationReport {
  EvaluationOptions options;
  EvaluationResult result;
  std::vector<SweepPoint> sweep;  // empty unless swept
  double dt = 1e-3;               // of the rollouts, to date the warnings
};

std::string evaluationToJson(const EvaluationReport& report);

// The sweep of an evaluation file written with --sweep (the statistics that a sweep plot
// draws; per-system values are not read back). InputError naming the file and field.
std::vector<SweepPoint> loadSweep(const std::filesystem::path& path);

}  // namespace dloplan
