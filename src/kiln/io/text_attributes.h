#pragma once
// kiln's attributes (kiln:recipe, kiln:recipeHash, ...) in the integer images it exports: PNG
// keeps them as text chunks; TIFF keeps only its own tags, so there they travel packed in
// ImageDescription. Read here without an image library, so that checking an export is up to
// date costs a few reads of its header, not OpenImageIO's start-up.
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace kiln::io {

using Attributes = std::vector<std::pair<std::string, std::string>>;

// ImageDescription's text: "kiln attributes\n", then per attribute "NAME LENGTH\nVALUE\n".
std::string packed_attributes(const Attributes& attributes);
Attributes unpacked_attributes(const std::string& text);  // empty if `text` is not kiln's

// The kiln:* attributes of a PNG (its tEXt chunks) or a TIFF (its packed ImageDescription); empty
// when it has none. nullopt when the file is neither (or not readable as one): ask an image library.
std::optional<Attributes> read_text_attributes(const std::filesystem::path& path);

}  // namespace kiln::io
