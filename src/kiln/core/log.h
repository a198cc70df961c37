#pragma once
// Where kiln's messages go. Passed explicitly to whatever speaks; there is no global logger.
#include <cstdio>
#include <string>

namespace kiln {

enum class Verbosity { Quiet = 0, Normal = 1, Verbose = 2 };

struct Log {
  Verbosity level = Verbosity::Normal;
  bool progress = false;  // a progress line on stderr (set when stderr is a terminal)

  void info(const std::string& m) const {
    if (level >= Verbosity::Normal) std::fprintf(stderr, "kiln: %s\n", m.c_str());
  }
  void verbose(const std::string& m) const {
    if (level >= Verbosity::Verbose) std::fprintf(stderr, "kiln: %s\n", m.c_str());
  }
  void warn(const std::string& m) const {
    if (level >= Verbosity::Normal) std::fprintf(stderr, "kiln: warning: %s\n", m.c_str());
  }
  void status(const std::string& m) const {  // overwritten in place on a terminal
    if (progress && level >= Verbosity::Normal) std::fprintf(stderr, "\r\033[K%s", m.c_str());
  }
  void end_status() const {
    if (progress && level >= Verbosity::Normal) std::fprintf(stderr, "\r\033[K");
  }
};

}  // namespace kiln
