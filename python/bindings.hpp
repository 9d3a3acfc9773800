#pragma once

// What the Python module's parts share (module.cpp puts them together): the task and plan
// objects, JSON through Python's json module, points as (N, 2) arrays, warnings.

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <memory>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"

namespace py = pybind11;

namespace dloplan::python {

inline std::string dumps(const py::object& value) {
  return py::module_::import("json").attr("dumps")(value).cast<std::string>();
}
inline py::object loads(const std::string& text) {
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
inline Eigen::MatrixX2d rows(const Eigen::Matrix2Xd& x) {
  return x.transpose();
}

inline Eigen::Matrix2Xd pointsFrom(const Eigen::MatrixXd& rows, const std::string& field) {
  if (rows.cols() != 2 || rows.rows() < 1) {
    throw InputError(field, "must be an (N, 2) array of points");
  }
  if (!rows.allFinite()) throw InputError(field, "must hold finite numbers");
  return rows.transpose();
}

// The outcome's warnings as Python warnings (RuntimeWarning), as the CLI prints them.
inline void warnAll(const std::vector<std::string>& lines) {
  if (lines.empty()) return;
  const py::object warn = py::module_::import("warnings").attr("warn");
  for (const std::string& line : lines) warn(line, py::module_::import("builtins").attr("RuntimeWarning"));
}

// The grasp points of each step.
inline py::list sequenceList(const GraspSequence& sequence) {
  py::list out;
  for (const GraspStep& step : sequence) out.append(py::cast(step.points));
  return out;
}

// The parts of the module, by topic.
void bindFiles(py::module_& m);    // Task, Plan (files.cpp)
void bindPlanner(py::module_& m);  // plan, replan (planner.cpp)
void bindRollouts(
    py::module_& m);               // Trajectory, simulate, evaluate, render, export, calibrate (rollouts.cpp)
void bindObserve(py::module_& m);  // observe (observe.cpp)

}  // namespace dloplan::python
