#include "common/field_check.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "dloplan/common/error.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/mppi/mppi.hpp"
#include "dloplan/mppi/options.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/refine/gauss_newton.hpp"
#include "support/fields.hpp"

namespace dloplan {
namespace {

// Every member is in its struct's field list: the file reader, isValid and the messages between
// processes see all of them. A new member must be added there (one line) for this to pass.
TEST(Fields, EveryMemberIsListed) {
  EXPECT_EQ(test::fieldCount<MppiOptions>(), test::memberCount<MppiOptions>());
  EXPECT_EQ(test::fieldCount<GaussNewtonOptions>(), test::memberCount<GaussNewtonOptions>());
  EXPECT_EQ(test::fieldCount<CandidateScreening>(), test::memberCount<CandidateScreening>());
  EXPECT_EQ(test::fieldCount<ObjectiveWeights>(), test::memberCount<ObjectiveWeights>());
  EXPECT_EQ(test::fieldCount<MppiSummary>(), test::memberCount<MppiSummary>());
  EXPECT_EQ(test::fieldCount<MppiState>(), test::memberCount<MppiState>());
  // The counting itself: a struct of three members has three.
  struct Three {
    int a;
    double b;
    std::string c;
  };
  EXPECT_EQ(test::memberCount<Three>(), 3U);
}

// The options that docs/files.md's table documents for `group`: the backticked names of the
// first cell of each row that starts with `group.` ("| `mppi.samples`, `iterations` | ...").
std::set<std::string> documentedOptions(const std::string& files_md, const std::string& group) {
  std::set<std::string> names;
  std::istringstream lines(files_md);
  const std::string start = "| `" + group + ".";
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind(start, 0) != 0) continue;
    const std::string cell = line.substr(1, line.find('|', 1) - 1);
    for (std::size_t open = cell.find('`'); open != std::string::npos; open = cell.find('`', open + 1)) {
      const std::size_t close = cell.find('`', open + 1);
      std::string name = cell.substr(open + 1, close - open - 1);
      if (name.rfind(group + ".", 0) == 0) name = name.substr(group.size() + 1);
      names.insert(name);
      open = close;
    }
  }
  return names;
}

template <class Options>
void expectDocumented(const std::string& files_md, const std::string& group) {
  const std::set<std::string> documented = documentedOptions(files_md, group);
  const Options defaults{};
  Options::fields(defaults, [&](const char* name, const auto&... /*value and range*/) {
    EXPECT_TRUE(documented.contains(name)) << group << "." << name << " is not in docs/files.md's table";
  });
}

TEST(Fields, EveryTaskFileOptionIsDocumented) {
  std::ifstream in(std::string(DLOPLAN_SOURCE_DIR) + "/docs/files.md");
  ASSERT_TRUE(in) << "docs/files.md";
  std::stringstream text;
  text << in.rdbuf();
  const std::string files_md = text.str();
  expectDocumented<MppiOptions>(files_md, "mppi");
  expectDocumented<GaussNewtonOptions>(files_md, "refine");
  expectDocumented<CandidateScreening>(files_md, "refine");
  expectDocumented<ObjectiveWeights>(files_md, "weights");
  EXPECT_FALSE(documentedOptions(files_md, "mppi").contains("no_such_option"));
  EXPECT_TRUE(documentedOptions(files_md, "mppi").contains("early_systems"));
}

// isValid and the task reader check the same ranges from the one list, each naming the field.
TEST(Fields, IsValidAndTheTaskReaderShareTheRanges) {
  MppiOptions mppi;
  std::string error;
  EXPECT_TRUE(mppi.isValid(&error));
  mppi.early_fraction = 1.5;
  EXPECT_FALSE(mppi.isValid(&error));
  EXPECT_EQ(error, "early_fraction: must be between 0 and 1, got 1.5");
  mppi.early_fraction = 0.5;
  mppi.lambda = 0.0;
  EXPECT_FALSE(mppi.isValid(&error));
  EXPECT_EQ(error, "lambda: must be positive, got 0");
  GaussNewtonOptions refine;
  refine.initial_damping = 1e13;
  EXPECT_FALSE(refine.isValid(&error));
  EXPECT_EQ(error, "initial_damping: must be below max_damping");
  EXPECT_EQ(rangeText(Range<int>{1, 20}), "must be between 1 and 20");
  EXPECT_EQ(rangeText(atLeast(0.0)), "must be >= 0");
  EXPECT_EQ(rangeText(kPositive), "must be positive");
}

}  // namespace
}  // namespace dloplan
