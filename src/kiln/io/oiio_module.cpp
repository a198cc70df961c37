// kiln's OpenImageIO module (see oiio_module.h): any format OpenImageIO reads, as float, and 8- or
// 16-bit integer exports. Loaded by io/images.cpp with dlopen; links no other part of kiln.
#include "kiln/io/oiio_module.h"

#include "kiln/core/text.h"

#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

namespace kiln::io {

namespace {

// libpng (and other readers under OpenImageIO) print their errors on stderr before OpenImageIO
// reports them itself: while a file is opened or read, stderr goes to /dev/null. kiln's own
// messages go to a duplicate of stderr (cli/options.cpp), which this leaves alone.
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(STDERR_FILENO);
    const int null = ::open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) ::dup2(null, STDERR_FILENO);
    if (null >= 0) ::close(null);
  }
  ~QuietStderr() {
    if (saved_ < 0) return;
    ::dup2(saved_, STDERR_FILENO);
    ::close(saved_);
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

// OpenImageIO's error text on one line ("first; second").
std::string one_line(std::string text) {
  while (!text.empty() && text.back() == '\n') text.pop_back();
  for (std::size_t at = text.find('\n'); at != std::string::npos; at = text.find('\n', at)) text.replace(at, 1, "; ");
  return text;
}

std::unique_ptr<OIIO::ImageInput> open_image(const char* path, std::string* error) {
  QuietStderr quiet;
  auto in = OIIO::ImageInput::open(path);
  if (!in) *error = std::string("cannot read ") + path + ": " + one_line(OIIO::geterror());
  return in;
}

bool keeps_free_text(const std::string& path) {
  const std::string ext = ascii_lower(path.substr(std::min(path.size(), path.find_last_of('.'))));
  return ext != ".tif" && ext != ".tiff";
}

bool image_info(const char* path, ImageInfo* info, std::string* error) {
  auto in = open_image(path, error);
  if (!in) return false;
  const OIIO::ImageSpec& spec = in->spec();
  *info = ImageInfo{};
  info->width = spec.width;
  info->height = spec.height;
  for (int c = 0; c < spec.nchannels; ++c) info->channels.push_back(spec.channel_name(c));
  info->stored_as = spec.format.c_str();
  info->format = in->format_name();
  info->compression = spec.get_string_attribute("compression");
  return true;
}

bool read_image(const char* path, const ImageInfo* expected, Image* image, std::string* error) {
  auto in = open_image(path, error);
  if (!in) return false;
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width != expected->width || spec.height != expected->height ||
      std::size_t(spec.nchannels) != expected->channels.size()) {
    *error = std::string("cannot read ") + path + ": it changed while it was read";
    return false;
  }
  image->width = spec.width;
  image->height = spec.height;
  image->channels.clear();
  for (int c = 0; c < spec.nchannels; ++c) image->channels.push_back(spec.channel_name(c));
  image->stored_as = spec.format.c_str();
  const std::size_t values = std::size_t(spec.width) * spec.height * spec.nchannels;
  image->pixels.resize(values);
  QuietStderr quiet;
  // 8- and 16-bit samples as they are stored, then unorm_value (image.h): what a Python array of
  // the same integers reads as, bit for bit.
  auto read_as = [&](OIIO::TypeDesc type, void* data) {
    if (in->read_image(0, 0, 0, spec.nchannels, type, data)) return true;
    *error = std::string("cannot read ") + path + ": " + one_line(in->geterror());
    return false;
  };
  auto read_integers = [&](auto zero, OIIO::TypeDesc type) {
    std::vector<decltype(zero)> stored(values);
    if (!read_as(type, stored.data())) return false;
    for (std::size_t k = 0; k < values; ++k) image->pixels[k] = unorm_value(stored[k]);
    return true;
  };
  bool ok = false;
  if (spec.format == OIIO::TypeDesc::UINT8)
    ok = read_integers(std::uint8_t{}, OIIO::TypeDesc::UINT8);
  else if (spec.format == OIIO::TypeDesc::UINT16)
    ok = read_integers(std::uint16_t{}, OIIO::TypeDesc::UINT16);
  else
    ok = read_as(OIIO::TypeDesc::FLOAT, image->pixels.data());
  if (!ok) return false;
  in->close();
  return true;
}

bool read_attributes(const char* path, Attributes* out, std::string* error) {
  auto in = open_image(path, error);
  if (!in) return false;
  out->clear();
  for (const auto& p : in->spec().extra_attribs)
    if (p.name().string().rfind("kiln:", 0) == 0 && p.type() == OIIO::TypeDesc::STRING)
      out->emplace_back(p.name().string(), p.get_string());
  if (out->empty()) *out = unpacked_attributes(in->spec().get_string_attribute("ImageDescription"));
  return true;
}

bool write_integer_image(const char* path, const char* format_from, const Image* image, int bits,
                         const Attributes* attributes, std::string* error) {
  const int nc = static_cast<int>(image->channel_count());
  const double top = bits == 16 ? 65535.0 : 255.0;
  OIIO::ImageSpec spec(image->width, image->height, nc, bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8);
  for (const auto& [k, v] : *attributes) spec.attribute(k, v);
  if (!keeps_free_text(format_from) && !attributes->empty())
    spec.attribute("ImageDescription", packed_attributes(*attributes));
  // OpenImageIO stamps files with the time of writing unless told a DateTime: a fixed one keeps
  // the same bake byte-identical (the recipe, not the clock, says what a file is).
  spec.attribute("DateTime", "1970:01:01 00:00:00");
  std::vector<std::uint16_t> wide;
  std::vector<std::uint8_t> narrow;
  auto quantise = [&](float v) { return std::floor(std::clamp(double(v), 0.0, 1.0) * top + 0.5); };
  if (bits == 16) {
    wide.resize(image->pixels.size());
    for (std::size_t k = 0; k < wide.size(); ++k) wide[k] = static_cast<std::uint16_t>(quantise(image->pixels[k]));
  } else {
    narrow.resize(image->pixels.size());
    for (std::size_t k = 0; k < narrow.size(); ++k) narrow[k] = static_cast<std::uint8_t>(quantise(image->pixels[k]));
  }
  auto out = OIIO::ImageOutput::create(format_from);
  if (!out) {
    *error = std::string("cannot write ") + format_from + ": " + one_line(OIIO::geterror());
    return false;
  }
  const void* data = bits == 16 ? static_cast<const void*>(wide.data()) : static_cast<const void*>(narrow.data());
  if (!out->open(path, spec) || !out->write_image(spec.format, data) || !out->close()) {
    *error = std::string("cannot write ") + format_from + ": " + one_line(out->geterror());
    return false;
  }
  return true;
}

}  // namespace

}  // namespace kiln::io

extern "C" const kiln::io::OiioModule* kiln_oiio_module() {
  static const kiln::io::OiioModule module{kiln::io::oiio_module_stamp(), kiln::io::image_info, kiln::io::read_image,
                                           kiln::io::read_attributes, kiln::io::write_integer_image};
  return &module;
}
