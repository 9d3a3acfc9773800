#include "dloplan/refine/calibration.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "common/option_check.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"
#include "dloplan/model/step.hpp"

namespace dloplan {

namespace {

constexpr std::array<std::pair<RodParameter, const char*>, 7> kNames = {{
    {RodParameter::kBendingStiffness, "bending_stiffness"},
    {RodParameter::kFriction, "friction"},
    {RodParameter::kStretchStiffness, "stretch_stiffness"},
    {RodParameter::kFrictionSmoothing, "friction_smoothing"},
    {RodParameter::kMass, "mass"},
    {RodParameter::kBendingDamping, "bending_damping"},
    {RodParameter::kStretchDamping, "stretch_damping"},
}};

}  // namespace

const char* toString(RodParameter parameter) {
  for (const auto& [p, name] : kNames) {
    if (p == parameter) return name;
  }
  return "?";
}

std::optional<RodParameter> rodParameterFromString(std::string_view name) {
  for (const auto& [p, text] : kNames) {
    if (name == text) return p;
  }
  return std::nullopt;
}

double& valueOf(RodMaterial& material, RodParameter parameter) {
  switch (parameter) {
    case RodParameter::kBendingStiffness:
      return material.bending_stiffness;
    case RodParameter::kFriction:
      return material.friction;
    case RodParameter::kStretchStiffness:
      return material.stretch_stiffness;
    case RodParameter::kFrictionSmoothing:
      return material.friction_smoothing;
    case RodParameter::kMass:
      return material.mass;
    case RodParameter::kBendingDamping:
      return material.bending_damping;
    case RodParameter::kStretchDamping:
      return material.stretch_damping;
  }
  DLOPLAN_ASSERT(false, "unknown rod parameter");
  return material.mass;
}

double valueOf(const RodMaterial& material, RodParameter parameter) {
  RodMaterial copy = material;
  return valueOf(copy, parameter);
}

TrialResiduals trialResiduals(const RodMaterial& material, double dt, const CalibrationTrial& trial,
                              const std::vector<RodParameter>& parameters) {
  const Rod rod = Rod::restingIn(material, trial.initial);
  const int n = rod.numMasses();
  const int count = static_cast<int>(parameters.size());
  const SymplecticEuler integrator(dt);
  // Every force term but friction's smoothing is linear in its coefficient, so ∂F/∂p is the
  // force of a rod whose p is doubled minus the rod's own, over p: exact, no step size.
  std::vector<Rod> doubled;
  for (const RodParameter p : parameters) {
    RodMaterial m = material;
    if (p != RodParameter::kMass && p != RodParameter::kFrictionSmoothing) valueOf(m, p) *= 2.0;
    doubled.emplace_back(m, rod.restLengths(), rod.restCurvature());
  }

  TrialResiduals out;
  out.residuals = Eigen::VectorXd::Zero(Eigen::Index{2} * n * static_cast<Eigen::Index>(trial.frames.size()));
  out.jacobian = Eigen::MatrixXd::Zero(out.residuals.size(), count);
  std::vector<int> frame_of(static_cast<std::size_t>(trial.schedule.numTimeSteps() + 1), -1);
  for (std::size_t f = 0; f < trial.frames.size(); ++f) {
    const int t = trial.frames[f].time_step;
    DLOPLAN_ASSERT(t >= 0 && t <= trial.schedule.numTimeSteps(), "frame outside the trial");
    frame_of[static_cast<std::size_t>(t)] = static_cast<int>(f);
  }
  RodState state(n);
  state.x = trial.initial;
  RodState next(n);
  StepData data(n);
  StepJacobians jacobians(n);
  Eigen::MatrixXd sensitivity = Eigen::MatrixXd::Zero(Eigen::Index{4} * n, count);  // per mass (x, y, vx, vy)
  Eigen::MatrixXd source(Eigen::Index{4} * n, count);
  Eigen::Matrix2Xd force_p(2, n);
  Eigen::Matrix2Xd dv(2, n);
  std::array<GripperCommand, kMaxGrippers> commands{};
  const auto record = [&](int t) {
    const int f = frame_of[static_cast<std::size_t>(t)];
    if (f < 0) return;
    const Eigen::Matrix2Xd& seen = trial.frames[static_cast<std::size_t>(f)].positions;
    for (int i = 0; i < n; ++i) {
      const Eigen::Index row = 2 * n * f + 2 * i;
      out.residuals.segment<2>(row) = state.x.col(i) - seen.col(i);
      // Without parameters both have no columns and no storage: a block of one would offset a
      // null pointer (UBSan's pointer-overflow).
      if (count > 0) out.jacobian.middleRows(row, 2) = sensitivity.middleRows(Eigen::Index{4} * i, 2);
    }
  };
  record(0);
  const double h_m = dt / material.mass;
  for (int t = 0; t < trial.schedule.numTimeSteps(); ++t) {
    const int active = trial.schedule.commands(t, trial.theta, commands);
    integrator.step(rod, state,
                    std::span<const GripperCommand>(commands.data(), static_cast<std::size_t>(active)), next,
                    data, &jacobians);
    if (!next.x.allFinite() || !next.v.allFinite()) {
      out.diverged = true;
      return out;
    }
    // ∂X'/∂p at fixed X: the free masses' v' = v + Δt F/m and x' = x + Δt v'; grasped ones
    // move kinematically, whatever the material.
    source.setZero();
    const Eigen::Matrix2Xd& force = data.force;  // the step's own, at the start state
    for (int k = 0; k < count; ++k) {
      const RodParameter p = parameters[static_cast<std::size_t>(k)];
      if (p == RodParameter::kMass) {
        dv = -(dt / (material.mass * material.mass)) * force;
      } else if (p == RodParameter::kFrictionSmoothing) {
        const double d = material.friction_smoothing;
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector2d v = state.v.col(i);
          dv.col(i) = h_m * material.friction * d * v / std::pow(v.squaredNorm() + d * d, 1.5);
        }
      } else {
        integrator.forces(doubled[static_cast<std::size_t>(k)], state, force_p, nullptr);
        dv = (h_m / valueOf(material, p)) * (force_p - force);
      }
      for (int i = 0; i < n; ++i) {
        if (jacobians.grasped[static_cast<std::size_t>(i)]) continue;
        source.block<2, 1>(4 * i + 2, k) = dv.col(i);
        source.block<2, 1>(Eigen::Index{4} * i, k) = dt * dv.col(i);
      }
    }
    sensitivity = jacobians.denseStateJacobian() * sensitivity + source;
    std::swap(state, next);
    record(t + 1);
  }
  return out;
}

