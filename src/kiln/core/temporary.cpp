#include "kiln/core/temporary.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "kiln/core/error.h"
#include "kiln/core/hash.h"
#include "kiln/core/text.h"

namespace kiln {

namespace fs = std::filesystem;

const char* signal_name(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : sig == SIGHUP ? "SIGHUP" : "a signal";
}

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
volatile sig_atomic_t json_report = 0;         // report_signals_as_json
volatile sig_atomic_t stderr_is_terminal = 0;  // set with the handler: isatty is no signal-safe call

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

// Cooperative stops (stop_cooperatively_on_signals): the first signal only asks, and this says
// which it was; the wind-down has kGraceSeconds before the handler ends the process itself.
std::atomic<bool> stop_requested{false};
volatile sig_atomic_t cooperative = 0, asked_by = 0;
constexpr unsigned kGraceSeconds = 5;

extern "C" void on_termination_signal(int sig) {
  if (cooperative && sig != SIGALRM && !stop_requested.exchange(true)) {
    asked_by = sig;
    ::alarm(kGraceSeconds);
    return;
  }
  if (sig == SIGALRM || asked_by) sig = asked_by;  // the wind-down took too long, or a second signal
  int removed = 0;
  for (auto& slot : slots)
    if (slot.used.load() && ::unlink(slot.path) == 0) ++removed;
  // Only async-signal-safe calls here: write(2) of fixed text.
  const char* name = signal_name(sig);
  auto say = [](const char* text) { (void)!::write(STDERR_FILENO, text, std::strlen(text)); };
  if (stderr_is_terminal) say("\r\033[K");  // over the progress line
  say("kiln: interrupted by ");
  say(name);
  say(removed ? "; the files being written were removed, those written before are whole\n"
              : "; the files written before are whole\n");
  if (json_report) {  // the shell's 128 + signal number, which re-raising it gives
    const char* code = sig == SIGINT ? "130" : sig == SIGTERM ? "143" : sig == SIGHUP ? "129" : "128";
    for (const char* text :
         {"{\n  \"error\": \"interrupted by ", name, "\",\n  \"exit_code\": ", code, ",\n  \"tasks\": []\n}\n"})
      (void)!::write(STDOUT_FILENO, text, std::strlen(text));
  }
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

std::string first_line(const char* file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  return line;
}

// Which PIDs a temporary's name can be checked against: 8 hex digits that differ between
// machines (host name, boot id) and between containers on one machine (PID namespace). Folders
// shared by shards on several machines or pods hold temporaries whose PIDs mean nothing here.
const std::string& process_space() {
  static const std::string token = [] {
    char host[256] = {};
    ::gethostname(host, sizeof host - 1);
    char ns[64] = {};
    const ssize_t n = ::readlink("/proc/self/ns/pid", ns, sizeof ns - 1);
    if (n > 0) ns[n] = 0;
    Hasher h;
    h.update(concat(host, "\n", first_line("/proc/sys/kernel/random/boot_id"), "\n", ns));
    return h.hex().substr(0, 8);
  }();
  return token;
}

// A temporary of another machine or container is left alone while it may still be written: it
// is removed only once nothing has touched it for this long (a write takes seconds).
constexpr auto kForeignTemporaryAge = std::chrono::hours(1);

}  // namespace

TemporaryFile::TemporaryFile(const fs::path& destination) : destination_(destination) {
  static std::atomic<unsigned> counter{0};
  path_ = destination.parent_path() / concat(".", destination.stem().string(), kMarker, process_space(), "-",
                                             ::getpid(), "-", counter++, destination.extension().string());
  slot_ = take_slot(path_);
}

TemporaryFile::~TemporaryFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  release_slot(slot_);
}

std::string TemporaryFile::named_as_destination(std::string message) const {
  const std::string tmp = path_.string(), dest = destination_.string();
  for (auto at = message.find(tmp); at != std::string::npos; at = message.find(tmp, at + dest.size()))
    message.replace(at, tmp.size(), dest);
  return message;
}

void TemporaryFile::commit() {
  std::error_code ec;
  fs::rename(path_, destination_, ec);
  if (ec) throw Error(ExitCode::IoError, concat("cannot write ", destination_.string(), ": ", ec.message()));
  committed_ = true;
}

void report_signals_as_json() { json_report = 1; }

const std::atomic<bool>* stop_cooperatively_on_signals() {
  cooperative = 1;
  struct sigaction action = {};
  action.sa_handler = on_termination_signal;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGALRM, &action, nullptr);
  return &stop_requested;
}

int interrupting_signal() { return asked_by; }

void end_as_interrupted() {
  const int sig = asked_by;
  if (!sig) return;
  ::alarm(0);
  if (stderr_is_terminal) std::fputs("\r\033[K", stderr);
  std::fprintf(stderr, "kiln: interrupted by %s; the files written before are whole\n", signal_name(sig));
  std::fflush(nullptr);
  ::signal(sig, SIG_DFL);
  ::raise(sig);  // the shell sees what it sent: 128 + the signal's number
}

void remove_temporaries_on_signals() {
  stderr_is_terminal = ::isatty(STDERR_FILENO);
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
    // ".NAME.kiln-tmp-SPACE-PID-N.EXT"; earlier kilns wrote ".NAME.kiln-tmp-PID-N.EXT" (this machine's).
    const char* rest = name.c_str() + at + std::strlen(kMarker);
    const bool spaced = std::strlen(rest) > 9 && rest[8] == '-' && std::all_of(rest, rest + 8, [](char c) {
                          return std::isxdigit(static_cast<unsigned char>(c));
                        });
    const bool ours = !spaced || std::string_view(rest, 8) == process_space();
    const long pid = std::strtol(spaced ? rest + 9 : rest, nullptr, 10);
    bool dead = false;
    if (ours) {
      dead = pid > 0 && pid != ::getpid() && !process_alive(pid);
    } else {
      const auto touched = fs::last_write_time(entry.path(), ec);
      dead = !ec && fs::file_time_type::clock::now() - touched > kForeignTemporaryAge;
    }
    if (dead && fs::remove(entry.path(), ec)) ++removed;
  }
  return removed;
}

void prepare_output_folder(const fs::path& destination) {
  const fs::path dir = destination.parent_path().empty() ? fs::path(".") : destination.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    fs::create_directories(dir, ec);
    if (ec) throw Error(ExitCode::IoError, concat("cannot create folder ", dir.string(), ": ", ec.message()));
  }
  sweep_temporaries(dir);
}

void require_writable_path(const fs::path& destination) {
  std::error_code ec;
  if (destination.parent_path().empty()) return require_writable_path(fs::path(".") / destination);
  if (fs::is_directory(destination, ec))
    throw Error(ExitCode::IoError, concat("cannot write ", destination.string(), ": it is a folder"));
  for (fs::path dir = destination.parent_path(); !dir.empty(); dir = dir.parent_path()) {
    if (fs::exists(dir, ec)) {
      if (!fs::is_directory(dir, ec))
        throw Error(ExitCode::IoError,
                    concat("cannot write ", destination.string(), ": ", dir.string(), " is a file, not a folder"));
      // The folder that will hold it (or its missing folders) must take a new file: the
      // temporary, then the rename.
      if (::access(dir.c_str(), W_OK | X_OK) != 0)
        throw Error(ExitCode::IoError,
                    concat("cannot write ", destination.string(), ": the folder ", dir.string(),
                           errno == EROFS ? " is on a read-only file system" : " is not writable (permission denied)"));
      break;
    }
    if (dir == dir.parent_path()) break;
  }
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
