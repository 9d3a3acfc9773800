#pragma once

// The commands of `dloplan`, one file each (cli/<command>.cpp): its options on its subcommand of
// the app, and how it runs once they are parsed.

#include <CLI/CLI.hpp>

#include <functional>

#include "dloplan/common/process_group.hpp"

namespace dloplan::cli {

struct Command {
  CLI::App* subcommand = nullptr;
  // Runs the parsed command; returns the process exit code (input errors are thrown as
  // InputError). `processes`: those of an mpirun, for a distributed command.
  std::function<int(const ProcessGroup& processes)> run;
  // Plan and replan under mpirun: every process runs the command and splits the planner's work
  // with the others (docs/scaling.md), and the first (rank 0) writes the files. Any other
  // command runs on the first process alone.
  bool distributed = false;
};

Command addSimulate(CLI::App& app);
Command addPlan(CLI::App& app);
Command addReplan(CLI::App& app);
Command addCalibrate(CLI::App& app);
Command addEvaluate(CLI::App& app);
Command addRender(CLI::App& app);
Command addConvergence(CLI::App& app);
Command addExport(CLI::App& app);

// A seed is a whole number; its range is the request's check (dloplan::kMaxSeed).
const CLI::Validator& seedCheck();

}  // namespace dloplan::cli
