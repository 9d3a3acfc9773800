// observe: a camera frame to the rope's polyline (docs/perception.md), when the camera pipeline
// is built.

#include "bindings.hpp"

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>

#include "dloplan/model/polyline.hpp"
#if DLOPLAN_WITH_PERCEPTION
#include "dloplan/perception/camera.hpp"
#include "dloplan/perception/observe.hpp"
#endif

namespace dloplan::python {
#if DLOPLAN_WITH_PERCEPTION
namespace {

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

}  // namespace
#endif

void bindObserve(py::module_& m) {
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

}  // namespace dloplan::python
