// view_input_test.cpp: the running viewer driven through its window: X11 key and mouse
// events sent to the GLFW window (XSendEvent on the private Xvfb) reach the callbacks:
// a left drag restarts the accumulation, C and R switch the culling, H the heatmap, P
// writes a screenshot, X the culling of the ray under the pointer, - larger pixels, Esc
// quits; the title bar shows samples, ms, rays/s, the share culled and the culling, and
// validation reports nothing.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "app/app_runner.h"
#include "io/image_io.h"
#include "scene/scene.h"
#include "test_support.h"
#include "xvfb_server.h"

// Last: Xlib's macros (None, Bool, Status) would break the headers above.
#include <X11/Xlib.h>
#include <X11/Xutil.h>
#include <X11/keysym.h>

namespace subcull::test {
namespace {

namespace fs = std::filesystem;

// The viewer in the background, in `dir`, its output in files there.
class ViewerProcess {
 public:
  ViewerProcess(const std::vector<std::string>& args, const fs::path& dir) : dir_(dir) {
    pid_ = fork();
    if (pid_ == 0) {
      if (chdir(dir.c_str()) != 0) _exit(126);
      const int out = open("out.txt", O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err = open("err.txt", O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(out, 1);
      dup2(err, 2);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(SUBCULL_APP_PATH));
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(SUBCULL_APP_PATH, argv.data());
      _exit(127);
    }
  }
  ~ViewerProcess() {
    if (pid_ > 0 && exit_code_ == kRunning) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  // The exit code once it exited (-1: by a signal), kRunning while it runs.
  int poll() {
    if (exit_code_ != kRunning) return exit_code_;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return exit_code_;
  }
  std::string out() const { return read_text_file(dir_ / "out.txt"); }
  std::string err() const { return read_text_file(dir_ / "err.txt"); }
  static constexpr int kRunning = -1000;

 private:
  fs::path dir_;
  pid_t pid_ = -1;
  int exit_code_ = kRunning;
};

// Finds the top-level window whose title starts with `prefix`.
Window find_window(Display* d, const std::string& prefix) {
  Window root = DefaultRootWindow(d), parent = 0, *children = nullptr;
  unsigned count = 0;
  Window found = 0;
  if (!XQueryTree(d, root, &root, &parent, &children, &count)) return 0;
  for (unsigned i = 0; i < count && !found; ++i) {
    char* name = nullptr;
    if (XFetchName(d, children[i], &name) && name) {
      if (std::string(name).rfind(prefix, 0) == 0) found = children[i];
      XFree(name);
    }
  }
  if (children) XFree(children);
  return found;
}

std::string title(Display* d, Window w) {
  char* name = nullptr;
  std::string t;
  if (XFetchName(d, w, &name) && name) {
    t = name;
    XFree(name);
  }
  return t;
}

void send(Display* d, Window w, XEvent e) {
  e.xany.display = d;
  e.xany.window = w;
  XSendEvent(d, w, True, NoEventMask, &e);  // no mask: to the window's creator
  XFlush(d);
}

void key(Display* d, Window w, KeySym sym) {
  XEvent e{};
  e.xkey.type = KeyPress;
  e.xkey.root = DefaultRootWindow(d);
  e.xkey.same_screen = True;
  e.xkey.x = e.xkey.y = 5;
  e.xkey.keycode = XKeysymToKeycode(d, sym);
  send(d, w, e);
  e.xkey.type = KeyRelease;
  e.xkey.time = 1;  // not the press's time: not a key repeat
  send(d, w, e);
}

void left_drag(Display* d, Window w, int x0, int y0, int x1, int y1) {
  XEvent e{};
  e.xmotion.type = MotionNotify;
  e.xmotion.root = DefaultRootWindow(d);
  e.xmotion.same_screen = True;
  e.xmotion.x = x0;
  e.xmotion.y = y0;
  send(d, w, e);
  XEvent b{};
  b.xbutton.type = ButtonPress;
  b.xbutton.root = DefaultRootWindow(d);
  b.xbutton.same_screen = True;
  b.xbutton.button = Button1;
  b.xbutton.x = x0;
  b.xbutton.y = y0;
  send(d, w, b);
  e.xmotion.state = Button1Mask;
  e.xmotion.x = x1;
  e.xmotion.y = y1;
  send(d, w, e);
  b.xbutton.type = ButtonRelease;
  b.xbutton.state = Button1Mask;
  b.xbutton.x = x1;
  b.xbutton.y = y1;
  send(d, w, b);
}

// Waits (up to a minute) until the title matches; returns it, or "" on timeout or
// when the viewer exited.
std::string wait_title(Display* d, Window w, ViewerProcess& v, const std::regex& re) {
  for (int i = 0; i < 1200; ++i) {
    const std::string t = title(d, w);
    if (std::regex_search(t, re)) return t;
    if (v.poll() != ViewerProcess::kRunning) return "";
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return "";
}

int samples_in(const std::string& t) {
  std::smatch m;
  return std::regex_search(t, m, std::regex("\\| (\\d+) spp \\|")) ? std::stoi(m[1]) : -1;
}

// A small OBJ scene: a ground quad and three boxes; its masks build in no time.
void write_boxes(const fs::path& file) {
  std::ofstream obj(file);
  obj << "v -2 0 -2\nv 2 0 -2\nv 2 0 2\nv -2 0 2\nf 1 3 2\nf 1 4 3\n";
  int base = 5;
  for (int b = 0; b < 3; ++b) {
    const float x = float(b) - 1.0f, s = 0.3f;
    for (int i = 0; i < 8; ++i)
      obj << "v " << x + (i & 1 ? s : -s) << " " << (i & 2 ? 2 * s : 0.0f) << " " << (i & 4 ? s : -s) << "\n";
    const int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : f)
      obj << "f " << base + q[0] << " " << base + q[1] << " " << base + q[2] << " " << base + q[3] << "\n";
    base += 8;
  }
}

// Opens the display and waits (up to a minute) for the viewer's window.
Window wait_window(Display* d, ViewerProcess& v, const std::string& prefix) {
  for (int i = 0; i < 1200 && v.poll() == ViewerProcess::kRunning; ++i) {
    if (const Window w = find_window(d, prefix)) return w;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return 0;
}

// Waits for the viewer to end, closes the display, and checks that it exited 0 with no
// validation message; `out` gets its stdout.
void expect_clean_exit(ViewerProcess& viewer, Display* d, std::string& out) {
  for (int i = 0; i < 1200 && viewer.poll() == ViewerProcess::kRunning; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  XCloseDisplay(d);
  ASSERT_EQ(viewer.poll(), 0) << viewer.err();
  out = viewer.out();
  const std::string err = viewer.err();
  EXPECT_EQ(err.find("vulkan error"), std::string::npos) << err;
  EXPECT_EQ(err.find("vulkan warning"), std::string::npos) << err;
  EXPECT_NE(out.find("validation errors 0, warnings 0"), std::string::npos) << out;
}

TEST(ViewInput, KeysAndMouseThroughTheWindow) {
  SUBCULL_REQUIRE_XVFB();
  const fs::path dir = temp_dir("view_input");
  write_boxes(dir / "boxes.obj");
  const std::string camera = "0.5,1.5,4,0,0.3,0,40";
  ViewerProcess viewer({"view", "boxes.obj", "--size", "64x48", "--max-depth", "2", "--cull", "none", "--camera", camera,
                        "--validation"},
                       dir);
  Display* d = XOpenDisplay(nullptr);
  ASSERT_NE(d, nullptr);
  const Window w = wait_window(d, viewer, "subcull view: boxes.obj");
  if (!w && viewer.err().find("no Vulkan device") != std::string::npos) GTEST_SKIP() << viewer.err();
  ASSERT_NE(w, Window(0)) << viewer.err();

  // Frames accumulate while nothing happens. The sample count only grows until the
  // accumulation restarts, so a smaller count than the last one seen is a restart.
  std::string t = wait_title(d, w, viewer, std::regex("\\| ([2-9]\\d|\\d{3,}) spp \\|"));
  ASSERT_FALSE(t.empty()) << viewer.err();
  EXPECT_TRUE(std::regex_search(t, std::regex("\\| \\d+ ms \\| [0-9.]+ M rays/s \\| [0-9.]+% culled \\| culling off$")))
      << t;
  auto wait_restart = [&](int before, const std::string& what) {
    for (int i = 0; i < 1200 && viewer.poll() == ViewerProcess::kRunning; ++i) {
      const std::string now = title(d, w);
      if (samples_in(now) >= 0 && samples_in(now) < before) return now;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "no restart after " << what << "; " << viewer.err();
    return std::string();
  };

  // A left drag: the camera orbits and the accumulation starts again.
  const int before_drag = samples_in(title(d, w));
  left_drag(d, w, 20, 20, 44, 26);
  t = wait_restart(before_drag, "the drag");
  ASSERT_FALSE(t.empty());
  EXPECT_TRUE(std::regex_search(t, std::regex("culling off$"))) << t;

  // C: culling on (R 4, optimized codebook); R: R 6; each a restart.
  t = wait_title(d, w, viewer, std::regex("\\| ([2-9]\\d|\\d{3,}) spp \\|"));
  key(d, w, XK_c);
  t = wait_title(d, w, viewer, std::regex("culling R4 exact cb-opt lut$"));
  ASSERT_FALSE(t.empty()) << viewer.err();
  key(d, w, XK_r);
  t = wait_title(d, w, viewer, std::regex("culling R6 exact cb-opt lut$"));
  ASSERT_FALSE(t.empty()) << viewer.err();

  // H: the heatmap, which does not restart; P: a screenshot of it.
  key(d, w, XK_h);
  t = wait_title(d, w, viewer, std::regex("\\| heatmap$"));
  ASSERT_FALSE(t.empty()) << viewer.err();
  key(d, w, XK_p);
  for (int i = 0; i < 600 && !fs::exists(dir / "subcull-view-1.png"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_TRUE(fs::exists(dir / "subcull-view-1.png")) << viewer.err();
  for (int i = 0; i < 100 && viewer.err().find("saved subcull-view-1") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const Image shot = read_exr(dir / "subcull-view-1.exr");
  EXPECT_EQ(shot.width, 64u);
  EXPECT_EQ(shot.height, 48u);

  // X with the pointer over the window's centre: the culling of the ray there.
  XWarpPointer(d, 0, w, 0, 0, 0, 0, 32, 24);
  XFlush(d);
  key(d, w, XK_x);
  std::smatch saved;
  const std::regex saved_line("saved subcull-view-ray-1.obj: the ray through pixel (\\d+),(\\d+), \\d+ boxes at the "
                              "culling point, \\d+ culled");
  std::string err;
  for (int i = 0; i < 600 && !std::regex_search(err = viewer.err(), saved, saved_line); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_FALSE(saved.empty()) << err;
  EXPECT_EQ(saved[1], "32");
  EXPECT_EQ(saved[2], "24");
  EXPECT_GE(load_scene((dir / "subcull-view-ray-1.obj").string()).triangle_count(), 12u);  // the ray at least

  // -: pixels twice as large, a restart.
  key(d, w, XK_minus);
  t = wait_title(d, w, viewer, std::regex("\\| heatmap \\| 1/2 res$"));
  ASSERT_FALSE(t.empty()) << viewer.err();

  // Esc: the viewer ends, cleanly.
  key(d, w, XK_Escape);
  std::string out;
  ASSERT_NO_FATAL_FAILURE(expect_clean_exit(viewer, d, out));
  EXPECT_NE(out.find("culling R6 exact cb-opt lut"), std::string::npos) << out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("restarts (\\d+)"))) << out;
  EXPECT_EQ(std::stoi(m[1]), 4) << out;  // the drag, C, R and -; not H, P or X
  EXPECT_NE(out.find("size 32x24 (1/2 of the window)"), std::string::npos) << out;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("camera ([-0-9.e]+),([-0-9.e]+),([-0-9.e]+),"))) << out;
  const glm::vec3 end(std::stof(m[1]), std::stof(m[2]), std::stof(m[3]));
  EXPECT_GT(glm::length(end - glm::vec3(0.5f, 1.5f, 4.0f)), 0.05f) << "the drag did not move the camera: " << out;
}

// The window resized and then closed by the window system (WM_DELETE_WINDOW): a new
// swapchain of the new size, a restart, and a clean exit.
TEST(ViewInput, ResizingAndClosingTheWindow) {
  SUBCULL_REQUIRE_XVFB();
  const fs::path dir = temp_dir("view_resize_close");
  write_boxes(dir / "boxes.obj");
  ViewerProcess viewer({"view", "boxes.obj", "--size", "64x48", "--max-depth", "1", "--cull", "none", "--validation"},
                       dir);
  Display* d = XOpenDisplay(nullptr);
  ASSERT_NE(d, nullptr);
  const Window w = wait_window(d, viewer, "subcull view: boxes.obj");
  if (!w && viewer.err().find("no Vulkan device") != std::string::npos) GTEST_SKIP() << viewer.err();
  ASSERT_NE(w, Window(0)) << viewer.err();
  ASSERT_FALSE(wait_title(d, w, viewer, std::regex("\\| ([2-9]\\d|\\d{3,}) spp \\|")).empty()) << viewer.err();

  const int before = samples_in(title(d, w));
  XResizeWindow(d, w, 90, 40);
  XFlush(d);
  XWindowAttributes a{};
  for (int i = 0; i < 200 && (a.width != 90 || a.height != 40); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    XGetWindowAttributes(d, w, &a);
  }
  ASSERT_EQ(a.width, 90);
  // A restart: frames go on at the new size (the summary says which).
  bool restarted = false;
  for (int i = 0; i < 1200 && !restarted && viewer.poll() == ViewerProcess::kRunning; ++i) {
    const int now = samples_in(title(d, w));
    restarted = now >= 0 && now < before;
    if (!restarted) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(restarted) << viewer.err();

  XEvent e{};
  e.xclient.type = ClientMessage;
  e.xclient.message_type = XInternAtom(d, "WM_PROTOCOLS", False);
  e.xclient.format = 32;
  e.xclient.data.l[0] = long(XInternAtom(d, "WM_DELETE_WINDOW", False));
  e.xclient.data.l[1] = CurrentTime;
  send(d, w, e);
  std::string out;
  ASSERT_NO_FATAL_FAILURE(expect_clean_exit(viewer, d, out));
  EXPECT_NE(out.find("size 90x40"), std::string::npos) << out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("restarts (\\d+)"))) << out;
  EXPECT_EQ(std::stoi(m[1]), 1) << out;  // the resize
}

}  // namespace
}  // namespace subcull::test
