// The plan rolled out: simulate, evaluate, render, export; and calibrate.

#include "bindings.hpp"

#include <filesystem>
#include <optional>

#include "dloplan/app/requests.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/evaluation_file.hpp"
#include "dloplan/io/export.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/render/animation.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan::python {
namespace {

// One number per frame of a trajectory, as a numpy vector.
template <class T, class Member>
py::array_t<T> perFrame(const Trajectory& t, Member member) {
  py::array_t<T> out(static_cast<py::ssize_t>(t.frames.size()));
  auto a = out.template mutable_unchecked<1>();
  for (std::size_t f = 0; f < t.frames.size(); ++f) a(static_cast<py::ssize_t>(f)) = t.frames[f].*member;
  return out;
}

}  // namespace

void bindRollouts(py::module_& m) {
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
        SimulateRequest request;
        request.every = every;
        request.validate();
        SimulateOutcome outcome;
        {
          const py::gil_scoped_release release;
          outcome = runSimulate(task->task, plan.plan, request);
        }
        warnAll(outcome.warnings);  // a diverged rollout: up to its last finite frame, .diverged
        return std::move(outcome.trajectory);
      },
      py::arg("task"), py::arg("plan"), py::kw_only(), py::arg("every") = SimulateRequest{}.every);

  m.def(
      "evaluate",
      [](const std::shared_ptr<const PyTask>& task, const PyPlan& plan, int systems,
         std::optional<std::uint64_t> seed, std::optional<double> perturbation_std,
         std::optional<double> rest_perturbation_std, std::optional<double> material_std,
         std::optional<std::string> placement, double tolerance, bool sweep, std::optional<int> threads) {
        EvaluateRequest request;
        request.systems = systems;
        request.seed = seed;
        request.perturbation_std = perturbation_std;
        request.rest_perturbation_std = rest_perturbation_std;
        request.material_std = material_std;
        request.placement = placement.value_or("");
        request.tolerance = tolerance;
        request.sweep = sweep;
        request.threads = threads.value_or(0);
        request.validate();
        EvaluateOutcome outcome;
        {
          const py::gil_scoped_release release;
          outcome = runEvaluate(task->task, plan.plan, request);
        }
        warnAll(outcome.warnings);
        if (!outcome.hasResult()) throw std::runtime_error(outcome.error);
        return loads(evaluationToJson(outcome.report));
      },
      py::arg("task"), py::arg("plan"), py::kw_only(), py::arg("systems") = EvaluateRequest{}.systems,
      py::arg("seed") = py::none(), py::arg("perturbation_std") = py::none(),
      py::arg("rest_perturbation_std") = py::none(), py::arg("material_std") = py::none(),
      py::arg("placement") = py::none(), py::arg("tolerance") = EvaluateRequest{}.tolerance,
      py::arg("sweep") = false, py::arg("threads") = py::none());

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
        ExportRequest request;
        request.rate = rate;
        request.validate();
        ExportOutcome outcome;
        {
          const py::gil_scoped_release release;
          outcome = runExport(task->task, plan.plan, request);
          if (outcome.hasResult()) {
            writeFileAtomically(path, format == ExportFormat::kCsv ? exportToCsv(outcome.exported)
                                                                   : exportToJson(outcome.exported));
          }
        }
        if (!outcome.hasResult()) throw std::runtime_error(outcome.error);
        return outcome.warnings;
      },
      py::arg("task"), py::arg("plan"), py::arg("path"), py::kw_only(),
      py::arg("rate") = ExportRequest{}.rate,
      "Write the grippers' trajectories (.csv or .json) for a robot driver; returns the warnings (limits the "
      "rollout breaks)");

  m.def(
      "calibrate",
      [](const std::shared_ptr<const PyTask>& task, const std::vector<std::filesystem::path>& trials,
         std::optional<std::vector<std::string>> fit, std::optional<double> noise,
         std::optional<double> time_limit) {
        CalibrateRequest request;
        for (const std::filesystem::path& path : trials) request.trials.push_back(path.string());
        if (fit) request.fit = *fit;
        if (noise) request.noise = *noise;
        request.time_limit = time_limit;
        request.validate();
        CalibrateOutcome outcome;
        {
          const py::gil_scoped_release release;
          outcome = runCalibrate(task->task, request);
        }
        warnAll(outcome.warnings);
        return loads(calibrationToJson(outcome.summary, request.trials));
      },
      py::arg("task"), py::arg("trials"), py::kw_only(), py::arg("fit") = py::none(),
      py::arg("noise") = py::none(), py::arg("time_limit") = py::none(),
      "Fit the rod's material to recorded trials (trial files); returns the fit file's dict");
}

}  // namespace dloplan::python
