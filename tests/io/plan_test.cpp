#include "dloplan/io/plan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/task.hpp"

namespace dloplan {
namespace {

using nlohmann::json;

const std::filesystem::path kSource = DLOPLAN_SOURCE_DIR;

// A valid plan: steps [0] and the bimanual [6, 12], 2 pieces, all coefficients zero.
json basePlan() {
  const json piece = json::array({0.0, 0.0, 0.0, 0.0});
  const json channel = json::array({piece, piece});
  const json gripper = json::array({channel, channel, channel});
  json plan = json::object();
  plan["sequence"] = json::parse("[[0], [6, 12]]");
  plan["duration"] = 1.0;
  plan["pieces"] = 2;
  plan["controls"] = json::array({json::array({gripper}), json::array({gripper, gripper})});
  return plan;
}

Task straightTask() {
  json points = json::array();
  for (int i = 0; i < 20; ++i) points.push_back({0.02 * i, 0.0});
  return parseTask(json{{"initial", points}, {"target", points}}.dump());
}

TEST(PlanFile, RoundTripIsExact) {
  Plan plan;
  plan.sequence = {GraspStep{{0}}, GraspStep{{6, 12}}, GraspStep{{18}}};
  plan.durations = {0.5, 0.25, 0.75};
  plan.pieces = 3;
  plan.settle = 0.25;
  plan.complete = false;
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  plan.theta.resize((1 + 2 + 1) * 3 * 3 * 4);
  for (Eigen::Index i = 0; i < plan.theta.size(); ++i)
    plan.theta(i) = normal(rng) * std::pow(10.0, static_cast<double>(i % 9) - 4);
  plan.theta(0) = 1.0 / 3.0;
  plan.theta(1) = -0.0;
  plan.theta(2) = 5e-324;  // smallest subnormal

  const std::string text = planToJson(plan);
  // Steps of different durations are written one per step; one for all as today's "duration".
  EXPECT_EQ(json::parse(text)["durations"], json({0.5, 0.25, 0.75}));
  EXPECT_FALSE(json::parse(text).contains("duration"));
  Plan uniform = plan;
  uniform.durations.assign(3, 0.5);
  EXPECT_EQ(json::parse(planToJson(uniform))["duration"], 0.5);
  EXPECT_FALSE(json::parse(planToJson(uniform)).contains("durations"));
  EXPECT_EQ(parsePlan(planToJson(uniform)).durations, uniform.durations);
  const Plan back = parsePlan(text);
  EXPECT_EQ(back.sequence, plan.sequence);
  EXPECT_EQ(back.durations, plan.durations);
  EXPECT_EQ(back.pieces, plan.pieces);
  ASSERT_TRUE(back.settle.has_value());
  EXPECT_EQ(*back.settle, 0.25);
  EXPECT_FALSE(back.complete);
  EXPECT_FALSE(back.stats.has_value());  // written as {}, read as none
  EXPECT_EQ(json::parse(planToJson(back))["stats"], json::object());
  ASSERT_EQ(back.theta.size(), plan.theta.size());
  for (Eigen::Index i = 0; i < plan.theta.size(); ++i)
    EXPECT_EQ(back.theta(i), plan.theta(i)) << "theta " << i;
}

// A record with every field set, none of them at its default.
PlanStats fullStats() {
  PlanStats s;
  s.cost = 1.0 / 3.0;
  s.coarse_cost = 2.5;
  s.terms = CostTerms{0.1, 0.2, 0.3, 0.4, 0.5};
  s.chosen = 1;
  s.coarse_seconds = 1.5;
  s.refine_seconds = 2.25;
  s.total_seconds = 3.75;
  s.rollout_mass_steps = 123456789012.0;
  s.threads = 7;
  s.seed = 9007199254740993ULL;  // beyond a double's whole numbers
  s.systems = 8;
  s.refine_systems = 12;
  s.validation_systems = 16;
  s.version = "1.2.3";
  s.warnings = {"a warning", "another"};
  SequenceStats coarse;
  coarse.index = 0;
  coarse.sequence = {GraspStep{{0}}, GraspStep{{6, 12}}};
  coarse.initial_cost = 10.0;
  coarse.cost = 4.0;
  coarse.mppi.emplace();
  coarse.mppi->best_cost = {9.0, 5.0, 4.0};
  coarse.mppi->mean_cost = {9.5, std::numeric_limits<double>::quiet_NaN(), 4.5};  // written null
  coarse.mppi->effective_samples = {3.0, 2.0, 1.5};
  coarse.mppi->initial_cost = 10.0;
  coarse.mppi->final_cost = 4.0;
  coarse.mppi->seconds = 0.75;
  coarse.mppi->mass_steps = 1e9;
  coarse.mppi->samples = 384;
  coarse.mppi->diverged = 2;
  coarse.mppi->early_iterations = 2;
  coarse.mppi->early_systems = 3;
  s.sequences.push_back(coarse);
  SequenceStats refined = coarse;
  refined.index = 1;
  refined.sequence = {GraspStep{{18}}};
  refined.refine.emplace();
  GaussNewtonSummary& r = *refined.refine;
  r.termination = Termination::kPaused;
  r.message = "paused after 2 iterations";
  r.initial_cost = 4.0;
  r.final_cost = 1.0 / 3.0;
  r.final_gradient_norm = 1e-4;
  r.final_terms = CostTerms{0.1, 0.2, 0.3, 0.4, 0.5};
  r.total_seconds = 2.0;
  r.derivative_seconds = 1.25;
  r.trial_seconds = 0.5;
  r.trials = 3;
  r.diverged_trials = 1;
  r.derivative_evaluations = 2;
  r.iterations = {GaussNewtonIteration{1, 2.0, 0.5, 0.25, 1e-3, 2, 1.0},
                  GaussNewtonIteration{2, 1.0 / 3.0, 0.1, 0.05, 1e-4, 1, 2.0}};
  refined.validation_cost = 0.5;
  refined.validation_costs = {0.7, 0.6, 0.5};
  refined.kept_iteration = 2;
  s.sequences.push_back(refined);
  s.memory_estimate_bytes = 1.5e8;
  s.memory_peak_bytes = 123456789;
  s.replan = ReplanStats{1, true, true, "from the earlier frame", 0.004, 0.05, 2e-3, 6, 0.03};
  return s;
}

TEST(PlanFile, StatsRoundTripExactly) {
  Plan plan = parsePlan(basePlan().dump());
  plan.stats = fullStats();
  const std::string text = planToJson(plan);
  const Plan back = parsePlan(text);
  EXPECT_EQ(planToJson(back), text);
  ASSERT_TRUE(back.stats.has_value());
  const PlanStats& s = *back.stats;
  EXPECT_EQ(s.cost, 1.0 / 3.0);
  ASSERT_TRUE(s.coarse_cost && s.terms && s.threads && s.memory_estimate_bytes && s.memory_peak_bytes);
  EXPECT_EQ(*s.coarse_cost, 2.5);
  EXPECT_EQ(s.terms->fold, 0.5);
  EXPECT_EQ(*s.threads, 7);
  EXPECT_EQ(s.seed, 9007199254740993ULL);
  EXPECT_EQ(s.rollout_mass_steps, 123456789012.0);
  EXPECT_EQ(*s.memory_peak_bytes, 123456789U);
  EXPECT_EQ(s.warnings, fullStats().warnings);
  ASSERT_EQ(s.sequences.size(), 2U);
  EXPECT_EQ(s.sequences[0].sequence, fullStats().sequences[0].sequence);
  EXPECT_FALSE(s.sequences[0].refine.has_value());
  EXPECT_FALSE(s.sequences[0].validation_cost.has_value());
  ASSERT_TRUE(s.sequences[0].mppi.has_value());
  EXPECT_EQ(s.sequences[0].mppi->samples, 384);
  EXPECT_EQ(s.sequences[0].mppi->early_iterations, 2);
  EXPECT_EQ(s.sequences[0].mppi->early_systems, 3);
  EXPECT_TRUE(std::isnan(s.sequences[0].mppi->mean_cost[1]));
  ASSERT_TRUE(s.sequences[1].refine.has_value());
  const GaussNewtonSummary& r = *s.sequences[1].refine;
  EXPECT_EQ(r.termination, Termination::kPaused);
  EXPECT_EQ(r.message, "paused after 2 iterations");
  ASSERT_EQ(r.iterations.size(), 2U);
  EXPECT_EQ(r.iterations[1].cost, 1.0 / 3.0);
  EXPECT_EQ(r.iterations[1].trials, 1);
  EXPECT_EQ(s.sequences[1].validation_costs.size(), 3U);
  EXPECT_EQ(s.sequences[1].kept_iteration, 2);
  ASSERT_TRUE(s.replan.has_value());
  EXPECT_EQ(s.replan->velocity, "from the earlier frame");
  EXPECT_TRUE(s.replan->flipped);
  EXPECT_EQ(s.replan->perturbation_std, 0.05);
  EXPECT_EQ(s.replan->rest_perturbation_std, 0.03);
}

// Issue 16: the beam search's stages under stats.beam, read back as written; a plan of the
// exhaustive search has none.
TEST(PlanFile, BeamStagesRoundTrip) {
  Plan plan = parsePlan(basePlan().dump());
  plan.stats = fullStats();
  EXPECT_FALSE(json::parse(planToJson(plan))["stats"].contains("beam"));
  BeamStage stage;
  stage.length = 2;
  stage.iterations = 10;
  stage.prefixes = {{GraspStep{{0}}, GraspStep{{6}}}, {GraspStep{{0, 12}}, GraspStep{{6}}}};
  stage.costs = {1.5, 0.25};
  stage.kept = {1};
  stage.seconds = 0.5;
  plan.stats->beam = {stage};
  const std::string text = planToJson(plan);
  const Plan back = parsePlan(text);
  EXPECT_EQ(planToJson(back), text);
  ASSERT_EQ(back.stats->beam.size(), 1U);
  const BeamStage& b = back.stats->beam.front();
  EXPECT_EQ(b.length, 2);
  EXPECT_EQ(b.iterations, 10);
  EXPECT_EQ(b.prefixes, stage.prefixes);
  EXPECT_EQ(b.costs, stage.costs);
  EXPECT_EQ(b.kept, stage.kept);
  EXPECT_EQ(b.seconds, 0.5);
  EXPECT_EQ(json::parse(text)["stats"]["beam"][0]["prefixes"][1], json::parse("[[0, 12], [6]]"));
}

TEST(PlanFile, StatsAreWrittenUnderTheDocumentedKeys) {
  Plan plan = parsePlan(basePlan().dump());
  plan.stats = fullStats();
  plan.stats->coarse_seconds = std::numeric_limits<double>::quiet_NaN();  // not recorded
  plan.stats->threads.reset();
  const json stats = json::parse(planToJson(plan))["stats"];
  for (const char* key : {"cost", "coarse_cost", "terms", "chosen", "coarse_seconds", "refine_seconds",
                          "total_seconds", "rollout_mass_steps", "seed", "systems", "refine_systems",
                          "validation_systems", "version", "warnings", "sequences", "memory", "replan"}) {
    EXPECT_TRUE(stats.contains(key)) << key;
  }
  EXPECT_FALSE(stats.contains("threads"));
  EXPECT_TRUE(stats["coarse_seconds"].is_null());
  EXPECT_EQ(stats["terms"]["total"], 0.1 + 0.2 + 0.3 + 0.4 + 0.5);
  EXPECT_EQ(stats["sequences"][1]["refine"]["termination"], "paused");
  EXPECT_EQ(stats["sequences"][1]["refine"]["seconds"], 2.0);
  EXPECT_EQ(stats["sequences"][1]["validation"]["kept_iteration"], 2);
  EXPECT_EQ(stats["sequences"][0]["mppi"]["mean_cost"][1], json());
  EXPECT_EQ(stats["sequences"][0]["mppi"]["early_iterations"], 2);
  EXPECT_EQ(stats["sequences"][0]["mppi"]["early_systems"], 3);
  EXPECT_FALSE(stats["sequences"][0].contains("validation"));
  // Without early iterations the keys are left out, as before they existed.
  plan.stats->sequences[0].mppi->early_iterations = 0;
  EXPECT_FALSE(json::parse(planToJson(plan))["stats"]["sequences"][0]["mppi"].contains("early_iterations"));
}

// Stats are informational: what another writer left out or typed otherwise reads as absent.
TEST(PlanFile, ForeignStatsReadAsAbsent) {
  json text = basePlan();
  text["stats"] = json::parse(R"({"cost": "low", "sequences": [{"index": 3, "mppi": {"best_cost": [1, "x"]}}],
                                 "extra": true})");
  const Plan plan = parsePlan(text.dump());
  ASSERT_TRUE(plan.stats.has_value());
  EXPECT_TRUE(std::isnan(plan.stats->cost));
  EXPECT_EQ(plan.stats->chosen, -1);
  ASSERT_EQ(plan.stats->sequences.size(), 1U);
  EXPECT_EQ(plan.stats->sequences[0].index, 3);
  ASSERT_TRUE(plan.stats->sequences[0].mppi.has_value());
  ASSERT_EQ(plan.stats->sequences[0].mppi->best_cost.size(), 2U);
  EXPECT_TRUE(std::isnan(plan.stats->sequences[0].mppi->best_cost[1]));
  text["stats"] = 5;
  EXPECT_FALSE(parsePlan(text.dump()).stats.has_value());
}

TEST(PlanFile, ThetaFollowsStepGripperChannelPieceOrder) {
  json plan_json = basePlan();
  plan_json["controls"][1][1][2][1] = json::array({1.0, 2.0, 3.0, 4.0});  // step 1, gripper 1, ω, piece 1
  const Plan plan = parsePlan(plan_json.dump());
  const ControlSchedule schedule = plan.schedule(straightTask());
  ASSERT_EQ(plan.theta.size(), schedule.parameterCount());
  const int at = schedule.offset(1, 1, 2, 1);
  for (int a = 0; a < 4; ++a) EXPECT_EQ(plan.theta(at + a), a + 1.0);
  EXPECT_EQ(plan.theta.sum(), 10.0);
}

TEST(PlanFile, HandWrittenExampleLoadsAndFitsItsTask) {
  const Plan plan = loadPlan(kSource / "examples/plans/s_shape_hand.json");
  const GraspSequence expected = {GraspStep{{0}}, GraspStep{{18}}, GraspStep{{6}}};
  EXPECT_EQ(plan.sequence, expected);
  EXPECT_EQ(plan.pieces, 1);
  EXPECT_EQ(plan.durations, std::vector<double>(3, 1.0));
  EXPECT_FALSE(plan.settle.has_value());
  ASSERT_EQ(plan.theta.size(), 3 * 3 * 4);
  EXPECT_EQ(plan.theta(0), 0.10);          // step 0 vx a0
  EXPECT_EQ(plan.theta(2 * 12 + 8), 0.5);  // step 2 ω a0
  const ControlSchedule schedule = plan.schedule(loadTask(kSource / "examples/s_shape.json"));
  EXPECT_EQ(schedule.numTimeSteps(), 3000);
}

// ---- Validation --------------------------------------------------------------------------

struct Case {
  const char* name;
  std::function<void(json&)> mutate;
  const char* field;
  const char* message;
};

const std::vector<Case> kCases = {
    {"WrongStepCount", [](json& p) { p["controls"].erase(1); }, "controls", "list of 2 grasp steps"},
    {"ControlsNotAList", [](json& p) { p["controls"] = 0; }, "controls", "list of 2 grasp steps"},
    {"WrongGripperCount", [](json& p) { p["controls"][1].erase(0); }, "controls[1]", "list of 2 grippers"},
    {"WrongChannelCount", [](json& p) { p["controls"][1][0].erase(2); }, "controls[1][0]",
     "list of 3 channels"},
    {"WrongPieceCount", [](json& p) { p["controls"][1][0][2].erase(1); }, "controls[1][0][2]",
     "list of 2 pieces"},
    {"WrongCoefficientCount", [](json& p) { p["controls"][1][0][2][1].erase(3); }, "controls[1][0][2][1]",
     "list of 4 coefficients"},
    {"CoefficientNotANumber", [](json& p) { p["controls"][1][1][0][1][3] = "x"; }, "controls[1][1][0][1][3]",
     "must be a number"},
    {"MissingSequence", [](json& p) { p.erase("sequence"); }, "sequence", "is required"},
    {"MissingDuration", [](json& p) { p.erase("duration"); }, "duration", "is required"},
    {"MissingPieces", [](json& p) { p.erase("pieces"); }, "pieces", "is required"},
    {"MissingControls", [](json& p) { p.erase("controls"); }, "controls", "is required"},
    {"UnknownKey", [](json& p) { p["duraton"] = 1.0; }, "duraton", "did you mean \"duration\""},
    {"EmptySequence", [](json& p) { p["sequence"] = json::array(); }, "sequence", "non-empty list"},
    {"StepWithThreePoints",
     [](json& p) {
       p["sequence"][1] = json::array({0, 6, 12});
     },
     "sequence[1]", "1 or 2 grasp points"},
    {"BimanualPairsOverlap",
     [](json& p) {
       p["sequence"][1] = json::array({3, 4});
     },
     "sequence[1]", "differ by 2 or more"},
    {"PointNotAnInteger", [](json& p) { p["sequence"][0][0] = 1.5; }, "sequence[0][0]", "whole number"},
    {"NegativePoint", [](json& p) { p["sequence"][0][0] = -1; }, "sequence[0][0]", "between 0 and"},
    {"DurationNotPositive", [](json& p) { p["duration"] = 0; }, "duration", "must be positive"},
    {"PiecesZero", [](json& p) { p["pieces"] = 0; }, "pieces", "between 1 and 64"},
    {"DurationAndDurations",
     [](json& p) {
       p["durations"] = {1.0, 2.0};
     },
     "durations", "either \"duration\""},
    {"DurationsOnePerStep",
     [](json& p) {
       p.erase("duration");
       p["durations"] = {1.0};
     },
     "durations", "a list of 2 durations"},
    {"DurationsNotPositive",
     [](json& p) {
       p.erase("duration");
       p["durations"] = {1.0, -2.0};
     },
     "durations[1]", "must be a positive number"},
    {"NegativeSettle", [](json& p) { p["settle"] = -1; }, "settle", "between 0 and"},
};

class PlanValidation : public testing::TestWithParam<Case> {};

TEST_P(PlanValidation, RejectsWithFieldAndReason) {
  json plan = basePlan();
  ASSERT_NO_THROW((void)parsePlan(plan.dump()));
  GetParam().mutate(plan);
  try {
    (void)parsePlan(plan.dump());
    ADD_FAILURE() << "no InputError; expected one naming " << GetParam().field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), GetParam().field) << e.what();
    EXPECT_NE(std::string(e.what()).find(GetParam().message), std::string::npos) << e.what();
  }
}

