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

// A copy at most `max_side` texels wide and tall (area averages), ready to store as 8 bits. Data
// that is signed by nature (`signed_data`: derivatives, signed normals, raw noise) in false colour
// (one channel: blue below 0, white at 0, red above, scaled by the largest magnitude; more:
// 0.5 + 0.5 v / max|v| per channel); other data (radiance, concentrations) tonemapped where it
// exceeds 1, else sRGB-encoded, negative values shown as 0. Always RGB. `how` says which, for the log.
Image thumbnail(const Image& image, int max_side, bool signed_data, std::string* how = nullptr);

// Thumbnails side by side in a grid, each captioned with its label below it, as it is written.
Image contact_sheet(const std::vector<std::pair<std::string, Image>>& thumbnails, int cell);

}  // namespace kiln::io
