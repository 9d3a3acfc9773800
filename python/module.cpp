// The Python module (docs/python.md): dloplan._core, wrapped by python/dloplan/__init__.py.
// Tasks and plans cross the boundary as the same JSON the files hold (through Python's json
// module), arrays as numpy; every computation runs with the GIL released.

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/common/system_memory.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/evaluation_file.hpp"
#include "dloplan/io/export.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/io/trajectory.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/planner/memory.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/planner/replan.hpp"
#include "dloplan/problem/evaluation.hpp"
#include "dloplan/refine/calibration.hpp"
#include "dloplan/render/animation.hpp"
#include "dloplan/render/render.hpp"
#if DLOPLAN_WITH_PERCEPTION
#include "dloplan/perception/camera.hpp"
#include "dloplan/perception/observe.hpp"
#endif

namespace py = pybind11;

namespace dloplan::python {
namespace {

std::string dumps(const py::object& value) {
  return py::module_::import("json").attr("dumps")(value).cast<std::string>();
}
py::object loads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

// A task with the text it was read from (for to_dict).
struct PyTask {
  Task task;
  std::string json;
};

struct PyPlan {
  Plan plan;
  std::shared_ptr<const PyTask> task;  // the task it was made for, when known (for _repr_png_)
};

// (N, 2) rows of points, as numpy shows a polyline; Eigen stores the rope as 2 × N.
Eigen::MatrixX2d rows(const Eigen::Matrix2Xd& x) {
  return x.transpose();
}

Eigen::Matrix2Xd pointsFrom(const Eigen::MatrixXd& rows, const std::string& field) {
  if (rows.cols() != 2 || rows.rows() < 1) {
    throw InputError(field, "must be an (N, 2) array of points");
  }
  if (!rows.allFinite()) throw InputError(field, "must hold finite numbers");
  return rows.transpose();
}

void checkThreads(const std::optional<int>& threads) {
  if (threads && (*threads < 0 || *threads > 1024)) {
    throw InputError("threads", "must be between 0 (all cores) and 1024, got " + std::to_string(*threads));
  }
}

py::list sequenceList(const GraspSequence& sequence) {
  py::list out;
  for (const GraspStep& step : sequence) out.append(py::cast(step.points));
  return out;
}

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

// Runs a planner (plan or replan) as the CLI does: the task's solver settings, a time limit,
// Ctrl-C (KeyboardInterrupt: the best plan so far, marked incomplete), and progress events for
// a Python callable. A callable that raises stops the search and its exception is raised.
template <class Solve>
PyPlan runPlanner(const std::shared_ptr<const PyTask>& task, const PlanningTask& planning,
                  std::optional<int> threads, std::optional<double> time_limit, const py::object& progress,
                  bool reproducible, Solve&& solve) {
  checkThreads(threads);
  PlannerOptions options = task->task.plannerOptions(threads.value_or(0));
  std::atomic<bool> stop{false};
  if (time_limit && !(*time_limit > 0.0))
    throw InputError("time_limit", "must be a positive number of seconds");
  const MemoryEstimate memory = estimatePlanMemory(planning, options);
  if (const auto available = availableMemoryBytes();
      available && memory.bytes > static_cast<double>(*available)) {
    throw InputError(memory.largest().field, "the plan needs about " + formatBytes(memory.bytes) +
                                                 " of memory (" + memory.describe() + "), more than the " +
                                                 formatBytes(static_cast<double>(*available)) +
                                                 " available here; lower " + memory.largest().field);
  }
  bool interrupted = false;
  std::optional<py::error_already_set> raised;
  // Called on the thread that called plan() (the planner calls back outside its parallel parts).
  const PlannerCallback callback = [&](const PlannerEvent& e) {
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
  // Ctrl-C (or a progress callable that raised) or the time limit; the clock starts with the plan.
  options.execution.stop =
      TerminationCondition::interrupt(&stop) ||
      TerminationCondition::timeLimit(time_limit.value_or(std::numeric_limits<double>::infinity()));
  PlannerSummary summary;
  {
    const py::gil_scoped_release release;
    summary = solve(planning, options, callback);
  }
  if (raised) throw std::move(*raised);
  if (!summary.hasResult()) {
    if (summary.status == PlannerStatus::kInterrupted) {
      PyErr_SetNone(PyExc_KeyboardInterrupt);
      throw py::error_already_set();
    }
    throw std::runtime_error("stopped before any grasp sequence was searched; no plan");
  }
  if (!std::isfinite(summary.best().cost)) {
    throw std::runtime_error(
        "the rollouts of every sequence diverged (non-finite states); no plan. Check the material, dt and "
        "the grasps");
  }
  PlanMemory recorded{memory.bytes, std::nullopt};
  if (const auto peak = peakResidentBytes()) recorded.peak_bytes = *peak;
  PyPlan out{makePlan(summary, planning, threads.value_or(0), reproducible, recorded), task};
  const py::object warn = py::module_::import("warnings").attr("warn");
  for (const std::string& line : summary.warnings)
    warn("plan: " + line, py::module_::import("builtins").attr("RuntimeWarning"));
  if (!summary.complete()) {
    warn(summary.message + ": the plan is the best found so far and is marked incomplete",
         py::module_::import("builtins").attr("RuntimeWarning"));
  }
  return out;
}

std::shared_ptr<const PyTask> withSeed(const std::shared_ptr<const PyTask>& task,
                                       std::optional<std::uint64_t> seed) {
  if (!seed) return task;
  auto copy = std::make_shared<PyTask>(*task);
  copy->task.ensemble.seed = *seed;
  return copy;
}

ControlSchedule scheduleOf(const PyTask& task, const PyPlan& plan) {
  return plan.plan.schedule(task.task);
}

// One number per frame of a trajectory, as a numpy vector.
template <class T, class Member>
py::array_t<T> perFrame(const Trajectory& t, Member member) {
  py::array_t<T> out(static_cast<py::ssize_t>(t.frames.size()));
  auto a = out.template mutable_unchecked<1>();
  for (std::size_t f = 0; f < t.frames.size(); ++f) a(static_cast<py::ssize_t>(f)) = t.frames[f].*member;
  return out;
}

#if DLOPLAN_WITH_PERCEPTION
// The camera: a path to a camera file (its errors name the file) or the dict such a file holds.
perception::Camera cameraFrom(const py::object& camera) {
  if (py::isinstance<py::dict>(camera)) return perception::parseCamera(dumps(camera));
  std::filesystem::path path;
  try {
    path = camera.cast<std::filesystem::path>();
  } catch (const py::cast_error&) {
    throw InputError("camera", "must be a path to a camera file or the dict it holds");
  }
  return perception::loadCamera(path);
}

// An earlier polyline of the rope: an observation dict (its "positions", checked as the CLI's
// --previous file is) or an (M, 2) array, checked the same way.
Eigen::Matrix2Xd previousFrom(const py::object& previous) {
  if (py::isinstance<py::dict>(previous)) return perception::parseRopePolyline(dumps(previous), "previous");
  Eigen::MatrixXd points;
  try {
    points = previous.cast<Eigen::MatrixXd>();
  } catch (const py::cast_error&) {
    throw InputError("previous",
                     "must be an (M, 2) array of points (m) or an observation dict with \"positions\"");
  }
  Eigen::Matrix2Xd polyline = pointsFrom(points, "previous");
  if (polyline.cols() < 2)
    throw InputError("previous", "needs at least 2 points, got " + std::to_string(polyline.cols()));
  const double length = arcLength(polyline);
  if (!(length > 0.0)) throw InputError("previous", "has zero length: all points coincide");
  if (!std::isfinite(length))
    throw InputError("previous", "is too long: its length overflows (coordinates are in m)");
  return polyline;
}

// An array of `dtype` with the given shape (-1: any), as a C-contiguous copy when it is not one
// already (a slice, a reversed view); the caller keeps it alive while the library reads it.
template <class T>
py::array_t<T, py::array::c_style> contiguous(const py::object& value, const std::vector<py::ssize_t>& shape,
                                              const char* field, const char* what) {
  const InputError wrong(field, std::string("must be ") + what);
  // Of exactly this dtype (a native byte order): another is refused rather than converted.
  if (!py::isinstance<py::array_t<T, 0>>(value)) throw wrong;
  const auto array = py::reinterpret_borrow<py::array>(value);
  if (array.ndim() != static_cast<py::ssize_t>(shape.size())) throw wrong;
  for (std::size_t d = 0; d < shape.size(); ++d) {
    const py::ssize_t n = array.shape(static_cast<py::ssize_t>(d));
    if (n < 1 || (shape[d] >= 0 && n != shape[d])) throw wrong;
  }
  if (array.shape(0) > std::numeric_limits<int>::max() || array.shape(1) > std::numeric_limits<int>::max())
    throw wrong;
  return py::array_t<T, py::array::c_style>::ensure(array);
}
#endif

}  // namespace
}  // namespace dloplan::python

PYBIND11_MODULE(_core, m) {
  using namespace dloplan;
  using namespace dloplan::python;
  m.doc() = "dloplan: robust grasp-sequence planning for deformable linear objects (docs/python.md)";
  m.attr("__version__") = DLOPLAN_VERSION;
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator(
      [](std::exception_ptr p) {  // NOLINT(performance-unnecessary-value-param): pybind11 signature
        try {
          if (p) std::rethrow_exception(p);
        } catch (const InputError& e) {
          py::object error = py::reinterpret_borrow<py::object>(input_error)(e.what());
          error.attr("field") = e.field();
          PyErr_SetObject(input_error.ptr(), error.ptr());
        }
      });

  py::class_<PyTask, std::shared_ptr<PyTask>>(m, "Task", "A planning task, validated, its defaults filled in")
      .def_static(
          "load",
          [](const std::filesystem::path& path) {
            auto t = std::make_shared<PyTask>();
            t->json = readFile(path, path.string());
            try {
              t->task = parseTask(t->json);
            } catch (const InputError& e) {
              throw InputError(path.string(), e.what());
            }
            return t;
          },
          py::arg("path"), "Read a task file; InputError names the file and the field")
      .def_static(
          "from_dict",
          [](const py::object& d) {
            auto t = std::make_shared<PyTask>();
            t->json = dumps(d);
            t->task = parseTask(t->json);
            return t;
          },
          py::arg("d"), "A task from the dict a task file holds")
      .def(
          "to_dict", [](const PyTask& t) { return loads(t.json); }, "The task as written (without defaults)")
      .def_property_readonly("description", [](const PyTask& t) { return t.task.description; })
      .def_property_readonly("num_masses", [](const PyTask& t) { return t.task.num_masses; })
      .def_property_readonly("dt", [](const PyTask& t) { return t.task.dt; })
      .def_property_readonly(
          "initial", [](const PyTask& t) { return rows(t.task.nominal); },
          "(N, 2) the rope's masses at the start (rebuilt with the rest length)")
      .def_property_readonly(
          "target", [](const PyTask& t) { return rows(t.task.target); }, "(N, 2)")
      .def_property_readonly(
          "rest",
          [](const PyTask& t) -> py::object {
            if (t.task.rest.cols() == 0) return py::none();
            return py::cast(rows(t.task.rest));
          },
          "(N, 2) the shape the rope rests in, or None when it is `initial`")
      .def_property_readonly("sequences",
                             [](const PyTask& t) {
                               py::list out;
                               for (const GraspSequence& s : t.task.planningTask().sequences)
                                 out.append(sequenceList(s));
                               return out;
                             })
      .def_property_readonly("warnings", [](const PyTask& t) { return t.task.warnings; })
      .def("__repr__", [](const PyTask& t) {
        return "<dloplan.Task " + std::to_string(t.task.num_masses) + " masses, " +
               std::to_string(t.task.planningTask().sequences.size()) + " sequences: " + t.task.description +
               ">";
      });

  py::class_<PyPlan>(m, "Plan", "A plan: a grasp sequence and the grippers' controls")
      .def_static(
          "load",
          [](const std::filesystem::path& path) {
            try {
              return PyPlan{loadPlan(path), nullptr};
            } catch (const InputError& e) {
              if (e.field() == path.string()) throw;
              throw InputError(path.string(), e.what());
            }
          },
          py::arg("path"))
      .def_static(
          "from_dict",
          [](const py::object& d) {
            return PyPlan{parsePlan(dumps(d)), nullptr};
          },
          py::arg("d"))
      .def(
          "save",
          [](const PyPlan& p, const std::filesystem::path& path) {
            writeFileAtomically(path, planToJson(p.plan));
          },
          py::arg("path"), "Write the plan file (atomically)")
      .def("to_dict", [](const PyPlan& p) { return loads(planToJson(p.plan)); })
      .def_property_readonly("sequence", [](const PyPlan& p) { return sequenceList(p.plan.sequence); })
      .def_property_readonly(
          "controls", [](const PyPlan& p) { return p.plan.theta; },
          "The control parameters θ, in the plan file's order")
      .def_property_readonly(
          "duration",
          [](const PyPlan& p) -> py::object {
            const std::vector<double>& d = p.plan.durations;
            if (d.empty() || std::any_of(d.begin(), d.end(), [&](double x) { return x != d.front(); }))
              return py::none();
            return py::float_(d.front());
          },
          "Every grasp step's duration in seconds, or None when the steps differ (see durations)")
      .def_property_readonly(
          "durations", [](const PyPlan& p) { return p.plan.durations; },
          "Each grasp step's duration in seconds")
      .def_property_readonly("pieces", [](const PyPlan& p) { return p.plan.pieces; })
      .def_property_readonly("complete", [](const PyPlan& p) { return p.plan.complete; })
      .def_property_readonly("stats", [](const PyPlan& p) { return loads(planStatsToJson(p.plan.stats)); })
      .def("_repr_png_",
           [](const PyPlan& p) -> py::object {
             if (!p.task) return py::none();
             std::string png;
             {
               const py::gil_scoped_release release;
               png = renderPlan(p.task->task, p.plan, RenderOptions{900, 600}, RenderFormat::kPng);
             }
             return py::bytes(png);
           })
      .def("__repr__", [](const PyPlan& p) {
        std::string seq;
        for (const GraspStep& s : p.plan.sequence) {
          seq += "[";
          for (std::size_t g = 0; g < s.points.size(); ++g) {
            if (g > 0) seq += ',';
            seq += std::to_string(s.points[g]);
          }
          seq += "]";
        }
        return "<dloplan.Plan " + seq + (p.plan.complete ? "" : " (incomplete)") + ">";
      });

  m.def(
      "plan",
      [](const std::shared_ptr<const PyTask>& task, std::optional<std::uint64_t> seed,
         std::optional<int> threads, std::optional<double> time_limit, const py::object& progress,
         bool reproducible) {
        const auto seeded = withSeed(task, seed);
        return runPlanner(seeded, seeded->task.planningTask(), threads, time_limit, progress, reproducible,
                          [](const PlanningTask& planning, const PlannerOptions& options,
                             const PlannerCallback& cb) { return dloplan::plan(planning, options, cb); });
      },
      py::arg("task"), py::kw_only(), py::arg("seed") = py::none(), py::arg("threads") = py::none(),
      py::arg("time_limit") = py::none(), py::arg("progress") = py::none(), py::arg("reproducible") = false);

  m.def(
      "replan",
      [](const std::shared_ptr<const PyTask>& task, const PyPlan& plan, const Eigen::MatrixXd& observed,
         int after, bool search, std::optional<double> perturbation_std, std::optional<std::uint64_t> seed,
         std::optional<int> threads, std::optional<double> time_limit, const py::object& progress) {
        const auto seeded = withSeed(task, seed);
        const Task& t = seeded->task;
        const ControlSchedule schedule = scheduleOf(*seeded, plan);
        if (after < 0 || after >= schedule.numSteps()) {
          throw InputError("after", "the plan has " + std::to_string(schedule.numSteps()) +
                                        " grasp steps, so 0 to " + std::to_string(schedule.numSteps() - 1) +
                                        " of them can have run");
        }
        RopeObservation observation;
        observation.points = pointsFrom(observed, "observed");
        checkObservedPoints(observation.points, t.rest_length * (t.num_masses - 1), "observed");
        ReplanOptions replan_options;
        replan_options.search = search;
        if (perturbation_std) replan_options.perturbation_std = *perturbation_std;
        const ObservedRope seen =
            observeAfterSteps(t, schedule, plan.plan.theta, after, observation, "after");
        const RemainingPlan remaining = remainingSteps(schedule, plan.plan.theta, after);
        const PlanningTask original = t.planningTask();
        const PlanningTask next = replanningTask(original, seen.rope, remaining, replan_options);
        PyPlan out =
            runPlanner(seeded, next, threads, time_limit, progress, false,
                       [&](const PlanningTask&, const PlannerOptions& options, const PlannerCallback& cb) {
                         return dloplan::replan(original, seen.rope, remaining, replan_options, options, cb);
                       });
        // The task of the observed rope, which the new plan runs under.
        auto observed_task = std::make_shared<PyTask>(*seeded);
        observed_task->json = taskWithRope(seeded->json, seen.rope.shape, seen.rope.restShape());
        observed_task->task = parseTask(observed_task->json);
        out.task = observed_task;
        return py::make_tuple(out, std::shared_ptr<const PyTask>(observed_task), seen.flipped);
      },
      py::arg("task"), py::arg("plan"), py::arg("observed"), py::arg("after"), py::kw_only(),
      py::arg("search") = false, py::arg("perturbation_std") = py::none(), py::arg("seed") = py::none(),
      py::arg("threads") = py::none(), py::arg("time_limit") = py::none(), py::arg("progress") = py::none());

  py::class_<Trajectory>(m, "Trajectory", "A rollout of a plan on the nominal rope")
      .def_readonly("dt", &Trajectory::dt)
      .def_readonly("diverged", &Trajectory::diverged)
      .def_property_readonly(
          "times", [](const Trajectory& t) { return perFrame<double>(t, &Trajectory::Frame::time); })
      .def_property_readonly("steps",
                             [](const Trajectory& t) { return perFrame<int>(t, &Trajectory::Frame::step); })
      .def_property_readonly("positions", [](const Trajectory& t) {
        const auto frames = static_cast<py::ssize_t>(t.frames.size());
        const py::ssize_t n = frames > 0 ? t.frames.front().positions.cols() : 0;
        py::array_t<double> out({frames, n, static_cast<py::ssize_t>(2)});
        auto a = out.mutable_unchecked<3>();
        for (py::ssize_t f = 0; f < frames; ++f) {
          for (py::ssize_t i = 0; i < n; ++i) {
            a(f, i, 0) = t.frames[static_cast<std::size_t>(f)].positions(0, i);
            a(f, i, 1) = t.frames[static_cast<std::size_t>(f)].positions(1, i);
          }
        }
        return out;
      });

  m.def(
      "simulate",
      [](const std::shared_ptr<const PyTask>& task, const PyPlan& plan, int every) {
        if (every < 1) throw InputError("every", "must be at least 1, got " + std::to_string(every));
        const ControlSchedule schedule = scheduleOf(*task, plan);
        const py::gil_scoped_release release;
        const RodSystem system = nominalSystem(task->task.material, task->task.rope());
        return recordTrajectory(task->task.dynamics(), system.rod, system.initial, schedule, plan.plan.theta,
                                every);
      },
      py::arg("task"), py::arg("plan"), py::kw_only(), py::arg("every") = 1);

  m.def(
      "evaluate",
      [](const std::shared_ptr<const PyTask>& task, const PyPlan& plan, int systems,
         std::optional<std::uint64_t> seed, std::optional<double> perturbation_std,
         std::optional<double> material_std, double tolerance, std::optional<int> threads) {
        checkThreads(threads);
        if (systems < 1 || systems > 100000) throw InputError("systems", "must be between 1 and 100000");
        if (perturbation_std && !EnsembleOptions::kPerturbationStdRange.contains(*perturbation_std))
          throw InputError("perturbation_std", "must be between 0 and pi rad");
        if (material_std && !EnsembleOptions::kMaterialStdRange.contains(*material_std))
          throw InputError("material_std", "must be between 0 and 2");
        if (!(tolerance > 0.0) || !std::isfinite(tolerance))
          throw InputError("tolerance", "must be a positive distance in m");
        const Task& t = task->task;
        const ControlSchedule schedule = scheduleOf(*task, plan);
        EvaluationReport report;
        report.dt = t.dt;
        report.options.systems = t.ensemble;
        report.options.systems.systems = systems;
        if (seed) report.options.systems.seed = *seed;
        if (perturbation_std) report.options.systems.perturbation_std = *perturbation_std;
        if (material_std)
          report.options.systems.bending_std = report.options.systems.friction_std = *material_std;
        report.options.tolerance = tolerance;
        report.options.threads = threads.value_or(0);
        {
          const py::gil_scoped_release release;
          report.result = evaluateControl(t.dynamics(), t.material, t.rope(), t.target, t.weights.goal,
                                          schedule, plan.plan.theta, report.options);
        }
        if (report.result.diverged == report.result.systems) {
          throw std::runtime_error("the rollouts of all " + std::to_string(report.result.systems) +
                                   " systems diverged (non-finite states)");
        }
        return loads(evaluationToJson(report));
      },
      py::arg("task"), py::arg("plan"), py::kw_only(), py::arg("systems") = 32, py::arg("seed") = py::none(),
      py::arg("perturbation_std") = py::none(), py::arg("material_std") = py::none(),
      py::arg("tolerance") = 0.01, py::arg("threads") = py::none());

  m.def(
      "render",
      [](const std::shared_ptr<const PyTask>& task, const PyPlan& plan, const std::filesystem::path& path,
         int width, int height, const std::string& layers, std::optional<double> fps) {
        const unsigned flags = parseRenderLayers(layers, "layers");
        if (isAnimationPath(path)) {
          AnimationOptions options;
          options.layers = flags;
          if (fps) options.fps = *fps;
          checkAnimationOptions(options);
          const py::gil_scoped_release release;
          renderAnimationToFile(task->task, plan.plan, options, path);
          return;
        }
        if (fps) throw InputError("fps", "only for an animation (a .html path)");
        (void)renderFormatFor(path, "path");
        const py::gil_scoped_release release;
        renderPlanToFile(task->task, plan.plan, RenderOptions{width, height, flags}, path);
      },
      py::arg("task"), py::arg("plan"), py::arg("path"), py::kw_only(), py::arg("width") = 1200,
      py::arg("height") = 800, py::arg("layers") = "all", py::arg("fps") = py::none(),
      "Draw the plan (.png, .svg, .pdf) or animate it (.html)");

  m.def(
      "export",
      [](const std::shared_ptr<const PyTask>& task, const PyPlan& plan, const std::filesystem::path& path,
         double rate) {
        const ExportFormat format = exportFormatFor(path, "path");
        if (!std::isfinite(rate) || !(rate > 0.0))
          throw InputError("rate", "must be a positive number of samples per second");
        const Task& t = task->task;
        const ControlSchedule schedule = scheduleOf(*task, plan);
        std::vector<std::string> warnings;
        {
          const py::gil_scoped_release release;
          const RodSystem system = nominalSystem(t.material, t.rope());
          const Dynamics integrator = t.dynamics();
          const GripperExport exported =
              exportGrippers(integrator, system.rod, system.initial, schedule, plan.plan.theta, rate, "rate");
          if (exported.diverged) {
            throw std::runtime_error("the rollout diverged (positions became non-finite); nothing written");
          }
          if (t.limits.any()) {
            warnings = limitWarnings(checkLimits(integrator, system.rod, system.initial, schedule,
                                                 plan.plan.theta, t.limits, plan.plan.armAssignment(t)),
                                     t.limits);
          }
          writeFileAtomically(path,
                              format == ExportFormat::kCsv ? exportToCsv(exported) : exportToJson(exported));
        }
        return warnings;
      },
      py::arg("task"), py::arg("plan"), py::arg("path"), py::kw_only(), py::arg("rate") = 1000.0,
      "Write the grippers' trajectories (.csv or .json) for a robot driver; returns the limit warnings");

  m.def(
      "calibrate",
      [](const std::shared_ptr<const PyTask>& task, const std::vector<std::filesystem::path>& trials,
         std::optional<std::vector<std::string>> fit, std::optional<double> noise) {
        if (trials.empty()) throw InputError("trials", "give at least one trial file");
        CalibrationOptions options;
        if (fit) {
          options.parameters.clear();
          for (const std::string& name : *fit) {
            const auto p = rodParameterFromString(name);
            if (!p) throw InputError("fit", "unknown rod parameter \"" + name + "\"");
            options.parameters.push_back(*p);
          }
        }
        if (noise) {
          if (!(*noise > 0.0)) throw InputError("noise", "must be a positive distance in m");
          options.noise = *noise;
        }
        std::vector<CalibrationTrial> loaded;
        std::vector<std::string> names;
        for (const std::filesystem::path& path : trials) {
          try {
            loaded.push_back(loadTrial(path, task->task).trial);
          } catch (const InputError& e) {
            if (e.field() == path.string()) throw;
            throw InputError(path.string(), e.what());
          }
          names.push_back(path.string());
        }
        CalibrationSummary summary;
        {
          const py::gil_scoped_release release;
          summary = dloplan::calibrate(task->task.material, task->task.dt, loaded, options);
        }
        return loads(calibrationToJson(summary, names));
      },
      py::arg("task"), py::arg("trials"), py::kw_only(), py::arg("fit") = py::none(),
      py::arg("noise") = py::none(),
      "Fit the rod's material to recorded trials (trial files); returns the fit file's dict");

  m.def(
      "observe",
      [](const py::object& image, const py::object& camera, const py::object& depth,
         const py::object& previous, const std::shared_ptr<const PyTask>& task, double spacing) -> py::dict {
#if DLOPLAN_WITH_PERCEPTION
        const perception::Camera cam = cameraFrom(camera);
        const auto rgb =
            contiguous<std::uint8_t>(image, {-1, -1, 3}, "image", "an (H, W, 3) uint8 RGB array");
        const perception::ImageView view{rgb.data(), static_cast<int>(rgb.shape(1)),
                                         static_cast<int>(rgb.shape(0)), 0,
                                         perception::ImageView::Order::rgb};
        std::optional<py::array_t<std::uint16_t, py::array::c_style>> depth_array;
        perception::DepthView depth_view;
        if (!depth.is_none()) {
          depth_array = contiguous<std::uint16_t>(depth, {-1, -1}, "depth", "an (H, W) uint16 array");
          depth_view = {depth_array->data(), static_cast<int>(depth_array->shape(1)),
                        static_cast<int>(depth_array->shape(0)), 0};
        }
        perception::ObserveOptions options;
        options.spacing = spacing;
        if (task) options.rope_length = task->task.rest_length * (task->task.num_masses - 1);
        if (!previous.is_none()) options.previous = previousFrom(previous);
        std::string json;
        {
          const py::gil_scoped_release release;
          json = perception::observationToJson(
              perception::observe(cam, view, depth_array ? &depth_view : nullptr, options));
        }
        // The file's numbers (rounded as written), the polylines as (M, 2) arrays.
        py::dict out = loads(json);
        const py::object array = py::module_::import("numpy").attr("array");
        for (const char* key : {"positions", "pixels"}) {
          out[key] = array(out[key], py::arg("dtype") = "float64").attr("reshape")(-1, 2);
        }
        return out;
#else
        (void)image, (void)camera, (void)depth, (void)previous, (void)task, (void)spacing;
        throw InputError("observe",
                         "this dloplan was built without perception "
                         "(-DDLOPLAN_PERCEPTION=OFF; needs OpenCV)");
#endif
      },
      py::arg("image"), py::arg("camera"), py::kw_only(), py::arg("depth") = py::none(),
      py::arg("previous") = py::none(), py::arg("task") = py::none(), py::arg("spacing") = 0.004,
      "The rope's centreline in a camera frame (an (H, W, 3) uint8 RGB array), as the CLI's observe "
      "writes it: a dict with \"positions\" and \"pixels\" as (M, 2) arrays");
}