std::string caseName(const testing::TestParamInfo<Case>& info) {
  return info.param.name;
}

INSTANTIATE_TEST_SUITE_P(PlanRules, PlanValidation, testing::ValuesIn(kCases), caseName);

TEST(PlanSchedule, RefusesAGraspPointOutsideTheTasksRod) {
  json plan_json = basePlan();
  plan_json["sequence"][1] = json::array({6, 19});  // 20 masses: points 0 to 18
  const Plan plan = parsePlan(plan_json.dump());
  try {
    (void)plan.schedule(straightTask());
    ADD_FAILURE() << "point 19 accepted on a rod of 20 masses";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "sequence[1][1]");
    EXPECT_NE(std::string(e.what()).find("outside the task's rod of 20 masses"), std::string::npos)
        << e.what();
  }
}

TEST(PlanSchedule, RefusesADurationThatIsNotWholeTimeSteps) {
  json plan_json = basePlan();
  plan_json["duration"] = 0.0105;  // 10.5 steps of 1 ms
  const Plan plan = parsePlan(plan_json.dump());
  try {
    (void)plan.schedule(straightTask());
    ADD_FAILURE() << "duration 0.0105 s accepted with dt 1 ms";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "duration");
    EXPECT_NE(std::string(e.what()).find("not a whole number of time steps"), std::string::npos) << e.what();
  }
}

