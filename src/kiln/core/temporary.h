#pragma once
// Outputs are written under a temporary name in their destination folder and renamed into
// place, so no reader ever sees a partial file, and an interrupted kiln leaves nothing behind.
#include <filesystem>
#include <string>
#include <string_view>

namespace kiln {

// A file being written: ".NAME.kiln-tmp-SPACE-PID-N.EXT" beside `destination`, where SPACE names
// this machine and PID namespace (unique within and across processes and machines, keeping the
// extension by which image libraries pick the format). commit() renames
// it into place; otherwise the destructor removes it, and so does SIGINT or SIGTERM once
// remove_temporaries_on_signals() has run.
class TemporaryFile {
 public:
  explicit TemporaryFile(const std::filesystem::path& destination);
  ~TemporaryFile();
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // A library's message about the temporary, naming the destination instead (users never named
  // the temporary).
  std::string named_as_destination(std::string message) const;
  // Renames the temporary into place (exit 2 naming the destination if that fails).
  void commit();

 private:
  std::filesystem::path destination_, path_;
  int slot_ = -1;  // in the registry the signal handler reads
  bool committed_ = false;
};

// On SIGINT, SIGTERM or SIGHUP (each unless ignored when kiln started): removes this process's
// temporaries, then ends it as the signal would.
void remove_temporaries_on_signals();
// ... and writes a JSON report of the interruption to stdout (`--json`: a report on every exit).
void report_signals_as_json();

// Removes the temporaries that kiln processes no longer running left in `folder` (a SIGKILL, a
// power loss): nothing will ever rename them. Another machine's or container's temporaries (a
// shared folder) are removed only when untouched for an hour. Returns how many.
int sweep_temporaries(const std::filesystem::path& folder);

// Before an output is written: creates its folder (exit 2 naming it if that fails) and sweeps
// the temporaries dead kilns left there and beside it.
void prepare_output_folder(const std::filesystem::path& destination);

// Refuses (exit 2), before anything is written, a destination that cannot become a file: a folder
// of that name, or a file where one of its folders should be. Writes nothing.
void require_writable_path(const std::filesystem::path& destination);

// Writes `text` to `path` through a temporary; `what` names the file in the error (exit 2).
void write_text_file(const std::filesystem::path& path, std::string_view text, std::string_view what);

}  // namespace kiln
