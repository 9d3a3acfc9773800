// Runs the real `dloplan` executable and checks the contract scripts rely on: exit codes, one
// error line on stderr naming the field, and outputs that are complete or not there at all.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "dloplan/io/task.hpp"
#include "support/sanitizers.hpp"

namespace dloplan {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kSource = DLOPLAN_SOURCE_DIR;
const fs::path kTask = kSource / "examples/s_shape.json";
const fs::path kPlan = kSource / "examples/plans/s_shape_hand.json";

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string quote(const std::string& s) {
  return "'" + s + "'";
}

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

// A fresh folder `work` to run in (and to inspect afterwards), with the captured streams kept
// outside it.
class Cli : public testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "dloplan_cli_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    root_ = pattern;
    work_ = root_ / "work";
    fs::create_directory(work_);
  }
  void TearDown() override {
    std::error_code ec;
    for (const auto& entry : fs::recursive_directory_iterator(root_, ec)) {
      if (entry.is_directory())
        fs::permissions(entry.path(), fs::perms::owner_all, fs::perm_options::add, ec);
    }
    fs::remove_all(root_, ec);
  }

  Result run(const std::string& args) const { return run_as("", args); }
  // `prefix` runs the CLI under another command (e.g. as another user).
  Result run_as(const std::string& prefix, const std::string& args) const {
    const std::string command = "cd " + quote(work_.string()) + " && " + prefix + quote(DLOPLAN_CLI) + " " +
                                args + " >" + quote((root_ / "stdout").string()) + " 2>" +
                                quote((root_ / "stderr").string());
    const int status = std::system(command.c_str());
    Result r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = readText(root_ / "stdout");
    r.err = readText(root_ / "stderr");
    return r;
  }

  Result simulate(const std::string& task, const std::string& plan, const std::string& output) const {
    return run("simulate " + quote(task) + " --plan " + quote(plan) + " -o " + quote(output));
  }

  // Names in `work`, hidden ones (temporary files) included.
  [[nodiscard]] std::set<std::string> workFiles() const {
    std::set<std::string> names;
    for (const auto& entry : fs::directory_iterator(work_)) names.insert(entry.path().filename().string());
    return names;
  }

  fs::path root_;
  fs::path work_;
};

// Exit 2 and exactly one stderr line, "dloplan: error: ...", that contains `names`.
void expectOneErrorLine(const Result& r, const std::string& names) {
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(r.err.rfind("dloplan: error:", 0), 0U) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n') << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(names), std::string::npos) << r.err;
}

TEST_F(Cli, SimulateWritesTheTrajectory) {
  const Result r = run("simulate " + quote(kTask.string()) + " --plan " + quote(kPlan.string()) +
                       " -o traj.json --every 10");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(workFiles(), (std::set<std::string>{"traj.json"}));
  const json traj = json::parse(readText(work_ / "traj.json"));
  for (const char* key : {"dt", "times", "positions", "grippers", "steps"})
    EXPECT_TRUE(traj.contains(key)) << key;
  EXPECT_EQ(traj["dt"].get<double>(), 1e-3);
  const std::size_t frames = 3000 / 10 + 1;
  ASSERT_EQ(traj["times"].size(), frames);
  EXPECT_EQ(traj["positions"].size(), frames);
  EXPECT_EQ(traj["grippers"].size(), frames);
  EXPECT_EQ(traj["steps"].size(), frames);
  EXPECT_EQ(traj["times"][0].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(traj["times"][1].get<double>(), 0.01);
  EXPECT_DOUBLE_EQ(traj["times"].back().get<double>(), 3.0);

  const Task task = loadTask(kTask);
  const json& first = traj["positions"][0];
  ASSERT_EQ(first.size(), 20U);
  for (std::size_t i = 0; i < 20; ++i) {
    EXPECT_EQ(first[i][0].get<double>(), task.nominal(0, static_cast<Eigen::Index>(i))) << "mass " << i;
    EXPECT_EQ(first[i][1].get<double>(), task.nominal(1, static_cast<Eigen::Index>(i))) << "mass " << i;
  }
  // The plan pulls the ropes's end: the final state is not the initial one.
  EXPECT_NE(traj["positions"].back(), first);
  // Frame 1 (t = 0.01 s) is in step 0, which grasps point 0.
  EXPECT_EQ(traj["steps"][1].get<int>(), 0);
  ASSERT_EQ(traj["grippers"][1].size(), 1U);
  EXPECT_EQ(traj["grippers"][1][0]["point"].get<int>(), 0);
}

TEST_F(Cli, BadTaskFailsWithOneLineAndNoOutput) {
  json task = json::parse(readText(kTask));
  task["rod"]["friction"] = -1;
  writeText(work_ / "task.json", task.dump());
  const Result r = simulate("task.json", kPlan.string(), "traj.json");
  expectOneErrorLine(r, "task.json: rod.friction: must be >= 0");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"task.json"}));
}

TEST_F(Cli, BadPlanNamesTheControlField) {
  json plan = json::parse(readText(kPlan));
  plan["controls"][1][0][2] = json::array();
  writeText(work_ / "plan.json", plan.dump());
  const Result r = simulate(kTask.string(), "plan.json", "traj.json");
  expectOneErrorLine(r, "plan.json: controls[1][0][2]: must be a list of 1 pieces");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"plan.json"}));
}

TEST_F(Cli, PlanThatDoesNotFitTheTaskNamesTheGraspPoint) {
  json plan = json::parse(readText(kPlan));
  plan["sequence"][2][0] = 19;
  writeText(work_ / "plan.json", plan.dump());
  const Result r = simulate(kTask.string(), "plan.json", "traj.json");
  expectOneErrorLine(r, "plan.json: sequence[2][0]: grasp point 19 is outside");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"plan.json"}));
}

TEST_F(Cli, MissingTaskFileIsNamed) {
  const Result r = simulate("absent.json", kPlan.string(), "traj.json");
  expectOneErrorLine(r, "absent.json");
  EXPECT_TRUE(workFiles().empty());
}

TEST_F(Cli, ExistingOutputIsUntouchedWhenTheCommandFails) {
  writeText(work_ / "task.json", "{\"initial\": [[0, 0], [1, 0]],\n \"target\": }");
  writeText(work_ / "traj.json", "sentinel");
  const Result r = simulate("task.json", kPlan.string(), "traj.json");
  expectOneErrorLine(r, "task.json: not valid JSON at line 2");
  EXPECT_EQ(readText(work_ / "traj.json"), "sentinel");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"task.json", "traj.json"}));
}

TEST_F(Cli, OutputNamingTheTaskIsRefused) {
  fs::copy_file(kTask, work_ / "task.json");
  const std::string before = readText(work_ / "task.json");
  const Result r = simulate("task.json", kPlan.string(), "task.json");
  expectOneErrorLine(r, "-o");
  EXPECT_EQ(readText(work_ / "task.json"), before);
  EXPECT_EQ(workFiles(), (std::set<std::string>{"task.json"}));
}

TEST_F(Cli, OutputNamingThePlanAnotherWayIsRefused) {
  fs::copy_file(kPlan, work_ / "plan.json");
  const std::string before = readText(work_ / "plan.json");
  const Result r = simulate(kTask.string(), "plan.json", "./../work/plan.json");
  expectOneErrorLine(r, "-o");
  EXPECT_EQ(readText(work_ / "plan.json"), before);
  EXPECT_EQ(workFiles(), (std::set<std::string>{"plan.json"}));
}

TEST_F(Cli, MissingOutputFolderIsAClearError) {
  const Result r = simulate(kTask.string(), kPlan.string(), "no/such/folder/traj.json");
  expectOneErrorLine(r, "cannot write no/such/folder/traj.json");
  EXPECT_TRUE(workFiles().empty());
}

// A folder that cannot hold the output: a regular file on the path fails for every user, root
// included (which is how CI runs); a 0555 folder only for a user without root's override.
TEST_F(Cli, UnwritableOutputFolderIsAClearError) {
  writeText(work_ / "blocker", "a regular file, not a folder\n");
  const Result r = simulate(kTask.string(), kPlan.string(), "blocker/traj.json");
  expectOneErrorLine(r, "output: cannot write blocker/traj.json: Not a directory");
  EXPECT_EQ(readText(work_ / "blocker"), "a regular file, not a folder\n");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"blocker"}));
}

