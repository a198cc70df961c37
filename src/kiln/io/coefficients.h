#pragma once
// Spherical-harmonic coefficients as JSON: {"order": 2, "coefficients": [[r, g, b], ...], ...},
// with kiln's attributes (the recipe, its hash, ...) as top-level string fields named "kiln:...",
// so that a JSON output is up to date by the same rule as an image.
#include <cstdint>
#include <filesystem>

#include "kiln/io/image.h"
#include "kiln/io/text_attributes.h"

namespace kiln::io {

bool json_path(const std::filesystem::path& path);  // ends in .json (any case)

// `coefficients` holds one texel per coefficient (W x 1, three channels). Written to a temporary
// name and renamed. Returns the bytes written.
std::uint64_t write_coefficients_json(const std::filesystem::path& path, const Image& coefficients,
                                      const Attributes& attributes);

// The top-level "kiln:..." string fields of a JSON file; empty where it has none.
Attributes read_json_attributes(const std::filesystem::path& path);

}  // namespace kiln::io
