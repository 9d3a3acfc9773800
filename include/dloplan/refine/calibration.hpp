#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dloplan/common/range.hpp"
#include "dloplan/common/termination.hpp"
#include "dloplan/control/schedule.hpp"
#include "dloplan/model/rod.hpp"

namespace dloplan {

// Fitting the rod's material to recorded motions (docs/closed_loop.md, "Calibration"): what the
// robot did (a plan) and what the camera saw (the rope at some times), for one or more trials.

// A material parameter that calibration can fit, by its task field name under "rod".
enum class RodParameter {
  kBendingStiffness,   // α
  kFriction,           // μ
  kStretchStiffness,   // k
  kFrictionSmoothing,  // d
  kMass,               // m
  kBendingDamping,     // β
  kStretchDamping,     // c
};
const char* toString(RodParameter parameter);
std::optional<RodParameter> rodParameterFromString(std::string_view name);
double& valueOf(RodMaterial& material, RodParameter parameter);
double valueOf(const RodMaterial& material, RodParameter parameter);

// One recorded motion of the full model's rope (N masses). The rope rests in `initial` at t = 0.
struct CalibrationTrial {
  Eigen::Matrix2Xd initial;
  ControlSchedule schedule;
  Eigen::VectorXd theta;
  struct Frame {
    int time_step = 0;           // t / Δt
    Eigen::Matrix2Xd positions;  // the camera's, as N masses
  };
  std::vector<Frame> frames;
};

// The residuals of a trial (model minus camera, per frame and mass, x and y: 2N per frame, m)
// and their exact derivatives by the parameters (forward sensitivities through every step).
struct TrialResiduals {
  Eigen::VectorXd residuals;
  Eigen::MatrixXd jacobian;  // rows as `residuals`, one column per parameter
  bool diverged = false;
};
TrialResiduals trialResiduals(const RodMaterial& material, double dt, const CalibrationTrial& trial,
                              const std::vector<RodParameter>& parameters);

struct CalibrationOptions {
  std::vector<RodParameter> parameters = {RodParameter::kBendingStiffness, RodParameter::kFriction};
  double huber = 3e-3;            // m: residuals beyond this count linearly (outliers)
  double noise = 1e-3;            // m: the camera's noise, the least spread assumed when judging the fit
  double identifiable_std = 0.1;  // a parameter is identifiable when its 1σ is below this fraction
  // The 1σ is the larger of the covariance's and the jackknife's over the trials (fits without
  // each trial in turn), which also sees errors the trials do not share (two trials or more).
  bool jackknife = true;
  int max_iterations = 50;
  double function_tolerance = 1e-12;  // stop when the robust cost falls by less than this fraction
  // On how many threads and until when it runs is the caller's Execution, as for Gauss–Newton.

  // The ranges isValid checks; huber and identifiable_std are positive, noise positive and below
  // 1 m.
  static constexpr Range<int> kMaxIterationsRange{0, 100000};
  static constexpr Range<double> kFunctionToleranceRange{0.0, 1.0};

  // Returns false and sets `error` ("field: problem") when an option is out of range or a
  // parameter is named twice.
  bool isValid(std::string* error) const;
};

struct CalibrationSummary {
  RodMaterial material;  // fitted (unidentifiable parameters keep the starting value)
  struct Parameter {
    RodParameter parameter;
    double start = 0.0;
    double value = 0.0;         // in `material`: the fit's when identifiable, else the start
    double estimate = 0.0;      // what the fit found, also for a parameter then held at its start
    double relative_std = 0.0;  // 1σ of log(value): about the relative 1σ; +inf when unbounded
    bool identifiable = false;
    std::string reason;  // why not, when not: "the trials cannot tell it" or "... disagree on it"
  };
  std::vector<Parameter> parameters;
  Eigen::MatrixXd correlation;    // between the parameters' estimates
  double residual_rms = 0.0;      // m, over every frame and mass of every trial
  std::vector<double> trial_rms;  // m, per trial
  std::vector<double> costs;      // robust cost after each iteration (first: at the start)
  int iterations = 0;
  // Why it stopped: kFunctionTolerance, kNoProgress (converged: no step lowers the cost),
  // kMaxIterations, kCompleted (nothing to fit) or the termination condition's stop; and in words.
  Termination termination = Termination::kMaxIterations;
  std::string message;
  bool complete = true;  // false: stopped by the Execution's condition, the fit so far
  double seconds = 0.0;
};

// Gauss–Newton (Levenberg–Marquardt) on the log-parameters with a Huber loss. A parameter the
// trials do not tell (its covariance or jackknife 1σ above `identifiable_std`) is reported as
// such and held at its starting value while the others are fitted again. Trials must not be empty
// and the options valid. When `execution.stop` says stop (a time limit, Ctrl-C), the fit so far
// is returned with `complete` false, its parameters judged by the covariance alone.
CalibrationSummary calibrate(const RodMaterial& start, double dt, const std::vector<CalibrationTrial>& trials,
                             const CalibrationOptions& options, const Execution& execution = {});

}  // namespace dloplan
