#include "kiln/io/exr.h"

#include <ImfChannelList.h>
#include <ImfEnvmapAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>
#include <ImfTiledOutputFile.h>
#include <half.h>

#include <algorithm>
#include <chrono>
#include <cmath>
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

}  // namespace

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

void round_as_stored(Image& image, PixelType type) {
  if (type != PixelType::Half) return;
  for (float& v : image.pixels) v = float(Imath::half(v));  // halves.assign's conversion, as written
}

}  // namespace kiln::io
