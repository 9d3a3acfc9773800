// The limits as terms of the objective: position and rate residuals, their costs and derivatives.
#include "dloplan/problem/limits.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"
#include "problem/limit_geometry.hpp"

namespace dloplan {

using detail::edgeDistance;
using detail::perpendicular;
using detail::polygonExcess;
using detail::sectorShape;
using detail::SectorShape;

LimitTerms::LimitTerms(const RobotLimits& limits, const ControlSchedule& schedule, ArmAssignment assignment)
    : limits_(limits), schedule_(schedule), assignment_(std::move(assignment)), dt_(schedule.dt()) {
  for (std::size_t i = 0; i < limits_.workspace.size(); ++i) {
    Eigen::Vector2d n;
    edgeDistance(limits_.workspace, i, Eigen::Vector2d::Zero(), &n);
    workspace_edges_.emplace_back(n.x(), n.y(), n.dot(limits_.workspace[i]));
  }
  for (int t = 0; t < schedule.stepStart(schedule.numSteps()); ++t) {
    const ControlSchedule::Instant phase = schedule.at(t);
    DLOPLAN_ASSERT(phase.s >= 0.0 && phase.s <= 1.0, "a piece's phase lies in [0, 1]");
    phases_.emplace_back(phase.piece, ControlSchedule::powers(phase.s));
  }
  // A stride that divides every step's length, so that each step's evaluations end with it.
  const int divisor = schedule.commonStepDivisor();
  const int most = std::max(1, static_cast<int>(std::floor(kPositionInterval / dt_ + 1e-9)));
  for (int stride = std::min(most, divisor); stride >= 1; --stride) {
    if (divisor % stride == 0) {
      position_stride_ = stride;
      break;
    }
  }
  DLOPLAN_ASSERT(assignment_.empty() || static_cast<int>(assignment_.arms.size()) == schedule.numSteps(),
                 "an arm assignment per grasp step");
  bool bimanual = false;
  for (int k = 0; k < schedule.numSteps(); ++k) bimanual = bimanual || schedule.numGrippers(k) > 1;
  positions_ = !limits_.workspace.empty() || !assignment_.empty() ||
               (bimanual && (limits_.min_gripper_distance || limits_.max_gripper_distance));
  rates_ = limits_.max_speed || limits_.max_angular_speed || limits_.max_acceleration;
}

namespace {

// Calls visit(r, d0, d1) with ∂r/∂p_g for every active position residual; `dt` is the time
// each evaluation stands for, `edges` the workspace's half-planes.
template <class Visit>
void forEachPosition(const RobotLimits& l, std::span<const Eigen::Vector3d> edges,
                     const ArmAssignment& assignment, double dt, int step,
                     std::span<const Eigen::Vector2d> positions, Visit&& visit) {
  const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
  const double margin = l.distance_margin;
  const auto one = [&](std::size_t g, double r, const Eigen::Vector2d& d) {
    if (g == 0) {
      visit(r, d, zero);
    } else {
      visit(r, zero, d);
    }
  };
  for (std::size_t g = 0; g < positions.size(); ++g) {
    const Eigen::Vector2d& p = positions[g];
    if (!edges.empty()) {
      // max_i n_i·p − c_i: the polygon's excess, as polygonExcess, without a square root.
      double excess = -std::numeric_limits<double>::infinity();
      std::size_t worst = 0;
      for (std::size_t i = 0; i < edges.size(); ++i) {  // without branches: the worst edge varies
        const double d = edges[i].x() * p.x() + edges[i].y() * p.y() - edges[i].z();
        worst = d > excess ? i : worst;
        excess = std::max(excess, d);
      }
      if (const double e = excess + margin; e > 0.0) {
        const double s = std::sqrt(dt * l.weights.workspace);
        one(g, s * e, s * edges[worst].head<2>());
      }
    }
    if (!assignment.empty()) {
      const int a = assignment.arms[static_cast<std::size_t>(step)][g];
      if (a < 0) continue;
      const Arm& arm = l.arms[static_cast<std::size_t>(a)];
      const double s = std::sqrt(dt * l.weights.reach);
      const Eigen::Vector2d r = p - arm.base;
      const double d = r.norm();
      if (!(d > 0.0)) continue;
      const Eigen::Vector2d u = r / d;
      if (const double e = d - arm.max_reach + margin; e > 0.0) one(g, s * e, s * u);
      if (const double e = arm.min_reach - d + margin; e > 0.0) one(g, s * e, -s * u);
      if (arm.sector) {
        const SectorShape shape = sectorShape(*arm.sector);
        const double off = std::remainder(std::atan2(r.y(), r.x()) - shape.middle, 2.0 * M_PI);
        const double e = arm.max_reach * (std::abs(off) - shape.half) + margin;
        // ∂φ/∂p = perp(r)/|r|².
        if (e > 0.0)
          one(g, s * e, (s * arm.max_reach * (off < 0.0 ? -1.0 : 1.0) / (d * d)) * perpendicular(r));
      }
    }
  }
  if (positions.size() == 2 && (l.min_gripper_distance || l.max_gripper_distance)) {
    const Eigen::Vector2d r = positions[0] - positions[1];
    const double d = r.norm();
    if (d > 0.0) {
      const Eigen::Vector2d u = r / d;
      const double s = std::sqrt(dt * l.weights.gripper_distance);
      if (l.min_gripper_distance) {
        if (const double e = *l.min_gripper_distance - d + margin; e > 0.0) visit(s * e, -s * u, s * u);
      }
      if (l.max_gripper_distance) {
        if (const double e = d - *l.max_gripper_distance + margin; e > 0.0) visit(s * e, s * u, -s * u);
      }
    }
  }
}

}  // namespace

void LimitTerms::positionResiduals(int step, std::span<const Eigen::Vector2d> positions,
                                   std::vector<PositionResidual>& out) const {
  out.clear();
  if (!positions_) return;
  forEachPosition(limits_, workspace_edges_, assignment_, dt_ * position_stride_, step, positions,
                  [&](double r, const Eigen::Vector2d& d0, const Eigen::Vector2d& d1) {
                    out.push_back(PositionResidual{r, {d0, d1}});
                  });
}

double LimitTerms::positionCost(int step, std::span<const Eigen::Vector2d> positions) const {
  double sum = 0.0;
  if (!positions_) return sum;
  forEachPosition(limits_, workspace_edges_, assignment_, dt_ * position_stride_, step, positions,
                  [&](double r, const Eigen::Vector2d&, const Eigen::Vector2d&) { sum += r * r; });
  return sum;
}

bool LimitTerms::pairTermsAt(int step) const {
  return schedule_ && schedule_->numGrippers(step) > 1 &&
         (limits_.min_gripper_distance || limits_.max_gripper_distance);
}

bool LimitTerms::clearThroughout(int step, int gripper, const Eigen::AlignedBox2d& box) const {
  if (!positions_) return true;
  if (box.isEmpty()) return false;
  // Each residual is clear at a point when its excess + margin is <= 0. A box clears it with
  // room far above the residuals' rounding and far below any margin.
  const double inside = limits_.distance_margin + 1e-9;
  const std::array<Eigen::Vector2d, 4> corners{
      box.corner(Eigen::AlignedBox2d::BottomLeft), box.corner(Eigen::AlignedBox2d::BottomRight),
      box.corner(Eigen::AlignedBox2d::TopLeft), box.corner(Eigen::AlignedBox2d::TopRight)};
  // A half-plane's excess is linear: its largest over the box is at a corner.
  for (const Eigen::Vector3d& e : workspace_edges_) {
    for (const Eigen::Vector2d& c : corners) {
      if (e.x() * c.x() + e.y() * c.y() - e.z() + inside > 0.0) return false;
    }
  }
  if (assignment_.empty()) return true;
  const int a = assignment_.arms[static_cast<std::size_t>(step)][static_cast<std::size_t>(gripper)];
  if (a < 0) return true;
  const Arm& arm = limits_.arms[static_cast<std::size_t>(a)];
  // The box's farthest point from the base is a corner; its nearest is the base clamped to it.
  double farthest = 0.0;
  for (const Eigen::Vector2d& c : corners) farthest = std::max(farthest, (c - arm.base).norm());
  const double nearest = std::sqrt(box.squaredExteriorDistance(arm.base));
  if (farthest + inside > arm.max_reach || nearest < arm.min_reach + inside) return false;
  if (!arm.sector) return true;
  // Seen from a base outside it (nearest > 0), the box spans less than half a turn of
  // directions, from one corner's to another's: when the corners' offsets from the sector's
  // middle spread less than π, every point's offset lies between theirs.
  const SectorShape shape = sectorShape(*arm.sector);
  double low = std::numeric_limits<double>::infinity();
  double high = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& c : corners) {
    const Eigen::Vector2d r = c - arm.base;
    const double off = std::remainder(std::atan2(r.y(), r.x()) - shape.middle, 2.0 * M_PI);
    low = std::min(low, off);
    high = std::max(high, off);
  }
  return high - low < M_PI && arm.max_reach * (std::max(-low, high) - shape.half) + inside <= 0.0;
}

