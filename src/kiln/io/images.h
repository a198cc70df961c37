#pragma once
// Images of any format: EXR through OpenEXR (io/exr.h), the rest through OpenImageIO, which is
// loaded (as kiln's module kiln-oiio.so, io/oiio_module.h) only when such a file is read or
// written. Inputs are read as float; exports are 8- or 16-bit integers (PNG, TIFF).
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "kiln/io/image.h"
#include "kiln/io/selection.h"
#include "kiln/io/text_attributes.h"

namespace kiln::io {

// The image `selection` chooses of a file (io/selection.h; by default every channel of its first
// part, as kiln's own outputs are read back). Its header's sizes are checked against the file's
// size first (exit 2), the image against kiln's limits and the memory budget (bytes; 0: none;
// exit 5), before anything is allocated for it; a selection the file cannot meet is exit 3.
Image read_image(const std::filesystem::path& path, const ImageSelection& selection = ImageSelection::every_channel(),
                 std::uint64_t memory_budget = 0);

// Whether the path ends in .exr, in any case (.EXR): kiln writes such outputs with OpenEXR.
bool exr_extension(const std::filesystem::path& path);

// An 8- or 16-bit integer copy (PNG, TIFF, ... by the path's extension) of an image whose values lie
// in [0, 1]: each value v is clamped and stored as round(v * (2^bits - 1)), never truncated.
// Written to a temporary name and renamed, like EXR outputs. Returns the bytes written.
// `attributes` are stored as text: PNG text chunks, TIFF's ImageDescription (read_kiln_attributes
// reads both back), so that every file kiln writes carries its recipe.
std::uint64_t write_integer_image(const std::filesystem::path& path, const Image& image, int bits,
                                  const Attributes& attributes = {});

// The string attributes named kiln:... in any image's header (EXR, PNG, TIFF, ...); empty if none.
Attributes read_kiln_attributes(const std::filesystem::path& path);

// Size and channel names from the file's header alone (for planning a bake before reading it),
// checked as read_image checks them.
ImageInfo image_info(const std::filesystem::path& path,
                     const ImageSelection& selection = ImageSelection::every_channel(),
                     std::uint64_t memory_budget = 0);

// The longest side of an image kiln reads, in texels.
inline constexpr std::uint64_t kMaxImageSide = std::uint64_t(1) << 20;
// Refuses (exit 5) an image `what` of width x height x channels past kMaxImageSide or, as float,
// over `memory_budget` bytes (0: none), saying how to raise the budget.
void require_image_limits(const std::string& what, std::uint64_t width, std::uint64_t height, std::size_t channels,
                          std::uint64_t memory_budget);

// Refuses (exit 2), before anything is baked, a path whose format needs the OpenImageIO module
// when the module is not installed. Looks for its file only: loading it costs 0.2 s.
void require_writer_for(const std::filesystem::path& path);

// Whether this process has loaded OpenImageIO (for tests and `kiln bench`: EXR-only work must not).
bool oiio_loaded();

}  // namespace kiln::io