// A 0555 folder: root writes into it anyway, so as root (how CI runs) the command runs as the
// unprivileged user `nobody` (setpriv, util-linux); without setpriv the test says it is skipped.
TEST_F(Cli, AFolderWithoutWritePermissionIsAClearError) {
  std::string as_user;
  if (::geteuid() == 0) {
    if (std::system("command -v setpriv >/dev/null 2>&1") != 0)
      GTEST_SKIP() << "running as root and setpriv is not installed: root writes into a 0555 folder";
    as_user = "setpriv --reuid=65534 --regid=65534 --clear-groups ";
    // `nobody` must reach the work folder; the streams are redirected by the (root) shell.
    ASSERT_EQ(::chmod(root_.c_str(), 0755), 0);
    ASSERT_EQ(::chmod(work_.c_str(), 0755), 0);
  }
  const fs::path locked = work_ / "locked";
  fs::create_directory(locked);
  ASSERT_EQ(::chmod(locked.c_str(), 0555), 0);
  const Result denied = run_as(as_user, "simulate " + quote(kTask.string()) + " --plan " +
                                            quote(kPlan.string()) + " -o locked/traj.json");
  expectOneErrorLine(denied, "output: cannot write locked/traj.json: Permission denied");
  EXPECT_TRUE(fs::is_empty(locked));
}

TEST_F(Cli, EveryZeroIsRefused) {
  const Result r = run("simulate " + quote(kTask.string()) + " --plan " + quote(kPlan.string()) +
                       " -o traj.json --every 0");
  expectOneErrorLine(r, "--every: must be at least 1");
  EXPECT_TRUE(workFiles().empty());
}

TEST_F(Cli, MissingRequiredOptionIsOneErrorLine) {
  const Result r = run("simulate " + quote(kTask.string()) + " -o traj.json");
  expectOneErrorLine(r, "--plan is required");
  EXPECT_TRUE(workFiles().empty());
}

TEST_F(Cli, VersionExitsZero) {
  const Result r = run("--version");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("dloplan ", 0), 0U) << r.out;
}

// ---- plan and evaluate ------------------------------------------------------------------

// A small task: 8 masses, two sequences of two 50 ms grasps, 2 systems; refines in well under
// a second.
const char* kSmallTask = R"({
  "rod": {"num_masses": 8},
  "initial": [[0.0, 0.0], [0.14, 0.0]],
  "target": [[0.0, 0.004], [0.14, 0.004]],
  "grasps": {"sequences": [[[0], [6]], [[6], [0]]], "duration": 0.05},
  "robust": {"systems": 2},
  "mppi": {"iterations": 0},
  "refine": {"max_iterations": 8}
})";

TEST_F(Cli, PlanWritesTheBestSequencesPlanWithStatsAndItRunsThroughSimulateAndEvaluate) {
  writeText(work_ / "task.json", kSmallTask);
  const Result planned = run("plan task.json -o plan.json");
  ASSERT_EQ(planned.code, 0) << planned.err;
  EXPECT_NE(planned.err.find("chose"), std::string::npos);
  const json plan = json::parse(readText(work_ / "plan.json"));
  for (const char* key : {"sequence", "duration", "pieces", "controls", "stats", "complete"}) {
    EXPECT_TRUE(plan.contains(key)) << key;
  }
  for (const char* key : {"coarse_seconds", "refine_seconds", "rollout_mass_steps", "cost", "sequences"}) {
    EXPECT_TRUE(plan["stats"].contains(key)) << key;
  }
  ASSERT_EQ(plan["stats"]["sequences"].size(), 2U);
  // The chosen sequence is the cheaper of the two.
  const json& seqs = plan["stats"]["sequences"];
  const int chosen = plan["stats"]["chosen"].get<int>();
  EXPECT_LE(seqs[chosen]["cost"].get<double>(), seqs[1 - chosen]["cost"].get<double>());
  EXPECT_EQ(plan["sequence"], seqs[chosen]["sequence"]);
  EXPECT_LT(seqs[chosen]["cost"].get<double>(), seqs[chosen]["initial_cost"].get<double>());

  const Result simulated = run("simulate task.json --plan plan.json -o traj.json");
  ASSERT_EQ(simulated.code, 0) << simulated.err;
  const Result evaluated = run("evaluate task.json --plan plan.json --systems 5 -o eval.json");
  ASSERT_EQ(evaluated.code, 0) << evaluated.err;
  const json eval = json::parse(readText(work_ / "eval.json"));
  EXPECT_EQ(eval["systems"], 5);
  EXPECT_EQ(eval["terminal_costs"].size(), 5U);
  for (const char* key : {"mean_terminal_cost", "std_terminal_cost", "mean_position_std"}) {
    EXPECT_GT(eval[key].get<double>(), 0.0) << key;
  }
}