template <class Theta>
Eigen::Vector3d LimitTerms::twistAt(int k, int g, int piece, const std::array<double, 4>& powers,
                                    const Theta& theta) const {
  Eigen::Vector3d u;
  for (int c = 0; c < ControlSchedule::kChannels; ++c) {
    const int a0 = schedule_->offset(k, g, c, piece);
    double value = 0.0;
    for (int j = ControlSchedule::kCoefficients; j-- > 0;)
      value += powers[static_cast<std::size_t>(j)] * static_cast<double>(theta[a0 + j]);
    u(c) = value;
  }
  return u;
}

template <class Visit>
void LimitTerms::visitRates(int g, const Eigen::Vector3d& u, const Eigen::Vector3d* previous, bool last,
                            Visit&& visit) const {
  const double keep = 1.0 - limits_.rate_margin;
  RateResidual res;
  res.gripper = g;
  // The speed's square root only where a term is active: most time steps are inside the limit.
  const double speed2 = u.x() * u.x() + u.y() * u.y();
  if (limits_.max_speed) {
    const double bound = keep * *limits_.max_speed;
    if (speed2 > bound * bound) {
      const double speed = std::sqrt(speed2);
      const double s = std::sqrt(dt_ * limits_.weights.speed);
      res.r = s * (speed - bound);
      res.d_now << s * u.head<2>() / speed, 0.0;
      res.d_previous.setZero();
      res.uses_previous = false;
      visit(res);
    }
  }
  if (limits_.max_angular_speed) {
    const double e = std::abs(u.z()) - keep * *limits_.max_angular_speed;
    if (e > 0.0) {
      const double s = std::sqrt(dt_ * limits_.weights.angular_speed);
      res.r = s * e;
      res.d_now << 0.0, 0.0, u.z() < 0.0 ? -s : s;
      res.d_previous.setZero();
      res.uses_previous = false;
      visit(res);
    }
  }
  if (limits_.max_acceleration) {
    const double s = std::sqrt(dt_ * limits_.weights.acceleration);
    const double bound = keep * *limits_.max_acceleration;
    // From the previous time step's twist (rest at the grasp) to this one's.
    Eigen::Vector2d change(u.x(), u.y());
    if (previous != nullptr) change -= previous->head<2>();
    const double a = change.norm() / dt_;
    if (const double e = a - bound; e > 0.0) {
      const Eigen::Vector2d d = (s / (dt_ * change.norm())) * change;
      res.r = s * e;
      res.d_now << d, 0.0;
      res.d_previous << -d, 0.0;
      res.uses_previous = previous != nullptr;
      visit(res);
    }
    // The release: from this twist to rest.
    const double speed = last ? std::sqrt(speed2) : 0.0;  // only the release needs it
    if (last && speed > 0.0) {
      if (const double e = speed / dt_ - bound; e > 0.0) {
        res.r = s * e;
        res.d_now << (s / (dt_ * speed)) * u.head<2>(), 0.0;
        res.d_previous.setZero();
        res.uses_previous = false;
        visit(res);
      }
    }
  }
}

