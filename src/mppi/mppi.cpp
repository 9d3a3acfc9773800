#include "dloplan/mppi/mppi.hpp"

#include <cmath>
#include <limits>

#include "dloplan/common/error.hpp"
#include "dloplan/common/random.hpp"
#include "dloplan/common/stopwatch.hpp"

namespace dloplan {

namespace {
constexpr std::uint32_t kMppiPurpose = 3;  // disjoint from the ensembles' streams
}

MppiSummary runMppi(const BatchRollout& rollout, Eigen::VectorXd& theta, const MppiOptions& options,
                    std::uint64_t seed, std::uint32_t sequence, int threads) {
  DLOPLAN_ASSERT(theta.size() == rollout.parameterCount(), "θ does not fit the problem");
  DLOPLAN_ASSERT(options.samples >= 1 && options.lambda > 0.0 && options.sigma >= 0.0,
                 "invalid MPPI options");
  const Stopwatch clock;
  const int params = rollout.parameterCount();
  const int samples = options.samples;
  MppiSummary summary;

  Eigen::VectorXd mean = theta;
  Eigen::VectorXd best = theta;
  double best_cost = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd noise(params, samples);
  Eigen::MatrixXf candidates(params, samples);
  Eigen::VectorXd costs;
  for (int iteration = 0; iteration < options.iterations; ++iteration) {
    const NormalStream stream(seed, kMppiPurpose, sequence, static_cast<std::uint32_t>(iteration));
    noise.col(0).setZero();  // the current mean is always among the samples
    for (int k = 1; k < samples; ++k) {
      for (int p = 0; p < params; ++p) {
        noise(p, k) = options.sigma * stream.normal(static_cast<std::uint32_t>(k * params + p));
      }
    }
    candidates = (noise.colwise() + mean).cast<float>();
    rollout.evaluate(candidates, costs, threads);
    summary.mass_steps += rollout.massStepsPerSample() * samples;
    if (iteration == 0) summary.initial_cost = costs(0);

    double min_cost = std::numeric_limits<double>::infinity();
    int argmin = 0;
    for (int k = 0; k < samples; ++k) {
      if (costs(k) < min_cost) {
        min_cost = costs(k);
        argmin = k;
      }
    }
    if (min_cost < best_cost) {
      best_cost = min_cost;
      best = candidates.col(argmin).cast<double>();
    }
    summary.mean_cost.push_back(costs(0));
    if (std::isfinite(min_cost)) {
      // Subtracting the minimum keeps the largest weight at 1: no overflow, no underflow to 0/0.
      Eigen::VectorXd weights(samples);
      for (int k = 0; k < samples; ++k) {
        weights(k) = std::isfinite(costs(k)) ? std::exp(-(costs(k) - min_cost) / options.lambda) : 0.0;
      }
      const double total = weights.sum();
      mean += noise * weights / total;
      summary.effective_samples.push_back(total * total / weights.squaredNorm());
    } else {
      summary.effective_samples.push_back(0.0);  // every sample diverged: keep the mean
    }
    summary.best_cost.push_back(best_cost);
  }
  if (options.iterations > 0) theta = best;
  summary.final_cost = summary.best_cost.empty() ? summary.initial_cost : summary.best_cost.back();
  summary.seconds = clock.seconds();
  return summary;
}

}  // namespace dloplan
