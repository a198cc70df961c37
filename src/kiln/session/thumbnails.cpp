#include "kiln/session/thumbnails.h"

#include <chrono>
#include <filesystem>

#include "kiln/bakers/baker.h"
#include "kiln/core/hash.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"
#include "kiln/io/display.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"

namespace kiln {

namespace fs = std::filesystem;

namespace {

std::string attribute(const std::vector<std::pair<std::string, std::string>>& attributes, const std::string& key) {
  for (const auto& [k, v] : attributes)
    if (k == key) return v;
  return "";
}

OutputReport write_png(const fs::path& path, const io::Image& image,
                       const std::vector<std::pair<std::string, std::string>>& attributes) {
  const auto start = std::chrono::steady_clock::now();
  const std::uint64_t bytes = io::write_integer_image(path, image, 8, attributes);
  return {path.string(), bytes,
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()};
}

}  // namespace

std::vector<OutputReport> write_thumbnails(const job::Job& job, const std::vector<PlannedTask>& tasks, int max_side,
                                           bool sheet, const Log& log) {
  std::vector<OutputReport> written;
  std::vector<std::pair<std::string, io::Image>> shown;
  std::string sheet_recipe = concat("kiln contact sheet, thumbnails of at most ", max_side, "\n");
  for (const auto& t : tasks) {
    if (t.for_others || (t.action != plan::Action::Bake && t.action != plan::Action::UpToDate)) continue;
    for (const auto& output : t.outputs) {
      const fs::path exr = output;
      if (!io::exr_extension(exr)) continue;
      const std::string hash = attribute(io::read_exr_string_attributes(exr), "kiln:recipeHash");
      const fs::path thumb = job::thumbnail_path(exr);
      const std::string recipe =
          concat("thumbnail of ", exr.filename().string(), " (", hash, "), at most ", max_side, ", kiln ", kVersion);
      io::Image image;
      std::error_code ec;
      if (fs::is_regular_file(thumb, ec) &&
          attribute(io::read_kiln_attributes(thumb), "kiln:recipeHash") == hash_hex(recipe)) {
        if (sheet) image = io::read_image(thumb);
      } else {
        std::string how;
        const bakers::Baker* baker = bakers::find_baker(t.kind);
        const bool signed_data = baker->signed_data && baker->signed_data(*job.find(t.name));
        io::Image pixels = io::read_image(exr);
        if (baker->thumbnail_view) pixels = baker->thumbnail_view(*job.find(t.name), pixels);
        image = io::thumbnail(pixels, max_side, signed_data, &how);
        written.push_back(write_png(thumb, image, {{"kiln:recipe", recipe}, {"kiln:recipeHash", hash_hex(recipe)}}));
        log.verbose(concat(thumb.string(), ": ", how));
      }
      const fs::path label = exr.lexically_relative(job.output_dir).replace_extension();
      sheet_recipe += concat(label.generic_string(), " ", hash, "\n");
      if (sheet) shown.emplace_back(label.generic_string(), std::move(image));
    }
  }
  if (!sheet || shown.empty() || job.file.empty()) return written;
  const fs::path path = job.output_dir / (job.file.stem().string() + ".contact.png");
  std::error_code ec;
  if (fs::is_regular_file(path, ec) &&
      attribute(io::read_kiln_attributes(path), "kiln:recipeHash") == hash_hex(sheet_recipe))
    return written;
  written.push_back(write_png(path, io::contact_sheet(shown, max_side),
                              {{"kiln:recipe", sheet_recipe}, {"kiln:recipeHash", hash_hex(sheet_recipe)}}));
  return written;
}

}  // namespace kiln
