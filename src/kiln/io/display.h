#pragma once
// Images for people to look at: tonemapped, sRGB-encoded exports of HDR renders, thumbnails that
// show signed data (derivatives, normals, noise) in false colour, and a job's contact sheet.
#include <string>
#include <utility>
#include <vector>

#include "kiln/core/enum_table.h"
#include "kiln/io/image.h"

namespace kiln::io {

enum class Tonemap {
  Clamp,     // min(v, 1): exact below 1
  Reinhard,  // v / (1 + v)
  Aces,      // Narkowicz's fit of the ACES filmic curve: keeps contrast, rolls highlights off
};

// Key `tonemap`: "aces", "reinhard", "clamp".
const EnumTable<Tonemap>& tonemaps();

struct DisplayOptions {
  double exposure = 0;  // stops: values are scaled by 2^exposure first
  Tonemap tonemap = Tonemap::Clamp;
};

// The linear image mapped to [0, 1] and sRGB-encoded, channel by channel; alpha (a channel named A,
// or the fourth) stays linear and is only clamped.
Image display_image(const Image& linear, const DisplayOptions& options);

// A copy at most `max_side` texels wide and tall (area averages), ready to store as 8 bits: data
// with negative values in false colour (one channel: blue below 0, white at 0, red above, scaled
// by the largest magnitude; more: 0.5 + 0.5 v / max|v| per channel), HDR (values above 1)
// tonemapped, the rest sRGB-encoded. Always RGB. `how` says which, for the log.
Image thumbnail(const Image& image, int max_side, std::string* how = nullptr);

// Thumbnails side by side in a grid, each captioned with its label below it (lower case).
Image contact_sheet(const std::vector<std::pair<std::string, Image>>& thumbnails, int cell);

}  // namespace kiln::io
