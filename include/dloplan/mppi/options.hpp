#pragma once

#include <string>

#include "dloplan/common/fields.hpp"

namespace dloplan {

// MPPI coarse search settings (paper Table I; σ in our units, docs/mppi.md).
struct MppiOptions {
  int samples = 128;
  int iterations = 30;  // 0: no coarse search, refine from a zero control
  double sigma = 1e-2;  // std of the spline-coefficient noise, m/s and rad/s
  double lambda = 0.1;
  // Successive halving over the grasp sequences (beyond the paper): the iterations are split
  // into `prune_rounds` rounds of growing length and after each round only the best
  // `prune_keep` fraction of the sequences goes on. prune_keep = 1 searches exhaustively.
  double prune_keep = 1.0;
  int prune_rounds = 3;
  // Fewer systems in the early iterations (beyond the paper; docs/mppi.md): the first
  // earlyIterations() iterations of a run evaluate each sample on the first `early_systems`
  // systems of the ensemble only (the nominal one first), the rest on all of them. Early
  // iterations move the mean by gross shape errors that every copy shares; the robust ranking
  // comes from the later ones. early_fraction = 0 evaluates every iteration on the whole ensemble.
  double early_fraction = 0.9;
  int early_systems = 2;

  // How many of `iterations` iterations are early ones: round(early_fraction · iterations),
  // always leaving the last on the whole ensemble.
  [[nodiscard]] int earlyIterations() const;

  // Every option with the values it may take, as the task file's mppi.* (common/fields.hpp).
  template <class Self, class Visit>
  static void fields(Self& o, Visit&& visit) {
    visit("samples", o.samples, Range<int>{1, 1 << 16});
    visit("iterations", o.iterations, Range<int>{0, 1000000});
    visit("sigma", o.sigma, atLeast(0.0));
    visit("lambda", o.lambda, kPositive);
    visit("prune_keep", o.prune_keep, Range<double>{1e-6, 1.0});
    visit("prune_rounds", o.prune_rounds, Range<int>{1, 20});
    visit("early_fraction", o.early_fraction, Range<double>{0.0, 1.0});
    visit("early_systems", o.early_systems, Range<int>{1, 1 << 16});
  }

  // Returns false and sets `error` (naming the field) when an option is out of range.
  bool isValid(std::string* error) const;
};

}  // namespace dloplan
