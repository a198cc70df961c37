// The kiln binary over the damaged files of the OpenEXR project's test images
// (../shared/data/openexr-images/Damaged; KILN_OPENEXR_IMAGES names another copy): each is
// refused (exit 2 or 3) in bounded time and memory, writing nothing. A damaged header once made
// an 85-byte file allocate 24 GB. tests/unit/test_openexr_images.cpp checks the messages and the
// valid images' pixels in-process.
#include <signal.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>

#include "cli_support.h"

namespace {

using namespace kiln::clitest;

fs::path corpus() {
  if (const char* dir = std::getenv("KILN_OPENEXR_IMAGES"); dir && *dir) return dir;
  return fs::path(KILN_SOURCE_DIR) / ".." / "shared" / "data" / "openexr-images";
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif
#else
constexpr bool kAsan = false;
#endif

struct Finished {
  int code = -1;       // the exit code, or -1 when killed
  double seconds = 0;  // wall time
  long peak_kib = 0;   // the process's own peak resident memory (wait4's ru_maxrss)
  std::string err;     // stderr
  bool timed_out = false;
};

// Runs kiln with `args` in `dir` (stdout and stderr to files there), killing it after `limit`
// seconds: its exit, its time and its peak resident memory.
struct Child {
  pid_t pid = -1;
  fs::path dir;
  std::chrono::steady_clock::time_point start;
};

Child start(const std::vector<std::string>& args, const fs::path& dir) {
  Child c;
  c.dir = dir;
  c.start = std::chrono::steady_clock::now();
  c.pid = ::fork();
  if (c.pid == 0) {
    // A safety net for the machine, should a damaged header make kiln allocate what it declares
    // (24 GB, once): 8 GiB of address space, or, under AddressSanitizer (which reserves terabytes
    // of it), allocations of at most 4 GiB. Either turns that into std::bad_alloc, which the test
    // refuses as a message.
    if (kAsan) {
      const char* asan = std::getenv("ASAN_OPTIONS");
      const std::string options = kiln::concat(asan ? asan : "", asan && *asan ? ":" : "",
                                               "max_allocation_size_mb=4096:allocator_may_return_null=1");
      ::setenv("ASAN_OPTIONS", options.c_str(), 1);
    } else {
      const struct rlimit limit = {rlim_t(8) << 30, rlim_t(8) << 30};
      ::setrlimit(RLIMIT_AS, &limit);
    }
    if (!freopen((dir / ".stderr").c_str(), "w", stderr) || !freopen((dir / ".stdout").c_str(), "w", stdout) ||
        ::chdir(dir.c_str()) != 0)
      _exit(126);
    std::vector<char*> argv = {const_cast<char*>(KILN_BINARY)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(KILN_BINARY, argv.data());
    _exit(127);
  }
  return c;
}

// Waits for one of `running` to end (killing any past `limit` seconds): which, and how it ended.
std::pair<std::size_t, Finished> wait_any(std::vector<Child>& running, double limit) {
  for (;;) {
    for (std::size_t i = 0; i < running.size(); ++i) {
      int status = 0;
      struct rusage usage {};
      const pid_t done = ::wait4(running[i].pid, &status, WNOHANG, &usage);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - running[i].start).count();
      if (done == 0 && seconds > limit) {
        ::kill(running[i].pid, SIGKILL);
        continue;  // reaped on the next pass, marked as killed
      }
      if (done != running[i].pid) continue;
      Finished f;
      f.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      f.timed_out = !WIFEXITED(status) && seconds > limit;
      f.seconds = seconds;
      f.peak_kib = usage.ru_maxrss;
      f.err = read_file(running[i].dir / ".stderr");
      return {i, f};
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

}  // namespace

// `kiln bump FILE -o out.exr` reads any image of any shape (an envmap would refuse most by their
// shape first) and opens the device only once the file's headers and chunk tables pass; the 185
// files run two at a time. Bounds: 10 s each (a safety limit, not a timing: most take under 0.2 s,
// the Vulkan driver's start included) and 256 MiB of peak resident memory (kiln with OpenImageIO
// loaded for the files that are no EXR peaks at some 185 MiB; under AddressSanitizer, whose shadow
// memory and quarantine inflate every process, 1 GiB).
TEST(OpenExrImages, EveryDamagedFileIsRefusedInBoundedTimeAndMemoryWritingNothing) {
  const fs::path damaged = corpus() / "Damaged";
  if (!fs::is_directory(damaged)) GTEST_SKIP() << "no openexr-images/Damaged at " << corpus();
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(damaged))
    if (e.is_regular_file() && e.path().extension() != ".rst") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty());
  const long bound_kib = kAsan ? 1024 * 1024 : 256 * 1024;
  const fs::path root = scratch("damaged");
  std::vector<Child> running;
  std::vector<fs::path> of;  // the file each running child reads
  long most_kib = 0;
  std::size_t next = 0, done = 0;
  while (done < files.size()) {
    while (running.size() < 2 && next < files.size()) {
      const fs::path dir = root / std::to_string(next);
      fs::create_directories(dir);
      running.push_back(start({"bump", files[next].string(), "-o", "out.exr"}, dir));
      of.push_back(files[next]);
      ++next;
    }
    auto [i, f] = wait_any(running, 10.0);
    const fs::path file = of[i], dir = running[i].dir;
    running.erase(running.begin() + std::ptrdiff_t(i));
    of.erase(of.begin() + std::ptrdiff_t(i));
    ++done;
    SCOPED_TRACE(file.filename().string());
    EXPECT_FALSE(f.timed_out) << "killed after " << f.seconds << " s";
    EXPECT_TRUE(f.code == 2 || f.code == 3) << "exit " << f.code << ": " << f.err;
    EXPECT_CONTAINS(f.err, file.string());
    EXPECT_EQ(f.err.find("bad_alloc"), std::string::npos) << "no reason given: " << f.err;
    EXPECT_LT(f.peak_kib, bound_kib) << f.err;
    most_kib = std::max(most_kib, f.peak_kib);
    fs::remove(dir / ".stdout");
    fs::remove(dir / ".stderr");
    EXPECT_EQ(listing(dir), std::vector<std::string>{}) << "written beside a refused input";
  }
  std::printf("%zu damaged files refused; the most resident memory any run held: %.1f MiB\n", files.size(),
              double(most_kib) / 1024);
}
