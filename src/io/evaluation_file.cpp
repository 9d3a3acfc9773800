#include "dloplan/io/evaluation_file.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "json_reader.hpp"

namespace dloplan {

namespace {

using nlohmann::json;

// JSON has no infinity or NaN: a value that is not finite is null.
json finiteOrNull(double value) {
  return std::isfinite(value) ? json(value) : json();
}

json perSystem(const std::vector<double>& values) {
  json out = json::array();
  for (const double v : values) out.push_back(finiteOrNull(v));
  return out;
}

// The statistics of one evaluation, the keys shared by the file's top level and its sweep.
json statistics(const EvaluationResult& r) {
  return {{"systems", r.systems},
          {"diverged", r.diverged},
          {"tolerance", r.tolerance},
          {"success_rate", r.success_rate},
          {"mean_terminal_cost", finiteOrNull(r.mean_terminal_cost)},
          {"std_terminal_cost", finiteOrNull(r.std_terminal_cost)},
          {"mean_rms", finiteOrNull(r.mean_rms)},
          {"median_rms", finiteOrNull(r.median_rms)},
          {"p90_rms", finiteOrNull(r.p90_rms)},
          {"max_rms", finiteOrNull(r.max_rms)},
          {"mean_position_std", finiteOrNull(r.mean_position_std)}};
}

}  // namespace

std::string evaluationToJson(const EvaluationReport& report) {
  const EnsembleOptions& systems = report.options.systems;
  json out = statistics(report.result);
  out["seed"] = systems.seed;
  out["perturbation_std"] = systems.perturbation_std;
  out["rest_perturbation_std"] = systems.restStd();
  out["bending_std"] = systems.bending_std;
  out["friction_std"] = systems.friction_std;
  out["placement"] = toString(systems.placement);
  out["warnings"] = report.result.health.describe(report.dt);
  // A diverged system's cost and RMS are null; the statistics are over the others.
  out["terminal_costs"] = perSystem(report.result.terminal_costs);
  out["rms"] = perSystem(report.result.rms);
  if (!report.sweep.empty()) {
    json sweep = json::array();
    for (const SweepPoint& p : report.sweep) {
      json point = statistics(p.result);
      point["perturbation_std"] = p.perturbation_std;
      EnsembleOptions at = systems;  // as evaluateSweep draws them: σ_ρ follows σ_ξ unless set
      at.perturbation_std = p.perturbation_std;
      point["rest_perturbation_std"] = at.restStd();
      sweep.push_back(std::move(point));
    }
    out["sweep"] = std::move(sweep);
  }
  return out.dump(2) + "\n";
}

std::vector<SweepPoint> loadSweep(const std::filesystem::path& path) {
  const std::string where = path.string();
  const json root = detail::parseJson(readFile(path, where));
  const auto it = root.is_object() ? root.find("sweep") : root.end();
  if (!root.is_object() || it == root.end() || !it->is_array() || it->empty()) {
    throw InputError("sweep", "missing or empty: write the file with `dloplan evaluate --sweep`");
  }
  std::vector<SweepPoint> points;
  for (std::size_t i = 0; i < it->size(); ++i) {
    const json& entry = (*it)[i];
    const std::string field = fmt::format("sweep[{}]", i);
    if (!entry.is_object()) throw InputError(field, "must be an object, got " + detail::describe(entry));
    const auto number = [&](const char* key, bool nullable) {
      const auto v = entry.find(key);
      if (v == entry.end()) throw InputError(field + "." + key, "is required");
      if (nullable && v->is_null()) return std::numeric_limits<double>::quiet_NaN();
      return detail::toNumber(*v, field + "." + key);
    };
    SweepPoint p;
    p.perturbation_std = number("perturbation_std", false);
    if (!(p.perturbation_std > 0.0)) {
      throw InputError(field + ".perturbation_std",
                       fmt::format("must be positive, got {}", p.perturbation_std));
    }
    p.result.success_rate = number("success_rate", false);
    if (!(p.result.success_rate >= 0.0 && p.result.success_rate <= 1.0)) {
      throw InputError(field + ".success_rate",
                       fmt::format("must be between 0 and 1, got {}", p.result.success_rate));
    }
    p.result.mean_terminal_cost = number("mean_terminal_cost", true);
    p.result.median_rms = number("median_rms", true);
    p.result.tolerance = number("tolerance", false);
    points.push_back(std::move(p));
  }
  return points;
}

}  // namespace dloplan
