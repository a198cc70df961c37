#include "kiln/io/display.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "kiln/core/parallel.h"

namespace kiln::io {

const EnumTable<Tonemap>& tonemaps() {
  static const EnumTable<Tonemap> table = {
      {"aces", Tonemap::Aces}, {"reinhard", Tonemap::Reinhard}, {"clamp", Tonemap::Clamp}};
  return table;
}

namespace {

float srgb_encode(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

float tonemapped(float v, Tonemap op) {
  v = std::max(v, 0.0f);
  switch (op) {
    case Tonemap::Reinhard: return v / (1.0f + v);
    case Tonemap::Aces: return std::min(1.0f, v * (2.51f * v + 0.03f) / (v * (2.43f * v + 0.59f) + 0.14f));
    default: return std::min(v, 1.0f);
  }
}

bool is_alpha(const Image& image, std::size_t c) {
  return image.channels[c] == "A" || (image.channel_count() == 4 && c == 3);
}

// 3-column glyphs of 6 rows (the last for descenders), one octal digit per row (bit 2 = the left
// column): upper and lower case, digits and the punctuation of file names.
const char* glyph(char ch) {
  static const char* digits[10] = {"755570", "262270", "717470", "717170", "557110",
                                   "747170", "747570", "711110", "757570", "757170"};
  static const char* upper[26] = {"257550", "656560", "344430", "655560", "746470", "746440", "345530",
                                  "557550", "722270", "111520", "556550", "444470", "577550", "655550",
                                  "255520", "656440", "255630", "656550", "342160", "722220", "555570",
                                  "555520", "557750", "552550", "552220", "712470"};
  static const char* lower[26] = {"063570", "465560", "034430", "135530", "025630", "127220", "035712",
                                  "465550", "202220", "101152", "456650", "622270", "077750", "065550",
                                  "025520", "065564", "035531", "034440", "036360", "272230", "055530",
                                  "055720", "057770", "052250", "055312", "073670"};
  if (ch >= '0' && ch <= '9') return digits[ch - '0'];
  if (ch >= 'A' && ch <= 'Z') return upper[ch - 'A'];
  if (ch >= 'a' && ch <= 'z') return lower[ch - 'a'];
  switch (ch) {
    case '.': return "000020";
    case '_': return "000070";
    case '-': return "007000";
    case '/': return "112440";
    case '{': return "326230";
    case '}': return "623260";
    case ' ': return "000000";
    default: return "712020";  // ?
  }
}

}  // namespace

Image display_image(const Image& linear, const DisplayOptions& options) {
  Image out = linear;
  const std::size_t nc = linear.channel_count();
  const float scale = static_cast<float>(std::exp2(options.exposure));
  parallel_for(std::size_t(linear.width) * linear.height, [&](std::size_t b, std::size_t e) {
    for (std::size_t k = b; k < e; ++k)
      for (std::size_t c = 0; c < nc; ++c) {
        float& v = out.pixels[k * nc + c];
        v = is_alpha(linear, c) ? std::clamp(v, 0.0f, 1.0f) : srgb_encode(tonemapped(v * scale, options.tonemap));
      }
  });
  return out;
}

Image thumbnail(const Image& image, int max_side, bool signed_data, std::string* how) {
  const int w = image.width, h = image.height, nc = static_cast<int>(image.channel_count());
  const double step = std::max({1.0, double(w) / max_side, double(h) / max_side});
  Image small;
  small.width = std::max(1, static_cast<int>(std::lround(w / step)));
  small.height = std::max(1, static_cast<int>(std::lround(h / step)));
  small.channels = {"R", "G", "B"};
  small.pixels.resize(std::size_t(small.width) * small.height * 3);
  const int shown = std::min(nc, 3);
  std::vector<double> mean(std::size_t(small.width) * small.height * 3, 0.0);
  double most = 0, least = 0;
  for (int y = 0; y < small.height; ++y) {
    const int y0 = int(y * step), y1 = std::max(y0 + 1, std::min(h, int((y + 1) * step)));
    for (int x = 0; x < small.width; ++x) {
      const int x0 = int(x * step), x1 = std::max(x0 + 1, std::min(w, int((x + 1) * step)));
      double sum[3] = {0, 0, 0};
      for (int yy = y0; yy < y1; ++yy)
        for (int xx = x0; xx < x1; ++xx)
          for (int c = 0; c < shown; ++c) {
            const float v = image.at(xx, yy, c);
            if (std::isfinite(v)) sum[c] += v;
          }
      for (int c = 0; c < shown; ++c) {
        const double v = sum[c] / (double(x1 - x0) * (y1 - y0));
        mean[(std::size_t(y) * small.width + x) * 3 + c] = v;
        most = std::max(most, v);
        least = std::min(least, v);
      }
    }
  }
  const double magnitude = std::max(most, -least);
  const bool is_signed = signed_data && least<0, hdr = most> 1;
  if (how) *how = is_signed ? "false colour (signed)" : hdr ? "tonemapped (HDR)" : "sRGB";
  for (std::size_t k = 0; k < std::size_t(small.width) * small.height; ++k) {
    const double* m = &mean[k * 3];
    float* out = &small.pixels[k * 3];
    if (is_signed && shown == 1) {  // blue - white - red
      const double s = magnitude > 0 ? m[0] / magnitude : 0;
      out[0] = srgb_encode(float(s < 0 ? 1 + s : 1));
      out[1] = srgb_encode(float(1 - std::abs(s)));
      out[2] = srgb_encode(float(s > 0 ? 1 - s : 1));
    } else if (is_signed) {
      for (int c = 0; c < 3; ++c) out[c] = c < shown && magnitude > 0 ? float(0.5 + 0.5 * m[c] / magnitude) : 0.5f;
    } else {
      for (int c = 0; c < 3; ++c) {
        const float v = float(m[shown == 1 ? 0 : std::min(c, shown - 1)]);
        out[c] = c < shown || shown == 1 ? srgb_encode(tonemapped(v, hdr ? Tonemap::Aces : Tonemap::Clamp)) : 0.0f;
      }
    }
  }
  return small;
}

Image contact_sheet(const std::vector<std::pair<std::string, Image>>& thumbnails, int cell) {
  constexpr int kScale = 2, kGlyphW = 4 * kScale, kGlyphRows = 6, kCaption = (kGlyphRows + 2) * kScale, kGap = 4;
  const int n = static_cast<int>(thumbnails.size());
  const int columns = std::max(1, std::min(n, static_cast<int>(std::ceil(std::sqrt(double(n))))));
  const int rows = std::max(1, (n + columns - 1) / columns);
  const int cw = cell + kGap, ch = cell + kCaption + kGap;
  Image sheet;
  sheet.width = columns * cw + kGap;
  sheet.height = rows * ch + kGap;
  sheet.channels = {"R", "G", "B"};
  sheet.pixels.assign(std::size_t(sheet.width) * sheet.height * 3, 0.18f);
  for (int i = 0; i < n; ++i) {
    const auto& [label, thumb] = thumbnails[i];
    const int ox = kGap + (i % columns) * cw, oy = kGap + (i / columns) * ch;
    const int dx = ox + (cell - std::min(cell, thumb.width)) / 2, dy = oy + (cell - std::min(cell, thumb.height)) / 2;
    for (int y = 0; y < std::min(cell, thumb.height); ++y)
      for (int x = 0; x < std::min(cell, thumb.width); ++x)
        for (int c = 0; c < 3; ++c) sheet.at(dx + x, dy + y, c) = thumb.at(x, y, c);
    // The caption: as much of the label as fits, its end kept (file names differ at their ends).
    const int fits = std::max(1, cell / kGlyphW);
    const std::string shown = int(label.size()) <= fits ? label : label.substr(label.size() - fits);
    for (std::size_t g = 0; g < shown.size(); ++g) {
      const char* rows_bits = glyph(shown[g]);
      for (int r = 0; r < kGlyphRows; ++r)
        for (int col = 0; col < 3; ++col) {
          if (!(((rows_bits[r] - '0') >> (2 - col)) & 1)) continue;
          for (int sy = 0; sy < kScale; ++sy)
            for (int sx = 0; sx < kScale; ++sx) {
              const int x = ox + int(g) * kGlyphW + col * kScale + sx, y = oy + cell + kScale + r * kScale + sy;
              if (x < sheet.width && y < sheet.height)
                for (int c = 0; c < 3; ++c) sheet.at(x, y, c) = 0.9f;
            }
        }
    }
  }
  return sheet;
}

}  // namespace kiln::io
