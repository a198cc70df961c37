#include "kiln/io/exr.h"

#include <ImfChannelList.h>
#include <ImfEnvmapAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfRgbaFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <ImfTestFile.h>
#include <ImfThreading.h>
#include <ImfTiledOutputFile.h>
#include <half.h>
#include <signal.h>
#include <unistd.h>

#include <strings.h>

#include <cerrno>
#include <cstdlib>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <thread>

#include "kiln/core/error.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::io {

namespace fs = std::filesystem;

namespace {

Imf::Compression to_imf(Compression c) {
  switch (c) {
    case Compression::Rle: return Imf::RLE_COMPRESSION;
    case Compression::Zips: return Imf::ZIPS_COMPRESSION;
    case Compression::Zip: return Imf::ZIP_COMPRESSION;
    case Compression::Piz: return Imf::PIZ_COMPRESSION;
    case Compression::Pxr24: return Imf::PXR24_COMPRESSION;
    case Compression::B44: return Imf::B44_COMPRESSION;
    case Compression::B44a: return Imf::B44A_COMPRESSION;
    case Compression::Dwaa: return Imf::DWAA_COMPRESSION;
    case Compression::Dwab: return Imf::DWAB_COMPRESSION;
    default: return Imf::NO_COMPRESSION;
  }
}

// OpenImageIO 2.4's order of a file's channels, which kiln keeps (a `channel = 0` means what it
// meant): layer by layer (the unlayered channels first); in a layer, R G B, then Y, A, depth Z;
// where the layer holds X with Y or Z, R G B, then X Y Z, then A and depth; the rest by name.
// (tests/unit/test_exr_channels.cpp holds it to what oiiotool 2.4.7 printed.)
std::vector<std::string> presented(std::vector<std::string> names) {
  auto layer_of = [](const std::string& n) { return n.substr(0, n.find_last_of('.') + 1); };
  auto suffix_of = [](const std::string& n) { return n.substr(n.find_last_of('.') + 1); };
  auto same = [](const std::string& a, const char* b) { return strcasecmp(a.c_str(), b) == 0; };
  std::map<std::string, bool> vector_layer;  // holds X and (Y or Z)
  for (const auto& n : names) {
    bool x = false, yz = false;
    for (const auto& m : names)
      if (layer_of(m) == layer_of(n)) {
        x = x || same(suffix_of(m), "X");
        yz = yz || same(suffix_of(m), "Y") || same(suffix_of(m), "Z");
      }
    vector_layer[layer_of(n)] = x && yz;
  }
  // OpenImageIO 2.4's ranks; a layer that holds X and Y or Z is a vector, whose X, Y, Z come
  // after the colours and before alpha (its Z no depth, its Y no luminance).
  auto rank = [&](const std::string& n) {
    static const char* const colour[] = {"R",     "Red", "G",  "Green", "B",  "Blue", "Y",  "real", "imag",  "A",
                                         "Alpha", "AR",  "RA", "AG",    "GA", "AB",   "BA", "Z",    "Depth", "Zback"};
    static const char* const vector[] = {"R", "Red",   "G",  "Green", "B",  "Blue", "X",  "Y",  "Z",     "real", "imag",
                                         "A", "Alpha", "AR", "RA",    "AG", "GA",   "AB", "BA", "Depth", "Zback"};
    const std::string suffix = suffix_of(n);
    const bool is_vector = vector_layer.at(layer_of(n));
    const auto& list = is_vector ? vector : colour;
    const int count = is_vector ? 21 : 20;
    for (int i = 0; i < count; ++i)
      if (same(suffix, list[i])) return i;
    return 10000;
  };
  std::stable_sort(names.begin(), names.end(), [&](const std::string& a, const std::string& b) {
    if (layer_of(a) != layer_of(b)) return layer_of(a) < layer_of(b);
    if (rank(a) != rank(b)) return rank(a) < rank(b);
    return suffix_of(a) < suffix_of(b);
  });
  return names;
}

// A luminance-chroma file (Y, RY, BY, usually with subsampled chroma), which OpenEXR's RGBA
// interface converts to R, G, B, as OpenImageIO presents it.
bool luminance_chroma(const Imf::Header& header) {
  return header.channels().findChannel("RY") && header.channels().findChannel("BY") &&
         header.channels().findChannel("Y");
}

std::vector<std::string> rgb_channels(const Imf::Header& header) {
  std::vector<std::string> names = {"R", "G", "B"};
  if (header.channels().findChannel("A")) names.emplace_back("A");
  return names;
}

Image read_luminance_chroma(const fs::path& path) {
  Imf::RgbaInputFile file(path.c_str(), Imf::globalThreadCount());
  const Imath::Box2i window = file.dataWindow();
  Image image;
  image.width = window.max.x - window.min.x + 1;
  image.height = window.max.y - window.min.y + 1;
  image.channels = rgb_channels(file.header());
  image.stored_as = "half";
  std::vector<Imf::Rgba> rgba(std::size_t(image.width) * image.height);
  file.setFrameBuffer(rgba.data() - window.min.x - std::ptrdiff_t(window.min.y) * image.width, 1, image.width);
  file.readPixels(window.min.y, window.max.y);
  const std::size_t nc = image.channels.size();
  image.pixels.resize(rgba.size() * nc);
  for (std::size_t k = 0; k < rgba.size(); ++k) {
    image.pixels[k * nc] = rgba[k].r;
    image.pixels[k * nc + 1] = rgba[k].g;
    image.pixels[k * nc + 2] = rgba[k].b;
    if (nc == 4) image.pixels[k * nc + 3] = rgba[k].a;
  }
  return image;
}

}  // namespace

