#include "dloplan/problem/limits.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <random>

#include "dloplan/control/random_controls.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/mppi/batch_rollout.hpp"
#include "dloplan/refine/sensitivity.hpp"
#include "support/numdiff.hpp"

namespace dloplan {
namespace {

constexpr double kDt = 1e-3;

Arm arm(const char* name, Eigen::Vector2d base, double min_reach, double max_reach) {
  Arm a;
  a.name = name;
  a.base = std::move(base);
  a.min_reach = min_reach;
  a.max_reach = max_reach;
  return a;
}

// Every position kind on, the margins at their defaults.
RobotLimits positionLimits() {
  RobotLimits l;
  l.workspace = {{-0.3, -0.2}, {0.3, -0.25}, {0.35, 0.3}, {-0.3, 0.25}};  // a convex quadrilateral
  Arm left = arm("left", {-0.2, -0.4}, 0.25, 0.5);
  left.sector = std::array<double, 2>{0.5, 2.0};
  l.arms = {left, arm("right", {0.2, -0.4}, 0.1, 0.5)};
  l.min_gripper_distance = 0.2;
  l.max_gripper_distance = 0.3;
  return l;
}

// Σ r² as a function of the two grasp frames' positions (x0, y0, x1, y1).
double positionCostAt(const LimitTerms& terms, int step, const Eigen::VectorXd& q) {
  const std::array<Eigen::Vector2d, 2> at{Eigen::Vector2d(q(0), q(1)), Eigen::Vector2d(q(2), q(3))};
  return terms.positionCost(step, at);
}

TEST(LimitTerms, PositionResidualDerivativesMatchFiniteDifferences) {
  const RobotLimits limits = positionLimits();
  const ControlSchedule schedule({GraspStep{{0, 8}}}, 0.01, 1, kDt);
  ArmAssignment assignment;
  assignment.arms = {{0, 1}};
  const LimitTerms terms(limits, schedule, assignment);
  ASSERT_TRUE(terms.hasPositionTerms());
  ASSERT_FALSE(terms.hasRateTerms());
  // Points where each kind is active in turn: outside the workspace's slanted edge, beyond the
  // left arm's reach and outside its sector, inside the right arm's inner radius, the grippers
  // too close and too far apart.
  const std::vector<Eigen::VectorXd> points = {
      (Eigen::VectorXd(4) << 0.36, 0.1, 0.1, 0.0).finished(),
      (Eigen::VectorXd(4) << -0.25, 0.2, 0.05, -0.1).finished(),
      (Eigen::VectorXd(4) << 0.2, -0.1, 0.21, -0.33).finished(),
      (Eigen::VectorXd(4) << -0.1, 0.0, -0.02, 0.01).finished(),
      (Eigen::VectorXd(4) << -0.2, 0.05, 0.2, 0.0).finished(),
  };
  std::vector<LimitTerms::PositionResidual> residuals;
  for (const Eigen::VectorXd& q : points) {
    const std::array<Eigen::Vector2d, 2> at{Eigen::Vector2d(q(0), q(1)), Eigen::Vector2d(q(2), q(3))};
    terms.positionResiduals(0, at, residuals);
    ASSERT_FALSE(residuals.empty()) << q.transpose();
    Eigen::VectorXd gradient = Eigen::VectorXd::Zero(4);
    double sum = 0.0;
    for (const auto& r : residuals) {
      sum += r.r * r.r;
      gradient.head<2>() += 2.0 * r.r * r.d[0];
      gradient.tail<2>() += 2.0 * r.r * r.d[1];
    }
    EXPECT_NEAR(sum, positionCostAt(terms, 0, q), 1e-15 + 1e-12 * sum);
    const Eigen::MatrixXd numeric = test::centralJacobian(
        [&](const Eigen::VectorXd& x) { return Eigen::VectorXd::Constant(1, positionCostAt(terms, 0, x)); },
        q, 1e-7);
    EXPECT_LT(test::relativeError(gradient.transpose(), numeric), 1e-6) << q.transpose();
  }
}

TEST(LimitTerms, EachPositionKindIsZeroInsideAndGrowsOutside) {
  const ControlSchedule single({GraspStep{{0}}}, 0.01, 1, kDt);
  const std::array<Eigen::Vector2d, 1> inside{Eigen::Vector2d(0.0, 0.0)};
  const std::array<Eigen::Vector2d, 1> near{Eigen::Vector2d(0.298, 0.0)};    // within the 5 mm margin
  const std::array<Eigen::Vector2d, 1> outside{Eigen::Vector2d(0.31, 0.0)};  // 1 cm out
  RobotLimits box;
  box.workspace = boxPolygon({-0.3, -0.3}, {0.3, 0.3});
  const LimitTerms terms(box, single, {});
  // Each evaluation stands for the 5 ms until the next one.
  ASSERT_EQ(terms.positionStride(), 5);
  const double interval = 5 * kDt;
  EXPECT_EQ(terms.positionCost(0, inside), 0.0);
  const double margin = box.distance_margin;
  EXPECT_NEAR(terms.positionCost(0, near),
              interval * box.weights.workspace * std::pow(0.298 - 0.3 + margin, 2), 1e-15);
  EXPECT_NEAR(terms.positionCost(0, outside), interval * box.weights.workspace * std::pow(0.01 + margin, 2),
              1e-12);
  // Inactive: no workspace, no terms at all.
  const LimitTerms none(RobotLimits{}, single, {});
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(none.positionCost(0, outside), 0.0);

  RobotLimits reach;
  reach.arms = {arm("a", {0.0, -0.5}, 0.2, 0.45)};
  ArmAssignment one;
  one.arms = {{0, -1}};
  const LimitTerms arm_terms(reach, single, one);
  // (0, 0) is 0.5 m from the base: 5 cm beyond the reach, plus the margin.
  EXPECT_NEAR(arm_terms.positionCost(0, inside), interval * reach.weights.reach * std::pow(0.05 + margin, 2),
              1e-12);
  const std::array<Eigen::Vector2d, 1> reachable{Eigen::Vector2d(0.0, -0.2)};
  EXPECT_EQ(arm_terms.positionCost(0, reachable), 0.0) << "0.3 m from the base";
  const std::array<Eigen::Vector2d, 1> too_close{Eigen::Vector2d(0.0, -0.4)};
  EXPECT_NEAR(arm_terms.positionCost(0, too_close),
              interval * reach.weights.reach * std::pow(0.1 + margin, 2), 1e-12);
}

TEST(LimitTerms, PositionsAreEvaluatedEveryFiveMillisecondsOnTheGraspStepsGrid) {
  RobotLimits box;
  box.workspace = boxPolygon({-0.3, -0.3}, {0.3, 0.3});
  // 10 ms steps at 1 ms: after time steps 4 and 9 of each step, the steps' last included.
  const ControlSchedule even({GraspStep{{0}}, GraspStep{{4}}}, 0.01, 1, kDt);
  const LimitTerms terms(box, even, {});
  std::vector<int> at;
  for (int t = 0; t < even.numTimeSteps(); ++t)
    if (terms.positionsAt(t)) at.push_back(t);
  EXPECT_EQ(at, (std::vector<int>{4, 9, 14, 19}));
  // 7 ms steps: the largest divisor of 7 time steps within 5 ms is 1, every time step.
  const ControlSchedule odd({GraspStep{{0}}}, 0.007, 1, kDt);
  EXPECT_EQ(LimitTerms(box, odd, {}).positionStride(), 1);
  // 2 ms time steps, 12 ms steps: every 2nd time step (4 ms).
  const ControlSchedule coarse({GraspStep{{0}}}, 0.012, 1, 2e-3);
  EXPECT_EQ(LimitTerms(box, coarse, {}).positionStride(), 2);
  // No position limits: never.
  RobotLimits rates;
  rates.max_speed = 0.1;
  const LimitTerms speed_only(rates, even, {});
  for (int t = 0; t < even.numTimeSteps(); ++t) EXPECT_FALSE(speed_only.positionsAt(t));
}

// The coarse search skips a grasp step's position terms when the box around its frame's
// path is clear; a box may be called clear only when no point in it has a residual, and boxes
// well inside every limit must be found clear (or the skip would never happen).
TEST(LimitTerms, ABoxIsClearOnlyWhereNoPointInItHasAResidual) {
  RobotLimits limits = positionLimits();
  limits.min_gripper_distance.reset();
  limits.max_gripper_distance.reset();
  const ControlSchedule schedule({GraspStep{{0, 8}}}, 0.01, 1, kDt);
  ArmAssignment assignment;
  assignment.arms = {{0, 1}};  // gripper 0: the left arm (with a sector), 1: the right
  const LimitTerms terms(limits, schedule, assignment);
  EXPECT_FALSE(terms.pairTermsAt(0));
  std::mt19937 random(5);
  std::uniform_real_distribution<double> where(-0.45, 0.45);
  std::uniform_real_distribution<double> size(0.0, 0.08);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int clear_boxes = 0;
  int boxes_with_a_residual = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const int g = trial % 2;
    const Eigen::Vector2d low(where(random), where(random));
    const Eigen::Vector2d high = low + Eigen::Vector2d(size(random), size(random));
    const Eigen::AlignedBox2d box(low, high);
    bool residual = false;
    for (int i = 0; i <= 10 && !residual; ++i) {  // a grid over the box, its edges included
      for (int j = 0; j <= 10 && !residual; ++j) {
        std::array<Eigen::Vector2d, 2> at{Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.0, 0.0)};
        at[static_cast<std::size_t>(g)] = low + Eigen::Vector2d(0.1 * i, 0.1 * j).cwiseProduct(high - low);
        at[static_cast<std::size_t>(1 - g)] = Eigen::Vector2d(0.0, 0.0);  // inside everything
        residual = terms.positionCost(0, at) > 0.0;
      }
    }
    for (int i = 0; i < 20 && !residual; ++i) {  // and random points inside it
      std::array<Eigen::Vector2d, 2> at{Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(0.0, 0.0)};
      at[static_cast<std::size_t>(g)] =
          low + Eigen::Vector2d(unit(random), unit(random)).cwiseProduct(high - low);
      residual = terms.positionCost(0, at) > 0.0;
    }
    const bool clear = terms.clearThroughout(0, g, box);
    if (clear) {
      EXPECT_FALSE(residual) << "gripper " << g << ", box " << low.transpose() << " to " << high.transpose();
      ++clear_boxes;
    }
    boxes_with_a_residual += residual ? 1 : 0;
  }
  // The left arm's sector and both arms' reach leave a good part of the square clear.
  EXPECT_GT(clear_boxes, 400);
  EXPECT_GT(boxes_with_a_residual, 400);
  // A point box deep inside is clear; the same box slid across the workspace's edge is not.
  EXPECT_TRUE(terms.clearThroughout(0, 1, Eigen::AlignedBox2d(Eigen::Vector2d(0.15, 0.0))));
  EXPECT_FALSE(terms.clearThroughout(
      0, 1, Eigen::AlignedBox2d(Eigen::Vector2d(0.15, 0.0), Eigen::Vector2d(0.4, 0.01))));
  // An empty box is never called clear, and with gripper distances the pair is not a gripper's own.
  EXPECT_FALSE(terms.clearThroughout(0, 1, Eigen::AlignedBox2d()));
  EXPECT_TRUE(LimitTerms(positionLimits(), schedule, assignment).pairTermsAt(0));
}

