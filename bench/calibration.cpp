// Calibration from recorded motions (docs/closed_loop.md, "Calibration"): three exploratory
// drags of a straight rope that the fit does not know, seen at 30 Hz with camera noise; the
// material fitted from a start that is off, and how far the fit lands from the truth.
//
//   dloplan_bench_calibration [--noise 0.001] [--seeds 1,2,3] [--fine 0]
//
// Materials: the paper's steel wire (α 1.2e-2, μ 0.5, a stiff one) and cotton rope (α 1e-6,
// μ 0.5, a limp one), and the pearl band (α 1e-5, μ 0.3). The fit starts with α × 2 and μ × 0.6.
// With --fine 1 the recorded rope has twice the masses (a structural mismatch, as in
// dloplan_bench_closed_loop).

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "dloplan/common/random.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/refine/calibration.hpp"
#include "exploration.hpp"

namespace {

using namespace dloplan;

constexpr double kDt = 1e-3;
constexpr int kMasses = 20;

// The recorded rope: straight, of the model's resolution or twice as fine.
struct Recorded {
  RodSystem rope;
  double dt;
  int scale;
};

Recorded recordedRope(const RodMaterial& truth, bool fine) {
  const Eigen::Matrix2Xd straight = nominalShape(
      resampleByArcLength((Eigen::Matrix2Xd(2, 2) << -0.19, 0.19, 0, 0).finished(), kMasses), 0.02);
  if (!fine) return {restingSystem(truth, straight), kDt, 1};
  RodMaterial material = truth;
  const double per_point = static_cast<double>(kMasses) / (2 * kMasses - 1);
  material.mass *= per_point;
  material.friction *= per_point;
  material.stretch_stiffness *= 2.0;
  return {restingSystem(material, resampleByArcLength(straight, 2 * kMasses - 1)), 5e-4, 2};
}

}  // namespace

int main(int argc, char** argv) {
  double noise = 1e-3;
  std::vector<std::string> seeds = {"1", "2", "3"};
  bool fine = false;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    const std::string value = argv[a + 1];
    if (flag == "--noise")
      noise = std::stod(value);
    else if (flag == "--seeds")
      seeds = dloplan::bench::splitList(value);
    else if (flag == "--fine")
      fine = value != "0";
    else {
      fmt::print(stderr, "unknown option {}\n", flag);
      return 2;
    }
  }
  fmt::print("machine: {}, {} hardware threads; noise {:g} m, frames at 30 Hz, {} recorded ropes\n",
             dloplan::bench::cpuModel(), std::thread::hardware_concurrency(), noise,
             fine ? "fine (2N - 1 masses)" : "model-resolution");
  fmt::print(
      "trials: a straight 0.38 m rope, 1 s drags then 0.3 s at rest: end 0 sideways, middle with a turn, end "
      "18 "
      "back and round; the fit starts at α x 2, μ x 0.6\n");
  const std::vector<dloplan::bench::ExplorationMotion> motions = dloplan::bench::explorationMotions();
  struct Material {
    const char* name;
    double alpha;
    double mu;
  };
  const std::vector<Material> materials = {
      {"steel wire", 1.2e-2, 0.5}, {"pearl band", 1e-5, 0.3}, {"cotton rope", 1e-6, 0.5}};
  fmt::print("{:<12} {:>5} {:>10} {:>10} {:>8} {:>13} {:>9} {:>8} {:>13} {:>11} {:>7}\n", "material", "seed",
             "α true", "α fit", "α error", "α 1σ", "μ fit", "μ error", "μ 1σ", "rms mm", "time s");
  for (const Material& m : materials) {
    RodMaterial truth;
    truth.bending_stiffness = m.alpha;
    truth.friction = m.mu;
    RodMaterial start = truth;
    start.bending_stiffness *= 2.0;
    start.friction *= 0.6;
    for (const std::string& seed_text : seeds) {
      const std::uint64_t seed = std::stoull(seed_text);
      const Recorded recorded = recordedRope(truth, fine);
      std::vector<CalibrationTrial> trials;
      for (std::size_t k = 0; k < motions.size(); ++k) {
        trials.push_back(dloplan::bench::recordExploration(recorded.rope, recorded.dt, recorded.scale,
                                                           kMasses, 0.02, kDt, motions[k], noise, seed,
                                                           static_cast<int>(k)));
      }
      CalibrationOptions options;
      options.noise = std::max(noise, 1e-6);
      const CalibrationSummary fit = calibrate(start, kDt, trials, options);
      const auto& a = fit.parameters[0];
      const auto& u = fit.parameters[1];
      // Not identifiable: "cannot" (the covariance's 1σ above 10 %) or "disagree" (the jackknife's).
      const auto spread = [](const CalibrationSummary::Parameter& p) {
        if (p.identifiable) return fmt::format("{:.2g} %", 100.0 * p.relative_std);
        return fmt::format("{} {:.2g}",
                           p.reason.find("disagree") != std::string::npos ? "disagree" : "cannot",
                           p.relative_std);
      };
      // The estimate is what the fit found, also where it is then held at its start.
      fmt::print(
          "{:<12} {:>5} {:>10.3g} {:>10.3g} {:>7.1f}% {:>13} {:>9.4g} {:>7.1f}% {:>13} {:>11.3f} {:>7.1f}\n",
          m.name, seed, m.alpha, a.estimate, 100.0 * (a.estimate / m.alpha - 1.0), spread(a), u.estimate,
          100.0 * (u.estimate / m.mu - 1.0), spread(u), 1e3 * fit.residual_rms, fit.seconds);
      std::fflush(stdout);
    }
  }
  return 0;
}
