#include "dloplan/planner/planner.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include "dloplan/model/polyline.hpp"
#include "dloplan/mppi/batch_rollout.hpp"

namespace dloplan {
namespace {

// Four sequences on a small rope; short grasps.
PlanningTask smallTask() {
  PlanningTask task;
  task.material.bending_stiffness = 2e-4;
  task.nominal = polylineFromAngles(Eigen::Vector2d::Zero(), Eigen::VectorXd::Constant(7, 0.1),
                                    Eigen::VectorXd::Constant(7, 0.02));
  task.target = task.nominal;
  task.target.row(1).array() += 0.01;
  task.sequences = {{GraspStep{{0}}, GraspStep{{6}}},
                    {GraspStep{{6}}, GraspStep{{0}}},
                    {GraspStep{{3}}, GraspStep{{0}}},
                    {GraspStep{{0, 4}}}};
  task.duration = 0.05;
  task.ensemble = EnsembleOptions{2, 0.2, 3};
  return task;
}

PlannerOptions smallOptions() {
  PlannerOptions options;
  options.mppi.samples = 16;
  options.mppi.iterations = 7;
  options.mppi.sigma = 0.02;
  options.refine.max_iterations = 3;
  return options;
}

TEST(Planner, ExhaustiveSearchRefinesTheSequenceWithTheLowestMppiCost) {
  PlannerOptions options = smallOptions();
  options.screening.candidates = 1;  // the paper's Algorithm 1
  const PlannerSummary summary = plan(smallTask(), options);
  ASSERT_EQ(summary.sequences.size(), 4U);
  for (const SequenceOutcome& o : summary.sequences) {
    EXPECT_TRUE(o.coarse);
    EXPECT_EQ(o.mppi.best_cost.size(), 7U);
  }
  const SequenceOutcome& best = summary.best();
  for (const SequenceOutcome& o : summary.sequences) {
    if (&o != &best) {
      EXPECT_GE(o.cost, best.mppi.final_cost);
      EXPECT_FALSE(o.refined);
    }
  }
  EXPECT_TRUE(best.refined);
  EXPECT_LE(best.cost, best.mppi.final_cost * (1.0 + 1e-4));  // refinement never makes it worse
  EXPECT_GT(summary.rollout_mass_steps, 0.0);
}

// With held-out validation systems the screened candidates are ranked on them: the winner is
// the candidate with the lowest cost on systems it was never optimized over, each screened
// candidate's held-out cost is the mean cost of its screened control on those systems, and the
// refinement runs on its own (larger) ensemble.
TEST(Planner, HeldOutValidationRanksTheScreenedCandidates) {
  PlanningTask task = smallTask();
  task.validation_systems = 6;
  task.refine_systems = 4;
  task.ensemble.perturbation_std = 0.5;
  // The paper's ensemble (copies from mass 0, one material), on which the two rankings of this
  // task disagree.
  task.ensemble.placement = Placement::kFromStart;
  task.ensemble.bending_std = task.ensemble.friction_std = 0.0;
  PlannerOptions options = smallOptions();
  options.refine.max_iterations = 6;
  options.screening = {3, 2};
  std::vector<double> reported;
  const PlannerSummary summary = plan(task, options, [&](const PlannerEvent& e) {
    if (e.kind == PlannerEvent::Kind::kScreened) reported.push_back(e.validation_cost);
  });
  ASSERT_EQ(reported.size(), 3U);
  double lowest = std::numeric_limits<double>::infinity();
  int screened = 0;
  for (const SequenceOutcome& o : summary.sequences) {
    if (!o.refined) {
      EXPECT_TRUE(std::isnan(o.validation_cost));
      continue;
    }
    ++screened;
    ASSERT_TRUE(std::isfinite(o.validation_cost));
    lowest = std::min(lowest, o.validation_cost);
  }
  EXPECT_EQ(screened, 3);
  const SequenceOutcome& winner = summary.best();
  EXPECT_EQ(winner.validation_cost, lowest);
  // The held-out cost is that of the screened control (the winner's: after its 2 screening
  // iterations) on the validation systems, which are none of the optimized ones.
  const RobustProblem held_out = task.validationProblem(winner.sequence);
  const RobustProblem optimized = task.refineProblem(winner.sequence);
  ASSERT_EQ(held_out.numSystems(), 6);
  ASSERT_EQ(optimized.numSystems(), 4);
  for (const RodSystem& v : held_out.systems()) {
    for (const RodSystem& o : optimized.systems()) EXPECT_GT((v.initial.x - o.initial.x).norm(), 1e-3);
  }
  // The refinement's ensemble starts with the coarse search's systems.
  const RobustProblem coarse = task.problem(winner.sequence);
  for (int i = 0; i < coarse.numSystems(); ++i) {
    EXPECT_EQ(coarse.systems()[static_cast<std::size_t>(i)].initial.x,
              optimized.systems()[static_cast<std::size_t>(i)].initial.x);
  }
  // Without validation the same candidates are ranked on their own costs.
  task.validation_systems = 0;
  const PlannerSummary plain = plan(task, options);
  for (const SequenceOutcome& o : plain.sequences) EXPECT_TRUE(std::isnan(o.validation_cost));
  // On this task the two rankings disagree: the held-out one changed the choice.
  EXPECT_NE(summary.chosen, plain.chosen);
  for (const SequenceOutcome& o : plain.sequences) {
    if (o.refined && &o != &plain.best()) {
      EXPECT_GE(o.cost, plain.best().refine.iterations[1].cost);
    }
  }
}

// The small task with widely spread systems and held-out ones: its 2 optimized systems overfit.
PlanningTask overfittingTask() {
  PlanningTask task = smallTask();
  task.validation_systems = 6;
  task.ensemble.perturbation_std = 0.3;
  return task;
}

// Twelve Gauss–Newton iterations on the best screened candidate, with no stop but the count.
PlannerOptions twelveIterations() {
  PlannerOptions options = smallOptions();
  options.refine.max_iterations = 12;
  options.refine.function_tolerance = 0.0;
  options.refine.gradient_tolerance = 1e-14;
  options.screening.candidates = 1;
  return options;
}

// Early stopping keeps, of the starting control and every Gauss–Newton iterate, the one with the
// lowest held-out cost; without it the refinement's last iterate is kept.
TEST(Planner, EarlyStoppingKeepsTheIterateWithTheLowestHeldOutCost) {
  PlanningTask task = overfittingTask();
  task.early_stopping = true;
  const PlannerOptions options = twelveIterations();
  const PlannerSummary summary = plan(task, options);
  const SequenceOutcome& best = summary.best();
  ASSERT_EQ(best.validation_costs.size(), best.refine.iterations.size() + 1);
  const auto lowest = std::min_element(best.validation_costs.begin(), best.validation_costs.end());
  EXPECT_EQ(best.kept_iteration, lowest - best.validation_costs.begin());
  // On this task the held-out cost rises again after a few iterations (overfitting).
  EXPECT_LT(best.kept_iteration, static_cast<int>(best.refine.iterations.size()));
  EXPECT_EQ(best.validation_cost, *lowest);
  const RobustProblem held_out = task.validationProblem(best.sequence);
  EXPECT_DOUBLE_EQ(held_out.cost(best.theta), *lowest);
  const double training =
      best.kept_iteration == 0
          ? best.refine.initial_cost
          : best.refine.iterations[static_cast<std::size_t>(best.kept_iteration) - 1].cost;
  EXPECT_EQ(best.cost, training);
  EXPECT_DOUBLE_EQ(task.refineProblem(best.sequence).cost(best.theta), training);

  task.early_stopping = false;
  const PlannerSummary last = plan(task, options);
  EXPECT_EQ(last.best().kept_iteration, static_cast<int>(last.best().refine.iterations.size()));
  EXPECT_EQ(last.best().cost, last.best().refine.final_cost);
  EXPECT_DOUBLE_EQ(held_out.cost(last.best().theta), last.best().validation_cost);
  EXPECT_LE(best.validation_cost, last.best().validation_cost);
}

// Ensemble growth: on a task whose 2 optimized systems overfit (the held-out cost is above the
// cost), the validation systems join the refined ones, and a fresh draw of validation systems
// judges the result.
TEST(Planner, EnsembleGrowthRefinesOnTheHeldOutSystemsWhenTheyCostMore) {
  PlanningTask task = overfittingTask();
  task.growth_rounds = 0;
  const PlannerOptions options = twelveIterations();
  const PlannerSummary plain = plan(task, options);
  const SequenceOutcome& before = plain.best();
  EXPECT_TRUE(before.growth.empty());
  ASSERT_GT(before.validation_cost, 1.2 * before.cost) << "the task overfits its 2 systems";

  task.growth_ratio = 1.2;
  task.growth_rounds = 2;
  const PlannerSummary grown = plan(task, options);
  const SequenceOutcome& after = grown.best();
  ASSERT_FALSE(after.growth.empty());
  const EnsembleGrowth& first = after.growth.front();
  EXPECT_EQ(first.systems, 2 + 6);
  // Round 1 starts from the plan without growth, judged on validation draw 1.
  EXPECT_DOUBLE_EQ(task.validationProblem(before.sequence, {}, 1).cost(before.theta),
                   first.validation_before);
  int kept = 0;
  for (const EnsembleGrowth& g : after.growth) {
    if (!g.kept) break;
    EXPECT_LT(g.validation_after, g.validation_before);
    ++kept;
  }
  // Kept rounds come first and stop at the first that is not; a later round adds another draw.
  EXPECT_LE(after.growth.size(), static_cast<std::size_t>(kept) + 1) << "a round after one that was not kept";
  EXPECT_GE(kept, 1) << "on this task the held-out systems help";
  if (after.growth.size() == 2) {
    EXPECT_EQ(after.growth[1].systems, 2 + 12);
  }
  if (kept > 0) {
    // The plan's cost is over the grown systems and its held-out cost on the last kept draw.
    EXPECT_DOUBLE_EQ(task.grownProblem(after.sequence, {}, kept).cost(after.theta), after.cost);
    EXPECT_DOUBLE_EQ(task.validationProblem(after.sequence, {}, kept).cost(after.theta),
                     after.validation_cost);
  } else {
    EXPECT_EQ(after.theta, before.theta);
  }

  // Below the ratio nothing grows: the plan is the one without growth.
  task.growth_ratio = 1e6;
  const PlannerSummary high = plan(task, options);
  EXPECT_TRUE(high.best().growth.empty());
  EXPECT_EQ(high.best().theta, before.theta);
}

TEST(Planner, ScreensTheBestFewSequencesAndRefinesTheBestOfThem) {
  PlanningTask task = smallTask();
  task.validation_systems = 0;  // ranked on the optimized systems' costs
  PlannerOptions options = smallOptions();
  options.refine.max_iterations = 8;
  options.refine.function_tolerance = 0.0;
  options.refine.gradient_tolerance = 1e-12;
  options.screening = {3, 2};
  std::vector<int> screened_order;
  const PlannerSummary summary = plan(task, options, [&](const PlannerEvent& e) {
    if (e.kind == PlannerEvent::Kind::kScreened) {
      EXPECT_EQ(e.candidate, static_cast<int>(screened_order.size()));
      EXPECT_EQ(e.num_candidates, 3);
      screened_order.push_back(e.sequence);
    }
  });
  ASSERT_EQ(summary.sequences.size(), 4U);
  // The candidates are the three lowest MPPI costs, screened best first.
  ASSERT_EQ(screened_order.size(), 3U);
  for (std::size_t c = 0; c + 1 < screened_order.size(); ++c) {
    EXPECT_LE(summary.sequences[static_cast<std::size_t>(screened_order[c])].mppi.final_cost,
              summary.sequences[static_cast<std::size_t>(screened_order[c + 1])].mppi.final_cost);
  }
  const SequenceOutcome& winner = summary.best();
  ASSERT_TRUE(winner.refined);
  ASSERT_GE(winner.refine.iterations.size(), 2U);
  const double winner_screened = winner.refine.iterations[1].cost;
  for (std::size_t s = 0; s < summary.sequences.size(); ++s) {
    const SequenceOutcome& o = summary.sequences[s];
    const bool candidate =
        std::find(screened_order.begin(), screened_order.end(), static_cast<int>(s)) != screened_order.end();
    EXPECT_EQ(o.refined, candidate) << s;
    if (!candidate) {
      EXPECT_GE(o.mppi.final_cost,
                summary.sequences[static_cast<std::size_t>(screened_order[2])].mppi.final_cost);
      EXPECT_EQ(o.cost, o.mppi.final_cost);
    } else if (&o != &winner) {
      // Screened only: 2 iterations from its own MPPI control (the double cost of the float
      // search's best, to 1e-3), and no lower than the winner after its 2.
      EXPECT_EQ(o.refine.iterations.size(), 2U);
      EXPECT_NEAR(o.refine.initial_cost, o.mppi.final_cost, 1e-3 * o.mppi.final_cost);
      EXPECT_GE(o.cost, winner_screened);
    }
  }
  // The winner went on to the full refinement.
  EXPECT_EQ(winner.refine.iterations.size(), 8U) << winner.refine.briefReport();
  EXPECT_LE(winner.cost, winner_screened);
  EXPECT_GT(summary.refine_seconds, 0.0);

  // candidates = 1 is the paper's: the lowest MPPI cost, refined alone; MPPI is the same.
  options.screening.candidates = 1;
  const PlannerSummary single = plan(task, options);
  EXPECT_EQ(single.chosen, screened_order.front());
  for (std::size_t s = 0; s < 4; ++s) {
    EXPECT_EQ(summary.sequences[s].mppi.final_cost, single.sequences[s].mppi.final_cost);
    EXPECT_EQ(single.sequences[s].refined, static_cast<int>(s) == single.chosen);
  }
}

// Stopped during the screening, the plan is the best screened so far, and its control, cost
// and sequence belong together.
TEST(Planner, InterruptedScreeningKeepsTheBestScreenedSoFar) {
  const PlanningTask task = smallTask();
  PlannerOptions options = smallOptions();
  options.screening = {4, 2};
  std::atomic<bool> stop{false};
  options.execution.stop = TerminationCondition::interrupt(&stop);
  std::vector<int> screened;
  const PlannerSummary summary = plan(task, options, [&](const PlannerEvent& e) {
    if (e.kind != PlannerEvent::Kind::kScreened) return;
    screened.push_back(e.sequence);
    if (e.candidate == 1) stop = true;
  });
  ASSERT_EQ(screened.size(), 2U);
  EXPECT_FALSE(summary.complete());
  EXPECT_EQ(summary.status, Termination::kInterrupted);
  EXPECT_EQ(summary.message, "interrupted");
  const auto& a = summary.sequences[static_cast<std::size_t>(screened[0])];
  const auto& b = summary.sequences[static_cast<std::size_t>(screened[1])];
  EXPECT_EQ(summary.chosen, b.cost < a.cost ? screened[1] : screened[0]);
  const SequenceOutcome& best = summary.best();
  EXPECT_TRUE(best.refined);
  EXPECT_EQ(best.refine.iterations.size(), 2U);  // not refined further
  EXPECT_EQ(best.cost, best.refine.final_cost);
  EXPECT_NEAR(task.problem(best.sequence).cost(best.theta), best.cost, 1e-12 * best.cost);
  int refined = 0;
  for (const SequenceOutcome& o : summary.sequences) refined += o.refined ? 1 : 0;
  EXPECT_EQ(refined, 2);
}

TEST(Planner, SuccessiveHalvingPrunesAndSavesWork) {
  PlannerOptions exhaustive = smallOptions();
  PlannerOptions halving = smallOptions();
  halving.mppi.prune_keep = 0.5;
  halving.mppi.prune_rounds = 3;  // iterations 1 + 2 + 4: 4 sequences, then 2, then 1
  const PlannerSummary all = plan(smallTask(), exhaustive);
  const PlannerSummary pruned = plan(smallTask(), halving);
  std::vector<std::size_t> iterations;
  for (const SequenceOutcome& o : pruned.sequences) iterations.push_back(o.mppi.best_cost.size());
  std::sort(iterations.begin(), iterations.end());
  EXPECT_EQ(iterations, (std::vector<std::size_t>{1, 1, 3, 7}));
  EXPECT_EQ(pruned.best().mppi.best_cost.size(), 7U);
  EXPECT_LT(pruned.rollout_mass_steps, 0.6 * all.rollout_mass_steps);
  // The survivor ran the same 7 iterations as in the exhaustive search: identical MPPI result.
  const int chosen = pruned.chosen;
  EXPECT_EQ(pruned.sequences[static_cast<std::size_t>(chosen)].mppi.best_cost,
            all.sequences[static_cast<std::size_t>(chosen)].mppi.best_cost);
}

// Fewer systems in MPPI's early iterations, with halving: a round that ends inside the early
// iterations still ranks every sequence by its control's whole-ensemble cost, and the survivor,
// resumed across the rounds and the switch, gets the run it gets in the exhaustive search.
TEST(Planner, EarlyIterationsWithHalvingRankOnTheWholeEnsembleAndKeepTheSurvivorsRun) {
  PlanningTask task = smallTask();
  task.ensemble.systems = 4;
  PlannerOptions exhaustive = smallOptions();
  exhaustive.mppi.early_fraction = 0.9;  // 6 of 7 iterations on 2 of the 4 systems
  exhaustive.mppi.early_systems = 2;
  PlannerOptions halving = exhaustive;
  halving.mppi.prune_keep = 0.5;
  halving.mppi.prune_rounds = 3;  // rounds of 1, 2 and 4 iterations
  const PlannerSummary all = plan(task, exhaustive);
  const PlannerSummary pruned = plan(task, halving);
  for (const SequenceOutcome& o : pruned.sequences) {
    EXPECT_EQ(o.mppi.early_iterations, std::min<int>(6, static_cast<int>(o.mppi.best_cost.size())));
    if (o.refined) continue;  // its cost is the refinement's
    Eigen::VectorXd whole;
    BatchRollout(task.problem(o.sequence)).evaluate(o.theta.cast<float>(), whole);
    EXPECT_EQ(o.cost, whole(0));
  }
  const auto chosen = static_cast<std::size_t>(pruned.chosen);
  EXPECT_EQ(pruned.sequences[chosen].mppi.best_cost, all.sequences[chosen].mppi.best_cost);
  EXPECT_EQ(pruned.sequences[chosen].mppi.final_cost, all.sequences[chosen].mppi.final_cost);
  EXPECT_LT(pruned.rollout_mass_steps, 0.6 * all.rollout_mass_steps);
}

// Three points over two steps on the small rope: 9 sequences of one length.
PlanningTask gridTask() {
  PlanningTask task = smallTask();
  task.sequences.clear();
  for (const int a : {0, 3, 6}) {
    for (const int b : {0, 3, 6}) task.sequences.push_back({GraspStep{{a}}, GraspStep{{b}}});
  }
  return task;
}

PlannerOptions beamOptions(int width) {
  PlannerOptions options = smallOptions();
  options.search.kind = SequenceSearch::Kind::kBeam;
  options.search.beam_width = width;
  options.search.prefix_iterations = 3;
  return options;
}

// Issue 16, bigger grasp spaces: a beam as wide as the prefixes are many prunes nothing, and
// the planner then runs the exhaustive search itself (no prefix stage, the same summary).
TEST(Planner, ABeamThatPrunesNothingIsTheExhaustiveSearch) {
  const PlannerSummary a = plan(gridTask(), smallOptions());
  const PlannerSummary b = plan(gridTask(), beamOptions(3));
  EXPECT_TRUE(b.beam.empty());
  EXPECT_EQ(a.chosen, b.chosen);
  ASSERT_EQ(a.sequences.size(), b.sequences.size());
  for (std::size_t s = 0; s < a.sequences.size(); ++s) {
    EXPECT_EQ(a.sequences[s].mppi.best_cost, b.sequences[s].mppi.best_cost) << s;
    EXPECT_EQ(a.sequences[s].theta, b.sequences[s].theta) << s;
    EXPECT_EQ(a.sequences[s].cost, b.sequences[s].cost) << s;
  }
  EXPECT_EQ(a.rollout_mass_steps, b.rollout_mass_steps);
}

// A beam of 2 over the 3 one-step prefixes: each prefix gets the prefix iterations, the 2 of
// lowest cost survive, and only their 6 extensions are searched, each from its prefix's control
// (so not from zero, as in the exhaustive search) for the full MPPI iterations.
TEST(Planner, BeamSearchRunsThePrefixesThenOnlyTheSurvivorsExtensions) {
  std::vector<PlannerEvent> prefix_events;
  const PlannerSummary summary = plan(gridTask(), beamOptions(2), [&](const PlannerEvent& e) {
    if (e.kind == PlannerEvent::Kind::kPrefixDone) prefix_events.push_back(e);
  });
  const PlannerSummary all = plan(gridTask(), smallOptions());
  ASSERT_EQ(summary.beam.size(), 1U);
  const BeamStage& stage = summary.beam.front();
  EXPECT_EQ(stage.length, 1);
  EXPECT_EQ(stage.iterations, 3);
  EXPECT_EQ(stage.prefixes,
            (std::vector<GraspSequence>{{GraspStep{{0}}}, {GraspStep{{3}}}, {GraspStep{{6}}}}));
  ASSERT_EQ(stage.costs.size(), 3U);
  ASSERT_EQ(stage.kept.size(), 2U);
  int dropped = 3 - stage.kept[0] - stage.kept[1];
  for (const int k : stage.kept)
    EXPECT_LE(stage.costs[static_cast<std::size_t>(k)], stage.costs[static_cast<std::size_t>(dropped)]);
  int searched = 0;
  for (int s = 0; s < 9; ++s) {
    const SequenceOutcome& o = summary.sequences[static_cast<std::size_t>(s)];
    const bool extends_a_survivor = s / 3 != dropped;
    EXPECT_EQ(o.coarse, extends_a_survivor) << s;
    if (!o.coarse) continue;
    ++searched;
    EXPECT_EQ(o.mppi.best_cost.size(), 7U);
    EXPECT_NE(o.mppi.initial_cost, all.sequences[static_cast<std::size_t>(s)].mppi.initial_cost) << s;
  }
  EXPECT_EQ(searched, 6);
  EXPECT_NE(summary.chosen / 3, dropped);
  EXPECT_TRUE(summary.best().refined);
  ASSERT_EQ(prefix_events.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(prefix_events[i].sequence, static_cast<int>(3 * i));
    EXPECT_EQ(prefix_events[i].prefix_length, 1);
    EXPECT_EQ(prefix_events[i].num_stages, 2);
    EXPECT_EQ(prefix_events[i].searched, static_cast<int>(i + 1));
    EXPECT_EQ(prefix_events[i].to_search, 3);
    EXPECT_EQ(prefix_events[i].sequence_cost, stage.costs[i]);
  }
  // 3 one-step prefixes × 3 iterations and 6 two-step sequences × 7 against 9 × 7.
  EXPECT_LT(summary.rollout_mass_steps, 0.8 * all.rollout_mass_steps);
  EXPECT_GT(summary.rollout_mass_steps, 0.6 * all.rollout_mass_steps);
}

// The exhaustive search, and the beam search (issue 16) with its prefix stage.
TEST(Planner, DecidedDurationsAreTheSameOnOneAndTwoThreads) {
  PlanningTask task = smallTask();
  task.max_duration = 0.1;
  task.duration_levels = 2;
  PlannerOptions one = smallOptions();
  one.execution.threads = 1;
  PlannerOptions two = smallOptions();
  two.execution.threads = 2;
  const PlannerSummary a = plan(task, one);
  const PlannerSummary b = plan(task, two);
  ASSERT_EQ(a.chosen, b.chosen);
  EXPECT_EQ(a.best().durations, b.best().durations);
  EXPECT_EQ(a.best().theta, b.best().theta);
  EXPECT_EQ(a.best().cost, b.best().cost);
}

TEST(Planner, SameResultOnOneAndTwoThreads) {
  for (const bool beam : {false, true}) {
    PlannerOptions one = beam ? beamOptions(2) : smallOptions();
    PlannerOptions two = one;
    one.execution.threads = 1;
    two.execution.threads = 2;
    const PlanningTask task = beam ? gridTask() : smallTask();
    const PlannerSummary a = plan(task, one);
    const PlannerSummary b = plan(task, two);
    EXPECT_EQ(a.chosen, b.chosen);
    EXPECT_EQ(a.best().theta, b.best().theta);
    ASSERT_EQ(a.beam.size(), beam ? 1U : 0U);
    if (beam) {
      EXPECT_EQ(a.beam.front().costs, b.beam.front().costs);
    }
  }
}

TEST(Planner, DivergedSamplesAreDiscardedCountedAndReported) {
  // σ = 1e4 m/s: nearly every MPPI sample tears the rope apart until it is non-finite.
  PlannerOptions wild = smallOptions();
  wild.mppi.sigma = 1e4;
  PlanningTask task = smallTask();
  task.sequences.resize(1);
  const PlannerSummary summary = plan(task, wild);
  const SequenceOutcome& best = summary.best();
  EXPECT_GT(best.mppi.diverged, best.mppi.samples / 2) << "σ is meant to make most samples diverge";
  EXPECT_LT(best.mppi.diverged, best.mppi.samples) << "the noiseless sample never diverges";
  EXPECT_EQ(best.mppi.samples, 16 * 7);
  EXPECT_LE(best.mppi.final_cost, best.mppi.initial_cost);
  EXPECT_TRUE(std::isfinite(best.cost));
  EXPECT_TRUE(best.theta.allFinite());
  ASSERT_FALSE(summary.warnings.empty());
  EXPECT_NE(summary.warnings.front().find(fmt::format("{} of {} coarse-search rollouts diverged",
                                                      best.mppi.diverged, best.mppi.samples)),
            std::string::npos)
      << summary.warnings.front();
}

// An acceleration limit needs grippers that start and end each step at rest with a continuous
// twist. From rest (the default with max_acceleration) the plan meets the limit at every
// simulation step and reaches the target; with jumps allowed, every move starts with a jump
// that the limit's term penalizes, and the plan that keeps the limit barely moves.
TEST(Planner, FromRestMeetsAnAccelerationLimitAndStillMoves) {
  PlanningTask task = smallTask();
  task.duration = 0.2;
  task.limits.max_acceleration = 5.0;
  PlannerOptions options = smallOptions();
  options.refine.max_iterations = 30;
  const auto acceleration = static_cast<std::size_t>(LimitKind::kAcceleration);
  task.schedule_settings.from_rest = true;
  const PlannerSummary smooth = plan(task, options);
  ASSERT_TRUE(smooth.hasResult());
  EXPECT_EQ(smooth.limit_excess[acceleration], 0.0);
  EXPECT_TRUE(smooth.limit_violations.empty());
  const Eigen::VectorXd& theta = smooth.best().theta;
  const ControlSchedule schedule = task.schedule(smooth.best().sequence);
  EXPECT_LT((schedule.parametrization().project(theta) - theta).norm(), 1e-9 * theta.norm());
  task.schedule_settings.from_rest = false;
  const PlannerSummary jumps = plan(task, options);
  ASSERT_TRUE(jumps.hasResult());
  EXPECT_LT(smooth.best().cost, 0.5 * jumps.best().cost);
}

// Durations as a decision: with a speed limit that the shortest duration cannot meet on the
// way to the target, the planner takes a longer one; with a time term that outweighs the
// target, the shortest. Every cost includes the time term, and each candidate's durations are
// one of the levels for every step.
TEST(Planner, DecidesDurationsUnderASpeedLimitAndWeighsTheTimeTerm) {
  PlanningTask task = smallTask();
  task.sequences.resize(2);
  task.duration = 0.05;
  task.max_duration = 0.15;
  task.duration_levels = 3;
  // 1 cm in 0.05 s from rest needs about 0.3 m/s at the peak; 0.12 m/s leaves 0.1 s or more.
  task.limits.max_speed = 0.12;
  task.schedule_settings.from_rest = true;
  PlannerOptions options = smallOptions();
  options.mppi.iterations = 12;
  options.refine.max_iterations = 10;
  const std::vector<double> levels = task.durationLevels();
  ASSERT_EQ(levels, (std::vector<double>{0.05, 0.1, 0.15}));
  const PlannerSummary slow = plan(task, options);
  ASSERT_TRUE(slow.hasResult());
  for (const SequenceOutcome& o : slow.sequences) {
    ASSERT_EQ(o.durations.size(), o.sequence.size());
    EXPECT_NE(std::find(levels.begin(), levels.end(), o.durations.front()), levels.end());
    EXPECT_EQ(o.durations, std::vector<double>(o.sequence.size(), o.durations.front()));
    EXPECT_NEAR(o.time_cost, task.weights.time * o.durations.front() * static_cast<double>(o.sequence.size()),
                1e-15);
    const double robust = o.refined ? o.refine.final_cost : o.mppi.final_cost;
    EXPECT_NEAR(o.cost, robust + o.time_cost, 1e-12 * o.cost);
  }
  EXPECT_GT(slow.best().durations.front(), 0.05);

  task.weights.time = 1e3;  // time outweighs everything: the shortest level wins
  const PlannerSummary hurried = plan(task, options);
  for (const SequenceOutcome& o : hurried.sequences) EXPECT_EQ(o.durations.front(), 0.05);
}

// Without a range nothing changes: the task's one duration, no time term.
TEST(Planner, AFixedDurationHasNoTimeTerm) {
  const PlannerSummary summary = plan(smallTask(), smallOptions());
  for (const SequenceOutcome& o : summary.sequences) {
    EXPECT_EQ(o.durations, std::vector<double>(o.sequence.size(), 0.05));
    EXPECT_EQ(o.time_cost, 0.0);
    EXPECT_EQ(o.cost, o.refined ? o.refine.final_cost : o.mppi.final_cost);
  }
}

// When no duration of the range can reach the target inside a workspace that the way to it
// leaves, the plan says so in one line naming the workspace and how far out the path goes.
TEST(Planner, WarnsWhenNoDurationReachesTheTargetAndNamesTheBindingLimit) {
  PlanningTask task = smallTask();
  task.sequences = {{GraspStep{{0}}, GraspStep{{6}}}};
  task.target.row(1).array() += 0.04;  // 5 cm sideways
  task.duration = 0.1;
  task.max_duration = 0.2;
  task.duration_levels = 2;
  // A workspace that ends 2 cm short of the target's side.
  const double top = task.nominal.row(1).maxCoeff() + 0.02;
  task.limits.workspace = {{-1.0, -1.0}, {1.0, -1.0}, {1.0, top}, {-1.0, top}};
  PlannerOptions options = smallOptions();
  options.refine.max_iterations = 10;
  const PlannerSummary summary = plan(task, options);
  ASSERT_TRUE(summary.hasResult());
  const auto it = std::find_if(summary.warnings.begin(), summary.warnings.end(), [](const std::string& w) {
    return w.find("no duration in 0.1-0.2 s reaches the target") != std::string::npos;
  });
  ASSERT_NE(it, summary.warnings.end()) << testing::PrintToString(summary.warnings);
  EXPECT_NE(it->find("limits.workspace binds: the path to the target leaves it by"), std::string::npos)
      << *it;
  EXPECT_EQ(it->find('\n'), std::string::npos);
}

// A speed cap that no duration of the range can meet on the way to the target: the line names
// the speed limit and estimates the duration that would meet it, longer than the range's.
TEST(Planner, WarnsWhenTheSpeedCapNeedsLongerStepsThanTheRange) {
  PlanningTask task = smallTask();
  task.sequences = {{GraspStep{{0}}, GraspStep{{6}}}};
  task.target.row(1).array() += 0.02;  // 3 cm sideways
  task.duration = 0.05;
  task.max_duration = 0.1;
  task.duration_levels = 2;
  task.limits.max_speed = 0.05;  // 3 cm at 0.05 m/s take more than 0.6 s
  PlannerOptions options = smallOptions();
  options.refine.max_iterations = 10;
  const PlannerSummary summary = plan(task, options);
  ASSERT_TRUE(summary.hasResult());
  const auto it = std::find_if(summary.warnings.begin(), summary.warnings.end(), [](const std::string& w) {
    return w.find("no duration in 0.05-0.1 s reaches the target") != std::string::npos;
  });
  ASSERT_NE(it, summary.warnings.end()) << testing::PrintToString(summary.warnings);
  EXPECT_NE(it->find("limits.max_speed binds (the path to the target peaks at "), std::string::npos) << *it;
  const auto at = it->find("about ");
  ASSERT_NE(at, std::string::npos) << *it;
  EXPECT_GT(std::stod(it->substr(at + 6)), 0.1) << *it;  // longer than the range allows
  EXPECT_NE(it->find(" s per step would meet the rates (estimated)"), std::string::npos) << *it;
  RecordProperty("warning", *it);
}

TEST(Planner, ACleanPlanHasNoWarnings) {
  const PlannerSummary summary = plan(smallTask(), smallOptions());
  EXPECT_TRUE(summary.warnings.empty()) << testing::PrintToString(summary.warnings);
}

}  // namespace
}  // namespace dloplan
