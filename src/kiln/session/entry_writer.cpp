#include "kiln/session/entry_writer.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "kiln/core/formats.h"
#include "kiln/core/hash.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"
#include "kiln/io/coefficients.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "kiln/plan/output_log.h"

namespace kiln {

EntryWriter::EntryWriter(const job::Job& job, const job::Entry& entry, const std::string& recipe,
                         const std::string& device, const Log& log)
    : entry_(entry),
      log_(log),
      files_(job::entry_files(job, entry, bakers::output_parts(entry))),
      attributes_{{"kiln:version", kVersion},
                  {"kiln:recipe", recipe},
                  {"kiln:recipeHash", hash_hex(recipe)},
                  {"kiln:device", device}} {}

io::ExrOptions EntryWriter::exr_options(const bakers::Header& header, const std::string& envmap) const {
  io::ExrOptions exr;
  exr.pixel_type = pixel_types().value(entry_.text("format"));
  exr.compression = resolved(compressions().value(entry_.text("compression")), exr.pixel_type);
  exr.attributes = attributes_;
  exr.attributes.insert(exr.attributes.end(), header.begin(), header.end());
  exr.envmap = envmap;
  return exr;
}

void EntryWriter::warn_half_overflows(const std::filesystem::path& path, std::uint64_t count) const {
  if (count)
    log_.warn(concat(path.string(), ": ", count,
                     " values exceed half's largest finite value 65504 and were stored as infinity; use "
                     "format = \"float\""));
}

OutputReport EntryWriter::write_exr(const std::filesystem::path& path, const io::Image& image,
                                    const bakers::Header& header, const std::string& envmap, int first_row, int rows) {
  if (io::json_path(path)) {  // spherical-harmonic coefficients
    const auto start = std::chrono::steady_clock::now();
    auto attributes = attributes_;
    attributes.insert(attributes.end(), header.begin(), header.end());
    const std::uint64_t bytes = io::write_coefficients_json(path, image, attributes);
    return announced({path.string(), bytes,
                      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()});
  }
  io::ExrOptions exr = exr_options(header, envmap);
  exr.first_row = first_row;
  exr.rows = rows;
  const io::ExrWriteReport w = io::write_exr(path, image, exr);
  warn_half_overflows(path, w.half_overflows);
  return announced({path.string(), w.bytes, w.seconds * 1e3});
}

OutputReport EntryWriter::write_export(const std::filesystem::path& path, const io::Image& image) {
  const auto start = std::chrono::steady_clock::now();
  const std::uint64_t bytes = io::write_integer_image(path, image, int(entry_.integer("export_bits")), attributes_);
  return announced({path.string(), bytes,
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()});
}

OutputReport EntryWriter::announced(OutputReport written) const {
  // In place and whole: its record in the folder's log is what lets the next plan trust it.
  plan::record_output_or_warn(written.path, log_);
  log_.wrote(concat("wrote ", written.path, " (", human_bytes(double(written.bytes)), ", ",
                    std::llround(written.encode_ms), " ms to write)"));
  return written;
}

void EntryWriter::write(std::size_t part, const io::Image& image, const bakers::Header& header,
                        const io::Image* exported, const std::string& envmap) {
  // The export first: the EXR, whose recipe says the part is up to date, lands last.
  if (exported && files_.export_per_part) streamed_.push_back(write_export(files_.exports.at(part), *exported));
  if (part < files_.outputs.size()) streamed_.push_back(write_exr(files_.outputs[part], image, header, envmap, 0, -1));
}

void EntryWriter::write_levels(std::size_t part, const std::vector<io::Image>& levels, const bakers::Header& header,
                               const std::string& envmap) {
  io::ExrOptions exr = exr_options(header, envmap);
  const std::filesystem::path& path = files_.outputs.at(part);
  const io::ExrWriteReport w = io::write_exr_mip_levels(path, levels, exr);
  warn_half_overflows(path, w.half_overflows);
  streamed_.push_back(announced({path.string(), w.bytes, w.seconds * 1e3}));
}

std::vector<OutputReport> EntryWriter::write_result(const std::vector<bakers::PartSource>& parts,
                                                    const bakers::TaskResult& result) {
  std::vector<OutputReport> written;
  std::size_t last_part = 0;
  for (std::size_t part = 0; part < files_.outputs.size(); ++part)
    if (part >= parts.size() || !parts[part].streamed) last_part = part;
  // The export first: the EXRs, whose recipes say the entry is up to date, land last, so that an
  // export that cannot be written leaves the entry as it was.
  if (result.export_image && !files_.exports.empty()) {
    // One export of the whole result, or the export of the part the result is (a sequence's last frame).
    const auto& path = files_.export_per_part ? files_.exports.at(last_part) : files_.exports.front();
    written.push_back(write_export(path, *result.export_image));
  }
  for (std::size_t part = 0; part < files_.outputs.size(); ++part) {
    const bakers::PartSource source = part < parts.size() ? parts[part] : bakers::PartSource{};
    if (source.streamed) continue;
    written.push_back(
        write_exr(files_.outputs[part], result.image, result.header, result.envmap, source.first_row, source.rows));
  }
  return written;
}

}  // namespace kiln
