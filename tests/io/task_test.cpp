#include "dloplan/io/task.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/model/rod.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "support/fixtures.hpp"

namespace dloplan {
namespace {

using nlohmann::json;

// n points on a straight line of the given length along x, centred at the origin.
json straightLine(int n, double length, double y = 0.0) {
  json points = json::array();
  for (int i = 0; i < n; ++i) points.push_back({-0.5 * length + length * i / (n - 1), y});
  return points;
}

json toJson(const Eigen::Matrix2Xd& polyline) {
  json points = json::array();
  for (Eigen::Index i = 0; i < polyline.cols(); ++i) points.push_back({polyline(0, i), polyline(1, i)});
  return points;
}

// The smallest valid task: a straight rope of 0.38 m moved sideways.
json minimalTask() {
  return {{"initial", straightLine(20, 0.38)}, {"target", straightLine(20, 0.38, 0.05)}};
}

// Parses `text` expecting an InputError naming `field` whose message contains `part`.
void expectInputError(const std::string& text, const std::string& field, const std::string& part) {
  try {
    (void)parseTask(text);
    ADD_FAILURE() << "no InputError; expected one naming " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(TaskDefaults, TableIValuesFillEverythingButInitialAndTarget) {
  const Task task = parseTask(minimalTask().dump());
  EXPECT_EQ(task.num_masses, 20);
  EXPECT_EQ(task.schedule_settings.dt, 1e-3);
  EXPECT_EQ(task.ensemble.systems, 8);
  EXPECT_EQ(task.ensemble.perturbation_std, 0.2);
  EXPECT_EQ(task.ensemble.seed, 1U);
  EXPECT_EQ(task.mppi.samples, 128);
  EXPECT_EQ(task.mppi.iterations, 30);
  EXPECT_EQ(task.mppi.lambda, 0.1);
  EXPECT_EQ(task.mppi.early_fraction, 0.9);
  EXPECT_EQ(task.mppi.early_systems, 2);
  EXPECT_EQ(task.weights.goal, 100.0);
  EXPECT_EQ(task.weights.control, 1.0);
  EXPECT_EQ(task.weights.velocity, 0.1);
  EXPECT_EQ(task.weights.acceleration, 1e-4);
  EXPECT_EQ(task.weights.fold, 100.0);
  EXPECT_EQ(task.refine.gradient_tolerance, 1e-3);
  EXPECT_EQ(task.refine.function_tolerance, 1e-3);
  EXPECT_EQ(task.refine.function_window, 10);
  EXPECT_EQ(task.screening.candidates, 5);
  EXPECT_EQ(task.screening.iterations, 10);
  EXPECT_EQ(task.material.bending_stiffness, 1.4e-4);
  EXPECT_EQ(task.material.friction, 0.5);
  EXPECT_EQ(task.material.mass, 0.1);
  EXPECT_EQ(task.material.stretch_stiffness, 2e4);
  EXPECT_EQ(task.material.bending_damping, 2e-6);
  EXPECT_EQ(task.material.stretch_damping, 0.0);
  EXPECT_EQ(task.grasps.points, (std::vector<int>{0, 6, 12, 18}));
  EXPECT_EQ(task.grasps.sequence_length, 3);
  EXPECT_EQ(task.duration, 1.0);
  EXPECT_EQ(task.schedule_settings.settle, 0.0);
  EXPECT_NEAR(task.rest_length, 0.38 / 19, 1e-15);
  EXPECT_TRUE(task.warnings.empty()) << task.warnings.front();
}

TEST(TaskDefaults, SixtyFourSequencesInOdometerOrderLastStepFastest) {
  const Task task = parseTask(minimalTask().dump());
  const std::vector<int> points = {0, 6, 12, 18};
  ASSERT_EQ(task.sequences.size(), 64U);
  for (std::size_t i = 0; i < 64; ++i) {
    const GraspSequence expected = {GraspStep{{points[i / 16]}}, GraspStep{{points[(i / 4) % 4]}},
                                    GraspStep{{points[i % 4]}}};
    EXPECT_EQ(task.sequences[i], expected) << "sequence " << i;
  }
}

// Issue 16, bigger grasp spaces: the search is exhaustive unless the task asks for the beam
// search, whose width and prefix iterations it may set; 7 points over 4 steps are 2401 sequences.
TEST(TaskDefaults, SearchIsExhaustiveUnlessTheBeamIsAskedFor) {
  const Task plain = parseTask(minimalTask().dump());
  EXPECT_EQ(plain.search.kind, SequenceSearch::Kind::kExhaustive);
  EXPECT_EQ(plain.plannerOptions().search.kind, SequenceSearch::Kind::kExhaustive);
  json t = minimalTask();
  t["grasps"] = {{"points", {0, 3, 6, 9, 12, 15, 18}},
                 {"sequence_length", 4},
                 {"search", "beam"},
                 {"beam_width", 6},
                 {"beam_iterations", 12}};
  const Task beam = parseTask(t.dump());
  EXPECT_EQ(beam.sequences.size(), 2401U);
  const PlannerOptions options = beam.plannerOptions();
  EXPECT_EQ(options.search.kind, SequenceSearch::Kind::kBeam);
  EXPECT_EQ(options.search.beam_width, 6);
  EXPECT_EQ(options.search.prefix_iterations, 12);
  t["grasps"].erase("beam_width");
  t["grasps"].erase("beam_iterations");
  const Task defaults = parseTask(t.dump());
  EXPECT_EQ(defaults.search.beam_width, 4);
  EXPECT_EQ(defaults.search.prefix_iterations, 10);
}

TEST(TaskDurations, ANumberIsEveryStepsDurationAndARangeIsDecidedByThePlanner) {
  json fixed = minimalTask();
  fixed["grasps"] = {{"duration", 1.5}};
  const Task one = parseTask(fixed.dump());
  EXPECT_FALSE(one.decidesDurations());
  EXPECT_EQ(one.duration, 1.5);
  EXPECT_EQ(one.durationLevels(), std::vector<double>{1.5});
  EXPECT_EQ(one.timeCost({1.5, 1.5, 1.5}), 0.0);  // a fixed duration costs nothing extra
  EXPECT_EQ(one.weights.time, 0.05);              // the documented default

  json range = minimalTask();
  range["grasps"] = {{"duration", {{"min", 1.0}, {"max", 3.0}}}};
  range["weights"] = {{"time", 0.02}};
  const Task decided = parseTask(range.dump());
  EXPECT_TRUE(decided.decidesDurations());
  EXPECT_EQ(decided.duration, 1.0);
  EXPECT_EQ(decided.max_duration, 3.0);
  EXPECT_EQ(decided.durationLevels(), (std::vector<double>{1.0, 2.0, 3.0}));
  EXPECT_NEAR(decided.timeCost({1.0, 2.0, 3.0}), 0.02 * 6.0, 1e-15);

  // Levels are whole time steps, evenly spaced, each once.
  range["grasps"] = {{"duration", {{"min", 1.0}, {"max", 1.004}, {"levels", 6}}}};
  EXPECT_EQ(parseTask(range.dump()).durationLevels().size(), 5U);  // 1.000 … 1.004: 5 whole steps
  range["grasps"] = {{"duration", {{"min", 0.5}, {"max", 2.0}, {"levels", 4}}}};
  const std::vector<double> four = parseTask(range.dump()).durationLevels();
  ASSERT_EQ(four.size(), 4U);
  EXPECT_NEAR(four[1], 1.0, 1e-12);
  EXPECT_NEAR(four[2], 1.5, 1e-12);
  // min == max is one duration, as the number would be.
  range["grasps"] = {{"duration", {{"min", 2.0}, {"max", 2.0}}}};
  EXPECT_FALSE(parseTask(range.dump()).decidesDurations());
}

TEST(TaskDefaults, GraspPointsAreFourEvenlySpacedPairsIncludingTheEnds) {
  EXPECT_EQ(defaultGraspPoints(20), (std::vector<int>{0, 6, 12, 18}));
  EXPECT_EQ(defaultGraspPoints(3), (std::vector<int>{0, 1}));
}

TEST(TaskRobust, MaterialStdSetsBothUnlessOneIsGivenAndTheOtherFieldsAreRead) {
  json task_json = minimalTask();
  task_json["robust"] = {{"material_std", 0.2}, {"friction_std", 0.05}, {"placement", "from_start"},
                         {"systems", 6},        {"refine_systems", 12}, {"validation_systems", 9},
                         {"growth_ratio", 4.0}, {"growth_rounds", 1}};
  task_json["rod"] = {{"bending_damping", 3e-6}, {"stretch_damping", 1.5}};
  const Task task = parseTask(task_json.dump());
  EXPECT_EQ(task.ensemble.bending_std, 0.2);
  EXPECT_EQ(task.ensemble.friction_std, 0.05);
  EXPECT_EQ(task.ensemble.placement, Placement::kFromStart);
  EXPECT_EQ(task.refine_systems, 12);
  EXPECT_EQ(task.validation_systems, 9);
  EXPECT_EQ(task.material.bending_damping, 3e-6);
  EXPECT_EQ(task.material.stretch_damping, 1.5);
  const PlanningTask planning = task.planningTask();
  EXPECT_EQ(planning.refine_systems, 12);
  EXPECT_EQ(planning.validation_systems, 9);
  EXPECT_EQ(planning.ensemble.bending_std, 0.2);
  EXPECT_EQ(planning.growth_ratio, 4.0);
  EXPECT_EQ(planning.growth_rounds, 1);
  task_json["robust"] = {{"placement", "rigid_fit"}};
  EXPECT_EQ(parseTask(task_json.dump()).growth_ratio, 3.0);
  // The rest shape's std: the shape's unless given.
  EXPECT_EQ(parseTask(task_json.dump()).ensemble.restStd(), 0.2);
  task_json["robust"] = {{"perturbation_std", 0.1}, {"rest_perturbation_std", 0.07}};
  const Task rest = parseTask(task_json.dump());
  EXPECT_EQ(rest.ensemble.perturbation_std, 0.1);
  EXPECT_EQ(rest.ensemble.rest_perturbation_std, 0.07);
  EXPECT_EQ(rest.ensemble.restStd(), 0.07);
  EXPECT_EQ(parseTask(task_json.dump()).growth_rounds, 2);
  EXPECT_EQ(parseTask(task_json.dump()).ensemble.placement, Placement::kRigidFit);
}

TEST(TaskMppi, EarlyFractionAndSystemsAreReadAndReachThePlannersOptions) {
  json task_json = minimalTask();
  task_json["mppi"] = {{"early_fraction", 0.5}, {"early_systems", 3}};
  const Task task = parseTask(task_json.dump());
  EXPECT_EQ(task.mppi.early_fraction, 0.5);
  EXPECT_EQ(task.mppi.early_systems, 3);
  EXPECT_EQ(task.plannerOptions().mppi.earlyIterations(), 15);
  task_json["mppi"] = {{"early_fraction", 0}};
  EXPECT_EQ(parseTask(task_json.dump()).plannerOptions().mppi.earlyIterations(), 0);
}

TEST(TaskDefaults, WholeNumbersWrittenWithAFractionAreIntegers) {
  json task_json = minimalTask();
  task_json["robust"] = {{"seed", 7.0}, {"systems", 4.0}};
  const Task task = parseTask(task_json.dump());
  EXPECT_EQ(task.ensemble.seed, 7U);
  EXPECT_EQ(task.ensemble.systems, 4);
}

TEST(TaskShape, ThreePointLShapeIsResampledEvenlyByArcLength) {
  // 0.2 m along x, then 0.18 m along y: 0.38 m, 19 edges of 0.02 m, mass 10 on the corner.
  const json l_shape = {{0.0, 0.0}, {0.2, 0.0}, {0.2, 0.18}};
  const Task task = parseTask(json{{"initial", l_shape}, {"target", l_shape}}.dump());
  ASSERT_EQ(task.initial.cols(), 20);
  ASSERT_EQ(task.target.cols(), 20);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector2d expected =
        i <= 10 ? Eigen::Vector2d(0.02 * i, 0.0) : Eigen::Vector2d(0.2, 0.02 * (i - 10));
    EXPECT_NEAR((task.initial.col(i) - expected).norm(), 0.0, 1e-12) << "point " << i;
  }
  EXPECT_NEAR(task.rest_length, 0.02, 1e-15);
  EXPECT_TRUE(task.warnings.empty()) << task.warnings.front();
}

TEST(TaskShape, TwentyPointInputIsUsedAsGiven) {
  // Slightly uneven spacing: resampling would move the points.
  json initial = straightLine(20, 0.38);
  initial[5][0] = initial[5][0].get<double>() + 0.001;
  initial[5][1] = 0.002;
  const Task task = parseTask(json{{"initial", initial}, {"target", straightLine(20, 0.38, 0.05)}}.dump());
  ASSERT_EQ(task.initial.cols(), 20);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(task.initial(0, i), initial[i][0].get<double>());
    EXPECT_EQ(task.initial(1, i), initial[i][1].get<double>());
  }
}

TEST(TaskShape, NominalHasRestLengthEdgesAndTheInitialsDirections) {
  const Eigen::Matrix2Xd initial = test::makeShape(test::Shape::kRandom, 20, 0.02, 7, /*stretched=*/true);
  const Task task = parseTask(json{{"initial", toJson(initial)}, {"target", toJson(initial)}}.dump());
  ASSERT_EQ(task.nominal.cols(), 20);
  EXPECT_NEAR(task.rest_length, arcLength(initial) / 19, 1e-15);
  EXPECT_EQ(task.nominal.col(0), task.initial.col(0));
  const Eigen::VectorXd want = edgeAngles(initial);
  const Eigen::VectorXd got = edgeAngles(task.nominal);
  for (int e = 0; e < 19; ++e) {
    EXPECT_NEAR((task.nominal.col(e + 1) - task.nominal.col(e)).norm(), task.rest_length, 1e-14)
        << "edge " << e;
    EXPECT_NEAR(std::remainder(got(e) - want(e), 2 * M_PI), 0.0, 1e-12) << "edge " << e;
  }
}

TEST(TaskShape, NoRestFieldMeansTheRopeRestsWhereItLies) {
  const Task task = parseTask(minimalTask().dump());
  EXPECT_EQ(task.rest.size(), 0);
  EXPECT_TRUE(task.rope().relaxed());
}

TEST(TaskShape, RestShapeIsResampledRebuiltAndSetsTheRestLength) {
  // A rope bent into a quarter circle, at rest when straight (its rest shape, 0.38 m long).
  json task_json = minimalTask();
  json bent = json::array();
  const double radius = 0.38 / (0.5 * M_PI);
  for (int i = 0; i < 20; ++i) {
    const double a = 0.5 * M_PI * i / 19.0;
    bent.push_back({radius * std::sin(a), radius * (1.0 - std::cos(a))});
  }
  task_json["initial"] = bent;
  task_json["rest"] = straightLine(7, 0.38);
  const Task task = parseTask(task_json.dump());
  ASSERT_EQ(task.rest.cols(), 20);
  EXPECT_NEAR(task.rest_length, 0.38 / 19, 1e-15);
  for (int e = 0; e + 1 < 20; ++e) {
    EXPECT_NEAR((task.rest.col(e + 1) - task.rest.col(e)).norm(), task.rest_length, 1e-14);
    EXPECT_NEAR(task.rest(1, e + 1), task.rest(1, 0), 1e-15);  // straight
  }
  // The nominal system rests straight but lies bent: its springs are at rest length, its
  // bending force is not zero.
  const RodSystem system = nominalSystem(task.material, task.rope());
  EXPECT_EQ(system.initial.x, task.nominal);
  EXPECT_NEAR(system.rod.restCurvature().cwiseAbs().maxCoeff(), 0.0, 1e-12);
  EXPECT_GT(std::abs(curvatureBinormal(task.nominal.col(1) - task.nominal.col(0),
                                       task.nominal.col(2) - task.nominal.col(1))),
            0.05);
}

TEST(TaskShape, TaskWithRopeReplacesInitialAndRestAndKeepsTheRest) {
  json task_json = minimalTask();
  task_json["rod"] = {{"friction", 0.4}};
  const Task task = parseTask(task_json.dump());
  Eigen::Matrix2Xd moved = task.nominal;
  moved.row(1).array() += 0.01;
  const Task next = parseTask(taskWithRope(task_json.dump(), moved, task.nominal));
  EXPECT_EQ(next.material.friction, 0.4);
  EXPECT_NEAR((next.nominal - moved).cwiseAbs().maxCoeff(), 0.0, 1e-15);
  EXPECT_NEAR((next.rest - task.nominal).cwiseAbs().maxCoeff(), 0.0, 1e-15);
  EXPECT_EQ(next.target, task.target);
}

TEST(TaskShape, ExplicitRestLengthOverridesTheInitialsLength) {
  json task_json = minimalTask();
  task_json["rod"] = {{"rest_length", 0.019}};
  const Task task = parseTask(task_json.dump());
  EXPECT_EQ(task.rest_length, 0.019);
  EXPECT_NEAR(arcLength(task.nominal), 19 * 0.019, 1e-14);
}

// ---- Validation: one case per rule -------------------------------------------------------

struct Case {
  const char* name;
  std::function<void(json&)> mutate;
  const char* field;
  const char* message;
};

void setPoint(json& task, const char* key, int i, json value) {
  task[key][static_cast<std::size_t>(i)] = std::move(value);
}

const std::vector<Case> kCases = {
    {"WrongType",
     [](json& t) {
       t["rod"] = {{"friction", "high"}};
     },
     "rod.friction", "must be a number, got the string"},
    {"Negative",
     [](json& t) {
       t["rod"] = {{"friction", -1}};
     },
     "rod.friction", "must be >= 0, got -1"},
    {"NotPositive",
     [](json& t) {
       t["rod"] = {{"mass", 0}};
     },
     "rod.mass", "must be positive"},
    {"OutOfRange",
     [](json& t) {
       t["robust"] = {{"perturbation_std", 4}};
     },
     "robust.perturbation_std", "between 0 and"},
    {"RestStdOutOfRange",
     [](json& t) {
       t["robust"] = {{"rest_perturbation_std", -0.1}};
     },
     "robust.rest_perturbation_std", "between 0 and"},
    {"NotAnInteger",
     [](json& t) {
       t["rod"] = {{"num_masses", 20.5}};
     },
     "rod.num_masses", "must be a whole number"},
    {"IntegerOutOfRange",
     [](json& t) {
       t["robust"] = {{"systems", 0}};
     },
     "robust.systems", "between 1 and"},
    {"SeedNotAnInteger",
     [](json& t) {
       t["robust"] = {{"seed", 1.5}};
     },
     "robust.seed", "must be a whole number, got 1.5"},
    {"NegativeBendingDamping",
     [](json& t) {
       t["rod"] = {{"bending_damping", -1e-6}};
     },
     "rod.bending_damping", "must be >= 0"},
    {"NegativeStretchDamping",
     [](json& t) {
       t["rod"] = {{"stretch_damping", -2}};
     },
     "rod.stretch_damping", "must be >= 0"},
    {"MaterialStdOutOfRange",
     [](json& t) {
       t["robust"] = {{"material_std", 3}};
     },
     "robust.material_std", "between 0 and 2"},
    {"BendingStdNegative",
     [](json& t) {
       t["robust"] = {{"bending_std", -0.1}};
     },
     "robust.bending_std", "between 0 and 2"},
    {"FrictionStdNotANumber",
     [](json& t) {
       t["robust"] = {{"friction_std", "high"}};
     },
     "robust.friction_std", "must be a number"},
    {"UnknownPlacement",
     [](json& t) {
       t["robust"] = {{"placement", "camera"}};
     },
     "robust.placement", "must be \"rigid_fit\" or \"from_start\", got \"camera\""},
    {"FewerRefineSystemsThanCoarse",
     [](json& t) {
       t["robust"] = {{"systems", 8}, {"refine_systems", 4}};
     },
     "robust.refine_systems", "must be at least robust.systems (8)"},
    {"NegativeValidationSystems",
     [](json& t) {
       t["robust"] = {{"validation_systems", -1}};
     },
     "robust.validation_systems", "between 0 and"},
    {"GrowthRatioBelowOne",
     [](json& t) {
       t["robust"] = {{"growth_ratio", 0.5}};
     },
     "robust.growth_ratio", "must be >= 1, got 0.5"},
    {"TooManyGrowthRounds",
     [](json& t) {
       t["robust"] = {{"growth_rounds", 17}};
     },
     "robust.growth_rounds", "between 0 and 16"},
    {"EarlyFractionAboveOne",
     [](json& t) {
       t["mppi"] = {{"early_fraction", 1.5}};
     },
     "mppi.early_fraction", "between 0 and 1"},
    {"NoEarlySystems",
     [](json& t) {
       t["mppi"] = {{"early_systems", 0}};
     },
     "mppi.early_systems", "between 1 and"},
    {"SectionNotAnObject", [](json& t) { t["mppi"] = 3; }, "mppi", "must be an object"},
    {"DescriptionNotAString", [](json& t) { t["description"] = 3; }, "description", "must be a string"},
    {"UnknownKeySuggestsTheNearest",
     [](json& t) {
       t["rod"] = {{"frition", 0.3}};
     },
     "rod.frition", "unknown field (did you mean \"friction\"?)"},
    {"UnknownTopLevelKey", [](json& t) { t["dtt"] = 1e-3; }, "dtt", "did you mean \"dt\""},
    {"UnknownKeyFarFromAllListsTheKnown",
     [](json& t) {
       t["weights"] = {{"zzzzzzzz", 1}};
     },
     "weights.zzzzzzzz", "known here:"},
    {"RestNotAList", [](json& t) { t["rest"] = 3; }, "rest", "must be a list of points"},
    {"RestPointNotXY",
     [](json& t) {
       t["rest"] = straightLine(20, 0.38);
       t["rest"][4] = {0.1};
     },
     "rest[4]", "must be a point [x, y]"},
    {"RestOfAnotherRope", [](json& t) { t["rest"] = straightLine(20, 0.5); }, "rest",
     "more than 10 % apart, so not the same rope"},
    {"RestFoldedBackOnItself",
     [](json& t) {
       t["rest"] = json::array();
       for (int i = 0; i < 20; ++i) t["rest"].push_back({i <= 9 ? 0.02 * i : 0.18 - 0.02 * (i - 9), 0.0});
     },
     "rest[9]", "turns back on itself at mass 9"},
    {"MissingInitial", [](json& t) { t.erase("initial"); }, "initial", "is required"},
    {"MissingTarget", [](json& t) { t.erase("target"); }, "target", "is required"},
    {"PolylineNotAList", [](json& t) { t["target"] = "S"; }, "target", "must be a list of points"},
    {"SinglePoint",
     [](json& t) {
       t["initial"] = {{0.0, 0.0}};
     },
     "initial", "at least 2 points"},
    {"PointNotXY",
     [](json& t) {
       setPoint(t, "initial", 3, {1.0, 2.0, 3.0});
     },
     "initial[3]", "must be a point [x, y]"},
    {"CoordinateNotANumber",
     [](json& t) {
       setPoint(t, "initial", 3, {0.0, "a"});
     },
     "initial[3][1]", "must be a number"},
    {"ZeroLength",
     [](json& t) {
       t["initial"] = {{0.1, 0.1}, {0.1, 0.1}, {0.1, 0.1}};
     },
     "initial", "zero length"},
    {"CoincidentConsecutivePoints", [](json& t) { t["target"][6] = t["target"][5]; }, "target[6]",
     "coincides with the point before it"},
    {"GraspPointOutOfRange",
     [](json& t) {
       t["grasps"] = {{"points", {0, 19}}};
     },
     "grasps.points[1]", "between 0 and 18"},
    {"GraspPointListedTwice",
     [](json& t) {
       t["grasps"] = {{"points", {0, 6, 6}}};
     },
     "grasps.points[2]", "listed twice"},
    {"SequencePointOutOfRange",
     [](json& t) {
       t["grasps"] = {{"sequences", json::parse("[[[0], [19]]]")}};
     },
     "grasps.sequences[0][1][0]", "between 0 and 18"},
    {"BimanualPairsOverlap",
     [](json& t) {
       t["grasps"] = {{"sequences", json::parse("[[[0], [3, 4]]]")}};
     },
     "grasps.sequences[0][1]", "would hold the same mass"},
    {"StepWithThreePoints",
     [](json& t) {
       t["grasps"] = {{"sequences", json::parse("[[[0, 6, 12]]]")}};
     },
     "grasps.sequences[0][0]", "1 or 2 grasp points"},
    {"EmptyStep",
     [](json& t) {
       t["grasps"] = {{"sequences", json::parse("[[[0], []]]")}};
     },
     "grasps.sequences[0][1]", "1 or 2 grasp points"},
    {"EmptySequence",
     [](json& t) {
       t["grasps"] = {{"sequences", json::parse("[[[0]], []]")}};
     },
     "grasps.sequences[1]", "non-empty list of grasp steps"},
    {"EmptySequences",
     [](json& t) {
       t["grasps"] = {{"sequences", json::array()}};
     },
     "grasps.sequences", "non-empty list of sequences"},
    {"DurationNotWholeSteps",
     [](json& t) {
       t["grasps"] = {{"duration", 0.0015}};
     },
     "grasps.duration", "not a whole number of time steps"},
    {"SettleNotWholeSteps",
     [](json& t) {
       t["grasps"] = {{"settle", 0.0005}};
     },
     "grasps.settle", "not a whole number of time steps"},
    {"UnknownModel", [](json& t) { t["model"] = "implicit"; }, "model", "must be \"full\" or \"abstracted\""},
    {"ModelNotAString", [](json& t) { t["model"] = 1; }, "model", "must be a string"},
    {"FunctionToleranceAboveOne",
     [](json& t) {
       t["refine"] = {{"function_tolerance", 1.5}};
     },
     "refine.function_tolerance", "between 0 and 1"},
    {"FunctionWindowZero",
     [](json& t) {
       t["refine"] = {{"function_window", 0}};
     },
     "refine.function_window", "between 1 and"},
    {"RefineCandidatesZero",
     [](json& t) {
       t["refine"] = {{"candidates", 0}};
     },
     "refine.candidates", "between 1 and"},
    {"ScreenIterationsNegative",
     [](json& t) {
       t["refine"] = {{"screen_iterations", -1}};
     },
     "refine.screen_iterations", "between 0 and"},
    {"AbstractedUnknownKey",
     [](json& t) {
       t["model"] = "abstracted";
       t["abstracted"] = {{"dampin", 1.0}};
     },
     "abstracted.dampin", "did you mean \"damping\""},
    {"AbstractedNegativeDamping",
     [](json& t) {
       t["model"] = "abstracted";
       t["abstracted"] = {{"damping", -1.0}};
     },
     "abstracted.damping", ">= 0"},
    {"AbstractedNewtonToleranceNotPositive",
     [](json& t) {
       t["model"] = "abstracted";
       t["abstracted"] = {{"newton_tolerance", 0.0}};
     },
     "abstracted.newton_tolerance", "positive"},
    {"AbstractedNewtonIterationsBelowOne",
     [](json& t) {
       t["model"] = "abstracted";
       t["abstracted"] = {{"newton_max_iterations", 0}};
     },
     "abstracted.newton_max_iterations", "must be between 1 and 10000, got 0"},
    {"AbstractedModelHasNoCoarseSearch",
     [](json& t) {
       t["model"] = "abstracted";
       t["mppi"] = {{"iterations", 30}};
     },
     "mppi.iterations", "the abstracted model has no coarse search"},
    {"AbstractedTimeStepMustDivideTheGrasp",
     [](json& t) {
       t["model"] = "abstracted";
       t["dt"] = 0.3;
     },
     "grasps.duration", "not a whole number of time steps"},
    {"UnknownSearch",
     [](json& t) {
       t["grasps"] = {{"search", "greedy"}};
     },
     "grasps.search", "must be \"exhaustive\" or \"beam\", got \"greedy\""},
    {"SearchNotAString",
     [](json& t) {
       t["grasps"] = {{"search", 2}};
     },
     "grasps.search", "must be a string"},
    {"BeamWidthZero",
     [](json& t) {
       t["grasps"] = {{"search", "beam"}, {"beam_width", 0}};
     },
     "grasps.beam_width", "between 1 and 100000"},
    {"BeamIterationsZero",
     [](json& t) {
       t["grasps"] = {{"search", "beam"}, {"beam_iterations", 0}};
     },
     "grasps.beam_iterations", "between 1 and"},
    {"BeamNeedsSequencesOfOneLength",
     [](json& t) {
       t["grasps"] = {{"search", "beam"}, {"sequences", json::parse("[[[0], [6]], [[0, 6]]]")}};
     },
     "grasps.search", "grasps.sequences[1] has 1 steps, grasps.sequences[0] has 2"},
    {"BeamNeedsMppi",
     [](json& t) {
       t["grasps"] = {{"search", "beam"}};
       t["mppi"] = {{"iterations", 0}};
     },
     "grasps.search", "with mppi.iterations 0 there is no coarse search"},
    {"BeamWidthMisspelt",
     [](json& t) {
       t["grasps"] = {{"search", "beam"}, {"beam_widht", 2}};
     },
     "grasps.beam_widht", "did you mean \"beam_width\""},
    {"DurationRangeMinAboveMax",
     [](json& t) {
       t["grasps"] = {{"duration", {{"min", 2.0}, {"max", 1.0}}}};
     },
     "grasps.duration.max", "is less than grasps.duration.min (2 s)"},
    {"DurationRangeMinBelowDt",
     [](json& t) {
       t["grasps"] = {{"duration", {{"min", 0.0005}, {"max", 1.0}}}};
     },
     "grasps.duration.min", "less than one time step (dt = 0.001 s)"},
    {"DurationRangeMinNotWholeTimeSteps",
     [](json& t) {
       t["grasps"] = {{"duration", {{"min", 1.0005}, {"max", 2.0}}}};
     },
     "grasps.duration.min", "is not a whole number of time steps"},
    {"DurationRangeMaxNotWholeTimeSteps",
     [](json& t) {
       t["grasps"] = {{"duration", {{"min", 1.0}, {"max", 2.0005}}}};
     },
     "grasps.duration.max", "is not a whole number of time steps"},
    {"DurationRangeWithoutMax",
     [](json& t) {
       t["grasps"] = {{"duration", {{"min", 1.0}}}};
     },
     "grasps.duration", "a range needs \"min\" and \"max\""},
    {"DurationRangeMisspelt",
     [](json& t) {
       t["grasps"] = {{"duration", {{"min", 1.0}, {"max", 2.0}, {"level", 3}}}};
     },
     "grasps.duration.level", "did you mean \"levels\""},
    {"DurationRangeOneLevel",
     [](json& t) {
       t["grasps"] = {{"duration", {{"min", 1.0}, {"max", 2.0}, {"levels", 1}}}};
     },
     "grasps.duration.levels", "between 2 and 16"},
    {"TimeWeightNegative",
     [](json& t) {
       t["weights"] = {{"time", -0.01}};
     },
     "weights.time", ">= 0"},
    {"TooManyDefaultSequences",
     [](json& t) {
       t["grasps"] = {{"sequence_length", 9}};
     },
     "grasps.sequence_length", "262144 sequences, more than 100000"},
};

class TaskValidation : public testing::TestWithParam<Case> {};

TEST_P(TaskValidation, RejectsWithFieldAndReason) {
  json task = minimalTask();
  GetParam().mutate(task);
  expectInputError(task.dump(), GetParam().field, GetParam().message);
}

std::string caseName(const testing::TestParamInfo<Case>& info) {
  return info.param.name;
}

INSTANTIATE_TEST_SUITE_P(TaskRules, TaskValidation, testing::ValuesIn(kCases), caseName);

TEST(TaskValidationText, NumberOverflowIsAnInputErrorWithItsPosition) {
  // JSON has no inf; an overflowing literal is the nearest a file gets to a non-finite number.
  expectInputError("{\"dt\":\n 1e999}", "",
                   "not valid JSON at line 2, column 2: number overflow parsing '1e999'");
}

TEST(TaskValidationText, InvalidJsonNamesLineAndColumn) {
  expectInputError("{\n  \"dt\": ,\n}", "", "not valid JSON at line 2, column 9");
}

TEST(TaskValidationText, TopLevelMustBeAnObject) {
  expectInputError("[1, 2]", "(top level)", "must be an object");
}

TEST(TaskValidationText, UnstableTimeStepNamesTheLargestStableOne) {
  const double max_dt = parseTask(minimalTask().dump()).stability.max_dt;
  ASSERT_GT(max_dt, 1e-3);
  ASSERT_LT(max_dt, 0.01);
  json task = minimalTask();
  task["dt"] = 0.01;
  expectInputError(task.dump(), "dt", fmt::format("the largest stable time step is {:.3g} s", max_dt));
}

TEST(TaskWarnings, TargetLengthOffByFivePercentIsNamed) {
  json task = minimalTask();
  task["target"] = straightLine(20, 0.38 * 1.05, 0.05);
  const Task parsed = parseTask(task.dump());
  ASSERT_EQ(parsed.warnings.size(), 1U);
  EXPECT_EQ(parsed.warnings[0].rfind("target", 0), 0U) << parsed.warnings[0];
  EXPECT_NE(parsed.warnings[0].find("+5.0 %"), std::string::npos) << parsed.warnings[0];
}

TEST(TaskWarnings, TargetLengthWithinOnePercentGivesNone) {
  json task = minimalTask();
  task["target"] = straightLine(20, 0.38 * 1.009, 0.05);
  const Task parsed = parseTask(task.dump());
  EXPECT_TRUE(parsed.warnings.empty()) << parsed.warnings.front();
}

TEST(TaskExamples, EveryExampleTaskParses) {
  int count = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::filesystem::path(DLOPLAN_SOURCE_DIR) / "examples")) {
    if (entry.path().extension() != ".json") continue;
    ++count;
    EXPECT_NO_THROW((void)loadTask(entry.path())) << entry.path();
  }
  EXPECT_GE(count, 5);
}

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