template <class Theta, class Visit>
void LimitTerms::forEachRate(int t, const Theta& theta, Visit&& visit) const {
  const ControlSchedule& schedule = *schedule_;
  const ControlSchedule::Instant now = schedule.at(t);
  if (now.step < 0) return;
  const bool first = now.local == 0;
  const bool last = now.local + 1 == schedule.stepLength(now.step);
  for (int g = 0; g < schedule.numGrippers(now.step); ++g) {
    const auto& [piece, powers] = phases_[static_cast<std::size_t>(t)];
    const Eigen::Vector3d u = twistAt(now.step, g, piece, powers, theta);
    Eigen::Vector3d previous = Eigen::Vector3d::Zero();
    if (!first && limits_.max_acceleration) {
      const auto& [piece_before, powers_before] = phases_[static_cast<std::size_t>(t - 1)];
      previous = twistAt(now.step, g, piece_before, powers_before, theta);
    }
    visitRates(g, u, first ? nullptr : &previous, last, visit);
  }
}

void LimitTerms::rateResiduals(int t, const Eigen::VectorXd& theta, std::vector<RateResidual>& out) const {
  out.clear();
  if (!rates_) return;
  forEachRate(t, theta, [&](const RateResidual& r) { out.push_back(r); });
}

template <class Theta>
bool LimitTerms::pieceIsClear(int k, int g, int piece, const Theta& theta) const {
  // On a piece (s in [0, 1]) each channel's cubic is at most the sum of its coefficients' sizes,
  // and its derivative at most |a1| + 2|a2| + 3|a3|.
  const auto coefficient = [&](int c, int j, int power) {
    return static_cast<double>(theta[schedule_->offset(k, g, c, j) + power]);
  };
  std::array<double, ControlSchedule::kChannels> bound{};
  for (int c = 0; c < ControlSchedule::kChannels; ++c) {
    for (int j = 0; j < ControlSchedule::kCoefficients; ++j)
      bound[static_cast<std::size_t>(c)] += std::abs(coefficient(c, piece, j));
  }
  // Room far above the rounding of the twist's evaluation.
  constexpr double kRoom = 1.0 - 1e-9;
  const double keep = kRoom * (1.0 - limits_.rate_margin);
  if (limits_.max_speed && bound[0] * bound[0] + bound[1] * bound[1] > std::pow(keep * *limits_.max_speed, 2))
    return false;
  if (limits_.max_angular_speed && bound[2] > keep * *limits_.max_angular_speed) return false;
  if (!limits_.max_acceleration) return true;
  // The acceleration between two time steps of the piece is at most the largest |du/ds| times
  // H / T_k; its first time step also compares with the previous piece's last (or with rest
  // at the grasp: the jump between them, 0 from rest), its last, for the release, with rest.
  const int pieces = schedule_->pieces();
  const double per_s = pieces / schedule_->duration(k);
  const auto slope = [&](int c, int j) {
    return std::abs(coefficient(c, j, 1)) + 2.0 * std::abs(coefficient(c, j, 2)) +
           3.0 * std::abs(coefficient(c, j, 3));
  };
  const auto end = [&](int c, int j) {
    double sum = 0.0;
    for (int p = 0; p < ControlSchedule::kCoefficients; ++p) sum += coefficient(c, j, p);
    return sum;
  };
  double acceleration2 = 0.0;
  for (int c = 0; c < 2; ++c) {
    double steepest = slope(c, piece);
    double jumps =
        piece == 0 ? std::abs(coefficient(c, 0, 0)) : std::abs(coefficient(c, piece, 0) - end(c, piece - 1));
    if (piece > 0) steepest = std::max(steepest, slope(c, piece - 1));
    if (piece + 1 == pieces) jumps += std::abs(end(c, piece));
    const double a = steepest * per_s + jumps / dt_;
    acceleration2 += a * a;
  }
  return acceleration2 <= std::pow(keep * *limits_.max_acceleration, 2);
}

