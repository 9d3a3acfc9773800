// dloplan: robust manipulation planning for deformable linear objects.

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "dloplan/app/requests.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/process_group.hpp"

namespace {
constexpr int kInputErrorExit = 2;
}  // namespace

const CLI::Validator& dloplan::cli::seedCheck() {
  static const CLI::Validator check(
      [](const std::string& text) -> std::string {
        std::size_t used = 0;
        try {
          (void)std::stoull(text, &used);
        } catch (...) {
          used = 0;
        }
        if (used == 0 || used != text.size() || text.front() == '-') return dloplan::seedProblem(text);
        return "";
      },
      "SEED");
  return check;
}

// `dloplan observe ...` runs `dloplan-observe ...` from this executable's folder.
int execObserve(int argc, char** argv) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path observe =
      (ec ? std::filesystem::path(argv[0]) : self).parent_path() / "dloplan-observe";
  std::vector<char*> args;
  std::string program = observe.string();
  args.push_back(program.data());
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  ::execv(program.c_str(), args.data());
  fmt::print(
      stderr,
      "dloplan: error: observe: {} cannot be run ({}); it is built with the perception library (OpenCV, "
      "-DDLOPLAN_PERCEPTION=ON)\n",
      program, std::strerror(errno));
  return kInputErrorExit;
}

int main(int argc, char** argv) {
  if (argc >= 2 && std::string_view(argv[1]) == "observe") return execObserve(argc, argv);
  CLI::App app{
      "dloplan: plans how a robot grasps and drags a rope, cable or band into a goal "
      "shape, robustly to how the real rope starts."};
  app.set_version_flag("--version", std::string("dloplan ") + DLOPLAN_VERSION);
  app.require_subcommand(1);

  namespace cli = dloplan::cli;
  // In the order of dloplan --help.
  std::vector<cli::Command> commands = {cli::addSimulate(app), cli::addPlan(app), cli::addReplan(app)};
  // `observe` is its own executable beside this one (cli/observe_main.cpp): OpenCV stays out of
  // the planner's process. Listed here for --help; run by exec before parsing.
  app.add_subcommand(
         "observe",
         "Find the rope in a top-down camera frame and write its polyline on the table: an observation "
         "file for replan --observed and calibration trials (dloplan observe --help; docs/perception.md).")
      ->prefix_command()
      ->allow_extras();
  for (cli::Command (*add)(CLI::App&) :
       {cli::addCalibrate, cli::addEvaluate, cli::addRender, cli::addConvergence, cli::addExport})
    commands.push_back(add(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // One line, like every other input error (CLI11's own report adds a second line).
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    fmt::print(stderr, "dloplan: error: {} (see dloplan --help)\n", what);
    return kInputErrorExit;
  }

  // Under mpirun, plan and replan run on every process and split the work (docs/scaling.md);
  // any other command runs on the first process alone. Without mpirun nothing touches MPI.
  std::unique_ptr<dloplan::ProcessGroup> processes;
  // An error on one process of several ends them all (MPI_Abort): the others may be waiting
  // for it in a collective. Each says why, so that the reason is seen whichever ends first.
  const auto fail = [&](const std::string& what, int code) {
    if (processes && processes->distributed()) {
      fmt::print(stderr, "dloplan: error{}: {}\n",
                 processes->leader() ? std::string() : fmt::format(" (process {})", processes->rank()), what);
      std::fflush(stderr);
      processes->abort(code);
    }
    fmt::print(stderr, "dloplan: error: {}\n", what);
    return code;
  };
  try {
    const auto parsed = std::find_if(commands.begin(), commands.end(),
                                     [](const cli::Command& c) { return c.subcommand->parsed(); });
    if (parsed == commands.end()) return kInputErrorExit;
    if (parsed->distributed) {
      processes = dloplan::ProcessGroup::fromEnvironment();
    } else if (dloplan::ProcessGroup::launchedByMpirun() && dloplan::ProcessGroup::launcherRank() != 0) {
      return 0;
    }
    if (!processes) processes = dloplan::ProcessGroup::single();
    return parsed->run(*processes);
  } catch (const dloplan::InputError& e) {
    return fail(e.what(), kInputErrorExit);
  } catch (const std::exception& e) {
    return fail(e.what(), 1);
  }
}
