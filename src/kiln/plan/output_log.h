#pragma once
// What kiln wrote in an output folder, so that "up to date" means the file is whole and unedited,
// not only that its header names the recipe. Every kiln that writes an output appends a record of
// it (size, modification time, XXH3 digest of its bytes) to FOLDER/.kiln_log, as Ninja keeps its
// .ninja_log. A plan checks each output against its last record: the stat first, the digest only
// where size or time differ, so that an intact folder costs one stat per output.
//
// Several kilns may write one folder at once (the shards of a Slurm array, on NFS): each record
// is one line appended under an open-file-description lock, and the log is compacted (rewritten
// with one record per file, renamed over itself) under the same lock.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

#include "kiln/core/enum_table.h"

namespace kiln {
struct Log;
}

namespace kiln::plan {

inline constexpr const char* kOutputLogName = ".kiln_log";

struct OutputRecord {
  std::uint64_t size = 0;
  std::int64_t mtime_ns = 0;  // st_mtim, nanoseconds since the epoch
  std::string digest;         // XXH3-128 of the file's bytes, 32 hex digits
  bool damaged = false;       // kiln verify found other bytes: stale whatever its stat (until rebaked)
};

enum class OutputState {
  Intact,      // as kiln wrote it
  Changed,     // its bytes differ from the record: truncated, edited or replaced
  Unrecorded,  // no record: written by another tool, an older kiln, or its folder's log was lost
  Missing,
};
// "intact", "damaged", "unrecorded", "missing": the words of kiln verify and its --json.
const EnumTable<OutputState>& output_states();

struct OutputCheck {
  OutputState state = OutputState::Missing;
  std::string reason;  // for the plan: "F: its content changed since kiln wrote it (20000 bytes, 131072 when written)"
  std::string why;     // the same without the path, for kiln verify
  bool refreshed = false;  // intact by its digest though its stat differed: record it again (see refresh)
};

// The logs of the folders one plan or verify reads, each read once.
class OutputLogs {
 public:
  // How `file` stands against its record. `always_hash`: hash it even where its stat matches (verify).
  OutputCheck check(const std::filesystem::path& file, bool always_hash = false);

 private:
  const std::map<std::string, OutputRecord>& folder(const std::filesystem::path& dir);
  std::map<std::filesystem::path, std::map<std::string, OutputRecord>> folders_;
};

// Appends `file`'s record, as it is now on disk, to its folder's log: after kiln has written it
// (renamed into place), or found it intact with another stat. Throws (exit 2) where the log
// cannot be written: the output is whole, but the next plan will not trust it.
void record_output(const std::filesystem::path& file);

// record_output, where a log that cannot be written is a warning naming the output: the output
// is whole, and the next bake bakes it again.
void record_output_or_warn(const std::filesystem::path& file, const Log& log);

// Appends that kiln removed `file` (a part an entry no longer makes): its record ends.
void forget_output(const std::filesystem::path& file);

// Appends that kiln verify found `file` damaged: a plan then hashes it whatever its stat, and
// rebakes it unless its bytes are those recorded again. Its record stays, so verify still names it.
void mark_damaged(const std::filesystem::path& file);

// The records of a folder's log, the last one of each file name ({} where there is no log).
std::map<std::string, OutputRecord> read_output_log(const std::filesystem::path& dir);

}  // namespace kiln::plan
