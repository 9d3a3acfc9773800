#pragma once

// The robot's kinematic limits as terms of the objective (docs/limits.md): what the robot can
// execute (RobotLimits, immutable), which arm executes each grasp step (ArmAssignment), the
// penalty terms of one grasp sequence (LimitTerms) and the check of a rollout against the
// limits themselves (checkLimits).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/rod.hpp"

namespace dloplan {

// One arm of the robot: its grasp frames reach the annulus min_reach <= |p − base| <= max_reach
// and, with a sector, only the directions from `sector[0]` counter-clockwise to `sector[1]`
// (rad, from +x; the sector is less than a full turn).
struct Arm {
  std::string name;
  Eigen::Vector2d base = Eigen::Vector2d::Zero();
  double min_reach = 0.0;
  double max_reach = 0.0;
  std::optional<std::array<double, 2>> sector;
};

// Weights of the penalty terms, per kind; each term is weight · Σ_t Δt · max(0, excess)².
// The units are those of the excess: m for the workspace, reach and gripper distances, m/s,
// rad/s and m/s² for the rates.
struct LimitWeights {
  double workspace = 1e6;
  double reach = 1e6;
  double speed = 1e4;
  double angular_speed = 1e2;
  double acceleration = 1.0;
  double gripper_distance = 1e6;
};

// The kinds of limit, in the order the summaries list them.
enum class LimitKind {
  kWorkspace,
  kReach,
  kSpeed,
  kAngularSpeed,
  kAcceleration,
  kMinGripperDistance,
  kMaxGripperDistance,
  kCrossing,
};
inline constexpr int kLimitKinds = 8;
// "workspace", "reach", "speed", ... and the task field that sets each ("limits.max_speed").
const char* limitKindName(LimitKind kind);
const char* limitKindField(LimitKind kind);

// What the robot that runs the plan can execute (the task's "limits"). Everything is optional;
// an absent limit is not a term and is not checked.
struct RobotLimits {
  // Where the grasp frames may go: a convex polygon, counter-clockwise; empty: anywhere.
  std::vector<Eigen::Vector2d> workspace;
  bool workspace_is_box = false;               // given as [[xmin, ymin], [xmax, ymax]]
  std::optional<double> max_speed;             // m/s, of a grasp frame's origin
  std::optional<double> max_angular_speed;     // rad/s, of a grasp frame
  std::optional<double> max_acceleration;      // m/s², of a grasp frame's origin
  std::optional<double> min_gripper_distance;  // m, between the two grippers of a bimanual step
  std::optional<double> max_gripper_distance;  // m, the same
  std::vector<Arm> arms;                       // empty: any gripper reaches anywhere
  LimitWeights weights;
  // The terms start before the limit, so that the optimum they leave is inside it: the rates
  // at (1 − rate_margin) × the limit, the geometric limits `distance_margin` (m) inside.
  double rate_margin = 0.05;
  double distance_margin = 0.005;