template <class Theta>
double LimitTerms::rateCostOf(const Theta& theta) const {
  double sum = 0.0;
  if (!rates_) return sum;
  // forEachRate over every time step, each twist evaluated once (MPPI calls this per sample).
  const auto add = [&](const RateResidual& r) {
    sum += r.r * r.r;
  };
  std::array<Eigen::Vector3d, kMaxGrippers> previous;
  for (int k = 0; k < schedule_->numSteps(); ++k) {
    const int grippers = schedule_->numGrippers(k);
    const int per_step = schedule_->stepLength(k);
    const auto* phases = phases_.data() + schedule_->stepStart(k);  // this step's
    for (int i = 0; i < per_step; ++i) {
      const auto& [piece, powers] = phases[i];
      if (i == 0 || piece != phases[i - 1].first) {
        bool clear = true;
        for (int g = 0; g < grippers && clear; ++g) clear = pieceIsClear(k, g, piece, theta);
        if (clear) {  // no time step of this piece adds anything: on to the next piece
          while (i + 1 < per_step && phases[i + 1].first == piece) ++i;
          if (limits_.max_acceleration) {  // the next piece's first acceleration starts here
            for (int g = 0; g < grippers; ++g)
              previous[static_cast<std::size_t>(g)] = twistAt(k, g, piece, phases[i].second, theta);
          }
          continue;
        }
      }
      for (int g = 0; g < grippers; ++g) {
        const Eigen::Vector3d u = twistAt(k, g, piece, powers, theta);
        visitRates(g, u, i == 0 ? nullptr : &previous[static_cast<std::size_t>(g)], i + 1 == per_step, add);
        previous[static_cast<std::size_t>(g)] = u;
      }
    }
  }
  return sum;
}