// Found by review: inputs that used to pass validation and then abort or diverge.
TEST(TaskValidation, RopeFoldedBackOnItselfIsRefused) {
  json task = minimalTask();
  task["initial"] = json::array({{0.0, 0.0}, {0.1, 0.0}, {0.2, 0.0}, {0.1, 0.0}});
  task["rod"] = {{"num_masses", 4}};
  expectInputError(task.dump(), "initial[2]", "turns back on itself at mass 2");
  task["rod"] = {{"num_masses", 20}};  // resampled: the field is the polyline
  expectInputError(task.dump(), "initial", "turns back on itself");
}

TEST(TaskValidation, RestLengthThatCannotBeRepresentedIsRefused) {
  json task = minimalTask();
  // Far along x, where 1e-12 m is below the coordinates' resolution.
  task["initial"] = json::array({{1e6, 0.0}, {1e6 + 0.38, 0.0}});
  task["target"] = json::array({{1e6, 0.05}, {1e6 + 0.38, 0.05}});
  task["rod"] = {{"rest_length", 1e-12}};
  expectInputError(task.dump(), "rod.rest_length", "cannot be represented");
}

// Found by review with the fuzz target's property (docs/reliability.md): a 2-point target
// 1e200 m long was accepted, and its resampling by arc length made NaN targets (inf / inf).
TEST(TaskValidation, PolylineWhoseLengthOverflowsIsRefused) {
  json task = minimalTask();
  task["target"] = json::array({{0.0, 0.05}, {1e200, 0.05}});
  expectInputError(task.dump(), "target", "overflows");
  task = minimalTask();
  task["initial"] = json::array({{0.0, 0.0}, {1e160, 1e160}, {0.0, 0.0}});
  expectInputError(task.dump(), "initial", "overflows");
}