  [[nodiscard]] bool any() const {
    return !workspace.empty() || max_speed || max_angular_speed || max_acceleration || min_gripper_distance ||
           max_gripper_distance || !arms.empty();
  }
};

// The box [min, max] as a counter-clockwise polygon.
inline std::vector<Eigen::Vector2d> boxPolygon(const Eigen::Vector2d& min, const Eigen::Vector2d& max) {
  return {min, {max.x(), min.y()}, max, {min.x(), max.y()}};
}

// How far `p` lies outside the convex polygon (counter-clockwise), Euclidean; 0 inside.
double distanceOutside(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p);
// The arm's excess at p: how far outside its annulus or sector, in m (the sector's excess is
// the angle outside it times max_reach); <= 0 when p is within reach (then minus the margin).
double reachExcess(const Arm& arm, const Eigen::Vector2d& p);

// Which arm runs each gripper of each grasp step (-1: no arms). Chosen before the search from
// where the grasp points lie on the initial rope (docs/limits.md).
struct ArmAssignment {
  std::vector<std::array<int, kMaxGrippers>> arms;  // [step][gripper]
  [[nodiscard]] bool empty() const { return arms.empty(); }
};

// The assignment of `sequence` on the rope lying at `x` (N points): for a single grasp the arm
// whose reach holds the grasp point deepest, for a bimanual step the two different arms
// whose segments from base to grasp point do not cross, the pair with the larger least depth.
// Without arms, an empty assignment. When some step has no arm that reaches its point(s),
// nullopt and `why` says which ("step 2: grasp point 19 at (0.81, 0.12) m is out of every
// arm's reach").
std::optional<ArmAssignment> assignArms(const RobotLimits& limits, const GraspSequence& sequence,
                                        const Eigen::Matrix2Xd& x, std::string* why = nullptr);

// Per gripper: workspace and three of the arm's (outer, inner, sector); per pair: two distances.
inline constexpr int kMaxPositionResiduals = kMaxGrippers * 4 + 2;
// The longest time between two evaluations of the position terms (s). A grasp frame at
// 0.4 m/s moves 2 mm in it, less than the default distance margin of 5 mm, so a plan that
// keeps the margin at the evaluated instants meets the limit between them (docs/limits.md).
inline constexpr double kPositionInterval = 0.005;

// The penalty terms of one grasp sequence under RobotLimits and an arm assignment: a sum of
// squared residuals r per time step, exact in θ and in the rod's positions (docs/limits.md).
// Immutable and cheap to copy. Residuals of the grasp frames' positions after each time step
// (workspace, reach, gripper distances) depend on the rollout; those of their rates (speed,
// angular speed, acceleration) on θ alone.
class LimitTerms {
 public:
  LimitTerms() = default;  // no limits: no terms
  LimitTerms(const RobotLimits& limits, const ControlSchedule& schedule, ArmAssignment assignment);

  [[nodiscard]] bool empty() const { return !positions_ && !rates_; }
  [[nodiscard]] bool hasPositionTerms() const { return positions_; }
  [[nodiscard]] bool hasRateTerms() const { return rates_; }
  [[nodiscard]] const ArmAssignment& assignment() const { return assignment_; }
  // The position terms are evaluated after every positionStride()-th time step (at most
  // kPositionInterval apart, a divisor of a grasp step's time steps), each weighted by the
  // time between evaluations. Every stage evaluates them at the same instants.
  [[nodiscard]] int positionStride() const { return position_stride_; }
  // Whether the position terms are evaluated after time step t.
  [[nodiscard]] bool positionsAt(int t) const { return positions_ && (t + 1) % position_stride_ == 0; }

  // A residual of the grasp frames' positions: r and ∂r/∂(position of gripper 0, 1). At most
  // kMaxPositionResiduals per time step.
  struct PositionResidual {
    double r = 0.0;
    std::array<Eigen::Vector2d, kMaxGrippers> d{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  };
  // The nonzero position residuals of grasp step `step` with its grippers at `positions`.
  // Appends to `out` (cleared first).
  void positionResiduals(int step, std::span<const Eigen::Vector2d> positions,
                         std::vector<PositionResidual>& out) const;
  // Σ r² of the same, without derivatives.
  [[nodiscard]] double positionCost(int step, std::span<const Eigen::Vector2d> positions) const;
  // Whether gripper `gripper` of grasp step `step` has no residual of its own (workspace,
  // its arm's reach) anywhere in `box`. Conservative: false when in doubt, so that a caller
  // may skip evaluating positions inside a clear box. The gripper distances are not its own
  // (pairTermsAt).
  [[nodiscard]] bool clearThroughout(int step, int gripper, const Eigen::AlignedBox2d& box) const;
  // Whether step `step` has gripper-distance terms (two grippers and a distance limit).
  [[nodiscard]] bool pairTermsAt(int step) const;

  // A residual of one gripper's rates at time step t: r and ∂r/∂u_t, ∂r/∂u_{t−1} (the twists
  // (vx, vy, ω) of that gripper; u_{t−1} is the previous time step's inside the same grasp
  // step, zero at the grasp: its derivative is then unused).
  struct RateResidual {
    double r = 0.0;
    int gripper = 0;
    Eigen::Vector3d d_now = Eigen::Vector3d::Zero();
    Eigen::Vector3d d_previous = Eigen::Vector3d::Zero();
    bool uses_previous = false;
  };
  // The nonzero rate residuals at time step t under θ (the release's deceleration to rest is
  // part of the step's last time step). Appends to `out` (cleared first).
  void rateResiduals(int t, const Eigen::VectorXd& theta, std::vector<RateResidual>& out) const;
  // Σ_t Σ r² of the rates over the whole schedule, without derivatives.
  [[nodiscard]] double rateCost(const Eigen::VectorXd& theta) const;
  // The same for float controls (one MPPI sample), evaluated in double.
  [[nodiscard]] double rateCost(const float* theta) const;

