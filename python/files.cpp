// Task and Plan: the files as Python objects (docs/python.md).

#include "bindings.hpp"

#include <filesystem>
#include <string>

#include "dloplan/io/atomic_file.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan::python {

void bindFiles(py::module_& m) {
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
      .def_property_readonly("dt", [](const PyTask& t) { return t.task.schedule_settings.dt; })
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
}

}  // namespace dloplan::python