namespace {

// Huber: ½ r² inside δ, δ (|r| − δ/2) outside, per mass point (|r| its 2D distance); and the
// IRLS weight of each point.
double huberCost(const Eigen::VectorXd& r, double delta, Eigen::VectorXd* weights) {
  double cost = 0.0;
  if (weights != nullptr) weights->resize(r.size());
  for (Eigen::Index i = 0; i + 1 < r.size(); i += 2) {
    const double norm = r.segment<2>(i).norm();
    const double w = norm <= delta ? 1.0 : delta / norm;
    cost += norm <= delta ? 0.5 * norm * norm : delta * (norm - 0.5 * delta);
    if (weights != nullptr) weights->segment<2>(i).setConstant(w);
  }
  return cost;
}

struct Evaluation {
  bool ok = false;
  double cost = 0.0;
  Eigen::VectorXd residuals;
  Eigen::VectorXd weights;
  Eigen::MatrixXd jacobian;              // by the log-parameters
  std::vector<Eigen::Index> trial_rows;  // first row of each trial, and the end
};

Evaluation evaluate(const RodMaterial& material, double dt, const std::vector<CalibrationTrial>& trials,
                    const std::vector<RodParameter>& parameters, double huber) {
  Evaluation e;
  std::vector<TrialResiduals> parts;
  Eigen::Index rows = 0;
  for (const CalibrationTrial& trial : trials) {
    parts.push_back(trialResiduals(material, dt, trial, parameters));
    if (parts.back().diverged) return e;
    e.trial_rows.push_back(rows);
    rows += parts.back().residuals.size();
  }
  e.trial_rows.push_back(rows);
  e.residuals.resize(rows);
  e.jacobian.resize(rows, static_cast<Eigen::Index>(parameters.size()));
  for (std::size_t k = 0; k < parts.size(); ++k) {
    e.residuals.segment(e.trial_rows[k], parts[k].residuals.size()) = parts[k].residuals;
    if (!parameters.empty())  // no columns, no storage: see trialResiduals
      e.jacobian.middleRows(e.trial_rows[k], parts[k].residuals.size()) = parts[k].jacobian;
  }
  for (std::size_t j = 0; j < parameters.size(); ++j) {
    e.jacobian.col(static_cast<Eigen::Index>(j)) *= valueOf(material, parameters[j]);  // d/d log p
  }
  e.cost = huberCost(e.residuals, huber, &e.weights);
  e.ok = std::isfinite(e.cost);
  return e;
}

RodMaterial withLogStep(const RodMaterial& material, const std::vector<RodParameter>& parameters,
                        const Eigen::VectorXd& step) {
  RodMaterial m = material;
  for (std::size_t j = 0; j < parameters.size(); ++j)
    valueOf(m, parameters[j]) *= std::exp(step(static_cast<Eigen::Index>(j)));
  return m;
}

// Levenberg–Marquardt on the log-parameters from `material`; returns the last evaluation.
Evaluation fit(RodMaterial& material, double dt, const std::vector<CalibrationTrial>& trials,
               const std::vector<RodParameter>& parameters, const CalibrationOptions& options,
               const Execution& execution, CalibrationSummary& summary) {
  Evaluation current = evaluate(material, dt, trials, parameters, options.huber);
  if (!current.ok) throw InputError("rod", "the rope's rollout diverges at the starting material");
  summary.costs.push_back(current.cost);
  if (parameters.empty()) {
    summary.termination = Termination::kCompleted;
    summary.message = "nothing to fit";
    return current;
  }
  double lambda = 1e-3;
  for (int it = 0; it < options.max_iterations; ++it) {
    if (const StopReason reason = execution.stop.check(); reason != StopReason::kNone) {
      summary.termination = terminationOf(reason);
      summary.message = fmt::format("{} after {} iterations", toString(reason), it);
      summary.complete = false;
      return current;
    }
    const Eigen::MatrixXd wj = current.weights.asDiagonal() * current.jacobian;
    const Eigen::MatrixXd h = current.jacobian.transpose() * wj;
    const Eigen::VectorXd g = wj.transpose() * current.residuals;
    bool accepted = false;
    for (int attempt = 0; attempt < 30 && !accepted; ++attempt) {
      Eigen::MatrixXd damped = h;
      damped.diagonal() += lambda * h.diagonal().cwiseMax(1e-30);
      const Eigen::VectorXd step = -damped.fullPivLu().solve(g);
      if (!step.allFinite()) {
        lambda *= 10.0;
        continue;
      }
      // Log-steps above 1 (a factor e) are trust-region excursions, not Gauss–Newton steps.
      const Eigen::VectorXd bounded =
          step * std::min(1.0, 1.0 / std::max(1e-300, step.cwiseAbs().maxCoeff()));
      const RodMaterial trial_material = withLogStep(material, parameters, bounded);
      Evaluation next = evaluate(trial_material, dt, trials, parameters, options.huber);
      if (next.ok && next.cost <= current.cost) {
        const double decrease = (current.cost - next.cost) / std::max(current.cost, 1e-300);
        material = trial_material;
        current = std::move(next);
        summary.costs.push_back(current.cost);
        ++summary.iterations;
        lambda = std::max(1e-12, lambda / 10.0);
        accepted = true;
        if (decrease < options.function_tolerance || bounded.cwiseAbs().maxCoeff() < 1e-12) {
          summary.termination = Termination::kFunctionTolerance;
          summary.message = "converged: the cost stopped falling";
          return current;
        }
      } else {
        lambda *= 10.0;
      }
    }
    if (!accepted) {
      summary.termination = Termination::kNoProgress;
      summary.message = "converged: no step lowers the cost";
      return current;
    }
  }
  summary.termination = Termination::kMaxIterations;
  summary.message = fmt::format("{} iterations", options.max_iterations);
  return current;
}

// The 1σ of each log-parameter and their correlations at a fit: the covariance s² (JᵀWJ)⁻¹, s the
// larger of the residuals' RMS per coordinate and the camera's noise. A parameter the trials
// cannot move the rope with has no bound (+inf).
void uncertainty(const Evaluation& fit, double noise, Eigen::VectorXd& stds, Eigen::MatrixXd& correlation) {
  const auto k = fit.jacobian.cols();
  stds = Eigen::VectorXd::Constant(k, std::numeric_limits<double>::infinity());
  correlation = Eigen::MatrixXd::Identity(k, k);
  if (k == 0) return;
  const double spread =
      std::max(noise, std::sqrt(fit.residuals.squaredNorm() / static_cast<double>(fit.residuals.size())));
  const Eigen::MatrixXd information = fit.jacobian.transpose() * fit.weights.asDiagonal() * fit.jacobian;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(information);
  const double largest = eig.eigenvalues().cwiseAbs().maxCoeff();
  if (largest > 0.0 && eig.eigenvalues().minCoeff() > 1e-14 * largest) {
    const Eigen::MatrixXd covariance = spread * spread * information.inverse();
    stds = covariance.diagonal().cwiseSqrt();
    correlation = covariance.array() / (stds * stds.transpose()).array();
    return;
  }
  const Eigen::MatrixXd covariance =
      spread * spread * information.completeOrthogonalDecomposition().pseudoInverse();
  for (Eigen::Index j = 0; j < k; ++j) {
    if (information(j, j) > 1e-14 * largest) stds(j) = std::sqrt(covariance(j, j));
  }
}

// The jackknife 1σ of each log-parameter over the trials: the fit repeated without each trial in
// turn (from the joint fit), σ² = (K − 1)/K Σ (θ₋ₖ − θ̄)². Unlike the covariance it counts what
// the residuals share within a trial (a wrong initial shape, a model that is not the rope's):
// trials that disagree give a large σ. Empty for fewer than two trials; +inf for a parameter a
// subset cannot fit.
Eigen::VectorXd jackknifeStds(const RodMaterial& fitted, double dt,
                              const std::vector<CalibrationTrial>& trials,
                              const std::vector<RodParameter>& parameters, const CalibrationOptions& options,
                              const Execution& execution) {
  const auto k = static_cast<Eigen::Index>(parameters.size());
  if (trials.size() < 2 || k == 0) return {};
  Eigen::MatrixXd logs(k, static_cast<Eigen::Index>(trials.size()));
  for (std::size_t left_out = 0; left_out < trials.size(); ++left_out) {
    std::vector<CalibrationTrial> subset;
    for (std::size_t t = 0; t < trials.size(); ++t) {
      if (t != left_out) subset.push_back(trials[t]);
    }
    RodMaterial material = fitted;
    CalibrationSummary scratch;
    try {
      (void)fit(material, dt, subset, parameters, options, execution, scratch);
      if (!scratch.complete) return {};  // stopped: the covariance alone judges the fit
    } catch (const InputError&) {
      return Eigen::VectorXd::Constant(k, std::numeric_limits<double>::infinity());
    }
    for (Eigen::Index j = 0; j < k; ++j) {
      logs(j, static_cast<Eigen::Index>(left_out)) =
          std::log(valueOf(material, parameters[static_cast<std::size_t>(j)]));
    }
  }
  const double n = static_cast<double>(trials.size());
  const Eigen::VectorXd mean = logs.rowwise().mean();
  return ((logs.colwise() - mean).rowwise().squaredNorm() * ((n - 1.0) / n)).cwiseSqrt();
}

}  // namespace