void require_image_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": no such file"));
  if (!fs::is_regular_file(path, ec))
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": it is a folder, not an image file"));
}

bool is_exr(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  return in && magic[0] == 0x76 && magic[1] == 0x2f && magic[2] == 0x31 && magic[3] == 0x01;
}

ImageInfo exr_info(const fs::path& path) {
  require_image_file(path);
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i window = file.header().dataWindow();
    ImageInfo info{window.max.x - window.min.x + 1, window.max.y - window.min.y + 1, {}};
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it)
      info.channels.push_back(it.name());
    info.channels = luminance_chroma(file.header()) ? rgb_channels(file.header()) : presented(info.channels);
    return info;
  } catch (const std::exception& e) {
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", e.what()));
  }
}

Image read_exr(const fs::path& path) {
  require_image_file(path);
  try {
    Imf::InputFile file(path.c_str(), Imf::globalThreadCount());
    const Imf::Header& header = file.header();
    if (luminance_chroma(header)) return read_luminance_chroma(path);
    const Imath::Box2i window = header.dataWindow();
    Image image;
    image.width = window.max.x - window.min.x + 1;
    image.height = window.max.y - window.min.y + 1;
    std::vector<std::string> names;
    bool all_half = true, any_uint = false;
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1)
        throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": channel ", it.name(),
                                              " is subsampled, which kiln does not read"));
      names.push_back(it.name());
      all_half = all_half && it.channel().type == Imf::HALF;
      any_uint = any_uint || it.channel().type == Imf::UINT;
    }
    image.channels = presented(names);
    image.stored_as = any_uint ? "uint" : all_half ? "half" : "float";
    const std::size_t nc = image.channels.size(), xstride = nc * sizeof(float), ystride = xstride * image.width;
    image.pixels.resize(std::size_t(image.width) * image.height * nc);
    // OpenEXR addresses the frame buffer by absolute pixel coordinates: the data window's corner
    // lands on the first texel.
    char* origin = reinterpret_cast<char*>(image.pixels.data()) - std::ptrdiff_t(window.min.x) * xstride -
                   std::ptrdiff_t(window.min.y) * ystride;
    Imf::FrameBuffer fb;
    for (std::size_t c = 0; c < nc; ++c)
      fb.insert(image.channels[c], Imf::Slice(Imf::FLOAT, origin + c * sizeof(float), xstride, ystride));
    file.setFrameBuffer(fb);
    file.readPixels(window.min.y, window.max.y);
    return image;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", e.what()));
  }
}

void set_exr_threads(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  Imf::setGlobalThreadCount(threads);
}

namespace {

Imf::Header exr_header(int width, int height, const std::vector<std::string>& channels, const ExrOptions& options) {
  Imf::Header header(width, height);
  header.compression() = to_imf(options.compression);
  const Imf::PixelType file_type = options.pixel_type == PixelType::Half ? Imf::HALF : Imf::FLOAT;
  for (const auto& name : channels) header.channels().insert(name, Imf::Channel(file_type));
  for (const auto& [key, value] : options.attributes) header.insert(key, Imf::StringAttribute(value));
  if (!options.envmap.empty())
    Imf::addEnvmap(header, options.envmap == "cube" ? Imf::ENVMAP_CUBE : Imf::ENVMAP_LATLONG);
  return header;
}

// The frame buffer OpenEXR writes from: `count` floats from `begin`, rows of `width` texels of the
// image's channels, in the file's own pixel type (half data converted into `halves`, which it uses).
Imf::FrameBuffer frame_buffer(const float* begin, std::size_t count, int width,
                              const std::vector<std::string>& channels, Imf::PixelType file_type,
                              std::vector<Imath::half>& halves) {
  if (file_type == Imf::HALF) halves.assign(begin, begin + count);
  const std::size_t nc = channels.size(), elem = file_type == Imf::HALF ? sizeof(Imath::half) : sizeof(float);
  const std::size_t xstride = nc * elem, ystride = xstride * std::size_t(width);
  char* data = file_type == Imf::HALF ? reinterpret_cast<char*>(halves.data())
                                      : reinterpret_cast<char*>(const_cast<float*>(begin));
  Imf::FrameBuffer fb;
  for (std::size_t c = 0; c < nc; ++c) fb.insert(channels[c], Imf::Slice(file_type, data + c * elem, xstride, ystride));
  return fb;
}

std::uint64_t half_overflows(const float* begin, const float* end) {
  std::uint64_t n = 0;
  for (const float* v = begin; v != end; ++v)
    if (std::isfinite(*v) && std::fabs(*v) > 65504.0f) ++n;
  return n;
}

}  // namespace