TEST_F(Cli, EvaluateReportsSuccessAndRmsSweepsAndPlotsIt) {
  writeText(work_ / "task.json", kSmallTask);
  ASSERT_EQ(run("plan task.json -o plan.json -q").code, 0);
  Result r =
      run("evaluate task.json --plan plan.json --systems 6 --perturbation-std 0.05 --material-std 0.2 "
          "--placement "
          "rigid_fit --tolerance 0.02 -o eval.json --sweep --plot sweep.png");
  ASSERT_EQ(r.code, 0) << r.err;
  // One summary line and one per scale on stdout; the success rate in each.
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 6) << r.out;
  EXPECT_NE(r.out.find("6 new ropes (σ 0.05 rad, α std 0.2, μ std 0.2, rigid_fit, seed 1): success"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  σ 0.0001 success"), std::string::npos) << r.out;
  const json eval = json::parse(readText(work_ / "eval.json"));
  for (const char* key : {"success_rate", "median_rms", "p90_rms", "max_rms", "mean_rms", "tolerance"}) {
    EXPECT_TRUE(eval.contains(key)) << key;
  }
  EXPECT_EQ(eval["tolerance"], 0.02);
  EXPECT_EQ(eval["placement"], "rigid_fit");
  EXPECT_EQ(eval["bending_std"], 0.2);
  EXPECT_EQ(eval["rest_perturbation_std"], 0.05);  // the shape's: each rope rests where it lies
  // A rest shape of its own std is reported beside the shape's.
  r = run(
      "evaluate task.json --plan plan.json --systems 6 --perturbation-std 0.05 --rest-perturbation-std 0.01 "
      "--material-std 0.2 --placement rigid_fit --tolerance 0.02 -o eval_rest.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("6 new ropes (σ 0.05 rad, rest shape 0.01 rad, α std"), std::string::npos) << r.out;
  const json eval_rest = json::parse(readText(work_ / "eval_rest.json"));
  EXPECT_EQ(eval_rest["rest_perturbation_std"], 0.01);
  EXPECT_NE(eval_rest["rms"][0], eval["rms"][0]);  // the same ropes' shapes, other rest shapes
  EXPECT_EQ(eval["sweep"][0]["rest_perturbation_std"], eval["sweep"][0]["perturbation_std"]);
  r = run("evaluate task.json --plan plan.json --rest-perturbation-std -1 -o eval_bad.json");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--rest-perturbation-std: must be between 0 and π rad, got -1"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(work_ / "eval_bad.json"));
  EXPECT_EQ(eval["perturbation_std"], 0.05);
  ASSERT_EQ(eval["rms"].size(), 6U);
  int within = 0;
  for (const json& rms : eval["rms"]) within += rms.get<double>() < 0.02 ? 1 : 0;
  EXPECT_DOUBLE_EQ(eval["success_rate"].get<double>(), within / 6.0);
  ASSERT_EQ(eval["sweep"].size(), 5U);
  EXPECT_EQ(eval["sweep"][0]["perturbation_std"], 1e-4);
  EXPECT_EQ(eval["sweep"][4]["perturbation_std"], 0.2);
  EXPECT_EQ(readText(work_ / "sweep.png").substr(1, 3), "PNG");
  // A second plot compares the first evaluation's sweep with this one.
  r =
      run("evaluate task.json --plan plan.json --systems 4 -o eval2.json --sweep --plot both.svg --compare "
          "eval.json");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(run("evaluate task.json --plan plan.json --systems 4 -o eval3.json --sweep --plot one.svg").code,
            0);
  EXPECT_EQ(readText(work_ / "eval2.json"), readText(work_ / "eval3.json"));
  EXPECT_NE(readText(work_ / "both.svg"), readText(work_ / "one.svg"));

  // Bad arguments: one line naming the option, nothing written.
  expectOneErrorLine(run("evaluate task.json --plan plan.json -o e.json --placement camera"),
                     "--placement: must be \"rigid_fit\" or \"from_start\"");
  expectOneErrorLine(run("evaluate task.json --plan plan.json -o e.json --tolerance 0"), "--tolerance");
  expectOneErrorLine(run("evaluate task.json --plan plan.json -o e.json --material-std -1"),
                     "--material-std");
  expectOneErrorLine(run("evaluate task.json --plan plan.json -o e.json --perturbation-std 5"),
                     "--perturbation-std");
  expectOneErrorLine(run("evaluate task.json --plan plan.json -o e.json --plot p.png"),
                     "--plot: draws a sweep");
  expectOneErrorLine(run("evaluate task.json --plan plan.json -o e.json --sweep --plot p.gif"), "--plot");
  expectOneErrorLine(
      run("evaluate task.json --plan plan.json -o e.json --sweep --plot p.png --compare task.json"), "sweep");
  EXPECT_FALSE(fs::exists(work_ / "e.json"));
  EXPECT_FALSE(fs::exists(work_ / "p.png"));
}

// Exit 3, one error line and no output file when every rollout diverges: `evaluate` and
// `export` on a plan whose first step throws the rope to 1e197 m (the full model's states
// overflow), and all three commands on a rope whose every implicit step fails (the abstracted
// model with one Newton iteration per step, on a rope that does not rest where it lies).
void expectDivergedExit(const Result& r) {
  EXPECT_EQ(r.code, 3) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n') << r.err;
  const std::string text = r.err.substr(0, r.err.size() - 1);
  const std::string last = text.substr(text.rfind('\n') + 1);  // the last line (npos + 1 = 0)
  EXPECT_EQ(last.rfind("dloplan: error: ", 0), 0U) << r.err;
  EXPECT_NE(last.find("diverged"), std::string::npos) << r.err;
}

TEST_F(Cli, EveryRolloutDivergingExits3AndWritesNothing) {
  writeText(work_ / "task.json", kSmallTask);
  json plan = {{"sequence", {{0}, {6}}}, {"duration", 0.05}, {"pieces", 1}};
  const json still = {{{0, 0, 0, 0}}, {{0, 0, 0, 0}}, {{0, 0, 0, 0}}};
  plan["controls"] = {{{{{1e200, 0, 0, 0}}, {{0, 0, 0, 0}}, {{0, 0, 0, 0}}}}, {still}};
  writeText(work_ / "plan.json", plan.dump());
  expectDivergedExit(run("evaluate task.json --plan plan.json --systems 4 -o eval.json"));
  expectDivergedExit(run("export task.json --plan plan.json -o grippers.csv"));
  EXPECT_EQ(workFiles(), (std::set<std::string>{"task.json", "plan.json"}));

  json task = json::parse(kSmallTask);
  task.erase("mppi");
  task["model"] = "abstracted";
  task["abstracted"] = {{"newton_max_iterations", 1}};
  task["grasps"]["duration"] = 0.1;
  task["initial"] = {{0.0, 0.0},   {0.02, 0.0},  {0.02, 0.02}, {0.04, 0.02},
                     {0.04, 0.04}, {0.06, 0.04}, {0.06, 0.06}, {0.08, 0.06}};  // a zigzag...
  task["rest"] = {{0.0, 0.0}, {0.14, 0.0}};                                    // ...resting straight
  writeText(work_ / "task.json", task.dump());
  plan["duration"] = 0.1;
  plan["controls"] = {{still}, {still}};
  writeText(work_ / "plan.json", plan.dump());
  expectDivergedExit(run("plan task.json -o new_plan.json"));
  expectDivergedExit(run("evaluate task.json --plan plan.json --systems 4 -o eval.json"));
  expectDivergedExit(run("export task.json --plan plan.json --rate 20 -o grippers.csv"));
  EXPECT_EQ(workFiles(), (std::set<std::string>{"task.json", "plan.json"}));
}

// A time step above half the largest stable one (at rest) is accepted with a warning that names
// both; the default step of the S task gets none.
TEST_F(Cli, TimeStepAboveHalfTheStableLimitIsWarnedAbout) {
  const std::string warning = "s is more than half the largest stable step at rest (";
  Result r = simulate(kTask.string(), kPlan.string(), "traj.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find(warning), std::string::npos) << r.err;

  json task = json::parse(readText(kTask));
  task["dt"] = 2e-3;  // the S rope's largest stable step is 2.16 ms
  writeText(work_ / "task.json", task.dump());
  r = simulate("task.json", kPlan.string(), "traj.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("dloplan: warning: task.json: dt: 0.002 " + warning + "0.00216 s)"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("large deformations may make the rollout unstable"), std::string::npos) << r.err;
  task["dt"] = 2.5e-3;  // beyond it: refused, naming the largest stable step
  writeText(work_ / "task.json", task.dump());
  expectOneErrorLine(simulate("task.json", kPlan.string(), "traj2.json"),
                     "dt: 0.0025 s is unstable for this rod: the largest stable time step is 0.00216 s");
}

TEST_F(Cli, PlanRunsMppiOnEverySequenceThenRefinesTheBest) {
  json task = json::parse(kSmallTask);
  task["mppi"] = {{"iterations", 4}, {"samples", 16}};
  task["refine"]["candidates"] = 1;  // the paper's Algorithm 1
  writeText(work_ / "task.json", task.dump());
  const Result planned = run("plan task.json -o plan.json");
  ASSERT_EQ(planned.code, 0) << planned.err;
  EXPECT_NE(planned.err.find("after MPPI"), std::string::npos) << planned.err;
  const json plan = json::parse(readText(work_ / "plan.json"));
  const json& stats = plan["stats"];
  // 2 sequences × 4 iterations × 16 samples × 2 systems × 100 steps × 8 masses.
  EXPECT_EQ(stats["rollout_mass_steps"].get<double>(), 2.0 * 4 * 16 * 2 * 100 * 8);
  EXPECT_GT(stats["coarse_seconds"].get<double>(), 0.0);
  const int chosen = stats["chosen"].get<int>();
  const json& seqs = stats["sequences"];
  ASSERT_EQ(seqs.size(), 2U);
  for (const json& s : seqs) {
    ASSERT_TRUE(s.contains("mppi"));
    EXPECT_EQ(s["mppi"]["best_cost"].size(), 4U);
  }
  // Algorithm 1: the sequence with the lowest MPPI cost is refined, and only that one.
  EXPECT_LE(seqs[chosen]["mppi"]["final_cost"].get<double>(),
            seqs[1 - chosen]["mppi"]["final_cost"].get<double>());
  EXPECT_TRUE(seqs[chosen].contains("refine"));
  EXPECT_FALSE(seqs[1 - chosen].contains("refine"));
  EXPECT_LE(stats["cost"].get<double>(), stats["coarse_cost"].get<double>() * (1.0 + 1e-3));
}

TEST_F(Cli, PlanScreensTheBestSequencesAndSaysSo) {
  json task = json::parse(kSmallTask);
  task["mppi"] = {{"iterations", 4}, {"samples", 16}};
  task["refine"]["screen_iterations"] = 2;
  task["refine"]["gradient_tolerance"] = 1e-12;
  task["refine"]["function_tolerance"] = 0;
  writeText(work_ / "task.json", task.dump());
  const Result planned = run("plan task.json -o plan.json");
  ASSERT_EQ(planned.code, 0) << planned.err;
  EXPECT_NE(planned.err.find("screened 1/2: sequence"), std::string::npos) << planned.err;
  EXPECT_NE(planned.err.find("screened 2/2: sequence"), std::string::npos) << planned.err;
  EXPECT_NE(planned.err.find("after 2 iterations"), std::string::npos) << planned.err;
  EXPECT_NE(planned.err.find("also screened (MPPI → Gauss–Newton): "), std::string::npos) << planned.err;
  EXPECT_NE(planned.err.find(" (2 it, held-out "), std::string::npos) << planned.err;
  EXPECT_NE(planned.err.find("(held-out "), std::string::npos) << planned.err;
  const json plan = json::parse(readText(work_ / "plan.json"));
  const json& seqs = plan["stats"]["sequences"];
  const int chosen = plan["stats"]["chosen"].get<int>();
  ASSERT_EQ(seqs.size(), 2U);
  // Both (the default's 5 candidates, capped at 2 sequences) were screened; the chosen one had
  // the lower cost on the held-out validation systems after 2 iterations and went on.
  ASSERT_TRUE(seqs[chosen].contains("refine"));
  ASSERT_TRUE(seqs[1 - chosen].contains("refine"));
  const json& mine = seqs[chosen]["refine"]["iterations"];
  EXPECT_EQ(mine.size(), 8U);  // the task's max_iterations
  EXPECT_EQ(seqs[1 - chosen]["refine"]["iterations"].size(), 2U);
  EXPECT_EQ(seqs[1 - chosen]["refine"]["termination"], "paused");
  EXPECT_EQ(seqs[1 - chosen]["refine"]["message"], "paused after 2 iterations");
  ASSERT_TRUE(seqs[1 - chosen].contains("validation_cost"));
  ASSERT_TRUE(seqs[chosen].contains("validation_cost"));
  EXPECT_EQ(plan["stats"]["validation_systems"], 16);
}

// A plan that would run for minutes: the S task, two sequences, a short coarse search and a
// long refinement.
json longTask() {
  json task = json::parse(readText(kTask));
  task["grasps"] = {{"sequences", {{{0}, {18}, {6}}, {{18}, {6}, {0}}}}};
  task["mppi"] = {{"iterations", 2}, {"samples", 8}};
  task["refine"] = {{"max_iterations", 100000}, {"gradient_tolerance", 1e-12}, {"function_tolerance", 0.0}};
  return task;
}

TEST_F(Cli, InterruptWritesTheBestPlanSoFarMarkedIncompleteAndExits130) {
  if (test::kUnderAddressSanitizer) {
    GTEST_SKIP() << "bounds the plan's wall-clock time: under AddressSanitizer one refinement iteration of "
                    "this task takes longer than the bound (the plain build runs it)";
  }
  writeText(work_ / "task.json", longTask().dump());
  const Result r = run("plan task.json -o plan.json 2>plan.err & pid=$!; sleep 2; kill -INT $pid; wait $pid");
  EXPECT_EQ(r.code, 130) << r.err;
  ASSERT_TRUE(fs::exists(work_ / "plan.json")) << r.err;
  const json plan = json::parse(readText(work_ / "plan.json"));
  EXPECT_FALSE(plan["complete"].get<bool>());
  EXPECT_TRUE(std::isfinite(plan["stats"]["cost"].get<double>()));
  EXPECT_LT(plan["stats"]["total_seconds"].get<double>(), 10.0);
  EXPECT_NE(readText(work_ / "plan.err").find("interrupted"), std::string::npos);
  // And the incomplete plan is a valid plan.
  EXPECT_EQ(run("simulate task.json --plan plan.json -o traj.json").code, 0);
}

TEST_F(Cli, TimeLimitStopsThePlanAndReturnsTheBestSoFar) {
  if (test::kUnderAddressSanitizer) {
    GTEST_SKIP() << "bounds the plan's wall-clock time: under AddressSanitizer one refinement iteration of "
                    "this task takes longer than the bound (the plain build runs it)";
  }
  writeText(work_ / "task.json", longTask().dump());
  const Result r = run("plan task.json -o plan.json --time-limit 1.5");
  EXPECT_EQ(r.code, 0) << r.err;
  const json plan = json::parse(readText(work_ / "plan.json"));
  EXPECT_FALSE(plan["complete"].get<bool>());
  EXPECT_LT(plan["stats"]["total_seconds"].get<double>(), 4.0);
  EXPECT_EQ(run("plan task.json -o plan2.json --time-limit 0").code, 2);
}

TEST_F(Cli, PlanIsReproducibleForASeedAndTheSeedMatters) {
  writeText(work_ / "task.json", kSmallTask);
  ASSERT_EQ(run("plan task.json -o a.json --seed 5 --threads 1").code, 0);
  ASSERT_EQ(run("plan task.json -o b.json --seed 5 --threads 2").code, 0);
  ASSERT_EQ(run("plan task.json -o c.json --seed 6").code, 0);
  const json a = json::parse(readText(work_ / "a.json"));
  const json b = json::parse(readText(work_ / "b.json"));
  const json c = json::parse(readText(work_ / "c.json"));
  EXPECT_EQ(a["controls"], b["controls"]);
  EXPECT_NE(a["controls"], c["controls"]);
}

TEST_F(Cli, ReproduciblePlansAreByteIdenticalOnOneAndTwoThreadsAndAcrossRuns) {
  writeText(work_ / "task.json", kSmallTask);
  ASSERT_EQ(run("plan task.json -o a.json --seed 5 --threads 1 --reproducible").code, 0);
  ASSERT_EQ(run("plan task.json -o b.json --seed 5 --threads 2 --reproducible").code, 0);
  ASSERT_EQ(run("plan task.json -o c.json --seed 5 --threads 2 --reproducible").code, 0);
  const std::string a = readText(work_ / "a.json");
  EXPECT_EQ(a, readText(work_ / "b.json"));
  EXPECT_EQ(a, readText(work_ / "c.json"));
  const json plan = json::parse(a);
  EXPECT_TRUE(plan["stats"]["coarse_seconds"].is_null());
  EXPECT_FALSE(plan["stats"].contains("threads"));
  EXPECT_TRUE(plan["stats"]["cost"].is_number());
  // Without the flag the times are there, and only they (and the thread count) differ.
  ASSERT_EQ(run("plan task.json -o d.json --seed 5 --threads 1").code, 0);
  EXPECT_TRUE(json::parse(readText(work_ / "d.json"))["stats"]["coarse_seconds"].is_number());
}

TEST_F(Cli, PlanAndEvaluateRefuseBadArguments) {
  writeText(work_ / "task.json", kSmallTask);
  Result r = run("plan task.json -o task.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("-o"), std::string::npos);
  r = run("plan task.json -o plan.json --threads -1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--threads"), std::string::npos);
  expectOneErrorLine(run("plan task.json -o plan.json --threads 5000"),
                     "--threads: must be between 0 (all cores) and 1024, got 5000");
  for (const char* seed : {"-1", "1e3", "18446744073709551616", "12x"}) {
    expectOneErrorLine(run(std::string("plan task.json -o plan.json --seed ") + seed),
                       std::string("--seed: must be a whole number from 0 to 9007199254740992, got ") + seed);
    expectOneErrorLine(run(std::string("evaluate task.json --plan p.json -o e.json --seed ") + seed),
                       "--seed");
  }
  EXPECT_FALSE(fs::exists(work_ / "plan.json"));
  ASSERT_EQ(run("plan task.json -o plan.json -q").code, 0);
  r = run("evaluate task.json --plan plan.json --systems 0 -o eval.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--systems"), std::string::npos);
  EXPECT_FALSE(fs::exists(work_ / "eval.json"));
}

// ---- replan ----------------------------------------------------------------------------

// Three short grasp steps on 8 masses; `replan` after one or two of them.
const char* kThreeStepTask = R"({
  "rod": {"num_masses": 8},
  "initial": [[0.0, 0.0], [0.14, 0.0]],
  "target": [[0.0, 0.006], [0.14, 0.006]],
  "grasps": {"points": [0, 3, 6], "sequences": [[[0], [6], [3]], [[6], [0], [3]]], "duration": 0.05},
  "robust": {"systems": 2, "validation_systems": 2},
  "mppi": {"iterations": 0},
  "refine": {"max_iterations": 4}
})";

class CliReplan : public Cli {
 protected:
  void SetUp() override {
    Cli::SetUp();
    writeText(work_ / "task.json", kThreeStepTask);
    ASSERT_EQ(run("plan task.json -o plan.json -q").code, 0);
    ASSERT_EQ(run("simulate task.json --plan plan.json -o traj.json -q").code, 0);
    // What the camera sees after step 1 (t = 0.05 s): the masses, and 10 ms before.
    const json traj = json::parse(readText(work_ / "traj.json"));
    const json& times = traj["times"];
    for (std::size_t f = 0; f < times.size(); ++f) {
      if (std::abs(times[f].get<double>() - 0.05) < 1e-9) after_one_ = traj["positions"][f];
      if (std::abs(times[f].get<double>() - 0.04) < 1e-9) before_ = traj["positions"][f];
    }
    ASSERT_FALSE(after_one_.is_null());
    ASSERT_FALSE(before_.is_null());
    writeText(work_ / "obs.json", json({{"positions", after_one_}}).dump());
  }
  json after_one_;
  json before_;
};

TEST_F(CliReplan, ReplansTheRemainingStepsFromTheObservedRope) {
  const Result r =
      run("replan task.json --plan plan.json --observed obs.json --after 1 -o next.json "
          "--task-out next_task.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("observed rope after 1 of 3 steps"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("at the plan's own controls"), std::string::npos) << r.err;
  const json plan = json::parse(readText(work_ / "plan.json"));
  const json next = json::parse(readText(work_ / "next.json"));
  ASSERT_EQ(next["sequence"].size(), 2U);
  EXPECT_EQ(next["sequence"][0], plan["sequence"][1]);
  const json& stats = next["stats"]["replan"];
  EXPECT_EQ(stats["after"], 1);
  EXPECT_EQ(stats["flipped"], false);
  EXPECT_EQ(stats["velocity"], "at rest");
  EXPECT_LT(stats["observed_rms_to_expected"].get<double>(), 1e-3);
  // Refined from the remaining controls: the ensemble around the observed rope is not the plan's,
  // so the refinement has work to do; it must lower the cost and converge (it accepts descents
  // only, so "not higher" would hold for any run).
  const json& outcome = next["stats"]["sequences"][0];
  EXPECT_LT(outcome["cost"].get<double>(), 0.99 * outcome["initial_cost"].get<double>());
  EXPECT_FALSE(outcome["refine"]["iterations"].empty());
  // A replan's budget: its 6 iterations (2 steps left) or the gradient tolerance before them.
  const std::string termination = outcome["refine"]["termination"];
  EXPECT_TRUE(termination == "gradient_tolerance" || termination == "max_iterations")
      << outcome["refine"]["message"];
  // The task of the observed rope runs the new plan.
  const Task observed = loadTask(work_ / "next_task.json");
  ASSERT_EQ(observed.rest.cols(), 8);
  EXPECT_NEAR(observed.nominal(0, 7), after_one_[7][0].get<double>(), 1e-3);
  EXPECT_EQ(run("simulate next_task.json --plan next.json -o next_traj.json -q").code, 0);
  EXPECT_EQ(run("evaluate next_task.json --plan next.json --systems 3 -o next_eval.json -q").code, 0);
}

TEST_F(CliReplan, AReversedObservationWithAnEarlierFrameIsRecognised) {
  json reversed = after_one_;
  std::reverse(reversed.begin(), reversed.end());
  writeText(work_ / "rev.json",
            json({{"positions", reversed}, {"previous", {{"positions", before_}, {"seconds_before", 0.01}}}})
                .dump());
  const Result r = run("replan task.json --plan plan.json --observed rev.json --after 1 -o next.json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("rev.json: the positions run from the rope's other end; reversed them"),
            std::string::npos)
      << r.err;
  const json next = json::parse(readText(work_ / "next.json"));
  EXPECT_EQ(next["stats"]["replan"]["flipped"], true);
  EXPECT_EQ(next["stats"]["replan"]["velocity"], "from the earlier frame");
}

TEST_F(CliReplan, BeforeTheFirstStepTheWholePlanIsRefinedForTheRopeAsItLies) {
  // The rope laid out 4 mm higher than the task says, at rest.
  const json traj = json::parse(readText(work_ / "traj.json"));
  json moved = traj["positions"][0];
  for (json& p : moved) p[1] = p[1].get<double>() + 0.004;
  writeText(work_ / "start.json", json({{"positions", moved}}).dump());
  const Result r =
      run("replan task.json --plan plan.json --observed start.json --after 0 -o next.json "
          "--task-out next_task.json -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(readText(work_ / "next.json"))["sequence"].size(), 3U);
  const Task observed = loadTask(work_ / "next_task.json");
  EXPECT_NEAR((observed.rest - observed.nominal).cwiseAbs().maxCoeff(), 0.0, 1e-12);  // relaxed
  EXPECT_NEAR(observed.nominal(1, 0), 0.004, 1e-9);
  writeText(
      work_ / "start_moving.json",
      json({{"positions", moved}, {"previous", {{"positions", moved}, {"seconds_before", 0.01}}}}).dump());
  expectOneErrorLine(
      run("replan task.json --plan plan.json --observed start_moving.json --after 0 -o n.json"),
      "--after: 0: the rope is at rest");
}

// A replan's budget by default (12 / K iterations for K steps left, at a multiple of the task's
// step, which its stats name); --thorough refines with the task's.
TEST_F(CliReplan, HasItsOwnBudgetAndThoroughTakesTheTasks) {
  ASSERT_EQ(run("replan task.json --plan plan.json --observed obs.json --after 1 -o fast.json -q").code, 0);
  ASSERT_EQ(
      run("replan task.json --plan plan.json --observed obs.json --after 1 --thorough -o full.json -q").code,
      0);
  const json fast = json::parse(readText(work_ / "fast.json"));
  const json full = json::parse(readText(work_ / "full.json"));
  const double task_dt = loadTask(work_ / "task.json").schedule_settings.dt;
  EXPECT_GT(fast["stats"]["replan"]["dt"].get<double>(), task_dt);
  EXPECT_EQ(full["stats"]["replan"]["dt"].get<double>(), task_dt);
  EXPECT_LE(fast["stats"]["sequences"][0]["refine"]["iterations"].size(), 6U);  // 12 / 2 steps left
  EXPECT_EQ(fast["stats"]["replan"]["systems"], 2);  // the task's 2: fewer than the budget's 8
  // The copies' rest shapes follow the ensemble's σ (the task sets no σ_ρ).
  EXPECT_EQ(fast["stats"]["replan"]["rest_perturbation_std"], fast["stats"]["replan"]["perturbation_std"]);
  // Both plans run at the task's step, and both improve on the remaining controls there.
  for (const char* name : {"fast.json", "full.json"}) {
    const json plan = json::parse(readText(work_ / name));
    EXPECT_LT(plan["stats"]["sequences"][0]["cost"].get<double>(),
              plan["stats"]["sequences"][0]["initial_cost"].get<double>())
        << name;
  }
}

TEST_F(CliReplan, SearchReChoosesTheRemainingGraspPoints) {
  const Result r =
      run("replan task.json --plan plan.json --observed obs.json --after 1 --search -o next.json -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const json next = json::parse(readText(work_ / "next.json"));
  // Endings of the task's sequences with two steps: [6][3] and [0][3].
  EXPECT_EQ(next["stats"]["sequences"].size(), 2U);
  EXPECT_EQ(next["stats"]["replan"]["search"], true);
}

TEST_F(CliReplan, BadArgumentsAndObservationsAreRefusedWithNoOutput) {
  const std::set<std::string> before = workFiles();
  const auto replan = [&](const std::string& extra) {
    return run("replan task.json --plan plan.json -o next.json --task-out t.json " + extra);
  };
  expectOneErrorLine(replan("--observed obs.json --after -1"),
                     "--after: the plan has 3 grasp steps, so 0 to 2");
  expectOneErrorLine(replan("--observed obs.json --after 3"), "--after");
  expectOneErrorLine(replan("--observed absent.json --after 1"), "absent.json");
  json few = json::array({after_one_[0], after_one_[3], after_one_[7]});
  writeText(work_ / "few.json", json({{"positions", few}}).dump());
  expectOneErrorLine(replan("--observed few.json --after 1"),
                     "few.json: positions: has 3 points; at least 5");
  json longer = after_one_;
  for (json& p : longer) p[0] = 1.5 * p[0].get<double>();
  writeText(work_ / "long.json", json({{"positions", longer}}).dump());
  expectOneErrorLine(replan("--observed long.json --after 1"),
                     "long.json: positions: is 0.2098 m long, the rope 0.14 m (+50 %): more than 10 % off");
  writeText(work_ / "typo.json", json({{"positions", after_one_}, {"previus", 1}}).dump());
  expectOneErrorLine(replan("--observed typo.json --after 1"), "typo.json: previus: unknown field");
  writeText(work_ / "nodt.json",
            json({{"positions", after_one_}, {"previous", {{"positions", before_}}}}).dump());
  expectOneErrorLine(replan("--observed nodt.json --after 1"),
                     "nodt.json: previous.seconds_before: is required");
  writeText(work_ / "zerodt.json",
            json({{"positions", after_one_}, {"previous", {{"positions", before_}, {"seconds_before", 0}}}})
                .dump());
  expectOneErrorLine(replan("--observed zerodt.json --after 1"),
                     "previous.seconds_before: must be a positive");
  writeText(work_ / "bad.json", json({{"positions", "here"}}).dump());
  expectOneErrorLine(replan("--observed bad.json --after 1"),
                     "bad.json: positions: must be a list of points");
  expectOneErrorLine(run("replan task.json --plan plan.json --observed obs.json --after 1 -o obs.json"),
                     "-o");
  expectOneErrorLine(
      run("replan task.json --plan plan.json --observed obs.json --after 1 -o n.json --task-out n.json"),
      "--task-out: must differ from -o");
  std::set<std::string> expected = before;
  for (const char* f : {"few.json", "long.json", "typo.json", "nodt.json", "zerodt.json", "bad.json"})
    expected.insert(f);
  EXPECT_EQ(workFiles(), expected);
}

// ---- calibrate -------------------------------------------------------------------------

// Trials recorded on a rope whose friction is 0.4 (the task says 0.5): the plan of the three-step
// task, seen every 10 ms (every other frame listed from the other end in the second trial).
class CliCalibrate : public CliReplan {
 protected:
  void SetUp() override {
    CliReplan::SetUp();
    json truth = json::parse(kThreeStepTask);
    truth["rod"]["friction"] = 0.4;
    writeText(work_ / "truth.json", truth.dump());
    ASSERT_EQ(run("simulate truth.json --plan plan.json -o truth_traj.json -q").code, 0);
    const json traj = json::parse(readText(work_ / "truth_traj.json"));
    const json plan = json::parse(readText(work_ / "plan.json"));
    for (int variant = 0; variant < 2; ++variant) {
      json observed = json::array();
      for (std::size_t f = 10; f < traj["times"].size(); f += 10) {
        json positions = traj["positions"][f];
        if (variant == 1 && f % 20 == 0) std::reverse(positions.begin(), positions.end());
        observed.push_back({{"time", traj["times"][f]}, {"positions", positions}});
      }
      trial_ = {{"initial", traj["positions"][0]}, {"plan", plan}, {"observed", observed}};
      writeText(work_ / ("trial" + std::to_string(variant) + ".json"), trial_.dump());
    }
  }
  json trial_;
};

TEST_F(CliCalibrate, FitsTheFrictionOfTheRecordedRope) {
  const Result r = run("calibrate task.json trial0.json trial1.json -o fit.json --fit friction --noise 1e-6");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("trial1.json: 7 frame(s) listed from the rope's other end"), std::string::npos)
      << r.err;
  EXPECT_NE(r.out.find("friction"), std::string::npos) << r.out;
  const json fit = json::parse(readText(work_ / "fit.json"));
  EXPECT_NEAR(fit["rod"]["friction"].get<double>(), 0.4, 1e-6);
  EXPECT_EQ(fit["identifiable"]["friction"], true);
  EXPECT_NEAR(fit["estimate"]["friction"].get<double>(), 0.4, 1e-6);
  EXPECT_TRUE(fit["not_identifiable_because"].empty());
  EXPECT_LT(fit["residual_rms"].get<double>(), 1e-8);
  EXPECT_EQ(fit["trials"].size(), 2U);
  for (const char* key : {"std", "correlation", "iterations", "termination", "seconds", "start", "fitted"}) {
    EXPECT_TRUE(fit.contains(key)) << key;
  }
  // The fitted rod pastes into a task.
  json task = json::parse(kThreeStepTask);
  task["rod"].update(fit["rod"]);
  EXPECT_NO_THROW((void)parseTask(task.dump()));
}

// A time limit that has passed before the first iteration: the fit file is still written, at the
// start, marked incomplete, with a warning; without the limit the same fit is complete.
TEST_F(CliCalibrate, ATimeLimitWritesTheFitSoFarMarkedIncomplete) {
  const Result r =
      run("calibrate task.json trial0.json trial1.json -o fit.json --fit friction --noise 1e-6 "
          "--time-limit 1e-9");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("dloplan: warning: calibrate: time_limit: the fit is the one found so far"),
            std::string::npos)
      << r.err;
  const json fit = json::parse(readText(work_ / "fit.json"));
  EXPECT_EQ(fit["complete"], false);
  EXPECT_EQ(fit["termination"], "time_limit");
  EXPECT_EQ(fit["iterations"], 0);
  EXPECT_EQ(fit["rod"]["friction"].get<double>(), fit["start"]["friction"].get<double>());
  ASSERT_EQ(run("calibrate task.json trial0.json trial1.json -o fit.json --fit friction --noise 1e-6").code,
            0);
  EXPECT_EQ(json::parse(readText(work_ / "fit.json"))["complete"], true);
}

TEST_F(CliCalibrate, BadTrialsAndOptionsAreRefusedWithNoOutput) {
  const std::set<std::string> before = workFiles();
  expectOneErrorLine(run("calibrate task.json trial0.json -o fit.json --fit stiffness"),
                     "--fit: unknown rod parameter \"stiffness\"");
  expectOneErrorLine(run("calibrate task.json trial0.json -o fit.json --fit friction,friction"),
                     "--fit: friction is named twice");
  expectOneErrorLine(run("calibrate task.json trial0.json -o fit.json --fit stretch_damping"),
                     "--fit: stretch_damping is 0 in the task");
  expectOneErrorLine(run("calibrate task.json trial0.json -o trial0.json"), "-o");
  const auto refuse = [&](const std::function<void(json&)>& mutate, const std::string& names) {
    json bad = trial_;
    mutate(bad);
    writeText(work_ / "bad.json", bad.dump());
    expectOneErrorLine(run("calibrate task.json bad.json -o fit.json"), "bad.json: " + names);
  };
  refuse([](json& t) { t.erase("plan"); }, "plan: is required");
  refuse([](json& t) { t["plan"]["sequence"][0][0] = 7; }, "plan.sequence[0][0]: grasp point 7 is outside");
  refuse([](json& t) { t.erase("observed"); }, "observed: is required");
  refuse([](json& t) { t["observed"] = json::array(); }, "observed: must be a non-empty list");
  refuse([](json& t) { t["observed"][1]["time"] = 0.0205; },
         "observed[1].time: 0.0205 s is not a whole number");
  refuse([](json& t) { t["observed"][1]["time"] = 0.005; },
         "observed[1].time: frames must come in increasing time");
  refuse([](json& t) { t["observed"][0]["time"] = 9.0; }, "observed[0].time: must be between 0 and");
  refuse([](json& t) { t["observed"][0].erase("time"); }, "observed[0].time: is required");
  refuse(
      [](json& t) {
        t["observed"][0]["positions"] = json::array({{0, 0}, {0.14, 0}});
      },
      "observed[0].positions: has 2 points; at least 5");
  refuse([](json& t) { t["observed"][0]["seen"] = 1; }, "observed[0].seen: unknown field");
  refuse(
      [](json& t) {
        t["initial"] = json::array({{0, 0}, {0.3, 0}, {0.5, 0}, {0.6, 0}, {0.7, 0}});
      },
      "initial: is 0.7 m long, the rope 0.14 m");
  std::set<std::string> expected = before;
  expected.insert("bad.json");
  EXPECT_EQ(workFiles(), expected);
}

TEST_F(Cli, TheBundledObservationAndTrialRunThroughReplanAndCalibrate) {
  const fs::path dir = kSource / "examples/closed_loop";
  const Result replanned =
      run("replan " + quote(kTask.string()) + " --plan " + quote(kPlan.string()) + " --observed " +
          quote((dir / "s_shape_after_step_1.json").string()) + " --after 1 --time-limit 0.1 -o next.json");
  ASSERT_EQ(replanned.code, 0) << replanned.err;
  EXPECT_NE(replanned.err.find("reversed them"), std::string::npos) << replanned.err;
  EXPECT_EQ(json::parse(readText(work_ / "next.json"))["sequence"].size(), 2U);
  const Result fitted = run("calibrate " + quote(kTask.string()) + " " +
                            quote((dir / "s_shape_trial.json").string()) + " -o fit.json -q");
  ASSERT_EQ(fitted.code, 0) << fitted.err;
  const json fit = json::parse(readText(work_ / "fit.json"));
  // The trial was recorded on the task's own rope with 1 mm of noise.
  EXPECT_NEAR(fit["rod"]["friction"].get<double>(), 0.3, 0.03);
  EXPECT_LT(fit["residual_rms"].get<double>(), 3e-3);
}

// ---- render ----------------------------------------------------------------------------

TEST_F(Cli, RenderWritesAPictureAndRefusesAnUnknownFormat) {
  const std::string inputs = quote(kTask.string()) + " --plan " + quote(kPlan.string());
  Result r = run("render " + inputs + " -o out.png --width 320 --height 240 --layers initial,final,legend");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(workFiles(), (std::set<std::string>{"out.png"}));
  const std::string png = readText(work_ / "out.png");
  ASSERT_GT(png.size(), 24U);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // Width and height are big-endian at bytes 16 and 20 of the IHDR chunk.
  const auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned>(static_cast<unsigned char>(png[at])) << 24) |
           (static_cast<unsigned>(static_cast<unsigned char>(png[at + 1])) << 16) |
           (static_cast<unsigned>(static_cast<unsigned char>(png[at + 2])) << 8) |
           static_cast<unsigned>(static_cast<unsigned char>(png[at + 3]));
  };
  EXPECT_EQ(be32(16), 320U);
  EXPECT_EQ(be32(20), 240U);

  r = run("render " + inputs + " -o out.txt");
  expectOneErrorLine(r, "-o");
  r = run("render " + inputs + " -o out.svg --layers initial,nonsense");
  expectOneErrorLine(r, "--layers: unknown layer \"nonsense\"");
  r = run("render " + inputs + " -o out.pdf --width 0");
  expectOneErrorLine(r, "--width");
  fs::copy_file(kPlan, work_ / "plan.png");
  r = run("render " + quote(kTask.string()) + " --plan plan.png -o plan.png");
  expectOneErrorLine(r, "-o");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"out.png", "plan.png"}));
}