TEST(PlanSchedule, SettleDefaultsToTheTasksAndThePlansOverrides) {
  const Task task = straightTask();
  json plan_json = basePlan();
  EXPECT_EQ(parsePlan(plan_json.dump()).schedule(task).numTimeSteps(), 2000);
  plan_json["settle"] = 0.5;
  EXPECT_EQ(parsePlan(plan_json.dump()).schedule(task).numTimeSteps(), 2500);
}

TEST(PlanFile, ArmsAreWrittenReadAndMappedToTheTasksArms) {
  json file = basePlan();
  file["arms"] = json::parse(R"([["left"], ["right", "left"]])");
  const Plan plan = parsePlan(file.dump());
  ASSERT_EQ(plan.arms.size(), 2U);
  EXPECT_EQ(plan.arms[1][0], "right");
  EXPECT_EQ(json::parse(planToJson(plan))["arms"], file["arms"]);
  Task task = straightTask();
  EXPECT_TRUE(plan.armAssignment(task).empty()) << "a task without arms";
  Arm left;
  left.name = "left";
  left.max_reach = 1.0;
  Arm right = left;
  right.name = "right";
  task.limits.arms = {left, right};
  const ArmAssignment a = plan.armAssignment(task);
  ASSERT_EQ(a.arms.size(), 2U);
  EXPECT_EQ(a.arms[0][0], 0);
  EXPECT_EQ(a.arms[1][0], 1);
  EXPECT_EQ(a.arms[1][1], 0);
  task.limits.arms[1].name = "other";
  try {
    (void)plan.armAssignment(task);
    ADD_FAILURE() << "an arm the task lacks was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "arms[1][0]");
  }
  file["arms"] = json::parse(R"([["left"], ["right"]])");
  try {
    (void)parsePlan(file.dump());
    ADD_FAILURE() << "one name for a bimanual step accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "arms[1]");
  }
}

}  // namespace
}  // namespace dloplan
