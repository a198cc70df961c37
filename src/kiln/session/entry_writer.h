#pragma once
// Writes one entry's files: each part of its output as an EXR (or JSON coefficients) carrying the
// entry's recipe, and
// its integer exports, each through a temporary renamed into place.
#include <string>
#include <vector>

#include "kiln/bakers/baker.h"
#include "kiln/core/log.h"
#include "kiln/io/exr.h"
#include "kiln/job/job.h"
#include "kiln/session/report.h"

namespace kiln {

class EntryWriter : public bakers::OutputSink {
 public:
  EntryWriter(const job::Job& job, const job::Entry& entry, const std::string& recipe, const std::string& device,
              const Log& log);

  // A part the run streams (a frame), written now.
  void write(std::size_t part, const io::Image& image, const bakers::Header& header, const io::Image* exported,
             const std::string& envmap = "") override;
  void write_levels(std::size_t part, const std::vector<io::Image>& levels, const bakers::Header& header,
                    const std::string& envmap) override;
  // After the run: the parts it did not stream (`parts`: the plan's), from the result's rows, and
  // the export of the whole result. Returns what it wrote.
  std::vector<OutputReport> write_result(const std::vector<bakers::PartSource>& parts,
                                         const bakers::TaskResult& result);
  // What write() has written so far (the streamed parts), handed over once.
  std::vector<OutputReport> take_streamed() { return std::move(streamed_); }

 private:
  OutputReport write_exr(const std::filesystem::path& path, const io::Image& image, const bakers::Header& header,
                         const std::string& envmap, int first_row, int rows);
  OutputReport write_export(const std::filesystem::path& path, const io::Image& image);
  OutputReport announced(OutputReport written) const;  // says "wrote PATH" on the log, now
  void warn_half_overflows(const std::filesystem::path& path, std::uint64_t count) const;
  // The entry's format and compression, its recipe attributes and `header`'s.
  io::ExrOptions exr_options(const bakers::Header& header, const std::string& envmap) const;

  const job::Entry& entry_;
  const Log& log_;
  job::EntryFiles files_;
  std::vector<std::pair<std::string, std::string>> attributes_;  // the recipe, its hash, kiln and device
  std::vector<OutputReport> streamed_;
};

}  // namespace kiln