TEST_F(Cli, RenderWritesAnAnimation) {
  const std::string inputs = quote(kTask.string()) + " --plan " + quote(kPlan.string());
  Result r = run("render " + inputs + " -o anim.HTML --fps 10");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(workFiles(), (std::set<std::string>{"anim.HTML"}));
  const std::string html = readText(work_ / "anim.HTML");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0U);
  EXPECT_NE(html.find("</html>"), std::string::npos);

  r = run("render " + inputs + " -o anim2.html --fps 0");
  expectOneErrorLine(r, "--fps");
  r = run("render " + inputs + " -o out.png --fps 30");
  expectOneErrorLine(r, "--fps");
  r = run("render " + inputs + " -o out.txt");
  expectOneErrorLine(r, ".html");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"anim.HTML"}));
}

TEST_F(Cli, RenderDrawsAnObservationFromTheEndOfItsStep) {
  const std::string inputs = quote(kTask.string()) + " --plan " + quote(kPlan.string());
  const fs::path observed = kSource / "examples/closed_loop/s_shape_after_step_1.json";
  Result r =
      run("render " + inputs + " --observed " + quote(observed.string()) + " --after 1 -o seen.html -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string html = readText(work_ / "seen.html");
  // One observation taken at the end of step 1 (1000 steps of 1 ms), with all its points.
  const std::size_t at = html.find("\"observations\":[{\"points\":");
  ASSERT_NE(at, std::string::npos);
  const nlohmann::json positions = nlohmann::json::parse(readText(observed))["positions"];
  EXPECT_NE(html.find("\"points\":" + std::to_string(positions.size()) + ",\"step\":1000,", at),
            std::string::npos);

  r = run("render " + inputs + " --observed " + quote(observed.string()) + " -o a.html");
  expectOneErrorLine(r, "--after: needed with --observed");
  r = run("render " + inputs + " --after 1 -o a.html");
  expectOneErrorLine(r, "--observed: needed with --after");
  r = run("render " + inputs + " --observed " + quote(observed.string()) + " --after 4 -o a.html");
  expectOneErrorLine(r, "--after: the plan has 3 grasp steps");
  r = run("render " + inputs + " --observed " + quote(observed.string()) + " --after 1 -o a.png");
  expectOneErrorLine(r, "--observed: only for an animation");
  writeText(work_ / "short.json", R"({"positions": [[0, 0], [0.01, 0], [0.02, 0], [0.03, 0], [0.04, 0]]})");
  r = run("render " + inputs + " --observed short.json --after 1 -o a.html");
  expectOneErrorLine(r, "positions");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"seen.html", "short.json"}));
}

