#pragma once
// EXR files through OpenEXR, on its thread pool: kiln's outputs, and the EXR inputs it reads (the
// common case, without OpenImageIO). Files are written to a temporary name in the destination
// folder and renamed into place, so a reader never sees a partial file.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "kiln/core/formats.h"
#include "kiln/io/image.h"
#include "kiln/io/selection.h"

namespace kiln::io {

using kiln::Compression;
using kiln::PixelType;

struct ExrOptions {
  PixelType pixel_type = PixelType::Float;
  Compression compression = Compression::None;                  // Auto is resolved by the caller (kiln::resolved)
  std::vector<std::pair<std::string, std::string>> attributes;  // string attributes for the header
  std::string envmap;            // "latlong" or "cube": OpenEXR's envmap attribute (its own conventions); "" = none
  int first_row = 0, rows = -1;  // write only these rows of the image (-1: all from first_row)
};

struct ExrWriteReport {
  std::uint64_t bytes = 0;
  double seconds = 0;
  std::uint64_t half_overflows = 0;  // values whose magnitude exceeds 65504 (they become inf in half)
};

ExrWriteReport write_exr(const std::filesystem::path& path, const Image& image, const ExrOptions& options);

// A tiled, mip-mapped EXR (OpenEXR's MIPMAP_LEVELS, ROUND_DOWN; tiles of 64^2 or the image's
// width): levels[k] is level k, max(1, W >> k) x max(1, H >> k) of levels[0]'s W x H, down to 1x1,
// the same channels in each. What renderers and OpenImageIO's texture system read directly.
// options.first_row and rows are unused.
ExrWriteReport write_exr_mip_levels(const std::filesystem::path& path, const std::vector<Image>& levels,
                                    const ExrOptions& options);

// Sizes OpenEXR's global thread pool (used for compression); 0 = all cores.
void set_exr_threads(int threads);

// Rounds every value as an output of `type` stores it (half: to the nearest half, as write_exr
// converts), so that an image returned in memory equals the file the CLI would write.
void round_as_stored(Image& image, PixelType type);

// Refuses (exit 2) what is not a readable file before an image library says it less clearly.
void require_image_file(const std::filesystem::path& path);

// An EXR input (exr_read.cpp), as float: the part, view and channels `selection` chooses
// (io/selection.h), in the order OpenImageIO presents them (per layer, the unlayered channels
// first: R G B A, or X Y Z A for vectors, then Z, then the rest by name; docs/CONVENTIONS.md);
// luminance-chroma images as R, G, B (and A). stored_as is "half", "float" or "uint".
// Every size the file's headers declare is checked against the file's size first, and the image
// against kiln's limits and `memory_budget` (bytes; 0: none), before anything is allocated for
// it: a damaged file is refused (exit 2) saying what is wrong with it, a deep image or one too
// large exit 5, a selection the file cannot meet exit 3 (SelectionError).
Image read_exr(const std::filesystem::path& path, const ImageSelection& selection = ImageSelection::every_channel(),
               std::uint64_t memory_budget = 0);
// The same from the headers alone.
ImageInfo exr_info(const std::filesystem::path& path, const ImageSelection& selection = ImageSelection::every_channel(),
                   std::uint64_t memory_budget = 0);
bool is_exr(const std::filesystem::path& path);  // by its first four bytes

// String attributes of an EXR's first header, for tests and for up-to-date checks (checked as
// read_exr checks it).
std::vector<std::pair<std::string, std::string>> read_exr_string_attributes(const std::filesystem::path& path);

}  // namespace kiln::io