  // Rate terms' gradient and Gauss–Newton Hessian (lower triangle added) in θ; returns Σ r².
  double addRateDerivatives(const Eigen::VectorXd& theta, Eigen::VectorXd& gradient,
                            Eigen::MatrixXd& hessian_lower) const;

 private:
  template <class Theta>
  double rateCostOf(const Theta& theta) const;
  // Whether no time step of piece `piece` of gripper g in grasp step k can have a rate
  // residual under θ (conservative: false when unsure), from bounds of the piece's cubics, their
  // slopes and the jumps into and out of the piece.
  template <class Theta>
  [[nodiscard]] bool pieceIsClear(int k, int g, int piece, const Theta& theta) const;
  template <class Theta, class Visit>
  void forEachRate(int t, const Theta& theta, Visit&& visit) const;
  // The rate residuals of gripper g from its twist u and the previous time step's (nullptr at
  // the grasp: from rest); `last`: the grasp step's last time step (then also to rest).
  template <class Visit>
  void visitRates(int g, const Eigen::Vector3d& u, const Eigen::Vector3d* previous, bool last,
                  Visit&& visit) const;
  // Gripper g's twist in grasp step k at the phase (piece, powers of s) under θ.
  template <class Theta>
  Eigen::Vector3d twistAt(int k, int g, int piece, const std::array<double, 4>& powers,
                          const Theta& theta) const;

  RobotLimits limits_;
  std::optional<ControlSchedule> schedule_;
  ArmAssignment assignment_;
  // The workspace's edges as half-planes n·p <= c: (n_x, n_y, c), n the outward unit normal.
  std::vector<Eigen::Vector3d> workspace_edges_;
  double dt_ = 0.0;
  int position_stride_ = 1;
  // Per time step of the grasp steps (numbered as the schedule does): its piece and the powers of s.
  std::vector<std::pair<int, std::array<double, 4>>> phases_;
  bool positions_ = false;
  bool rates_ = false;
};

// A place where a rollout breaks one of the limits. Contiguous simulation steps in violation
// make one violation, reported at its worst value.
struct LimitViolation {
  LimitKind kind = LimitKind::kSpeed;
  int step = 0;
  int gripper = 0;
  int point = 0;
  int arm = -1;             // reach and crossing: the arm (index into RobotLimits::arms)
  double time = 0.0;        // s, of the worst value
  double start_time = 0.0;  // s, first and last instants in violation
  double end_time = 0.0;
  // By how much the limit is broken, in its units: m outside the workspace or the reach
  // (the sector's angle outside times max_reach), m/s, rad/s, m/s² above the limit, m closer or
  // farther than the gripper distance; for a crossing 0.
  double excess = 0.0;
  double value = 0.0;  // the speed, angular speed, acceleration or distance itself
  double limit = 0.0;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // where (of gripper `gripper`)
  int other_point = -1;  // gripper distance, crossing: the other gripper's point
};

// Rolls θ out on `rod` from `initial` and checks every simulation step of every grasp against
// the limits themselves (no margin): each grasp frame's position against the workspace and its
// arm's reach, its speed, angular speed and acceleration (from rest at the grasp, to rest at
// the release) over each step, the two grippers' distance and whether their arms cross.
// Ordered by kind, then time.
std::vector<LimitViolation> checkLimits(const Dynamics& integrator, const Rod& rod, const RodState& initial,
                                        const ControlSchedule& schedule, const Eigen::VectorXd& theta,
                                        const RobotLimits& limits, const ArmAssignment& assignment);

// One line per violation ("gripper 0 of step 2 (point 18) at t = 1.234 s: speed 0.52 m/s
// exceeds limits.max_speed 0.4 ..."), at most `per_kind` per kind, then "and N more ...".
std::vector<std::string> limitWarnings(const std::vector<LimitViolation>& violations,
                                       const RobotLimits& limits, int per_kind = 3);

// The largest excess of each kind (0: met; NaN: the kind is not a limit of the task).
std::array<double, kLimitKinds> largestExcess(const std::vector<LimitViolation>& violations,
                                              const RobotLimits& limits);

}  // namespace dloplan