TEST(LimitTerms, RateDerivativesMatchFiniteDifferences) {
  RobotLimits limits;
  limits.max_speed = 0.05;
  limits.max_angular_speed = 0.3;
  limits.max_acceleration = 2.0;
  const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{3, 9}}}, 0.03, 3, kDt);
  const LimitTerms terms(limits, schedule, {});
  ASSERT_TRUE(terms.hasRateTerms());
  std::mt19937 rng(7);
  std::normal_distribution<double> normal(0.0, 0.1);
  Eigen::VectorXd theta(schedule.parameterCount());
  for (Eigen::Index i = 0; i < theta.size(); ++i) theta(i) = normal(rng);
  Eigen::VectorXd gradient = Eigen::VectorXd::Zero(theta.size());
  Eigen::MatrixXd hessian = Eigen::MatrixXd::Zero(theta.size(), theta.size());
  const double cost = terms.addRateDerivatives(theta, gradient, hessian);
  ASSERT_GT(cost, 0.0);
  EXPECT_NEAR(cost, terms.rateCost(theta), 1e-14 * cost);
  const Eigen::VectorXf theta_f = theta.cast<float>();
  EXPECT_NEAR(terms.rateCost(theta_f.data()), terms.rateCost(theta_f.cast<double>().eval()), 1e-14 * cost);
  const Eigen::MatrixXd numeric = test::centralJacobian(
      [&](const Eigen::VectorXd& th) { return Eigen::VectorXd::Constant(1, terms.rateCost(th)); }, theta,
      1e-7);
  EXPECT_LT(test::relativeError(gradient.transpose(), numeric), 1e-6);
  // The Gauss–Newton Hessian is positive semidefinite (lower triangle filled).
  const Eigen::MatrixXd full = hessian.selfadjointView<Eigen::Lower>();
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(full).eigenvalues().minCoeff(),
            -1e-9 * full.norm());

  // Inactive below the limits: slow controls cost nothing.
  const Eigen::VectorXd slow = 1e-4 * theta;
  EXPECT_EQ(terms.rateCost(slow), 0.0);
}

