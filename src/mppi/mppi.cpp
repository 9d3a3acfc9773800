#include "dloplan/mppi/mppi.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <utility>

#include "dloplan/common/error.hpp"
#include "dloplan/common/random.hpp"
#include "dloplan/common/stopwatch.hpp"

namespace dloplan {

namespace {
constexpr std::uint32_t kMppiPurpose = 3;  // disjoint from the ensembles' streams
}  // namespace

std::string MppiSummary::briefReport() const {
  return fmt::format(
      "MPPI: {} after {} iterations, cost {:.6g} -> {:.6g}, {} of {} samples diverged, {:.2f} s ({})",
      toString(termination), best_cost.size(), initial_cost, final_cost, diverged, samples, seconds, message);
}

MppiSolver::MppiSolver(const BatchRollout& rollout, const Eigen::VectorXd& theta, const MppiOptions& options,
                       std::uint64_t seed, std::uint32_t stream, const Execution& execution)
    : MppiSolver(rollout, MppiState{theta, theta}, MppiSummary{}, options, seed, stream, execution) {}

MppiSolver::MppiSolver(const BatchRollout& rollout, MppiState state, MppiSummary summary,
                       const MppiOptions& options, std::uint64_t seed, std::uint32_t stream,
                       const Execution& execution)
    : rollout_(rollout),
      options_(options),
      seed_(seed),
      stream_(stream),
      execution_(execution),
      state_(std::move(state)),
      summary_(std::move(summary)) {
  std::string error;
  DLOPLAN_ASSERT(options_.isValid(&error), "invalid MPPI options");
  DLOPLAN_ASSERT(state_.mean.size() == rollout.parameterCount(), "θ does not fit the problem");
  if (state_.iterations_done == 0) {
    state_.mean = rollout.schedule().parametrization().project(state_.mean);
    state_.best = state_.mean;
  }
}

void MppiSolver::run(int iterations) {
  const Stopwatch clock;
  const BatchRollout& rollout = rollout_;
  const MppiOptions& options = options_;
  MppiState& state = state_;
  MppiSummary& summary = summary_;
  const int params = rollout.parameterCount();
  const int samples = options.samples;
  // The noise is B ε, ε drawn over φ, so that every sample (and so the mean, their weighted
  // average) stays in the controls' subspace.
  const ControlParametrization& parametrization = rollout.schedule().parametrization();
  const int drawn = parametrization.freeParameterCount();
  Eigen::MatrixXd draws(drawn, samples);
  Eigen::MatrixXd expanded;  // B ε (unused when B is the identity)
  Eigen::MatrixXf candidates(params, samples);
  Eigen::VectorXd costs;
  Eigen::VectorXd weights(samples);
  // The early iterations rank the samples on the first systems alone; their costs are not
  // comparable with the whole ensemble's, so the best starts again at the first full one.
  const int early = rollout.numSystems() > options.early_systems ? options.earlyIterations() : 0;
  Eigen::VectorXd early_best;  // at the switch: the early iterations' best
  const auto wholeEnsembleCost = [&](const Eigen::VectorXd& theta) {
    Eigen::VectorXd cost;
    rollout.evaluate(theta.cast<float>(), cost, execution_.threads);
    summary.mass_steps += rollout.massStepsPerSample();  // not counted in `samples`
    return cost(0);
  };
  StopReason stop = StopReason::kNone;
  for (int step = 0; state.iterations_done < iterations; ++step) {
    // After one iteration, so that the cost is known.
    if (step > 0 && (stop = execution_.stop.check()) != StopReason::kNone) break;
    const int iteration = state.iterations_done++;
    const int systems = iteration < early ? options.early_systems : rollout.numSystems();
    if (iteration < early) {
      ++summary.early_iterations;
      summary.early_systems = systems;
    } else if (early > 0 && iteration == early) {
      early_best = state.best;
      state.best_cost = std::numeric_limits<double>::infinity();
      state.best = state.mean;
    }
    const NormalStream stream(seed_, kMppiPurpose, stream_, static_cast<std::uint32_t>(iteration));
    draws.col(0).setZero();  // the current mean is always among the samples
    for (int k = 1; k < samples; ++k) {
      for (int p = 0; p < drawn; ++p) {
        draws(p, k) =
            options.sigma * stream.normal(static_cast<std::uint32_t>(k) * static_cast<std::uint32_t>(drawn) +
                                          static_cast<std::uint32_t>(p));
      }
    }
    const Eigen::MatrixXd& noise = parametrization.controls(draws, expanded);
    candidates = (noise.colwise() + state.mean).cast<float>();
    rollout.evaluate(candidates, costs, execution_.threads, systems);
    summary.mass_steps += rollout.massStepsPerSample(systems) * samples;
    summary.samples += samples;
    for (int k = 0; k < samples; ++k) summary.diverged += std::isfinite(costs(k)) ? 0 : 1;
    if (iteration == 0) {
      // The starting control's cost is the whole ensemble's, as without early iterations.
      summary.initial_cost = systems < rollout.numSystems() ? wholeEnsembleCost(state.mean) : costs(0);
    }

    Eigen::Index argmin = 0;
    const double min_cost = costs.minCoeff(&argmin);  // +inf entries never win; NaN cannot occur
    if (early_best.size() != 0 && iteration == early && !std::isfinite(min_cost)) {
      // Every sample diverged on the whole ensemble: go on from the early best if it does not.
      const double cost = wholeEnsembleCost(early_best);
      if (std::isfinite(cost)) {
        state.best_cost = cost;
        state.best = state.mean = early_best;
      }
    }
    if (min_cost < state.best_cost) {
      state.best_cost = min_cost;
      state.best = candidates.col(argmin).cast<double>();
    }
    summary.mean_cost.push_back(costs(0));
    if (std::isfinite(min_cost)) {
      // Subtracting the minimum keeps the largest weight at 1: no overflow, no 0/0.
      for (int k = 0; k < samples; ++k) {
        weights(k) = std::isfinite(costs(k)) ? std::exp(-(costs(k) - min_cost) / options.lambda) : 0.0;
      }
      const double total = weights.sum();
      state.mean += noise * weights / total;
      summary.effective_samples.push_back(total * total / weights.squaredNorm());
    } else {
      summary.effective_samples.push_back(0.0);  // every sample diverged: keep the mean
    }
    summary.best_cost.push_back(state.best_cost);
  }
  summary.final_cost = summary.best_cost.empty() ? summary.initial_cost : summary.best_cost.back();
  if (state.iterations_done > 0 && state.iterations_done <= early) {
    // Stopped inside the early iterations (a halving round, an interruption): the run's result
    // is still ranked by its whole-ensemble cost.
    summary.final_cost = wholeEnsembleCost(state.best);
  }
  summary.termination = terminationOf(stop);
  summary.message = stop == StopReason::kNone
                        ? fmt::format("{} iterations", state.iterations_done)
                        : fmt::format("{} after {} iterations", toString(stop), state.iterations_done);
  summary.seconds += clock.seconds();
}

MppiSummary runMppi(const BatchRollout& rollout, Eigen::VectorXd& theta, const MppiOptions& options,
                    std::uint64_t seed, std::uint32_t stream, const Execution& execution) {
  MppiSolver solver(rollout, theta, options, seed, stream, execution);
  solver.run(options.iterations);
  if (options.iterations > 0) theta = solver.best();
  return solver.summary();
}

}  // namespace dloplan
