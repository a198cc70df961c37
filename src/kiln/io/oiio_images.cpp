#include "kiln/io/oiio_images.h"

#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <memory>
#include <system_error>

#include "kiln/core/error.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::io {

namespace {

// libpng (and other readers under OpenImageIO) print their errors on stderr before OpenImageIO
// reports them itself: while a file is opened or read, stderr goes to /dev/null. kiln's own
// messages come from the thread that reads, which is not printing then.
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

std::unique_ptr<OIIO::ImageInput> open_image(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": no such file"));
  if (!std::filesystem::is_regular_file(path, ec))
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": it is a folder, not an image file"));
  QuietStderr quiet;
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", one_line(OIIO::geterror())));
  return in;
}

// Formats that keep free-text attributes (PNG's text chunks) carry kiln's as they are; TIFF keeps
// only its own tags, so there they travel in ImageDescription, each as "NAME LENGTH\nVALUE\n"
// after a first line "kiln attributes".
constexpr const char* kPackedHeader = "kiln attributes\n";

bool keeps_free_text(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  return ext != ".tif" && ext != ".tiff" && ext != ".TIF" && ext != ".TIFF";
}

std::string packed(const std::vector<std::pair<std::string, std::string>>& attributes) {
  std::string s = kPackedHeader;
  for (const auto& [k, v] : attributes) s += concat(k, " ", v.size(), "\n", v, "\n");
  return s;
}

std::vector<std::pair<std::string, std::string>> unpacked(const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  if (text.rfind(kPackedHeader, 0) != 0) return out;
  std::size_t at = std::string(kPackedHeader).size();
  while (at < text.size()) {
    const std::size_t space = text.find(' ', at), newline = text.find('\n', at);
    if (space == std::string::npos || newline == std::string::npos || space > newline) break;
    const std::string key = text.substr(at, space - at);
    const std::size_t length = std::strtoull(text.c_str() + space + 1, nullptr, 10);
    if (newline + 1 + length > text.size()) break;
    out.emplace_back(key, text.substr(newline + 1, length));
    at = newline + 1 + length + 1;
  }
  return out;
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
  QuietStderr quiet;
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, image.pixels.data()))
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", one_line(in->geterror())));
  in->close();
  return image;
}

std::vector<std::pair<std::string, std::string>> read_kiln_attributes(const std::filesystem::path& path) {
  auto in = open_image(path);
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& p : in->spec().extra_attribs)
    if (p.name().string().rfind("kiln:", 0) == 0 && p.type() == OIIO::TypeDesc::STRING)
      out.emplace_back(p.name().string(), p.get_string());
  if (out.empty()) out = unpacked(in->spec().get_string_attribute("ImageDescription"));
  return out;
}

std::uint64_t write_integer_image(const std::filesystem::path& path, const Image& image, int bits,
                                  const std::vector<std::pair<std::string, std::string>>& attributes) {
  namespace fs = std::filesystem;
  const int nc = static_cast<int>(image.channel_count());
  const double top = bits == 16 ? 65535.0 : 255.0;
  OIIO::ImageSpec spec(image.width, image.height, nc, bits == 16 ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8);
  for (const auto& [k, v] : attributes) spec.attribute(k, v);
  if (!keeps_free_text(path) && !attributes.empty()) spec.attribute("ImageDescription", packed(attributes));
  // OpenImageIO stamps TIFFs with the time of writing unless told a DateTime: a fixed one keeps
  // the same bake byte-identical (the recipe, not the clock, says what a file is).
  spec.attribute("DateTime", "1970:01:01 00:00:00");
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
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  fs::create_directories(dir, ec);
  sweep_temporaries(dir);
  TemporaryFile tmp(path);
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", OIIO::geterror()));
  const void* data = bits == 16 ? static_cast<const void*>(wide.data()) : static_cast<const void*>(narrow.data());
  if (!out->open(tmp.path().string(), spec) || !out->write_image(spec.format, data) || !out->close())
    throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", out->geterror()));
  tmp.commit();
  return fs::file_size(path);
}

}  // namespace kiln::io