// rateCost skips the pieces whose coefficients bound the twist (and, with an acceleration
// limit, its rate of change, the jumps into the piece and the release) inside the limits; it
// must still equal the sum over every time step's residuals. With an acceleration limit the
// controls are drawn from rest (where most pieces are clear) and with jumps.
TEST(LimitTerms, RateCostSkipsOnlyPiecesThatCannotBreakALimit) {
  for (const bool acceleration : {false, true}) {
    RobotLimits limits;
    limits.max_speed = 0.05;
    limits.max_angular_speed = 0.3;
    if (acceleration) limits.max_acceleration = 12.0;
    const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{3, 9}}}, 0.03, 3, kDt, 0.0, acceleration);
    const LimitTerms terms(limits, schedule, {});
    std::mt19937 rng(11);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::uniform_real_distribution<double> scale(0.0, 0.06);
    int with_residuals = 0;
    for (int trial = 0; trial < 200; ++trial) {
      // Pieces of every size: far inside the limits, near them and beyond.
      Eigen::VectorXd theta(schedule.parameterCount());
      for (Eigen::Index i = 0; i < theta.size(); i += ControlSchedule::kCoefficients) {
        const double size = (trial % 2 == 0 ? 0.25 : 1.0) * scale(rng);
        for (int j = 0; j < ControlSchedule::kCoefficients; ++j) theta(i + j) = size * normal(rng);
      }
      if (acceleration && trial % 4 < 2) theta = schedule.parametrization().project(theta);
      double every_step = 0.0;
      std::vector<LimitTerms::RateResidual> residuals;
      for (int t = 0; t < schedule.numTimeSteps(); ++t) {
        terms.rateResiduals(t, theta, residuals);
        for (const auto& r : residuals) every_step += r.r * r.r;
      }
      with_residuals += every_step > 0.0 ? 1 : 0;
      EXPECT_NEAR(terms.rateCost(theta), every_step, 1e-14 * every_step) << trial;
      const Eigen::VectorXf theta_f = theta.cast<float>();
      EXPECT_NEAR(terms.rateCost(theta_f.data()), terms.rateCost(theta_f.cast<double>().eval()),
                  1e-14 * every_step);
    }
    EXPECT_GT(with_residuals, 50) << "acceleration " << acceleration;
    EXPECT_LT(with_residuals, 200) << "acceleration " << acceleration;
  }
}

