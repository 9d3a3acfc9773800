#pragma once

// What every command does with the files it is given (dloplan and dloplan-observe).

#include <fmt/format.h>

#include <filesystem>
#include <initializer_list>
#include <string>

#include "dloplan/common/error.hpp"

namespace dloplan::cli {

// Errors in a file are reported as "<file>: <field>: <problem>".
template <class Load>
auto loadNamed(const std::string& path, Load&& load) {
  try {
    return load(path);
  } catch (const InputError& e) {
    if (e.field() == path) throw;
    throw InputError(path, e.what());
  }
}

// Outputs never replace an input.
inline void refuseOverwritingInput(const std::string& output, std::initializer_list<std::string> inputs) {
  std::error_code ec;
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    if (std::filesystem::equivalent(output, input, ec))
      throw InputError("-o",
                       fmt::format("{} is an input of this command; choose another output file", output));
  }
}

}  // namespace dloplan::cli