// ---- export ----------------------------------------------------------------------------

TEST_F(Cli, ExportWritesGripperTrajectoriesAndRefusesAnUnknownFormat) {
  const std::string inputs = quote(kTask.string()) + " --plan " + quote(kPlan.string());
  Result r = run("export " + inputs + " -o g.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(workFiles(), (std::set<std::string>{"g.csv"}));
  std::istringstream csv(readText(work_ / "g.csv"));
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "time,gripper,step,point,event,x,y,theta");
  int rows = 0;
  int grasps = 0;
  int releases = 0;
  while (std::getline(csv, line)) {
    ++rows;
    if (line.find(",grasp,") != std::string::npos) ++grasps;
    if (line.find(",release,") != std::string::npos) ++releases;
  }
  // The hand plan: 3 single-gripper steps of 1 s at 100 Hz, both ends of each.
  EXPECT_EQ(rows, 3 * 101);
  EXPECT_EQ(grasps, 3);
  EXPECT_EQ(releases, 3);

  r = run("export " + inputs + " -o g.json --rate 10 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const json exported = json::parse(readText(work_ / "g.json"));
  EXPECT_EQ(exported["rate"].get<double>(), 10.0);
  ASSERT_EQ(exported["grippers"].size(), 3U);
  EXPECT_EQ(exported["grippers"][0]["samples"].size(), 11U);

  r = run("export " + inputs + " -o g.txt");
  expectOneErrorLine(r, "-o");
  r = run("export " + inputs + " -o g2.csv --rate 0");
  expectOneErrorLine(r, "--rate");
  r = run("export " + inputs + " -o g2.csv --rate 5000");
  expectOneErrorLine(r, "--rate");
  r = run("export " + quote(kTask.string()) + " --plan " + quote(kTask.string()) + " -o " +
          quote(kTask.string()));
  expectOneErrorLine(r, "-o");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"g.csv", "g.json"}));
}