TEST(TaskValidation, AbsurdMassGivesAStabilityErrorNotAnOverflow) {
  json task = minimalTask();
  task["rod"] = {{"mass", 1e-300}};
  expectInputError(task.dump(), "dt", "largest stable time step");
}

TEST(TaskValidation, TrajectoryLengthIsBounded) {
  json task = minimalTask();
  task["grasps"] = {{"settle", 1e6}};
  expectInputError(task.dump(), "grasps.settle", "more than");
}

// ---- limits (dloplan export checks the motion against them) -----------------------------

TEST(TaskLimits, AbsentByDefault) {
  const Task task = parseTask(minimalTask().dump());
  EXPECT_FALSE(task.limits.any());
  EXPECT_TRUE(task.limits.workspace.empty());
  EXPECT_FALSE(task.limits.max_speed.has_value());
  EXPECT_TRUE(task.limits.arms.empty());
}

TEST(TaskLimits, EveryFieldIsReadAndEachIsOptional) {
  json task = minimalTask();
  task["limits"] = {{"workspace", {{-0.5, -0.4}, {0.5, 0.3}}},
                    {"max_speed", 0.4},
                    {"max_angular_speed", 2.0},
                    {"min_gripper_distance", 0.05}};
  const Task t = parseTask(task.dump());
  ASSERT_EQ(t.limits.workspace.size(), 4U);
  EXPECT_TRUE(t.limits.workspace_is_box);
  EXPECT_EQ(t.limits.workspace[0], Eigen::Vector2d(-0.5, -0.4));
  EXPECT_EQ(t.limits.workspace[2], Eigen::Vector2d(0.5, 0.3));
  EXPECT_EQ(t.limits.max_speed, 0.4);
  EXPECT_EQ(t.limits.max_angular_speed, 2.0);
  EXPECT_EQ(t.limits.min_gripper_distance, 0.05);

  task["limits"] = {{"max_speed", 0.4}};
  const Task only = parseTask(task.dump());
  EXPECT_TRUE(only.limits.any());
  EXPECT_EQ(only.limits.max_speed, 0.4);
  EXPECT_TRUE(only.limits.workspace.empty());
  EXPECT_FALSE(only.limits.max_angular_speed.has_value());
  EXPECT_FALSE(only.limits.min_gripper_distance.has_value());
}

