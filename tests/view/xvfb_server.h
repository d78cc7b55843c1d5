// xvfb_server.h: a private X server (Xvfb) for the viewer tests, so that ctest needs no
// display of its own. Xvfb picks a free display number itself (-displayfd) and says
// when it is ready; the server lives until the test process exits.
#pragma once
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <memory>
#include <string>

namespace subcull::test {

class XvfbServer {
 public:
  // The server of this process, started on first use, with DISPLAY set to it; nullptr
  // (and why) when Xvfb is not installed or does not start.
  static XvfbServer* instance(std::string* why_missing = nullptr) {
    static std::string missing;
    static std::unique_ptr<XvfbServer> server = [] {
      auto s = std::unique_ptr<XvfbServer>(new XvfbServer());
      if (!s->start(missing)) s.reset();
      return s;
    }();
    if (why_missing) *why_missing = missing;
    return server.get();
  }
  ~XvfbServer() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  const std::string& display() const { return display_; }

 private:
  XvfbServer() = default;

  bool start(std::string& why) {
    std::string xvfb;
    for (const char* dir : {"/usr/bin/", "/usr/local/bin/", "/bin/"})
      if (access((std::string(dir) + "Xvfb").c_str(), X_OK) == 0) xvfb = std::string(dir) + "Xvfb";
    if (xvfb.empty()) {
      why = "Xvfb is not installed (package xvfb)";
      return false;
    }
    int fds[2];
    if (pipe(fds) != 0) {
      why = "pipe failed";
      return false;
    }
    pid_ = fork();
    if (pid_ == 0) {
      close(fds[0]);
      const int null = open("/dev/null", O_RDWR);
      dup2(null, 0);
      dup2(null, 1);
      dup2(null, 2);
      const std::string fd = std::to_string(fds[1]);
      execl(xvfb.c_str(), "Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "1024x768x24", "-nolisten", "tcp",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[1]);
    if (pid_ < 0) {
      close(fds[0]);
      why = "fork failed";
      return false;
    }
    // Xvfb writes the display number and a newline once it accepts connections.
    std::string number;
    char c = 0;
    while (read(fds[0], &c, 1) == 1 && c != '\n') number += c;
    close(fds[0]);
    if (number.empty()) {
      why = "Xvfb did not start";
      return false;
    }
    display_ = ":" + number;
    setenv("DISPLAY", display_.c_str(), 1);
    return true;
  }

  pid_t pid_ = -1;
  std::string display_;
};

// Skips the calling test without Xvfb.
#define SUBCULL_REQUIRE_XVFB()                                                  \
  do {                                                                          \
    std::string why_no_xvfb;                                                    \
    if (!::subcull::test::XvfbServer::instance(&why_no_xvfb)) GTEST_SKIP() << why_no_xvfb; \
  } while (0)

}  // namespace subcull::test
