#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "dloplan/common/termination.hpp"
#include "dloplan/mppi/batch_rollout.hpp"
#include "dloplan/mppi/options.hpp"

namespace dloplan {

// What one MPPI run did (one grasp sequence).
struct MppiSummary {
  // MPPI has no convergence test: kCompleted when it ran the iterations it was asked for, else
  // the termination condition's stop; run() again goes on either way.
  Termination termination = Termination::kCompleted;
  std::string message = "Solve was not called.";
  // After each iteration: lowest cost evaluated so far; from the first iteration on the whole
  // ensemble on, over those iterations only (MppiOptions::early_fraction).
  std::vector<double> best_cost;
  std::vector<double> mean_cost;          // cost of the noiseless sample (the current mean) per iteration
  std::vector<double> effective_samples;  // (Σw)² / Σw² per iteration, between 1 and `samples`
  double initial_cost = 0.0;
  // = best_cost.back(); after a stop inside the early iterations, best()'s cost on the whole
  // ensemble (as initial_cost always is).
  double final_cost = 0.0;
  double seconds = 0.0;
  double mass_steps = 0.0;  // mass points × steps × rollouts simulated
  long long samples = 0;    // robust rollouts evaluated (samples × iterations)
  long long diverged = 0;   // of those, how many became non-finite (+inf cost, zero weight)
  // Of the iterations, how many evaluated on the first `early_systems` systems only.
  int early_iterations = 0;
  int early_systems = 0;

  [[nodiscard]] std::string briefReport() const;

  // Every member, as the plan file's stats name it (common/fields.hpp): the messages between
  // processes carry them all; the plan file all but the termination and the message.
  template <class Self, class Visit>
  static void fields(Self& s, Visit&& visit) {
    visit("termination", s.termination);
    visit("message", s.message);
    visit("initial_cost", s.initial_cost);
    visit("final_cost", s.final_cost);
    visit("seconds", s.seconds);
    visit("mass_steps", s.mass_steps);
    visit("best_cost", s.best_cost);
    visit("mean_cost", s.mean_cost);
    visit("effective_samples", s.effective_samples);
    visit("samples", s.samples);
    visit("diverged", s.diverged);
    visit("early_iterations", s.early_iterations);
    visit("early_systems", s.early_systems);
  }
};

// Where an MPPI run stands: what an MppiSolver exports and a new one on another BatchRollout of
// the same problem (or in another process) imports to go on (successive halving, the beam
// search, the coarse search under MPI).
struct MppiState {
  Eigen::VectorXd mean;  // the control distribution's mean
  Eigen::VectorXd best;  // the best control evaluated so far
  double best_cost = std::numeric_limits<double>::infinity();
  int iterations_done = 0;

  template <class Self, class Visit>
  static void fields(Self& s, Visit&& visit) {
    visit("mean", s.mean);
    visit("best", s.best);
    visit("best_cost", s.best_cost);
    visit("iterations_done", s.iterations_done);
  }
};

// MPPI on the spline coefficients (paper Sec. IV-D), robust cost inside, no gradients, as a
// solver object: each iteration draws `samples` perturbations ε_k ~ N(0, σ²) of θ (sample 0 is
// noiseless), evaluates them on the whole ensemble (the early iterations on its first systems:
// MppiOptions::early_fraction) with the float32 batch kernel, and moves θ
// by Σ w_k ε_k / Σ w_k with w_k = exp(−(R_k − R_min)/λ); diverged samples weigh nothing. The
// noise is counter-based from (seed, stream, iteration, sample), so the result depends neither
// on the thread count nor on how the iterations are split over run() calls: running in pieces,
// or exporting the state and importing it into a new solver, gives exactly one uninterrupted
// run. `rollout` must outlive the solver.
class MppiSolver {
 public:
  // A run starting with its mean at `theta` (the options must be valid: MppiOptions::isValid).
  MppiSolver(const BatchRollout& rollout, const Eigen::VectorXd& theta, const MppiOptions& options,
             std::uint64_t seed, std::uint32_t stream, const Execution& execution = {});
  // Goes on from `state` and `summary`, as exported by another solver of the same problem.
  MppiSolver(const BatchRollout& rollout, MppiState state, MppiSummary summary, const MppiOptions& options,
             std::uint64_t seed, std::uint32_t stream, const Execution& execution = {});
  MppiSolver(BatchRollout&& rollout, const Eigen::VectorXd& theta, const MppiOptions& options,
             std::uint64_t seed, std::uint32_t stream, const Execution& execution = {}) = delete;

  // Iterates until `iterations` iterations in all, or until the execution's termination
  // condition says stop; it is asked before every iteration but the first of each call (so
  // that a call that iterates at all leaves a cost), and its reason ends up in the summary.
  // Which iterations are early ones depends on options.iterations (the whole run's), not on
  // this call's `iterations`.
  void run(int iterations);

  // The best control evaluated so far (its cost never rises, but for the restart at the first
  // iteration on the whole ensemble after early ones), and the distribution's mean.
  [[nodiscard]] const Eigen::VectorXd& best() const { return state_.best; }
  [[nodiscard]] const Eigen::VectorXd& theta() const { return state_.mean; }
  [[nodiscard]] int iterationsDone() const { return state_.iterations_done; }
  [[nodiscard]] const MppiState& state() const { return state_; }
  // So far; `seconds` counts the time spent in run().
  [[nodiscard]] const MppiSummary& summary() const { return summary_; }

 private:
  const BatchRollout& rollout_;
  MppiOptions options_;
  std::uint64_t seed_;
  std::uint32_t stream_;
  Execution execution_;
  MppiState state_;
  MppiSummary summary_;
};

// One MPPI run of `options.iterations` iterations from `theta`, which it overwrites with the
// best control evaluated (untouched with no iterations).
MppiSummary runMppi(const BatchRollout& rollout, Eigen::VectorXd& theta, const MppiOptions& options,
                    std::uint64_t seed, std::uint32_t stream, const Execution& execution = {});

}  // namespace dloplan
