#include "kiln/io/exr_writer.h"

#include <ImfChannelList.h>
#include <ImfEnvmapAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <ImfTestFile.h>
#include <ImfThreading.h>
#include <half.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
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

ExrWriteReport write_exr(const fs::path& path, const Image& image, const ExrOptions& options) {
  auto start = std::chrono::steady_clock::now();
  ExrWriteReport report;
  const std::size_t nc = image.channel_count();
  const int first_row = std::clamp(options.first_row, 0, image.height);
  const int rows = options.rows < 0 ? image.height - first_row : std::min(options.rows, image.height - first_row);
  const float* begin = image.pixels.data() + std::size_t(first_row) * image.width * nc;
  const float* end = begin + std::size_t(rows) * image.width * nc;
  if (options.pixel_type == PixelType::Half)
    for (const float* v = begin; v != end; ++v)
      if (std::isfinite(*v) && std::fabs(*v) > 65504.0f) ++report.half_overflows;

  fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    fs::create_directories(dir, ec);
    if (ec) throw Error(ExitCode::IoError, concat("cannot create folder ", dir.string(), ": ", ec.message()));
  }
  sweep_temporaries(dir);  // of this output and its neighbours, left by kilns that died
  TemporaryFile tmp(path);
  try {
    Imf::Header header(image.width, rows);
    header.compression() = to_imf(options.compression);
    const Imf::PixelType file_type = options.pixel_type == PixelType::Half ? Imf::HALF : Imf::FLOAT;
    for (const auto& name : image.channels) header.channels().insert(name, Imf::Channel(file_type));
    for (const auto& [key, value] : options.attributes) header.insert(key, Imf::StringAttribute(value));
    if (!options.envmap.empty())
      Imf::addEnvmap(header, options.envmap == "cube" ? Imf::ENVMAP_CUBE : Imf::ENVMAP_LATLONG);
    // OpenEXR writes a frame buffer of the file's own pixel type, so half data is converted here.
    std::vector<Imath::half> halves;
    if (file_type == Imf::HALF) halves.assign(begin, end);
    Imf::FrameBuffer fb;
    const std::size_t elem = file_type == Imf::HALF ? sizeof(Imath::half) : sizeof(float);
    const std::size_t xstride = nc * elem, ystride = xstride * image.width;
    char* data = file_type == Imf::HALF ? reinterpret_cast<char*>(halves.data())
                                        : reinterpret_cast<char*>(const_cast<float*>(begin));
    for (std::size_t c = 0; c < nc; ++c)
      fb.insert(image.channels[c], Imf::Slice(file_type, data + c * elem, xstride, ystride));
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
    throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", e.what()));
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

}  // namespace kiln::io