// A short problem of the bundled S task with every limit kind active.
// Steps of 0.05 s, or of their own `durations`.
RobustProblem limitedProblem(const RobotLimits& limits, const GraspSequence& sequence,
                             const std::vector<double>& durations = {}) {
  const Task task = loadTask(std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json");
  PlanningTask planning = task.planningTask();
  planning.duration = 0.05;
  planning.schedule_settings.pieces = 2;
  planning.ensemble.systems = 3;
  planning.limits = limits;
  return planning.problem(sequence, durations);
}

RobotLimits everyLimitOf(const Eigen::Matrix2Xd& rope) {
  RobotLimits l;
  // A workspace that clips the rope's first grasp point, arms whose reach cuts through it.
  const Eigen::Vector2d lo = rope.rowwise().minCoeff();
  const Eigen::Vector2d hi = rope.rowwise().maxCoeff();
  l.workspace = boxPolygon(lo + Eigen::Vector2d(0.02, -0.1), hi + Eigen::Vector2d(0.1, 0.1));
  l.arms = {arm("left", {lo.x(), lo.y() - 0.3}, 0.1, 0.36), arm("right", {hi.x(), lo.y() - 0.3}, 0.1, 0.5)};
  l.max_speed = 0.02;
  l.max_angular_speed = 0.2;
  l.max_acceleration = 1.0;
  l.min_gripper_distance = 0.3;
  l.max_gripper_distance = 0.31;
  return l;
}

// The robust gradient with every limit against central differences; with steps of one duration
// and with steps of their own (each step's phases and position evaluations its own).
void expectLimitedGradientMatchesFiniteDifferences(const std::vector<double>& durations) {
  const Task task = loadTask(std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json");
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{6, 18}}};
  const RobotLimits limits = everyLimitOf(task.nominal);
  const RobustProblem problem = limitedProblem(limits, sequence, durations);
  ASSERT_TRUE(problem.limits().hasPositionTerms());
  const Eigen::VectorXd theta = randomSmoothControls(problem.schedule(), 1, 3, 0.1F).col(0).cast<double>();
  CostTerms terms;
  const double cost = problem.cost(theta, &terms);
  ASSERT_GT(terms.limits, 0.1 * cost) << "the limits must matter in this check";
  const RobustDerivatives d = computeDerivatives(problem, theta);
  ASSERT_FALSE(d.diverged);
  EXPECT_NEAR(d.cost, cost, 1e-12 * cost);
  EXPECT_NEAR(d.terms.limits, terms.limits, 1e-12 * cost);
  const Eigen::MatrixXd numeric = test::centralJacobian(
      [&](const Eigen::VectorXd& th) { return Eigen::VectorXd::Constant(1, problem.cost(th)); }, theta, 1e-6);
  EXPECT_LT(test::relativeError(d.gradient.transpose(), numeric), 1e-6);
}

