#include "kiln/core/temporary.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <string>

#include "kiln/core/error.h"
#include "kiln/core/text.h"

namespace kiln {

namespace fs = std::filesystem;

namespace {

// Whether a process runs: it exists and is no zombie (a killed kiln whose parent never reaped it).
bool process_alive(long pid) {
  if (::kill(pid_t(pid), 0) != 0) return errno != ESRCH;
  std::ifstream stat(concat("/proc/", pid, "/stat"));
  std::string line;
  if (!std::getline(stat, line)) return true;
  const auto paren = line.rfind(')');  // "PID (name) STATE ..."
  return paren == std::string::npos || paren + 2 >= line.size() || line[paren + 2] != 'Z';
}

}  // namespace

fs::path temporary_path(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  // A temporary of this path left by a kiln that died (SIGKILL, power loss) is removed: its
  // process is gone, so nothing will ever rename it.
  const std::string prefix = concat(".", path.stem().string(), ".kiln-tmp-");
  std::error_code ec;
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && pid != ::getpid() && !process_alive(pid)) fs::remove(entry.path(), ec);
  }
  return path.parent_path() / concat(prefix, ::getpid(), "-", counter++, path.extension().string());
}

void write_text_file(const fs::path& path, std::string_view text, std::string_view what) {
  const fs::path tmp = temporary_path(path);
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    if (!f) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw Error(ExitCode::IoError, concat(what, " ", path.string(), ": cannot write"));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(ExitCode::IoError, concat(what, " ", path.string(), ": ", ec.message()));
  }
}

}  // namespace kiln