TEST_F(Cli, ExportWarnsAboutTheTasksLimits) {
  json task = json::parse(readText(kTask));
  task["limits"] = {{"max_speed", 0.05}, {"workspace", {{-1.0, -1.0}, {1.0, 1.0}}}};
  writeText(work_ / "task.json", task.dump());
  const Result r = run("export task.json --plan " + quote(kPlan.string()) + " -o g.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("dloplan: warning: gripper 0 of step 0 (point 0) at t = "), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("exceeds limits.max_speed 0.05"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("limits.workspace"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(work_ / "g.csv"));
}

TEST_F(Cli, ConvergencePlotOfAPlan) {
  json task = json::parse(kSmallTask);
  task["mppi"] = {{"iterations", 3}, {"samples", 8}};
  writeText(work_ / "task.json", task.dump());
  ASSERT_EQ(run("plan task.json -o plan.json -q").code, 0);
  const Result ok = run("convergence plan.json -o conv.png --width 300 --height 200");
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(fs::exists(work_ / "conv.png"));
  const Result bad = run("convergence plan.json -o conv.txt");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  EXPECT_FALSE(fs::exists(work_ / "conv.txt"));
}

TEST_F(Cli, PlanCanWriteItsPictureToo) {
  writeText(work_ / "task.json", kSmallTask);
  const Result r = run("plan task.json -o plan.json --render plan.png -q");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(work_ / "plan.json"));
  EXPECT_TRUE(fs::exists(work_ / "plan.png"));
  const Result bad = run("plan task.json -o plan2.json --render plan.txt");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--render"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(work_ / "plan2.json"));  // refused before planning
  const Result html = run("plan task.json -o plan3.json --render plan3.html -q");
  EXPECT_EQ(html.code, 0) << html.err;
  EXPECT_TRUE(fs::exists(work_ / "plan3.html"));
}

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

