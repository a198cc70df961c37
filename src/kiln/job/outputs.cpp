#include "kiln/job/outputs.h"

#include "kiln/job/job.h"

namespace kiln::job {

bool holds(std::string_view path, std::string_view placeholder) {
  return path.find(placeholder) != std::string_view::npos;
}

bool holds_placeholder(std::string_view path) {
  for (std::string_view p : kPlaceholders)
    if (holds(path, p)) return true;
  return false;
}

std::string substitute(std::string pattern, const OutputPart& part) {
  for (const auto& [placeholder, value] : part.values)
    for (auto at = pattern.find(placeholder); at != std::string::npos;
         at = pattern.find(placeholder, at + value.size()))
      pattern.replace(at, placeholder.size(), value);
  return pattern;
}

std::vector<std::filesystem::path> EntryFiles::all() const {
  std::vector<std::filesystem::path> files = outputs;
  files.insert(files.end(), exports.begin(), exports.end());
  return files;
}

EntryFiles entry_files(const Job& job, const Entry& e, const OutputSet& parts) {
  EntryFiles files;
  if (const auto path = job.output_path(e); !path.empty())
    for (const auto& part : parts) files.outputs.emplace_back(substitute(path.string(), part));
  if (const auto path = job.output_path(e, "export"); !path.empty()) {
    files.export_per_part = holds_placeholder(path.string());
    if (files.export_per_part)
      for (const auto& part : parts) files.exports.emplace_back(substitute(path.string(), part));
    else
      files.exports.push_back(path);
  }
  return files;
}

}  // namespace kiln::job
