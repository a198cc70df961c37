#pragma once
// Images through OpenImageIO: any input format it reads (EXR, PNG, TIFF, HDR, JPEG, ...) as float,
// and 8- or 16-bit integer exports (PNG, TIFF).
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "kiln/io/image.h"

namespace kiln::io {

Image read_image(const std::filesystem::path& path);

// An 8- or 16-bit integer copy (PNG, TIFF, ... by the path's extension) of an image whose values lie
// in [0, 1]: each value v is clamped and stored as round(v * (2^bits - 1)), never truncated.
// Written to a temporary name and renamed, like EXR outputs. Returns the bytes written.
// `attributes` are stored as text: PNG text chunks, TIFF's ImageDescription (read_kiln_attributes
// reads both back), so that every file kiln writes carries its recipe.
std::uint64_t write_integer_image(const std::filesystem::path& path, const Image& image, int bits,
                                  const std::vector<std::pair<std::string, std::string>>& attributes = {});

// The string attributes named kiln:... in any image's header (EXR, PNG, ...); empty if none.
std::vector<std::pair<std::string, std::string>> read_kiln_attributes(const std::filesystem::path& path);

// Size and channel names from the file's header alone (for planning a bake before reading it).
struct ImageInfo {
  int width = 0, height = 0;
  std::vector<std::string> channels;
};
ImageInfo image_info(const std::filesystem::path& path);

}  // namespace kiln::io