TEST(TaskLimits, BadFieldsAreNamed) {
  const auto withLimits = [](const json& limits) {
    json task = minimalTask();
    task["limits"] = limits;
    return task.dump();
  };
  expectInputError(withLimits(json::array()), "limits", "must be an object");
  expectInputError(withLimits({{"max_speed", -1.0}}), "limits.max_speed", "must be positive");
  expectInputError(withLimits({{"max_speed", 0.0}}), "limits.max_speed", "must be positive");
  expectInputError(withLimits({{"max_speed", "fast"}}), "limits.max_speed",
                   "must be a number, got the string \"fast\"");
  expectInputError(withLimits({{"max_angular_speed", -2.0}}), "limits.max_angular_speed", "must be positive");
  expectInputError(withLimits({{"min_gripper_distance", -0.01}}), "limits.min_gripper_distance",
                   "must be >= 0");
  expectInputError(withLimits({{"max_sped", 0.4}}), "limits.max_sped", "did you mean \"max_speed\"");
  expectInputError(withLimits({{"workspace", {1.0, 2.0, 3.0}}}), "limits.workspace",
                   "[[xmin, ymin], [xmax, ymax]]");
  expectInputError(withLimits({{"workspace", {{0.0, 0.0}, {1.0}}}}), "limits.workspace[1]",
                   "must be a point");
  expectInputError(withLimits({{"workspace", {{0.0, 0.0}, {1.0, "a"}}}}), "limits.workspace[1][1]",
                   "must be a number, got the string \"a\"");
  expectInputError(withLimits({{"workspace", {{0.5, 0.0}, {0.5, 1.0}}}}), "limits.workspace",
                   "xmin must be less than xmax");
  expectInputError(withLimits({{"workspace", {{0.0, 2.0}, {1.0, 1.0}}}}), "limits.workspace",
                   "ymin must be less than ymax");
  json task = minimalTask();
  task["limit"] = {{"max_speed", 0.4}};
  expectInputError(task.dump(), "limit", "did you mean \"limits\"");
}

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