TEST(LimitTerms, RobustGradientWithLimitsMatchesFiniteDifferences) {
  expectLimitedGradientMatchesFiniteDifferences({});
}

TEST(LimitTerms, RobustGradientWithLimitsMatchesFiniteDifferencesForStepsOfTheirOwnDurations) {
  expectLimitedGradientMatchesFiniteDifferences({0.03, 0.07});
}

// The float kernel's limit part (its cost with the limits minus without) and its whole cost
// against the double reference, for random controls.
void expectKernelAgreesOnTheLimitTerms(const std::vector<double>& durations) {
  const Task task = loadTask(std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json");
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{6, 18}}};
  const RobotLimits limits = everyLimitOf(task.nominal);
  const RobustProblem limited = limitedProblem(limits, sequence, durations);
  const RobustProblem free = limitedProblem(RobotLimits{}, sequence, durations);
  const BatchRollout batch(limited);
  const BatchRollout batch_free(free);
  const Eigen::MatrixXf thetas = randomSmoothControls(limited.schedule(), 8, 5, 0.1F);
  Eigen::VectorXd costs;
  Eigen::VectorXd costs_free;
  batch.evaluate(thetas, costs);
  batch_free.evaluate(thetas, costs_free);
  for (int k = 0; k < thetas.cols(); ++k) {
    CostTerms terms;
    const double reference = limited.cost(thetas.col(k).cast<double>(), &terms);
    ASSERT_GT(terms.limits, 0.0);
    EXPECT_NEAR(costs(k) - costs_free(k), terms.limits, 1e-5 * reference) << "sample " << k;
    EXPECT_NEAR(costs(k), reference, 1e-5 * reference) << "sample " << k;
  }
}

TEST(LimitTerms, FloatKernelAndDoubleReferenceAgreeOnTheLimitTerms) {
  expectKernelAgreesOnTheLimitTerms({});
}

