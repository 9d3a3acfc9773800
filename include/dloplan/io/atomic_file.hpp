#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace dloplan {

// Writes `content` to a temporary file beside `path` and renames it over `path`, so that
// `path` is either untouched or complete. Throws InputError("output", ...) on failure,
// leaving any earlier file at `path` as it was.
void writeFileAtomically(const std::filesystem::path& path, std::string_view content);

// The file name's extension in lower case (".png"), empty when there is none.
std::string lowercaseExtension(const std::filesystem::path& path);

// The whole file, or InputError naming `field`.
std::string readFile(const std::filesystem::path& path, const std::string& field);

}  // namespace dloplan