bool CalibrationOptions::isValid(std::string* error) const {
  using detail::outside;
  const auto fail = [&](const char* field, const std::string& what) {
    return detail::invalidOption(error, field, what);
  };
  for (std::size_t j = 0; j < parameters.size(); ++j) {
    if (std::find(parameters.begin(), parameters.begin() + static_cast<std::ptrdiff_t>(j), parameters[j]) !=
        parameters.begin() + static_cast<std::ptrdiff_t>(j)) {
      return fail("fit", fmt::format("{} is named twice", toString(parameters[j])));
    }
  }
  if (!(huber > 0.0) || !std::isfinite(huber)) return fail("huber", "must be a positive distance in m");
  if (!(noise > 0.0 && noise < 1.0)) {
    return fail("noise", fmt::format("must be a positive number of metres below 1, got {}", noise));
  }
  if (!(identifiable_std > 0.0)) return fail("identifiable_std", "must be positive");
  if (!kMaxIterationsRange.contains(max_iterations))
    return fail("max_iterations", outside(kMaxIterationsRange));
  if (!kFunctionToleranceRange.contains(function_tolerance)) {
    return fail("function_tolerance", outside(kFunctionToleranceRange));
  }
  return true;
}

CalibrationSummary calibrate(const RodMaterial& start, double dt, const std::vector<CalibrationTrial>& trials,
                             const CalibrationOptions& options, const Execution& execution) {
  DLOPLAN_ASSERT(!trials.empty(), "calibration needs at least one trial");
  std::string error;
  DLOPLAN_ASSERT(options.isValid(&error), "invalid calibration options");
  const Stopwatch watch;
  CalibrationSummary summary;
  // Every parameter asked for, judged by the first fit (all free); those the trials do not tell
  // are then held at their start while the others are fitted again.
  for (const RodParameter p : options.parameters) {
    CalibrationSummary::Parameter e;
    e.parameter = p;
    e.start = valueOf(start, p);
    summary.parameters.push_back(e);
  }
  std::vector<RodParameter> free = options.parameters;
  RodMaterial material = start;
  Evaluation last;
  Eigen::VectorXd stds;
  Eigen::MatrixXd correlation;
  const auto entry = [&](RodParameter p) -> CalibrationSummary::Parameter& {
    return *std::find_if(summary.parameters.begin(), summary.parameters.end(),
                         [&](const auto& x) { return x.parameter == p; });
  };
  for (int pass = 0; pass < 2; ++pass) {
    material = start;  // held parameters stay at their start
    summary.costs.clear();
    summary.iterations = 0;
    last = fit(material, dt, trials, free, options, execution, summary);
    uncertainty(last, options.noise, stds, correlation);
    const Eigen::VectorXd jackknife = options.jackknife && summary.complete
                                          ? jackknifeStds(material, dt, trials, free, options, execution)
                                          : Eigen::VectorXd();
    std::vector<RodParameter> told;
    for (std::size_t j = 0; j < free.size(); ++j) {
      const auto jj = static_cast<Eigen::Index>(j);
      CalibrationSummary::Parameter& e = entry(free[j]);
      e.estimate = valueOf(material, free[j]);
      e.relative_std = stds(jj);
      e.reason.clear();
      if (stds(jj) >= options.identifiable_std) {
        e.reason = "the trials cannot tell it";
      } else if (jackknife.size() > 0 && jackknife(jj) >= options.identifiable_std) {
        e.relative_std = jackknife(jj);
        e.reason = "the trials disagree on it";
      } else {
        e.relative_std = std::max(stds(jj), jackknife.size() > 0 ? jackknife(jj) : 0.0);
        told.push_back(free[j]);
      }
      e.identifiable = e.reason.empty();
    }
    if (told.size() == free.size() || pass == 1 || !summary.complete) {
      // A parameter judged untold only now keeps its start too (without a third fit).
      for (const RodParameter p : free) {
        if (!entry(p).identifiable) valueOf(material, p) = valueOf(start, p);
      }
      break;
    }
    free = told;
  }
  for (CalibrationSummary::Parameter& e : summary.parameters) e.value = valueOf(material, e.parameter);
  const auto k = static_cast<Eigen::Index>(options.parameters.size());
  summary.correlation = Eigen::MatrixXd::Identity(k, k);
  for (Eigen::Index a = 0; a < k; ++a) {
    const auto ia = std::find(free.begin(), free.end(), options.parameters[static_cast<std::size_t>(a)]);
    if (ia == free.end()) continue;
    for (Eigen::Index b = 0; b < k; ++b) {
      const auto ib = std::find(free.begin(), free.end(), options.parameters[static_cast<std::size_t>(b)]);
      if (ib != free.end()) summary.correlation(a, b) = correlation(ia - free.begin(), ib - free.begin());
    }
  }
  summary.material = material;
  summary.residual_rms = std::sqrt(last.residuals.squaredNorm() /
                                   std::max(1.0, 0.5 * static_cast<double>(last.residuals.size())));
  for (std::size_t t = 0; t + 1 < last.trial_rows.size(); ++t) {
    const Eigen::Index rows = last.trial_rows[t + 1] - last.trial_rows[t];
    summary.trial_rms.push_back(
        rows == 0 ? 0.0
                  : std::sqrt(last.residuals.segment(last.trial_rows[t], rows).squaredNorm() /
                              (0.5 * static_cast<double>(rows))));
  }
  summary.seconds = watch.seconds();
  return summary;
}

}  // namespace dloplan
