#include "dloplan/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "dloplan/common/error.hpp"

namespace dloplan {

void writeFileAtomically(const std::filesystem::path& path, std::string_view content) {
  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  // A hidden name beside the output, so the rename stays inside one file system.
  std::string name = ".";
  name.append(path.filename().string()).append(".XXXXXX");
  std::string pattern = (folder / name).string();
  const int fd = ::mkstemp(pattern.data());
  if (fd < 0) {
    throw InputError("output", "cannot write " + path.string() + ": " + std::strerror(errno));
  }
  const auto fail = [&](int error) {
    ::close(fd);
    ::unlink(pattern.c_str());
    throw InputError("output", "cannot write " + path.string() + ": " + std::strerror(error));
  };
  std::size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(errno);
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) fail(errno);
  // mkstemp makes the file 0600; give it the usual permissions (umask applies).
  const mode_t mask = ::umask(0);
  ::umask(mask);
  if (::fchmod(fd, 0666 & ~mask) != 0) fail(errno);
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(pattern.c_str());
    throw InputError("output", "cannot write " + path.string() + ": " + std::strerror(error));
  }
  if (::rename(pattern.c_str(), path.c_str()) != 0) {
    const int error = errno;
    ::unlink(pattern.c_str());
    throw InputError("output", "cannot write " + path.string() + ": " + std::strerror(error));
  }
}

std::string lowercaseExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

std::string readFile(const std::filesystem::path& path, const std::string& field) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(field, "is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(field, std::string("cannot read: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(field, "cannot read the file");
  return text.str();
}

}  // namespace dloplan
