#pragma once
// What the test binaries share: a scratch folder of the test process, removed when it exits, and
// the small vector helpers of the analytic references (double precision).
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <string>

namespace kiln::test {

inline constexpr double kPi = 3.14159265358979323846;

using Vec3 = std::array<double, 3>;
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline Vec3 normalized(Vec3 d) {
  const double n = std::sqrt(dot(d, d));
  return {d[0] / n, d[1] / n, d[2] / n};
}

// The folder of this test process's files (ctest runs each test in a process of its own), made on
// first use and removed with everything in it when the process exits.
inline const std::filesystem::path& scratch_dir() {
  struct Folder {
    std::filesystem::path path = std::filesystem::temp_directory_path() / ("kiln_test_" + std::to_string(::getpid()));
    Folder() { std::filesystem::create_directories(path); }
    ~Folder() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Folder folder;
  return folder.path;
}

// An empty folder `name` inside scratch_dir().
inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path d = scratch_dir() / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace kiln::test