TEST(TaskModel, FullByDefault) {
  const Task task = parseTask(minimalTask().dump());
  EXPECT_EQ(task.model.kind, ModelKind::kFull);
  EXPECT_EQ(task.dynamics().kind(), ModelKind::kFull);
  EXPECT_EQ(task.planningTask().model.kind, ModelKind::kFull);
}

TEST(TaskModel, AbstractedDefaultsToThePriorWorksStepNoMppiAndDampingMuOverD) {
  json t = minimalTask();
  t["model"] = "abstracted";
  t["rod"] = {{"friction", 0.2}, {"friction_smoothing", 0.1}};
  const Task task = parseTask(t.dump());
  EXPECT_EQ(task.model.kind, ModelKind::kAbstracted);
  EXPECT_EQ(task.schedule_settings.dt, 0.05);  // refused as unstable by the full model (next test)
  EXPECT_EQ(task.mppi.iterations, 0);
  EXPECT_DOUBLE_EQ(task.model.damping, 2.0);
  EXPECT_EQ(task.dynamics().kind(), ModelKind::kAbstracted);
  EXPECT_EQ(task.dynamics().dt(), 0.05);
  EXPECT_EQ(task.planningTask().model.kind, ModelKind::kAbstracted);
  EXPECT_TRUE(task.warnings.empty());
  t["model"] = "full";
  t["dt"] = 0.05;
  expectInputError(t.dump(), "dt", "unstable");
}

