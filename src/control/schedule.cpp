#include "dloplan/control/schedule.hpp"

#include <fmt/format.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "dloplan/common/error.hpp"

namespace dloplan {

int wholeTimeSteps(double seconds, double dt, const char* field) {
  const double steps = seconds / dt;
  const double rounded = std::round(steps);
  if (!std::isfinite(steps) || std::abs(steps - rounded) > 1e-6 * std::max(1.0, rounded)) {
    throw InputError(field, fmt::format("{} s is not a whole number of time steps of {} s", seconds, dt));
  }
  if (rounded > kMaxTimeSteps) {
    throw InputError(field, fmt::format("{} s is {:g} time steps of {} s, more than the {:g} allowed",
                                        seconds, rounded, dt, static_cast<double>(kMaxTimeSteps)));
  }
  return static_cast<int>(rounded);
}

ControlSchedule::ControlSchedule(GraspSequence sequence, double duration, int pieces, double dt,
                                 double settle, bool from_rest)
    : ControlSchedule(std::move(sequence), std::vector<double>(), pieces, dt, settle, from_rest) {
  // Delegated with no durations: each step gets this one, checked below as every other is.
  if (!(duration > 0.0)) throw InputError("duration", "must be positive");
  durations_.assign(sequence_.size(), duration);
  setTiming();
}

ControlSchedule::ControlSchedule(GraspSequence sequence, std::vector<double> durations, int pieces, double dt,
                                 double settle, bool from_rest)
    : sequence_(std::move(sequence)),
      durations_(std::move(durations)),
      pieces_(pieces),
      dt_(dt),
      settle_(settle),
      from_rest_(from_rest) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw InputError("dt", "must be a positive number");
  if (pieces < 1) throw InputError("pieces", "must be at least 1");
  if (settle < 0.0) throw InputError("settle", "must be zero or positive");
  settle_steps_ = wholeTimeSteps(settle, dt, "settle");
  if (!durations_.empty()) {
    if (durations_.size() != sequence_.size())
      throw InputError("durations",
                       fmt::format("has {} entries for {} grasp steps", durations_.size(), sequence_.size()));
    setTiming();
  }
  const int per_gripper = kChannels * pieces_ * kCoefficients;
  for (const GraspStep& step : sequence_) {
    DLOPLAN_ASSERT(!step.points.empty() && step.points.size() <= kMaxGrippers,
                   "a grasp step has one or two grippers");
    step_offsets_.push_back(parameter_count_);
    parameter_count_ += per_gripper * static_cast<int>(step.points.size());
  }
  if (from_rest_) buildBasis();
}

void ControlSchedule::setTiming() {
  step_starts_.assign(1, 0);
  common_divisor_ = 0;
  double total = static_cast<double>(settle_steps_);
  for (const double duration : durations_) {
    if (!(duration > 0.0)) throw InputError("duration", "must be positive");
    const int steps = wholeTimeSteps(duration, dt_, "duration");
    total += steps;
    if (total > kMaxTimeSteps) {
      throw InputError("duration",
                       fmt::format("{} steps and {} s settling are more than {:g} time steps",
                                   sequence_.size(), settle_, static_cast<double>(kMaxTimeSteps)));
    }
    if (steps < pieces_) {
      throw InputError("pieces", fmt::format("{} pieces need at least as many time steps per grasp "
                                             "({} here)",
                                             pieces_, steps));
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

void ControlSchedule::buildBasis() {
  // One cubic after another per (step, gripper, channel), [piece][a0..a3]: each free
  // coefficient counts once where it is, once in the a0 of every later piece (the twist at a
  // piece's end is the sum of its coefficients), and −1 in the last piece's a3 (the step's end
  // is the sum of all free coefficients of the block, and must be 0).
  const int blocks = parameter_count_ / (kCoefficients * pieces_);
  std::vector<Eigen::Triplet<double>> entries;
  for (int b = 0; b < blocks; ++b) {
    const int base = b * kCoefficients * pieces_;
    const int last_a3 = base + kCoefficients * (pieces_ - 1) + 3;
    for (int j = 0; j < pieces_; ++j) {
      for (int k = 1; k < kCoefficients; ++k) {
        const int index = base + kCoefficients * j + k;
        if (index == last_a3) continue;
        const int column = static_cast<int>(free_index_.size());
        free_index_.push_back(index);
        entries.emplace_back(index, column, 1.0);
        for (int later = j + 1; later < pieces_; ++later)
          entries.emplace_back(base + kCoefficients * later, column, 1.0);
        entries.emplace_back(last_a3, column, -1.0);
      }
    }
  }
  basis_.resize(parameter_count_, freeParameterCount());
  basis_.setFromTriplets(entries.begin(), entries.end());
}

Eigen::VectorXd ControlSchedule::freeParameters(const Eigen::VectorXd& theta) const {
  DLOPLAN_ASSERT(theta.size() == parameter_count_, "θ does not fit the schedule");
  if (!from_rest_) return theta;
  Eigen::VectorXd phi(freeParameterCount());
  for (Eigen::Index i = 0; i < phi.size(); ++i) phi(i) = theta(free_index_[static_cast<std::size_t>(i)]);
  return phi;
}

Eigen::VectorXd ControlSchedule::fromRestPart(const Eigen::VectorXd& theta) const {
  if (!from_rest_) return theta;
  // In the subspace to float precision (MPPI's best sample): its free coefficients define it.
  Eigen::VectorXd kept = basis_ * freeParameters(theta);
  if ((kept - theta).norm() <= 1e-6 * theta.norm()) return kept;
  // Otherwise (a warm start with jumps) the twist nearest in L2 over every piece, so that a
  // motion is not lost with its a0: φ = (Bᵀ G B)⁻¹ Bᵀ G θ, G the Gram matrix of 1, s, s², s³
  // on [0, 1], one block per piece.
  std::vector<Eigen::Triplet<double>> gram;
  gram.reserve(static_cast<std::size_t>(parameter_count_) * kCoefficients);
  for (int piece = 0; piece < parameter_count_ / kCoefficients; ++piece) {
    for (int i = 0; i < kCoefficients; ++i) {
      for (int j = 0; j < kCoefficients; ++j)
        gram.emplace_back(piece * kCoefficients + i, piece * kCoefficients + j, 1.0 / (i + j + 1));
    }
  }
  Eigen::SparseMatrix<double> g(parameter_count_, parameter_count_);
  g.setFromTriplets(gram.begin(), gram.end());
  const Eigen::SparseMatrix<double> normal = basis_.transpose() * g * basis_;
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal);
  DLOPLAN_ASSERT(solver.info() == Eigen::Success, "the subspace's normal equations are singular");
  const Eigen::VectorXd rhs = basis_.transpose() * (g * theta);
  return basis_ * solver.solve(rhs);
}

int ControlSchedule::offset(int step, int gripper, int channel, int piece) const {
  return step_offsets_[static_cast<std::size_t>(step)] +
         ((gripper * kChannels + channel) * pieces_ + piece) * kCoefficients;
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
  const long scaled = static_cast<long>(instant.local) * pieces_;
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
