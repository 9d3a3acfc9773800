#include "json_reader.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/model/polyline.hpp"

namespace dloplan::detail {

namespace {

std::size_t editDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0U : 1U)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string formatNumber(double v) {
  return fmt::format("{:g}", v);
}

}  // namespace

json parseJson(std::string_view text) {
  // A byte offset as line and column, which an editor can jump to.
  const auto position = [&](std::size_t offset) {
    offset = std::min(offset, text.size());
    std::size_t line = 1;
    std::size_t column = 1;
    for (std::size_t i = 0; i < offset; ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    return fmt::format("line {}, column {}", line, column);
  };
  const auto reason = [](const std::string& what) {
    const auto colon = what.rfind(": ");
    return colon != std::string::npos ? what.substr(colon + 2) : what.substr(what.find(']') + 2);
  };
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError("", fmt::format("not valid JSON at {}: {}", position(e.byte == 0 ? 0 : e.byte - 1),
                                     reason(e.what())));
  } catch (const json::out_of_range& e) {
    // A number too large for a double ("1e999"): nlohmann gives no position; find the literal.
    const std::string what = e.what();
    const auto open = what.find('\'');
    const auto close = what.rfind('\'');
    const std::string literal =
        open != std::string::npos && close > open ? what.substr(open + 1, close - open - 1) : "";
    const std::size_t at = literal.empty() ? std::string_view::npos : text.find(literal);
    throw InputError(
        "", fmt::format("not valid JSON{}: {}", at == std::string_view::npos ? "" : " at " + position(at),
                        reason(what)));
  }
}

std::string describe(const json& value) {
  switch (value.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return value.get<bool>() ? "true" : "false";
    case json::value_t::string:
      return fmt::format("the string \"{}\"", value.get<std::string>());
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    default:
      return value.dump();
  }
}

double toNumber(const json& value, const std::string& field) {
  if (!value.is_number()) throw InputError(field, "must be a number, got " + describe(value));
  const double v = value.get<double>();
  if (!std::isfinite(v)) throw InputError(field, "must be a finite number");
  return v;
}

int toInteger(const json& value, const std::string& field, int min, int max) {
  const double v = value.is_number() ? value.get<double>() : std::numeric_limits<double>::quiet_NaN();
  if (!value.is_number() || v != std::floor(v)) {
    throw InputError(field, "must be a whole number, got " + describe(value));
  }
  if (v < min || v > max) {
    throw InputError(field, fmt::format("must be between {} and {}, got {}", min, max, value.dump()));
  }
  return static_cast<int>(v);
}

GraspStep readGraspStep(const json& value, const std::string& field, int max_point) {
  if (!value.is_array() || value.empty() || value.size() > kMaxGrippers) {
    throw InputError(field, "a grasp step must list 1 or 2 grasp points, got " + describe(value) +
                                (value.is_array() ? fmt::format(" of {}", value.size()) : ""));
  }
  GraspStep step;
  for (std::size_t g = 0; g < value.size(); ++g) {
    step.points.push_back(toInteger(value[g], fmt::format("{}[{}]", field, g), 0, max_point));
  }
  if (step.points.size() == 2 && std::abs(step.points[0] - step.points[1]) < 2) {
    throw InputError(field, fmt::format("grippers at points {} and {} would hold the same mass; two "
                                        "grasp points of one step must differ by 2 or more",
                                        step.points[0], step.points[1]));
  }
  return step;
}

ObjectReader::ObjectReader(const json& object, std::string path) : object_(object), path_(std::move(path)) {
  if (!object_.is_object()) {
    throw InputError(path_.empty() ? "(top level)" : path_, "must be an object, got " + describe(object_));
  }
}

std::string ObjectReader::field(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

const json* ObjectReader::find(std::string_view key) {
  known_.emplace(key);
  const auto it = object_.find(key);
  return it == object_.end() ? nullptr : &*it;
}

double ObjectReader::number(std::string_view key, double fallback, double min, double max) {
  const json* value = find(key);
  if (value == nullptr) return fallback;
  const double v = toNumber(*value, field(key));
  if (v < min || v > max) {
    const std::string range =
        max == std::numeric_limits<double>::infinity()
            ? fmt::format("must be >= {}", formatNumber(min))
            : fmt::format("must be between {} and {}", formatNumber(min), formatNumber(max));
    throw InputError(field(key), fmt::format("{}, got {}", range, formatNumber(v)));
  }
  return v;
}

double ObjectReader::positiveNumber(std::string_view key, double fallback) {
  const json* value = find(key);
  if (value == nullptr) return fallback;
  const double v = toNumber(*value, field(key));
  if (!(v > 0.0)) throw InputError(field(key), "must be positive, got " + formatNumber(v));
  return v;
}

int ObjectReader::integer(std::string_view key, int fallback, int min, int max) {
  const json* value = find(key);
  return value == nullptr ? fallback : toInteger(*value, field(key), min, max);
}

std::string ObjectReader::string(std::string_view key, std::string fallback) {
  const json* value = find(key);
  if (value == nullptr) return fallback;
  if (!value->is_string()) throw InputError(field(key), "must be a string, got " + describe(*value));
  return value->get<std::string>();
}

bool ObjectReader::boolean(std::string_view key, bool fallback) {
  const json* value = find(key);
  if (value == nullptr) return fallback;
  if (!value->is_boolean()) throw InputError(field(key), "must be true or false, got " + describe(*value));
  return value->get<bool>();
}

void ObjectReader::finish() const {
  for (const auto& [key, value] : object_.items()) {
    if (known_.contains(key)) continue;
    std::string best;
    std::size_t best_distance = 3;  // suggest only near misses
    for (const std::string& candidate : known_) {
      const std::size_t d = editDistance(key, candidate);
      if (d < best_distance) {
        best_distance = d;
        best = candidate;
      }
    }
    std::string message = "unknown field";
    if (!best.empty())
      message += fmt::format(" (did you mean \"{}\"?)", best);
    else
      message += fmt::format("; known here: {}", fmt::join(known_, ", "));
    throw InputError(field(key), message);
  }
}

Eigen::Matrix2Xd readPolyline(const json* value, const std::string& field) {
  if (value == nullptr) throw InputError(field, "is required: a list of points [[x, y], ...]");
  if (!value->is_array())
    throw InputError(field, "must be a list of points [[x, y], ...], got " + detail::describe(*value));
  if (value->size() < 2)
    throw InputError(field, fmt::format("needs at least 2 points, got {}", value->size()));
  Eigen::Matrix2Xd points(2, static_cast<Eigen::Index>(value->size()));
  for (std::size_t i = 0; i < value->size(); ++i) {
    const json& p = (*value)[i];
    const std::string name = fmt::format("{}[{}]", field, i);
    if (!p.is_array() || p.size() != 2)
      throw InputError(name, "must be a point [x, y], got " + detail::describe(p));
    points(0, static_cast<Eigen::Index>(i)) = detail::toNumber(p[0], name + "[0]");
    points(1, static_cast<Eigen::Index>(i)) = detail::toNumber(p[1], name + "[1]");
  }
  const double length = arcLength(points);
  if (!(length > 0.0)) throw InputError(field, "has zero length: all points coincide");
  // Coordinates of about 1e154 m overflow the edge lengths; resampling would then make NaN.
  if (!std::isfinite(length))
    throw InputError(field, "is too long: its length overflows (coordinates are in m)");
  return points;
}

}  // namespace dloplan::detail