TEST(TaskModel, AbstractedSettingsAreRead) {
  json t = minimalTask();
  t["model"] = "abstracted";
  t["dt"] = 0.01;
  t["abstracted"] = {{"damping", 3.5}, {"newton_tolerance", 1e-11}, {"newton_max_iterations", 80}};
  const Task task = parseTask(t.dump());
  EXPECT_EQ(task.schedule_settings.dt, 0.01);
  EXPECT_EQ(task.model.damping, 3.5);
  EXPECT_EQ(task.model.implicit.tolerance, 1e-11);
  EXPECT_EQ(task.model.implicit.max_iterations, 80);
  // The dynamics step as the abstracted model with this damping (it acts on a moving rope).
  const Rod rod = Rod::restingIn(task.material, task.nominal);
  RodState in(task.num_masses);
  in.x = task.nominal;
  in.v.row(1).setConstant(0.1);
  const auto stepped = [&](const Dynamics& dynamics) {
    RodState out(task.num_masses);
    DynamicsData data(task.num_masses);
    EXPECT_EQ(dynamics.step(rod, in, {}, out, data), StepStatus::kOk);
    return out.x;
  };
  const Eigen::Matrix2Xd x = stepped(task.dynamics());
  EXPECT_EQ(x, stepped(ImplicitEuler::abstracted(0.01, 3.5, task.model.implicit)));
  EXPECT_NE(x, stepped(ImplicitEuler::abstracted(0.01, 2.0, task.model.implicit)));
}