// Issue 7, numerical faults: a plan far outside what the model describes (1 km/s) runs through
// every command without a NaN or an infinity in any output, and each command says what happened.
TEST_F(Cli, AnAbsurdPlanIsNamedAndNoOutputHoldsANonFiniteNumber) {
  writeText(work_ / "absurd.json", R"({"sequence": [[0]], "duration": 1.0, "pieces": 1,
    "controls": [[[[[1000.0, 0, 0, 0]], [[0, 0, 0, 0]], [[0, 0, 0, 0]]]]]})");
  const auto finite = [](const json& value, const auto& self) -> bool {
    if (value.is_number()) return std::isfinite(value.get<double>());
    if (value.is_array() || value.is_object()) {
      return std::all_of(value.begin(), value.end(), [&](const json& v) { return self(v, self); });
    }
    return true;
  };
  const std::string task = kSource / "examples/line.json";
  const Result sim = simulate(task, "absurd.json", "traj.json");
  EXPECT_EQ(sim.code, 0) << sim.err;
  EXPECT_NE(sim.err.find("warning: simulate: the rope was torn apart from t = 0.001 s"), std::string::npos)
      << sim.err;
  EXPECT_NE(sim.err.find("faster than 20 m/s"), std::string::npos) << sim.err;
  const std::string trajectory = readText(work_ / "traj.json");
  EXPECT_TRUE(finite(json::parse(trajectory), finite));
  EXPECT_EQ(trajectory.find("null"), std::string::npos);

  const Result eval = run("evaluate " + quote(task) + " --plan absurd.json --systems 4 -o eval.json");
  EXPECT_EQ(eval.code, 0) << eval.err;
  EXPECT_NE(eval.err.find("warning: evaluate (worst of 4 systems): the rope was torn apart"),
            std::string::npos)
      << eval.err;
  const json evaluation = json::parse(readText(work_ / "eval.json"));
  EXPECT_TRUE(finite(evaluation, finite));
  EXPECT_FALSE(evaluation.at("warnings").empty());

  const Result exported = run("export " + quote(task) + " --plan absurd.json -o grippers.csv");
  EXPECT_EQ(exported.code, 0) << exported.err;
  EXPECT_NE(exported.err.find("warning: export: the rope was torn apart"), std::string::npos) << exported.err;
  const std::string csv = readText(work_ / "grippers.csv");
  for (const char* bad : {"nan", "inf", "NaN", "Inf"}) EXPECT_EQ(csv.find(bad), std::string::npos) << bad;
}

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

