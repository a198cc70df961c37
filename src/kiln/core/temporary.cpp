#include "kiln/core/temporary.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "kiln/core/error.h"
#include "kiln/core/text.h"

namespace kiln {

namespace fs = std::filesystem;

namespace {

constexpr const char* kMarker = ".kiln-tmp-";

// The temporaries this process is writing, in fixed slots the signal handler can read without
// locks or allocation. More writes at once than slots (kiln has a few) only lose the handler's
// help for the extra ones: the next bake's sweep removes them.
constexpr int kSlots = 64;
struct Slot {
  std::atomic<bool> used{false};
  char path[4096] = {};
};
Slot slots[kSlots];

int take_slot(const fs::path& path) {
  const std::string s = path.string();
  if (s.size() >= sizeof slots[0].path) return -1;
  for (int i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (!slots[i].used.load() && slots[i].used.compare_exchange_strong(expected, true)) {
      std::memcpy(slots[i].path, s.c_str(), s.size() + 1);
      return i;
    }
  }
  return -1;
}

void release_slot(int i) {
  if (i >= 0) slots[i].used.store(false);
}

extern "C" void on_termination_signal(int sig) {
  for (auto& slot : slots)
    if (slot.used.load()) ::unlink(slot.path);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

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

TemporaryFile::TemporaryFile(const fs::path& destination) : destination_(destination) {
  static std::atomic<unsigned> counter{0};
  path_ = destination.parent_path() / concat(".", destination.stem().string(), kMarker, ::getpid(), "-", counter++,
                                             destination.extension().string());
  slot_ = take_slot(path_);
}

TemporaryFile::~TemporaryFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  release_slot(slot_);
}

void TemporaryFile::commit() {
  std::error_code ec;
  fs::rename(path_, destination_, ec);
  if (ec) throw Error(ExitCode::IoError, concat("cannot write ", destination_.string(), ": ", ec.message()));
  committed_ = true;
}

void remove_temporaries_on_signals() {
  struct sigaction action = {};
  action.sa_handler = on_termination_signal;
  sigemptyset(&action.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    // A signal ignored at start stays ignored (a background job's SIGINT, nohup's SIGHUP).
    struct sigaction old = {};
    if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    ::sigaction(sig, &action, nullptr);
  }
}

int sweep_temporaries(const fs::path& folder) {
  int removed = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder.empty() ? fs::path(".") : folder, ec)) {
    const std::string name = entry.path().filename().string();
    const auto at = name.find(kMarker);
    if (name.empty() || name[0] != '.' || at == std::string::npos) continue;
    const long pid = std::strtol(name.c_str() + at + std::strlen(kMarker), nullptr, 10);
    if (pid > 0 && pid != ::getpid() && !process_alive(pid) && fs::remove(entry.path(), ec)) ++removed;
  }
  return removed;
}

void write_text_file(const fs::path& path, std::string_view text, std::string_view what) {
  TemporaryFile tmp(path);
  {
    std::ofstream f(tmp.path(), std::ios::binary);
    f << text;
    if (!f) throw Error(ExitCode::IoError, concat(what, " ", path.string(), ": cannot write"));
  }
  try {
    tmp.commit();
  } catch (const Error& e) {
    throw Error(ExitCode::IoError, concat(what, " ", path.string(), ": ", e.what()));
  }
}

}  // namespace kiln
