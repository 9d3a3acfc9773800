#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dloplan/common/process_group.hpp"

namespace dloplan::cli {

struct SimulateArgs {
  std::string task;
  std::string plan;
  std::string output;
  int every = 1;
  bool quiet = false;
};

struct PlanArgs {
  std::string task;
  std::string output;
  std::optional<std::uint64_t> seed;
  std::optional<double> time_limit;
  std::string render;  // optional picture of the plan, written beside it
  int threads = 0;
  bool quiet = false;
  bool reproducible = false;  // no wall-clock times or thread count in the plan
};

struct ReplanArgs {
  std::string task;
  std::string plan;
  std::string observed;
  int after = 0;  // grasp steps of the plan already executed
  std::string output;
  std::string task_output;  // optional: the task of the observed rope, for simulate/evaluate/render
  bool search = false;
  std::optional<double> perturbation_std;  // default: ReplanOptions'
  std::optional<std::uint64_t> seed;
  std::optional<double> time_limit;
  std::string render;
  int threads = 0;
  bool quiet = false;
  bool reproducible = false;
};

struct CalibrateArgs {
  std::string task;
  std::vector<std::string> trials;
  std::string output;
  std::string fit = "bending_stiffness,friction";
  double noise = 1e-3;  // m, the camera's
  std::optional<double> time_limit;
  bool quiet = false;
};

struct EvaluateArgs {
  std::string task;
  std::string plan;
  std::string output;
  int systems = 32;
  std::optional<std::uint64_t> seed;
  std::optional<double> perturbation_std;  // default: the task's robust.perturbation_std
  std::optional<double> material_std;      // default: the task's robust.bending_std, friction_std
  std::string placement;                   // default: the task's robust.placement
  double tolerance = 0.01;                 // m
  bool sweep = false;
  std::string plot;     // sweep picture (.png, .svg, .pdf); needs --sweep
  std::string compare;  // an earlier evaluation file with a sweep, drawn beside this one
  int threads = 0;
  bool quiet = false;
};

struct RenderArgs {
  std::string task;
  std::string plan;
  std::string output;
  int width = 1200;
  int height = 800;
  std::string layers = "all";
  std::optional<double> fps;  // HTML only
  std::string observed;       // HTML only: an observation file, drawn from the end of step `after`
  std::optional<int> after;
  bool quiet = false;
};

struct ConvergenceArgs {
  std::string plan;
  std::string compare;  // empty: none
  std::string output;
  int width = 1200;
  int height = 800;
  bool quiet = false;
};

struct ExportArgs {
  std::string task;
  std::string plan;
  std::string output;
  double rate = 100.0;  // Hz
  bool quiet = false;
};

// Each returns the process exit code; input errors are thrown as InputError.
int runSimulate(const SimulateArgs& args);
// plan and replan under mpirun: every process of `processes` runs the command, splits the
// planner's work with the others (docs/scaling.md), and the first (rank 0) writes the files.
int runPlan(const PlanArgs& args, const ProcessGroup& processes);
int runReplan(const ReplanArgs& args, const ProcessGroup& processes);
int runEvaluate(const EvaluateArgs& args);
int runCalibrate(const CalibrateArgs& args);
int runRender(const RenderArgs& args);
int runExport(const ExportArgs& args);
int runConvergence(const ConvergenceArgs& args);

}  // namespace dloplan::cli
