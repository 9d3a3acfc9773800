#pragma once

namespace dloplan {

// MPPI coarse search settings (paper Table I; σ in our units, docs/mppi.md).
struct MppiOptions {
  int samples = 128;
  int iterations = 30;  // 0: no coarse search, refine from a zero control
  double sigma = 1e-2;  // std of the spline-coefficient noise, m/s and rad/s
  double lambda = 0.1;
};

}  // namespace dloplan
