#include "kiln/io/image_reader.h"

#include <OpenImageIO/imageio.h>

#include <memory>
#include <system_error>

#include "kiln/core/error.h"
#include "kiln/core/text.h"

namespace kiln::io {

namespace {

std::unique_ptr<OIIO::ImageInput> open_image(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(ExitCode::IoError, cat("cannot read ", path.string(), ": no such file"));
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw Error(ExitCode::IoError, cat("cannot read ", path.string(), ": ", OIIO::geterror()));
  return in;
}

}  // namespace

std::pair<int, int> image_size(const std::filesystem::path& path) {
  auto in = open_image(path);
  return {in->spec().width, in->spec().height};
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
    throw Error(ExitCode::IoError, cat("cannot read ", path.string(), ": ", in->geterror()));
  in->close();
  return image;
}

}  // namespace kiln::io