TEST(TaskModel, AbstractedSettingsWithTheFullModelAreIgnoredWithAWarning) {
  json t = minimalTask();
  t["abstracted"] = {{"damping", 3.5}};
  const Task task = parseTask(t.dump());
  EXPECT_EQ(task.model.kind, ModelKind::kFull);
  ASSERT_EQ(task.warnings.size(), 1U);
  EXPECT_NE(task.warnings[0].find("abstracted: ignored"), std::string::npos);
}

TEST(TaskLimits, PolygonArmsWeightsAndMarginsAreRead) {
  json task = minimalTask();
  // A clockwise polygon is stored counter-clockwise.
  task["limits"] = {{"workspace", {{-0.5, -0.4}, {-0.5, 0.3}, {0.5, 0.3}, {0.6, -0.4}}},
                    {"max_acceleration", 3.0},
                    {"max_gripper_distance", 0.3},
                    {"arms",
                     {{{"name", "left"}, {"base", {-0.2, -0.5}}, {"max_reach", 0.8}},
                      {{"name", "right"},
                       {"base", {0.2, -0.5}},
                       {"min_reach", 0.1},
                       {"max_reach", 0.8},
                       {"sector", {0.2, 2.5}}}}},
                    {"weights", {{"speed", 5.0}}},
                    {"rate_margin", 0.1},
                    {"distance_margin", 0.01}};
  const Task t = parseTask(task.dump());
  ASSERT_EQ(t.limits.workspace.size(), 4U);
  EXPECT_FALSE(t.limits.workspace_is_box);
  EXPECT_EQ(t.limits.workspace[0], Eigen::Vector2d(0.6, -0.4));  // reversed
  EXPECT_EQ(distanceOutside(t.limits.workspace, Eigen::Vector2d(0.0, 0.0)), 0.0);
  EXPECT_NEAR(distanceOutside(t.limits.workspace, Eigen::Vector2d(0.0, 0.5)), 0.2, 1e-12);
  EXPECT_EQ(t.limits.max_acceleration, 3.0);
  EXPECT_EQ(t.limits.max_gripper_distance, 0.3);
  ASSERT_EQ(t.limits.arms.size(), 2U);
  EXPECT_EQ(t.limits.arms[0].name, "left");
  EXPECT_EQ(t.limits.arms[0].min_reach, 0.0);
  EXPECT_FALSE(t.limits.arms[0].sector.has_value());
  ASSERT_TRUE(t.limits.arms[1].sector.has_value());
  EXPECT_EQ((*t.limits.arms[1].sector)[1], 2.5);
  EXPECT_EQ(t.limits.weights.speed, 5.0);
  EXPECT_EQ(t.limits.weights.reach, LimitWeights{}.reach);
  EXPECT_EQ(t.limits.rate_margin, 0.1);
  EXPECT_EQ(t.limits.distance_margin, 0.01);
  EXPECT_EQ(t.sequences.size(), 64U) << "both arms reach the whole rope";
}

