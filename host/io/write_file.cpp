// write_file.cpp: open, write everything, close, and check each.
#include "io/write_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "common/error.h"

namespace subcull {

CheckedFile::CheckedFile(const std::filesystem::path& path) : name_(path.string()), target_(path) {
  std::error_code ec;
  const auto status = std::filesystem::symlink_status(target_, ec);
  if (!std::filesystem::exists(status) || std::filesystem::is_regular_file(status)) {
    temporary_ = target_;
    temporary_ += ".subcull-" + std::to_string(::getpid()) + ".tmp";
  }
  const std::filesystem::path& open_path = temporary_.empty() ? target_ : temporary_;
  fd_ = ::open(open_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    temporary_.clear();  // nothing to remove
    fail(errno);
  }
}

CheckedFile::~CheckedFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!temporary_.empty()) ::unlink(temporary_.c_str());
}

void CheckedFile::fail(int error) {
  if (!error_) error_ = error;
  throw RuntimeError(name_ + ": cannot write: " + std::strerror(error));
}

void CheckedFile::write(const char* data, std::size_t size) {
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail(n < 0 ? errno : EIO);
    done += std::size_t(n);
  }
  position_ += size;
}

void CheckedFile::seek(std::uint64_t offset) {
  if (::lseek(fd_, off_t(offset), SEEK_SET) < 0) fail(errno);
  position_ = offset;
}

void CheckedFile::close() {
  const int fd = fd_;
  fd_ = -1;
  const bool closed = fd < 0 || ::close(fd) == 0;
  if (error_) fail(error_);
  if (!closed) fail(errno);
  if (!temporary_.empty()) {
    if (::rename(temporary_.c_str(), target_.c_str()) != 0) fail(errno);
    temporary_.clear();
  }
}

void write_file(const std::filesystem::path& path, std::string_view bytes) {
  CheckedFile file(path);
  file.write(bytes.data(), bytes.size());
  file.close();
}

}  // namespace subcull