ExrWriteReport write_exr_mip_levels(const fs::path& path, const std::vector<Image>& levels, const ExrOptions& options) {
  auto start = std::chrono::steady_clock::now();
  ExrWriteReport report;
  if (levels.empty()) throw Error(ExitCode::IoError, concat("internal: no levels for ", path.string()));
  const Image& top = levels[0];
  int count = 1;
  while ((std::max(top.width, top.height) >> count) > 0) ++count;
  if (int(levels.size()) != count)
    throw Error(ExitCode::IoError,
                concat("internal: ", path.string(), " needs ", count, " levels, got ", levels.size()));
  for (int k = 0; k < count; ++k)
    if (levels[k].width != std::max(1, top.width >> k) || levels[k].height != std::max(1, top.height >> k) ||
        levels[k].channels != top.channels)
      throw Error(ExitCode::IoError, concat("internal: level ", k, " of ", path.string(), " has the wrong shape"));
  const Imf::PixelType file_type = options.pixel_type == PixelType::Half ? Imf::HALF : Imf::FLOAT;
  prepare_output_folder(path);
  TemporaryFile tmp(path);
  try {
    Imf::Header header = exr_header(top.width, top.height, top.channels, options);
    const int tile = std::min(64, top.width);  // no wider than the image
    header.setTileDescription(Imf::TileDescription(tile, tile, Imf::MIPMAP_LEVELS, Imf::ROUND_DOWN));
    {
      Imf::TiledOutputFile file(tmp.path().c_str(), header);
      for (int k = 0; k < count; ++k) {
        const Image& level = levels[k];
        if (options.pixel_type == PixelType::Half)
          report.half_overflows += half_overflows(level.pixels.data(), level.pixels.data() + level.pixels.size());
        std::vector<Imath::half> halves;
        const Imf::FrameBuffer fb =
            frame_buffer(level.pixels.data(), level.pixels.size(), level.width, top.channels, file_type, halves);
        file.setFrameBuffer(fb);
        file.writeTiles(0, file.numXTiles(k) - 1, 0, file.numYTiles(k) - 1, k);
      }
    }
    report.bytes = fs::file_size(tmp.path());
    tmp.commit();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", tmp.named_as_destination(e.what())));
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

ExrWriteReport write_exr(const fs::path& path, const Image& image, const ExrOptions& options) {
  auto start = std::chrono::steady_clock::now();
  ExrWriteReport report;
  const std::size_t nc = image.channel_count();
  const int first_row = std::clamp(options.first_row, 0, image.height);
  const int rows = options.rows < 0 ? image.height - first_row : std::min(options.rows, image.height - first_row);
  const float* begin = image.pixels.data() + std::size_t(first_row) * image.width * nc;
  const float* end = begin + std::size_t(rows) * image.width * nc;
  if (options.pixel_type == PixelType::Half) report.half_overflows = half_overflows(begin, end);

  prepare_output_folder(path);
  TemporaryFile tmp(path);
  try {
    Imf::Header header = exr_header(image.width, rows, image.channels, options);
    const Imf::PixelType file_type = options.pixel_type == PixelType::Half ? Imf::HALF : Imf::FLOAT;
    // OpenEXR writes a frame buffer of the file's own pixel type, so half data is converted here.
    std::vector<Imath::half> halves;
    const Imf::FrameBuffer fb =
        frame_buffer(begin, std::size_t(end - begin), image.width, image.channels, file_type, halves);
    {
      Imf::OutputFile file(tmp.path().c_str(), header);
      file.setFrameBuffer(fb);
      file.writePixels(rows);
    }
    report.bytes = fs::file_size(tmp.path());
    tmp.commit();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", tmp.named_as_destination(e.what())));
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::vector<std::pair<std::string, std::string>> read_exr_string_attributes(const fs::path& path) {
  std::vector<std::pair<std::string, std::string>> out;
  try {
    Imf::InputFile file(path.c_str());
    for (auto it = file.header().begin(); it != file.header().end(); ++it)
      if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
        out.emplace_back(it.name(), s->value());
  } catch (const std::exception& e) {
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", e.what()));
  }
  return out;
}

std::string read_exr_envmap(const fs::path& path) {
  try {
    if (!Imf::isOpenExrFile(path.c_str())) return "";
    Imf::InputFile file(path.c_str());
    if (!Imf::hasEnvmap(file.header())) return "";
    return Imf::envmap(file.header()) == Imf::ENVMAP_CUBE ? "cube" : "latlong";
  } catch (const std::exception& e) {
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", e.what()));
  }
}

void round_as_stored(Image& image, PixelType type) {
  if (type != PixelType::Half) return;
  for (float& v : image.pixels) v = float(Imath::half(v));  // halves.assign's conversion, as written
}

}  // namespace kiln::io
