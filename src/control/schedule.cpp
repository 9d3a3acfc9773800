#include "dloplan/control/schedule.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "dloplan/common/error.hpp"

namespace dloplan {

bool isWholeTimeSteps(double seconds, double dt) {
  const double steps = seconds / dt;
  const double rounded = std::round(steps);
  return std::isfinite(steps) && std::abs(steps - rounded) <= 1e-6 * std::max(1.0, rounded);
}

int wholeTimeSteps(double seconds, double dt, const char* field) {
  const double rounded = std::round(seconds / dt);
  if (!isWholeTimeSteps(seconds, dt)) {
    throw InputError(field, fmt::format("{} s is not a whole number of time steps of {} s", seconds, dt));
  }
  if (rounded > kMaxTimeSteps) {
    throw InputError(field, fmt::format("{} s is {:g} time steps of {} s, more than the {:g} allowed",
                                        seconds, rounded, dt, static_cast<double>(kMaxTimeSteps)));
  }
  return static_cast<int>(rounded);
}

ControlSchedule::ControlSchedule(GraspSequence sequence, double duration, const ScheduleSettings& settings)
    : ControlSchedule(std::move(sequence), std::vector<double>(), settings) {
  // Delegated with no durations: each step gets this one, checked below as every other is.
  if (!(duration > 0.0)) throw InputError("duration", "must be positive");
  durations_.assign(sequence_.size(), duration);
  setTiming();
}

ControlSchedule::ControlSchedule(GraspSequence sequence, std::vector<double> durations,
                                 const ScheduleSettings& settings)
    : sequence_(std::move(sequence)), settings_(settings), durations_(std::move(durations)) {
  const double dt = settings_.dt;
  if (!(dt > 0.0) || !std::isfinite(dt)) throw InputError("dt", "must be a positive number");
  if (settings_.pieces < 1) throw InputError("pieces", "must be at least 1");
  if (settings_.settle < 0.0) throw InputError("settle", "must be zero or positive");
  settle_steps_ = wholeTimeSteps(settings_.settle, dt, "settle");
  if (!durations_.empty()) {
    if (durations_.size() != sequence_.size())
      throw InputError("durations",
                       fmt::format("has {} entries for {} grasp steps", durations_.size(), sequence_.size()));
    setTiming();
  }
  const int per_gripper = kChannels * settings_.pieces * kCoefficients;
  for (const GraspStep& step : sequence_) {
    DLOPLAN_ASSERT(!step.points.empty() && step.points.size() <= kMaxGrippers,
                   "a grasp step has one or two grippers");
    step_offsets_.push_back(parameter_count_);
    parameter_count_ += per_gripper * static_cast<int>(step.points.size());
  }
  // One cubic block per (step, gripper, channel), [piece][a0..a3], one after another.
  parametrization_ = settings_.from_rest
                         ? ControlParametrization::fromRest(
                               parameter_count_ / (kCoefficients * settings_.pieces), settings_.pieces)
                         : ControlParametrization::free(parameter_count_);
}

void ControlSchedule::setTiming() {
  step_starts_.assign(1, 0);
  common_divisor_ = 0;
  double total = static_cast<double>(settle_steps_);
  for (const double duration : durations_) {
    if (!(duration > 0.0)) throw InputError("duration", "must be positive");
    const int steps = wholeTimeSteps(duration, settings_.dt, "duration");
    total += steps;
    if (total > kMaxTimeSteps) {
      throw InputError("duration",
                       fmt::format("{} steps and {} s settling are more than {:g} time steps",
                                   sequence_.size(), settings_.settle, static_cast<double>(kMaxTimeSteps)));
    }
    if (steps < settings_.pieces) {
      throw InputError("pieces", fmt::format("{} pieces need at least as many time steps per grasp "
                                             "({} here)",
                                             settings_.pieces, steps));
    }
    step_starts_.push_back(step_starts_.back() + steps);
    common_divisor_ = std::gcd(common_divisor_, steps);
  }
  common_divisor_ = std::max(common_divisor_, 1);
}

bool ControlSchedule::uniformDurations() const {
  for (const double d : durations_) {
    if (d != durations_.front()) return false;
  }
  return true;
}

int ControlSchedule::offset(int step, int gripper, int channel, int piece) const {
  return step_offsets_[static_cast<std::size_t>(step)] +
         ((gripper * kChannels + channel) * settings_.pieces + piece) * kCoefficients;
}

ControlSchedule::Instant ControlSchedule::at(int t) const {
  DLOPLAN_ASSERT(t >= 0 && t < numTimeSteps(), "time step outside the schedule");
  Instant instant;
  if (t >= step_starts_.back()) return instant;
  const auto step =
      static_cast<int>(std::upper_bound(step_starts_.begin(), step_starts_.end(), t) - step_starts_.begin()) -
      1;
  const int length = stepLength(step);
  instant.step = step;
  instant.local = t - stepStart(step);
  // Integer arithmetic keeps piece boundaries exact: τH/T_k = i H / S_k.
  const long scaled = static_cast<long>(instant.local) * settings_.pieces;
  instant.piece = static_cast<int>(scaled / length);
  instant.s = static_cast<double>(scaled - static_cast<long>(instant.piece) * length) / length;
  return instant;
}

int ControlSchedule::commands(int t, const Eigen::VectorXd& theta,
                              std::array<GripperCommand, kMaxGrippers>& out) const {
  const Instant instant = at(t);
  if (instant.step < 0) return 0;
  const auto p = powers(instant.s);
  const GraspStep& step = sequence_[static_cast<std::size_t>(instant.step)];
  const int count = static_cast<int>(step.points.size());
  for (int g = 0; g < count; ++g) {
    out[static_cast<std::size_t>(g)].point = step.points[static_cast<std::size_t>(g)];
    for (int c = 0; c < kChannels; ++c) {
      const double* a = theta.data() + offset(instant.step, g, c, instant.piece);
      out[static_cast<std::size_t>(g)].twist(c) = a[0] * p[0] + a[1] * p[1] + a[2] * p[2] + a[3] * p[3];
    }
  }
  return count;
}

Eigen::MatrixXd ControlSchedule::twistJacobian(int t) const {
  const Instant instant = at(t);
  const int grippers = instant.step < 0 ? 0 : numGrippers(instant.step);
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(kChannels * grippers, parameter_count_);
  if (instant.step < 0) return jacobian;
  const auto p = powers(instant.s);
  for (int g = 0; g < grippers; ++g) {
    for (int c = 0; c < kChannels; ++c) {
      const int a0 = offset(instant.step, g, c, instant.piece);
      for (int k = 0; k < kCoefficients; ++k)
        jacobian(kChannels * g + c, a0 + k) = p[static_cast<std::size_t>(k)];
    }
  }
  return jacobian;
}

}  // namespace dloplan
