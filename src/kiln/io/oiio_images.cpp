#include "kiln/io/oiio_images.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>

#include <memory>
#include <system_error>

#include "kiln/core/error.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::io {

namespace {

std::unique_ptr<OIIO::ImageInput> open_image(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": no such file"));
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", OIIO::geterror()));
  return in;
}

}  // namespace

ImageInfo image_info(const std::filesystem::path& path) {
  auto in = open_image(path);
  ImageInfo info{in->spec().width, in->spec().height, {}};
  for (int c = 0; c < in->spec().nchannels; ++c) info.channels.push_back(in->spec().channel_name(c));
  return info;
}

Image read_image(const std::filesystem::path& path) {
  auto in = open_image(path);
  const OIIO::ImageSpec& spec = in->spec();
  Image image;
  image.width = spec.width;
  image.height = spec.height;
  for (int c = 0; c < spec.nchannels; ++c) image.channels.push_back(spec.channel_name(c));
  image.stored_as = spec.format.c_str();
  image.pixels.resize(std::size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, image.pixels.data()))
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", in->geterror()));
  in->close();
  return image;
}

std::vector<std::pair<std::string, std::string>> read_kiln_attributes(const std::filesystem::path& path) {
  auto in = open_image(path);
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& p : in->spec().extra_attribs)
    if (p.name().string().rfind("kiln:", 0) == 0 && p.type() == OIIO::TypeDesc::STRING)
      out.emplace_back(p.name().string(), p.get_string());
  return out;
}

std::uint64_t write_integer_image(const std::filesystem::path& path, const Image& image, int bits,
                                  const std::vector<std::pair<std::string, std::string>>& attributes) {
  namespace fs = std::filesystem;
  const int nc = static_cast<int>(image.channel_count());
  const double top = bits == 16 ? 65535.0 : 255.0;
  OIIO::ImageSpec spec(image.width, image.height, nc, bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8);
  for (const auto& [k, v] : attributes) spec.attribute(k, v);
  std::vector<std::uint16_t> wide;
  std::vector<std::uint8_t> narrow;
  auto quantise = [&](float v) { return std::floor(std::clamp(double(v), 0.0, 1.0) * top + 0.5); };
  if (bits == 16) {
    wide.resize(image.pixels.size());
    for (std::size_t k = 0; k < wide.size(); ++k) wide[k] = static_cast<std::uint16_t>(quantise(image.pixels[k]));
  } else {
    narrow.resize(image.pixels.size());
    for (std::size_t k = 0; k < narrow.size(); ++k) narrow[k] = static_cast<std::uint8_t>(quantise(image.pixels[k]));
  }
  std::error_code ec;
  fs::create_directories(path.parent_path().empty() ? fs::path(".") : path.parent_path(), ec);
  const fs::path tmp = temporary_path(path);
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", OIIO::geterror()));
  const void* data = bits == 16 ? static_cast<const void*>(wide.data()) : static_cast<const void*>(narrow.data());
  if (!out->open(tmp.string(), spec) || !out->write_image(spec.format, data) || !out->close()) {
    std::string why = out->geterror();
    fs::remove(tmp, ec);
    throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", why));
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", ec.message()));
  }
  return fs::file_size(path);
}

}  // namespace kiln::io
