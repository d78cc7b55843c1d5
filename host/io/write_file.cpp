// write_file.cpp: open, write everything, close, and check each.
#include "io/write_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "common/error.h"

namespace subcull {

void write_file(const std::filesystem::path& path, std::string_view bytes) {
  auto fail = [&](int error) {
    throw RuntimeError(path.string() + ": cannot write: " + std::strerror(error));
  };
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) fail(errno);
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int error = n < 0 ? errno : EIO;
      ::close(fd);
      fail(error);
    }
    done += std::size_t(n);
  }
  if (::close(fd) != 0) fail(errno);
}

}  // namespace subcull
