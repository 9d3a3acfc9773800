#pragma once

#include <string>

namespace dloplan::cli {

struct SimulateArgs {
  std::string task;
  std::string plan;
  std::string output;
  int every = 1;
  bool quiet = false;
};

// Each returns the process exit code; input errors are thrown as InputError.
int runSimulate(const SimulateArgs& args);

}  // namespace dloplan::cli
