// plan and replan: the planner with progress events, Ctrl-C and the time limit.

#include "bindings.hpp"

#include <atomic>
#include <optional>

#include "dloplan/app/requests.hpp"

namespace dloplan::python {
namespace {

py::dict eventDict(const PlannerEvent& e, const PlanningTask& planning) {
  static const char* const kKinds[] = {"coarse_done", "refine_iteration", "screened", "sequence_done",
                                       "prefix_done"};
  py::dict d;
  d["kind"] = kKinds[static_cast<int>(e.kind)];
  d["sequence"] = e.sequence;
  d["num_sequences"] = e.num_sequences;
  d["points"] = sequenceList(planning.sequences.at(static_cast<std::size_t>(e.sequence)));
  d["best_cost"] = e.best_cost;
  d["elapsed_seconds"] = e.elapsed_seconds;
  if (e.kind == PlannerEvent::Kind::kRefineIteration) {
    d["iteration"] = e.iteration.iteration;
    d["cost"] = e.iteration.cost;
    d["gradient_norm"] = e.iteration.gradient_norm;
    d["step_norm"] = e.iteration.step_norm;
    d["damping"] = e.iteration.damping;
  } else {
    d["cost"] = e.sequence_cost;
  }
  if (e.kind == PlannerEvent::Kind::kPrefixDone) d["prefix_length"] = e.prefix_length;
  if (e.kind == PlannerEvent::Kind::kScreened) {
    d["candidate"] = e.candidate;
    d["num_candidates"] = e.num_candidates;
    d["iterations"] = e.iteration.iteration;
    d["validation_cost"] = e.validation_cost;
  }
  return d;
}

// Runs a planner (plan or replan, through `run`) with the control the CLI gives it: Ctrl-C
// (KeyboardInterrupt: the best plan so far, marked incomplete) and progress events for a Python
// callable. A callable that raises stops the search and its exception is raised.
template <class Run>
Plan runPlanner(const py::object& progress, Run&& run) {
  std::atomic<bool> stop{false};
  bool interrupted = false;
  std::optional<py::error_already_set> raised;
  PlanControl control;
  control.interrupt = &stop;
  // Called on the thread that called plan() (the planner calls back outside its parallel parts).
  control.progress = [&](const PlannerEvent& e, const PlanningTask& planning) {
    const py::gil_scoped_acquire gil;
    if (raised || interrupted) return;
    if (PyErr_CheckSignals() != 0) {  // only the main thread sees signals
      if (PyErr_ExceptionMatches(PyExc_KeyboardInterrupt)) {
        PyErr_Clear();
        interrupted = true;
      } else {
        raised.emplace();
      }
      stop.store(true);
      return;
    }
    if (progress.is_none()) return;
    try {
      progress(eventDict(e, planning));
    } catch (py::error_already_set& error) {
      // Ctrl-C while the callable ran is an interruption like any other.
      if (error.matches(PyExc_KeyboardInterrupt)) {
        interrupted = true;
      } else {
        raised.emplace(std::move(error));
      }
      stop.store(true);
    }
  };
  PlanOutcome outcome;
  {
    const py::gil_scoped_release release;
    outcome = run(control);
  }
  if (raised) throw std::move(*raised);
  if (!outcome.hasResult()) {
    if (outcome.status == CommandStatus::kInterrupted) {
      PyErr_SetNone(PyExc_KeyboardInterrupt);
      throw py::error_already_set();
    }
    throw std::runtime_error(outcome.error);
  }
  warnAll(outcome.warnings);
  return std::move(*outcome.plan);
}

std::shared_ptr<const PyTask> withSeed(const std::shared_ptr<const PyTask>& task,
                                       std::optional<std::uint64_t> seed) {
  if (!seed) return task;
  auto copy = std::make_shared<PyTask>(*task);
  copy->task.ensemble.seed = *seed;
  return copy;
}

}  // namespace

void bindPlanner(py::module_& m) {
  m.def(
      "plan",
      [](const std::shared_ptr<const PyTask>& task, std::optional<std::uint64_t> seed,
         std::optional<int> threads, std::optional<double> time_limit, const py::object& progress,
         bool reproducible) {
        PlanRequest request;
        request.seed = seed;
        request.time_limit = time_limit;
        request.threads = threads.value_or(0);
        request.reproducible = reproducible;
        request.validate();
        return PyPlan{
            runPlanner(progress,
                       [&](const PlanControl& control) { return runPlan(task->task, request, control); }),
            withSeed(task, seed)};
      },
      py::arg("task"), py::kw_only(), py::arg("seed") = py::none(), py::arg("threads") = py::none(),
      py::arg("time_limit") = py::none(), py::arg("progress") = py::none(), py::arg("reproducible") = false);

  m.def(
      "replan",
      [](const std::shared_ptr<const PyTask>& task, const PyPlan& plan, const Eigen::MatrixXd& observed,
         int after, const std::optional<Eigen::MatrixXd>& previous, std::optional<double> seconds_before,
         bool search, std::optional<double> perturbation_std, bool thorough,
         std::optional<std::uint64_t> seed, std::optional<int> threads, std::optional<double> time_limit,
         const py::object& progress) {
        ReplanRequest request;
        request.after = after;
        request.observation.points = pointsFrom(observed, "observed");
        if (previous) {
          request.observation.previous = pointsFrom(*previous, "previous");
          if (!seconds_before)
            throw InputError("seconds_before", "needed with previous: how long before observed it was seen");
          request.observation.seconds_before = *seconds_before;
        } else if (seconds_before) {
          throw InputError("seconds_before", "only with previous");
        }
        request.search = search;
        request.perturbation_std = perturbation_std;
        request.thorough = thorough;
        request.run.seed = seed;
        request.run.threads = threads.value_or(0);
        request.run.time_limit = time_limit;
        const PreparedReplan prepared = [&] {
          try {
            return prepareReplan(task->task, plan.plan, request);
          } catch (const InputError& e) {  // the Python keyword
            if (e.field() == "previous.seconds_before") throw InputError("seconds_before", e.problem());
            throw;
          }
        }();
        // The task of the observed rope, which the new plan runs under.
        auto observed_task = std::make_shared<PyTask>(*task);
        observed_task->json =
            taskWithRope(task->json, prepared.observed.rope.shape, prepared.observed.rope.restShape());
        observed_task->task = parseTask(observed_task->json);
        PyPlan out{
            runPlanner(progress, [&](const PlanControl& control) { return runReplan(prepared, control); }),
            observed_task};
        return py::make_tuple(out, std::shared_ptr<const PyTask>(observed_task), prepared.observed.flipped);
      },
      py::arg("task"), py::arg("plan"), py::arg("observed"), py::arg("after"), py::kw_only(),
      py::arg("previous") = py::none(), py::arg("seconds_before") = py::none(), py::arg("search") = false,
      py::arg("perturbation_std") = py::none(), py::arg("thorough") = false, py::arg("seed") = py::none(),
      py::arg("threads") = py::none(), py::arg("time_limit") = py::none(), py::arg("progress") = py::none());
}

}  // namespace dloplan::python
