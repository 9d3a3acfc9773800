#pragma once

// Internal: strict reading of JSON objects with error messages that name the field.

#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>

#include "dloplan/common/error.hpp"
#include "dloplan/common/range.hpp"
#include "dloplan/control/schedule.hpp"

namespace dloplan::detail {

using nlohmann::json;

// Syntax errors become InputError("", "not valid JSON at line L, column C: ...").
json parseJson(std::string_view text);

// "a string", "an array", ... for messages.
std::string describe(const json& value);

// A finite number, or InputError naming `field`.
double toNumber(const json& value, const std::string& field);
// A whole number within [min, max].
int toInteger(const json& value, const std::string& field, int min, int max);

// A polyline [[x, y], ...] of at least 2 points, of finite non-zero length; `value` nullptr:
// the field is missing.
Eigen::Matrix2Xd readPolyline(const json* value, const std::string& field);

// One grasp step: 1 or 2 grasp points in [0, max_point] whose pairs do not share a mass.
GraspStep readGraspStep(const json& value, const std::string& field, int max_point);

// Reads an object's fields; finish() rejects keys nobody asked for (a typo must not be
// silently ignored) and suggests the closest known key.
class ObjectReader {
 public:
  ObjectReader(const json& object, std::string path);

  [[nodiscard]] std::string field(std::string_view key) const;
  // The value at key, or nullptr when absent (the key then counts as known).
  const json* find(std::string_view key);
  // Optional numbers with a default; `min`/`max` inclusive unless `positive`.
  double number(std::string_view key, double fallback, double min, double max);
  double positiveNumber(std::string_view key, double fallback);
  int integer(std::string_view key, int fallback, int min, int max);
  double number(std::string_view key, double fallback, Range<double> range) {
    if (range.above_min) {
      // The one open range the options use.
      DLOPLAN_ASSERT(range.min == kPositive.min && range.max == kPositive.max,
                     "an open range other than kPositive");
      return positiveNumber(key, fallback);
    }
    return number(key, fallback, range.min, range.max);
  }
  int integer(std::string_view key, int fallback, Range<int> range) {
    return integer(key, fallback, range.min, range.max);
  }
  std::string string(std::string_view key, std::string fallback);
  bool boolean(std::string_view key, bool fallback);
  void finish() const;

 private:
  const json& object_;
  std::string path_;
  std::set<std::string, std::less<>> known_;
};

// Reads every field of `options` (its field list, common/fields.hpp) from `reader`'s object by
// its name: a missing key keeps the field's value, a present one must lie in its range.
// readFields' visitor.
struct FieldReader {
  ObjectReader& reader;
  void operator()(const char* name, bool& value) { value = reader.boolean(name, value); }
  void operator()(const char* name, int& value, const Range<int>& range) {
    value = reader.integer(name, value, range);
  }
  void operator()(const char* name, double& value, const Range<double>& range) {
    value = reader.number(name, value, range);
  }
};

template <class Options>
void readFields(ObjectReader& reader, Options& options) {
  FieldReader read{reader};
  Options::fields(options, read);
}

}  // namespace dloplan::detail
