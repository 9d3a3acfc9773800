// The Python module (docs/python.md): dloplan._core, wrapped by python/dloplan/__init__.py.
// Tasks and plans cross the boundary as the same JSON the files hold (through Python's json
// module), arrays as numpy; every computation runs with the GIL released. The commands run the
// library's requests (include/dloplan/app/requests.hpp), as the CLI does.

#include "bindings.hpp"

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
  bindFiles(m);
  bindPlanner(m);
  bindRollouts(m);
  bindObserve(m);
}