double LimitTerms::rateCost(const Eigen::VectorXd& theta) const {
  return rateCostOf(theta);
}
double LimitTerms::rateCost(const float* theta) const {
  return rateCostOf(theta);
}

double LimitTerms::addRateDerivatives(const Eigen::VectorXd& theta, Eigen::VectorXd& gradient,
                                      Eigen::MatrixXd& hessian_lower) const {
  double sum = 0.0;
  if (!rates_) return sum;
  const ControlSchedule& schedule = *schedule_;
  // ∂r/∂θ of one residual: at most 2 instants × 3 channels × 4 coefficients, merged by index.
  std::vector<std::pair<int, double>> row;
  for (int t = 0; t < schedule.numTimeSteps(); ++t) {
    forEachRate(t, theta, [&](const RateResidual& res) {
      row.clear();
      const auto add = [&](const ControlSchedule::Instant& at, const Eigen::Vector3d& d) {
        const auto powers = ControlSchedule::powers(at.s);
        for (int c = 0; c < ControlSchedule::kChannels; ++c) {
          if (d(c) == 0.0) continue;
          const int a0 = schedule.offset(at.step, res.gripper, c, at.piece);
          for (int k = 0; k < ControlSchedule::kCoefficients; ++k)
            row.emplace_back(a0 + k, d(c) * powers[static_cast<std::size_t>(k)]);
        }
      };
      add(schedule.at(t), res.d_now);
      if (res.uses_previous) add(schedule.at(t - 1), res.d_previous);
      std::sort(row.begin(), row.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      std::size_t unique = 0;
      for (std::size_t i = 0; i < row.size(); ++i) {
        if (unique > 0 && row[unique - 1].first == row[i].first) {
          row[unique - 1].second += row[i].second;
        } else {
          row[unique++] = row[i];
        }
      }
      row.resize(unique);
      sum += res.r * res.r;
      for (std::size_t i = 0; i < row.size(); ++i) {
        gradient(row[i].first) += 2.0 * res.r * row[i].second;
        for (std::size_t j = 0; j <= i; ++j)
          hessian_lower(row[i].first, row[j].first) += 2.0 * row[i].second * row[j].second;
      }
    });
  }
  return sum;
}

}  // namespace dloplan
