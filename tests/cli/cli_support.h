#pragma once
// What the tests of the kiln binary share: running it in a folder, and the files they make.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "support/test_support.h"

namespace kiln::clitest {

namespace fs = std::filesystem;

struct Outcome {
  int code;
  std::string out, err;
};

inline std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

// `s` quoted for the shell.
inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline fs::path scratch(const std::string& name) { return kiln::test::fresh_dir(name); }

// Runs kiln with `args` in folder `cwd`, with extra environment assignments `env`.
inline Outcome run_kiln(const std::vector<std::string>& args, const fs::path& cwd, const std::string& env = "") {
  fs::path out = cwd / ".stdout", err = cwd / ".stderr";
  std::string cmd = kiln::concat("cd ", quote(cwd.string()), " && ", env, " ", quote(KILN_BINARY));
  for (const auto& a : args) cmd += kiln::concat(" ", quote(a));
  cmd += kiln::concat(" >", quote(out.string()), " 2>", quote(err.string()), " </dev/null");
  int status = std::system(cmd.c_str());
  Outcome r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(out), read_file(err)};
  fs::remove(out);
  fs::remove(err);
  return r;
}

// Runs a shell command in `cwd`: its exit code and its output (stdout and stderr).
inline std::pair<int, std::string> run_shell(const std::string& cmd, const fs::path& cwd) {
  const std::string full = kiln::concat("cd ", quote(cwd.string()), " && (", cmd, ") > .shell.txt 2>&1");
  const int status = std::system(full.c_str());
  std::string out = read_file(cwd / ".shell.txt");
  fs::remove(cwd / ".shell.txt");
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// Everything in a folder, for "nothing was written" checks; each folder's output log
// (.kiln_log, the records of what kiln wrote there) aside: it has tests of its own.
inline std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename() != ".kiln_log") names.push_back(fs::relative(e.path(), dir).string());
  std::sort(names.begin(), names.end());
  return names;
}

inline void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

inline std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// An image of one value.
inline kiln::io::Image filled(int w, int h, int channels, float value) {
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  const char* names[] = {"R", "G", "B", "A", "E"};
  for (int c = 0; c < channels; ++c) img.channels.push_back(channels == 1 ? "Y" : names[c]);
  img.pixels.assign(std::size_t(w) * h * channels, value);
  return img;
}

// A lat-long (or any) test image: R = 1 + x/W, G = 0.5, B = 2 - y/H, or `fill` everywhere.
inline fs::path env_image(const fs::path& dir, const std::string& name, int w, int h, float fill = -1) {
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  img.channels = {"R", "G", "B"};
  img.pixels.resize(std::size_t(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      img.at(x, y, 0) = fill >= 0 ? fill : 1 + float(x) / w;
      img.at(x, y, 1) = fill >= 0 ? fill : 0.5f;
      img.at(x, y, 2) = fill >= 0 ? fill : 2 - float(y) / h;
    }
  kiln::io::write_exr(dir / name, img, {});
  return dir / name;
}

}  // namespace kiln::clitest

#define EXPECT_CONTAINS(haystack, needle) EXPECT_NE((haystack).find(needle), std::string::npos) << (haystack)
