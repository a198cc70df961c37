#pragma once
// Input images through OpenImageIO (EXR, PNG, TIFF, HDR, JPEG, ...), converted to float.
#include <filesystem>

#include "kiln/io/image.h"

namespace kiln::io {

Image read_image(const std::filesystem::path& path);

}  // namespace kiln::io