// Issue 7, memory: a task whose estimate exceeds what the machine has is refused before any
// work, with the estimate and the field to lower in one line; a normal plan records both.
TEST_F(Cli, APlanTooBigForTheMachineIsRefusedUpFront) {
  json task = json::parse(readText(kTask));
  task["grasps"] = {{"sequence_length", 20}, {"pieces", 64}, {"sequences", {json::array()}}};
  for (int k = 0; k < 20; ++k) task["grasps"]["sequences"][0].push_back({0, 12});
  task["robust"] = {{"systems", 4096}};  // 4096 Hessians of 30720² doubles: about 28 TiB
  writeText(work_ / "big.json", task.dump());
  const Result r = run("plan big.json -o plan.json");
  expectOneErrorLine(r, "big.json: robust.systems: the plan needs about 28.");
  EXPECT_NE(r.err.find("TiB of memory (Gauss-Newton Hessians (one per system): "), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("available here; lower robust.systems"), std::string::npos) << r.err;
  EXPECT_EQ(workFiles(), (std::set<std::string>{"big.json"}));
}

// Issue 16, bigger grasp spaces: 7 points over 4 steps (2401 sequences) on short grasps, searched
// exhaustively (every sequence's record kept: the estimate's largest part) and by the beam
// (28 sequences recorded). Each estimate is near its measured peak and never far below it; the
// progress and the summary say what the beam search did.
TEST_F(Cli, TheLargeGraspSpacesMemoryEstimateMatchesTheMeasuredPeak) {
  json task = {{"initial", {{-0.19, 0.0}, {0.19, 0.0}}},
               {"target", {{-0.19, 0.004}, {0.19, 0.004}}},
               {"grasps", {{"points", {0, 3, 6, 9, 12, 15, 18}}, {"sequence_length", 4}, {"duration", 0.02}}},
               {"robust", {{"systems", 2}, {"validation_systems", 0}}},
               {"mppi", {{"samples", 8}, {"iterations", 3}}},
               {"refine", {{"max_iterations", 2}, {"candidates", 2}, {"screen_iterations", 1}}}};
  std::vector<double> estimates;
  for (const bool beam : {false, true}) {
    if (beam) task["grasps"]["search"] = "beam";
    writeText(work_ / "large.json", task.dump());
    const Result r = run("plan large.json -o plan.json");
    ASSERT_EQ(r.code, 0) << r.err;
    const json plan = json::parse(readText(work_ / "plan.json"));
    const json& memory = plan["stats"]["memory"];
    const double estimate = memory["estimate_bytes"].get<double>();
    const double peak = memory["peak_bytes"].get<double>();
    estimates.push_back(estimate);
    EXPECT_EQ(plan["stats"]["sequences"].size(), beam ? 28U : 2401U);
    // The estimate is an upper bound (docs/results.md, "Memory"), and not a loose one.
    // AddressSanitizer's shadow memory and redzones are not in the estimate.
    if (!test::kUnderAddressSanitizer) {
      EXPECT_GE(estimate, peak) << (beam ? "beam" : "exhaustive");
      EXPECT_LT(estimate, 2.0 * peak) << (beam ? "beam" : "exhaustive");
    }
    EXPECT_NE(r.err.find("chose "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(" of 2401 sequences: "), std::string::npos) << r.err;
    if (beam) {
      ASSERT_EQ(plan["stats"]["beam"].size(), 3U);
      EXPECT_EQ(plan["stats"]["beam"][1]["prefixes"].size(), 28U);
      EXPECT_EQ(plan["stats"]["beam"][1]["kept"].size(), 4U);
      EXPECT_NE(r.err.find("beam stage 3/4 [28/28] "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("coarse [28/28] "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("beam search kept 4 of 7 1-step prefixes, 4 of 28 2-step prefixes, 4 of 28 "
                           "3-step prefixes; MPPI searched 28 of the 2401 sequences"),
                std::string::npos)
          << r.err;
    } else {
      EXPECT_FALSE(plan["stats"].contains("beam"));
      EXPECT_NE(r.err.find("coarse [2401/2401] "), std::string::npos) << r.err;
    }
  }
  EXPECT_LT(estimates[1], estimates[0]);
}

TEST_F(Cli, APlanRecordsItsEstimatedAndPeakMemory) {
  writeText(work_ / "task.json", kSmallTask);
  ASSERT_EQ(run("plan task.json -o plan.json -q").code, 0);
  const json memory = json::parse(readText(work_ / "plan.json"))["stats"]["memory"];
  const double estimate = memory["estimate_bytes"].get<double>();
  const double peak = memory["peak_bytes"].get<double>();
  EXPECT_GT(peak, 1e6);
  EXPECT_GT(estimate, 1e6);
  if (!test::kUnderAddressSanitizer) {  // its shadow memory and redzones are not in the estimate
    EXPECT_GE(estimate, peak);          // an upper bound (docs/results.md, "Memory")
    EXPECT_LT(estimate, 4.0 * peak);
  }
}

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

// Issue 7, nothing lost: a disk that fills up mid-write (here a 1 KiB file size limit, with
// SIGXFSZ ignored so that the write fails as on a full disk) gives a clear error, leaves the
// earlier output untouched and no temporary file behind.
TEST_F(Cli, AFullDiskIsAClearErrorAndTheEarlierOutputIsUntouched) {
  writeText(work_ / "traj.json", "{\"earlier\": true}\n");
  const std::string command = "cd " + quote(work_.string()) + " && (trap '' XFSZ; ulimit -f 1; " +
                              quote(DLOPLAN_CLI) + " simulate " + quote(kTask.string()) + " --plan " +
                              quote(kPlan.string()) + " -o traj.json) 2>" +
                              quote((root_ / "stderr").string());
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  const std::string err = readText(root_ / "stderr");
  EXPECT_EQ(err, "dloplan: error: output: cannot write traj.json: File too large\n");
  EXPECT_EQ(readText(work_ / "traj.json"), "{\"earlier\": true}\n");
  EXPECT_EQ(workFiles(), (std::set<std::string>{"traj.json"}));
}

}  // namespace
}  // namespace dloplan
