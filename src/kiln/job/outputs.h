#pragma once
// The files one entry writes. Its `output` (and `export`) path may hold placeholders that its
// baker fills: {face} (a cube's faces), {frame} (a sequence's steps), {mip} (mip levels). The baker
// lists the parts of its output; each part is one file per path, every placeholder replaced.
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kiln::job {

inline constexpr std::string_view kFacePlaceholder = "{face}";
inline constexpr std::string_view kFramePlaceholder = "{frame}";
inline constexpr std::string_view kMipPlaceholder = "{mip}";
inline constexpr std::string_view kPlaceholders[] = {kFacePlaceholder, kFramePlaceholder, kMipPlaceholder};

// A cube's faces in GL order +X -X +Y -Y +Z -Z, as {face} names them.
inline constexpr const char* kFaceNames[6] = {"px", "nx", "py", "ny", "pz", "nz"};

// One file of an entry's output: the value of each placeholder its path holds.
struct OutputPart {
  std::vector<std::pair<std::string_view, std::string>> values;  // (placeholder, value)
};

// An entry's parts, in the order its bake makes them. One part without values: a single file.
using OutputSet = std::vector<OutputPart>;

bool holds(std::string_view path, std::string_view placeholder);
bool holds_placeholder(std::string_view path);  // any of kPlaceholders

// `pattern` with each placeholder of `part` replaced by its value.
std::string substitute(std::string pattern, const OutputPart& part);

class Entry;
struct Job;

// Every file an entry writes, by key.
struct EntryFiles {
  std::vector<std::filesystem::path> outputs;  // one per part; none without an output key
  // One per part where the export path holds a placeholder, else the one file (written once, of
  // the whole result); none without an export key.
  std::vector<std::filesystem::path> exports;
  bool export_per_part = false;
  std::vector<std::filesystem::path> all() const;
};
EntryFiles entry_files(const Job& job, const Entry& e, const OutputSet& parts);

// The --preview thumbnail of an EXR: NAME.thumb.png beside it.
inline std::filesystem::path thumbnail_path(std::filesystem::path exr) { return exr.replace_extension(".thumb.png"); }

}  // namespace kiln::job