TEST(TaskLimits, NewFieldsAreValidatedAndNamed) {
  const auto withLimits = [](const json& limits) {
    json task = minimalTask();
    task["limits"] = limits;
    return task.dump();
  };
  const json arm = {{"name", "a"}, {"base", {0.0, -0.3}}, {"max_reach", 1.0}};
  expectInputError(withLimits({{"workspace", {{0.0, 0.0}, {1.0, 0.0}, {0.2, 0.2}, {0.0, 1.0}}}}),
                   "limits.workspace", "must be convex");
  expectInputError(withLimits({{"workspace", {{0.0, 0.0}, {1.0, 0.0}, {2.0, 0.0}}}}), "limits.workspace",
                   "no area");
  expectInputError(withLimits({{"max_acceleration", -1.0}}), "limits.max_acceleration", "must be positive");
  expectInputError(withLimits({{"min_gripper_distance", 0.3}, {"max_gripper_distance", 0.2}}),
                   "limits.max_gripper_distance", "must be more than limits.min_gripper_distance");
  expectInputError(withLimits({{"arms", json::array()}}), "limits.arms", "must be a list of arms");
  expectInputError(withLimits({{"arms", {{{"name", "a"}, {"base", {0.0, 0.0}}}}}}),
                   "limits.arms[0].max_reach", "is required");
  expectInputError(withLimits({{"arms", {{{"name", "a"}, {"max_reach", 1.0}}}}}), "limits.arms[0].base",
                   "is required");
  expectInputError(withLimits({{"arms", {{{"name", "a"}, {"base", {0.0}}, {"max_reach", 1.0}}}}}),
                   "limits.arms[0].base", "must be a point");
  json inner = arm;
  inner["min_reach"] = 2.0;
  expectInputError(withLimits({{"arms", {inner}}}), "limits.arms[0].min_reach",
                   "must be less than max_reach");
  json sector = arm;
  sector["sector"] = {1.0, 0.5};
  expectInputError(withLimits({{"arms", {sector}}}), "limits.arms[0].sector", "counter-clockwise");
  json typo = arm;
  typo["max_rech"] = 1.0;
  expectInputError(withLimits({{"arms", {typo}}}), "limits.arms[0].max_rech", "did you mean \"max_reach\"");
  expectInputError(withLimits({{"arms", {arm, arm}}}), "limits.arms[1].name", "names two arms");
  expectInputError(withLimits({{"weights", {{"sped", 1.0}}}}), "limits.weights.sped",
                   "did you mean \"speed\"");
  expectInputError(withLimits({{"weights", {{"speed", -1.0}}}}), "limits.weights.speed", "must be >= 0");
  expectInputError(withLimits({{"rate_margin", 0.9}}), "limits.rate_margin",
                   "must be between 0 and 0.5, got 0.9");
}

// grasps.from_rest follows limits.max_acceleration unless the task says otherwise.
TEST(TaskLimits, AnAccelerationLimitMakesEveryStepStartAndEndAtRest) {
  json task = minimalTask();
  EXPECT_FALSE(parseTask(task.dump()).schedule_settings.from_rest);
  task["limits"] = {{"max_acceleration", 3.0}};
  const Task limited = parseTask(task.dump());
  EXPECT_TRUE(limited.schedule_settings.from_rest);
  EXPECT_TRUE(limited.schedule(limited.sequences.front()).fromRest());
  // A plan runs under the task's schedule settings (its own pieces and settle): the solvers'
  // parametrization when it is replanned.
  Plan plan;
  plan.sequence = limited.sequences.front();
  plan.durations.assign(plan.sequence.size(), limited.duration);
  plan.pieces = 1;
  plan.theta =
      Eigen::VectorXd::Zero(ControlSchedule(plan.sequence, plan.durations, 1, 1e-3).parameterCount());
  const ControlSchedule planned = plan.schedule(limited);
  EXPECT_TRUE(planned.fromRest());
  EXPECT_EQ(planned.pieces(), 1);
  EXPECT_EQ(
      planned.parametrization().freeParameterCount(),
      planned.parameterCount() / ControlSchedule::kCoefficients * ControlParametrization::freePerBlock(1));
  task["grasps"] = {{"from_rest", false}};
  EXPECT_FALSE(parseTask(task.dump()).schedule_settings.from_rest);
  task["limits"] = json::object();
  task["grasps"] = {{"from_rest", true}};
  EXPECT_TRUE(parseTask(task.dump()).schedule_settings.from_rest);
  task["grasps"] = {{"from_rest", 1}};
  expectInputError(task.dump(), "grasps.from_rest", "must be true or false");
}

TEST(TaskLimits, SequencesNoArmCanExecuteAreSkippedAndNoneLeftIsRefused) {
  json task = minimalTask();  // the rope lies along x from −0.19 to 0.19 m
  // One arm that reaches only the rope's left half: every sequence with a right-half point goes.
  task["limits"] = {{"arms", {{{"name", "left"}, {"base", {-0.19, -0.1}}, {"max_reach", 0.2}}}}};
  const Task t = parseTask(task.dump());
  // Default points 0, 6, 12, 18 at x = −0.18, −0.06, 0.06, 0.18: only 0 and 6 are in reach.
  EXPECT_EQ(t.sequences.size(), 8U);
  for (const GraspSequence& sequence : t.sequences) {
    for (const GraspStep& step : sequence) EXPECT_LE(step.points[0], 6);
  }
  bool warned = false;
  for (const std::string& w : t.warnings)
    warned = warned || w.find("56 of the 64 grasp sequences") != std::string::npos;
  EXPECT_TRUE(warned);
  task["limits"] = {{"arms", {{{"name", "far"}, {"base", {5.0, 5.0}}, {"max_reach", 0.5}}}}};
  expectInputError(task.dump(), "limits.arms", "no grasp sequence can be executed");
}

// examples/yumi_s_shape.json: the rope's right end lies out of the right arm's reach, so the left
// arm takes it, and with the right arm alone no sequence that grasps it is left.
TEST(TaskLimits, DualArmExampleHasTheRopesRightEndOutOfTheRightArmsReach) {
  const Task t = loadTask(std::filesystem::path(DLOPLAN_SOURCE_DIR) / "examples/yumi_s_shape.json");
  ASSERT_EQ(t.limits.arms.size(), 2U);
  const Arm& left = t.limits.arms[0];
  const Arm& right = t.limits.arms[1];
  ASSERT_EQ(right.name, "right");
  const Eigen::Vector2d end = graspFramePosition(t.nominal, 18);  // (0.18, 0)
  EXPECT_GT(reachExcess(right, end), 0.008) << "0.9 cm beyond the right arm's 0.48 m, and outside its sector";
  EXPECT_LT(reachExcess(left, end), -0.05);
  EXPECT_EQ(t.sequences.size(), 64U) << "both arms together reach every grasp point";
  const std::optional<ArmAssignment> assigned = assignArms(t.limits, {GraspStep{{18}}}, t.nominal);
  ASSERT_TRUE(assigned);
  EXPECT_EQ(assigned->arms[0][0], 0) << "the left arm";

  RobotLimits right_only = t.limits;
  right_only.arms = {right};
  std::string why;
  EXPECT_FALSE(assignArms(right_only, {GraspStep{{18}}}, t.nominal, &why));
  EXPECT_NE(why.find("out of every arm's reach"), std::string::npos) << why;
}

}  // namespace
}  // namespace dloplan
