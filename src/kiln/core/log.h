#pragma once
// Where kiln's messages go. Passed explicitly to whatever speaks; there is no global logger.
#include <cstdio>
#include <functional>
#include <string>

namespace kiln {

enum class Verbosity { Quiet = 0, Normal = 1, Verbose = 2 };

struct Log {
  Verbosity level = Verbosity::Normal;
  bool progress = false;  // a progress line on stderr (set when stderr is a terminal)
  bool writes = true;     // a "wrote" line as each file lands
  bool events = false;    // --progress json: one JSON object per line for each task's start and end
  // Where messages go: stderr, or (the CLI) a duplicate of it, which keeps them while an image
  // library's own chatter on stderr is silenced on another thread.
  std::FILE* stream = stderr;
  // Where warnings go instead of `stream`, where set (the Python module: its warnings module).
  std::function<void(const std::string&)> on_warning;

  void info(const std::string& m) const {
    if (level >= Verbosity::Normal) std::fprintf(stream, "%skiln: %s\n", clear(), m.c_str());
  }
  void verbose(const std::string& m) const {
    if (level >= Verbosity::Verbose) std::fprintf(stream, "%skiln: %s\n", clear(), m.c_str());
  }
  void warn(const std::string& m) const {
    if (on_warning)
      on_warning(m);
    else if (level >= Verbosity::Normal)
      std::fprintf(stream, "%skiln: warning: %s\n", clear(), m.c_str());
  }
  // A file renamed into place, said at once: a bake cut short still leaves its record.
  void wrote(const std::string& m) const {
    if (writes) info(m);
  }
  void event(const std::string& json_object) const {  // a line for CI log parsers, whatever the level
    if (events) std::fprintf(stream, "%s\n", json_object.c_str());
  }
  void status(const std::string& m) const {  // overwritten in place on a terminal
    if (progress && level >= Verbosity::Normal) std::fprintf(stream, "\r\033[K%s", m.c_str());
  }
  void end_status() const {
    if (progress && level >= Verbosity::Normal) std::fprintf(stream, "\r\033[K");
  }

 private:
  const char* clear() const { return progress ? "\r\033[K" : ""; }  // the progress line, if any
};

}  // namespace kiln