// 30 and 70 ms: the position terms' stride must divide both steps (10 time steps here).
TEST(LimitTerms, FloatKernelAndDoubleReferenceAgreeOnTheLimitTermsForStepsOfTheirOwnDurations) {
  const Task task = loadTask(std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json");
  const RobustProblem problem =
      limitedProblem(everyLimitOf(task.nominal), {GraspStep{{0}}, GraspStep{{6, 18}}}, {0.03, 0.07});
  EXPECT_EQ(problem.schedule().commonStepDivisor(), 10);
  EXPECT_EQ(30 % problem.limits().positionStride(), 0);
  EXPECT_EQ(70 % problem.limits().positionStride(), 0);
  expectKernelAgreesOnTheLimitTerms({0.03, 0.07});
}

TEST(AssignArms, TheDeepestReachForOneGripperAndNoCrossingForTwo) {
  // A straight rope along x from −0.4 to 0.4 m, 9 masses; arms left and right of it.
  Eigen::Matrix2Xd x(2, 9);
  for (int i = 0; i < 9; ++i) x.col(i) << -0.4 + 0.1 * i, 0.0;
  RobotLimits l;
  l.arms = {arm("left", {-0.3, -0.3}, 0.0, 0.5), arm("right", {0.3, -0.3}, 0.0, 0.5)};
  std::string why;
  const std::optional<ArmAssignment> a =
      assignArms(l, {GraspStep{{0}}, GraspStep{{7}}, GraspStep{{1, 6}}, GraspStep{{6, 1}}}, x, &why);
  ASSERT_TRUE(a.has_value()) << why;
  EXPECT_EQ(a->arms[0][0], 0);  // point 0 at x = −0.35: the left arm
  EXPECT_EQ(a->arms[1][0], 1);  // point 7 at x = 0.35: the right arm
  EXPECT_EQ(a->arms[2][0], 0);  // left point to the left arm, right point to the right one
  EXPECT_EQ(a->arms[2][1], 1);
  EXPECT_EQ(a->arms[3][0], 1);  // listed the other way round: still no crossing
  EXPECT_EQ(a->arms[3][1], 0);

  // Point 7 out of the left arm's reach, and only the left arm: impossible, and why.
  RobotLimits one_arm;
  one_arm.arms = {l.arms[0]};
  EXPECT_FALSE(assignArms(one_arm, {GraspStep{{0}}, GraspStep{{7}}}, x, &why).has_value());
  EXPECT_NE(why.find("step 1: grasp point 7"), std::string::npos) << why;
  EXPECT_NE(why.find("out of every arm's reach"), std::string::npos) << why;
  // A bimanual step needs two different arms.
  EXPECT_FALSE(assignArms(one_arm, {GraspStep{{0, 1}}}, x, &why).has_value());
  EXPECT_NE(why.find("no two arms"), std::string::npos) << why;
}

TEST(CheckLimits, AccelerationReachAndTheMaximumDistanceAreReported) {
  Eigen::Matrix2Xd x(2, 9);
  for (int i = 0; i < 9; ++i) x.col(i) << -0.09 + 0.0225 * i, 0.0;
  RodMaterial material;
  const Rod rod = Rod::restingIn(material, x);
  RodState initial(9);
  initial.x = x;
  const ControlSchedule schedule({GraspStep{{0, 7}}}, 0.1, 1, kDt);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  theta(schedule.offset(0, 0, 1, 0)) = 0.2;  // gripper 0 leaves along +y at 0.2 m/s at once: 200 m/s²
  RobotLimits l;
  l.max_acceleration = 5.0;
  l.max_gripper_distance = 0.158;
  l.arms = {arm("left", {-0.1, -0.1}, 0.0, 0.12), arm("right", {0.1, -0.1}, 0.0, 0.3)};
  ArmAssignment a;
  a.arms = {{0, 1}};
  const std::vector<LimitViolation> v =
      checkLimits(SymplecticEuler(kDt), rod, initial, schedule, theta, l, a);
  const std::array<double, kLimitKinds> largest = largestExcess(v, l);
  EXPECT_NEAR(largest[static_cast<std::size_t>(LimitKind::kAcceleration)], 200.0 - 5.0, 1e-6);
  // Frame 0 starts at (−0.07875, 0) and ends 2 cm higher; frame 1 stays at (0.07875, 0).
  EXPECT_NEAR(largest[static_cast<std::size_t>(LimitKind::kMaxGripperDistance)],
              std::hypot(0.1575, 0.02) - 0.158, 1e-9);
  EXPECT_NEAR(largest[static_cast<std::size_t>(LimitKind::kReach)], std::hypot(0.02125, 0.12) - 0.12, 1e-9);
  EXPECT_EQ(largest[static_cast<std::size_t>(LimitKind::kCrossing)], 0.0);
  EXPECT_TRUE(std::isnan(largest[static_cast<std::size_t>(LimitKind::kSpeed)])) << "not a limit";
  bool reach_named = false;
  for (const std::string& line : limitWarnings(v, l, 10))
    reach_named = reach_named || line.find("reach of arm \"left\"") != std::string::npos;
  EXPECT_TRUE(reach_named);
}

}  // namespace
}  // namespace dloplan
