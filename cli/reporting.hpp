#pragma once

// What the commands share: reading the task and plan, naming a request's fields as options, and
// printing warnings.

#include <fmt/format.h>

#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "file_arguments.hpp"

namespace dloplan::cli {

struct TaskAndPlan {
  Task task;
  Plan plan;
};
// Both files read (errors name the file), the task's warnings printed, the plan checked against
// the task.
TaskAndPlan loadTaskAndPlan(const std::string& task_path, const std::string& plan_path, bool quiet);
Task loadTaskFile(const std::string& path, bool quiet);

// The option a request's field (include/dloplan/app/requests.hpp) came from: "time_limit" is
// --time-limit. `renamed` gives the fields that came from elsewhere, such as a file's field
// ({"previous", "obs.json: previous"}).
using Renamed = std::initializer_list<std::pair<const char*, std::string>>;
std::string optionFor(const std::string& field, Renamed renamed = {});

// Runs `run`, reporting a request's InputError under the option's name; errors about a file's
// fields ("task.json: rod.friction") pass unchanged.
template <class Run>
auto withOptionNames(Run&& run, Renamed renamed = {}) {
  try {
    return run();
  } catch (const InputError& e) {
    const std::string option = optionFor(e.field(), renamed);
    if (option == e.field()) throw;
    throw InputError(option, e.problem());
  }
}

// renderFormatFor, with .html named among the choices: render and plan --render animate too.
void pictureOrAnimation(const std::string& path, const std::string& field);
// plan's and replan's --render: a picture or animation path that is neither an input nor -o.
void checkRenderPath(const std::string& render, const std::string& output,
                     std::initializer_list<std::string> inputs);

// "dloplan: warning: <line>" for each (nothing when quiet).
void printWarnings(const std::vector<std::string>& lines, bool quiet);
// "dloplan: error: <what>" and the exit code of a command that could not finish: 3.
int failed(const std::string& what);

}  // namespace dloplan::cli
