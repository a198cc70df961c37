#pragma once
// Input images through OpenImageIO (EXR, PNG, TIFF, HDR, JPEG, ...), converted to float.
#include <filesystem>
#include <utility>

#include "kiln/io/image.h"

namespace kiln::io {

Image read_image(const std::filesystem::path& path);

// Width and height from the file's header alone (for sizing a bake before reading it).
std::pair<int, int> image_size(const std::filesystem::path& path);

}  // namespace kiln::io
