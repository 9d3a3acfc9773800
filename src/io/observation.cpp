#include "dloplan/io/observation.hpp"

#include <fmt/format.h>

#include <cmath>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/model/polyline.hpp"
#include "json_reader.hpp"

namespace dloplan {

namespace {

constexpr double kSameRope = 0.1;  // as the task's rest: lengths further apart are another rope

Eigen::Matrix2Xd readObservedPoints(detail::ObjectReader& reader, const std::string& prefix,
                                    double rope_length) {
  const std::string field = prefix + "positions";
  const Eigen::Matrix2Xd points = detail::readPolyline(reader.find("positions"), field);
  if (points.cols() < kMinObservedPoints) {
    throw InputError(field, fmt::format("has {} points; at least {} are needed to describe the rope's shape",
                                        points.cols(), kMinObservedPoints));
  }
  const double length = arcLength(points);
  const double off = length / rope_length - 1.0;
  if (std::abs(off) > kSameRope) {
    throw InputError(field, fmt::format("is {:.4g} m long, the rope {:.4g} m ({:+.0f} %): more than {:.0f} % "
                                        "off, so not this rope (or not all of it)",
                                        length, rope_length, 100.0 * off, 100.0 * kSameRope));
  }
  return points;
}

}  // namespace

RopeObservation parseObservation(std::string_view json_text, double rope_length) {
  DLOPLAN_ASSERT(rope_length > 0.0, "the rope needs a length");
  const detail::json root = detail::parseJson(json_text);
  detail::ObjectReader top(root, "");
  RopeObservation observation;
  observation.points = readObservedPoints(top, "", rope_length);
  if (const detail::json* previous = top.find("previous")) {
    detail::ObjectReader earlier(*previous, "previous");
    observation.previous = readObservedPoints(earlier, "previous.", rope_length);
    if (earlier.find("seconds_before") == nullptr) {
      throw InputError("previous.seconds_before",
                       "is required: how long before `positions` the frame was taken (s)");
    }
    observation.seconds_before = earlier.number("seconds_before", 0.0, 0.0, 10.0);
    if (!(observation.seconds_before > 0.0)) {
      throw InputError("previous.seconds_before", "must be a positive number of seconds, at most 10");
    }
    earlier.finish();
  }
  top.finish();
  return observation;
}

RopeObservation loadObservation(const std::filesystem::path& path, double rope_length) {
  return parseObservation(readFile(path, path.string()), rope_length);
}

}  // namespace dloplan
