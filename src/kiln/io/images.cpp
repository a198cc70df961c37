#include "kiln/io/images.h"

#include <dlfcn.h>

#include <atomic>
#include <cstdlib>
#include <system_error>

#include "kiln/core/error.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "kiln/io/coefficients.h"
#include "kiln/io/exr.h"
#include "kiln/io/oiio_module.h"

namespace kiln::io {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> loaded{false};

// Where kiln-oiio.so may be: $KILN_MODULE_DIR alone where it is set; else, for the Python module,
// beside it (a wheel) and the install tree's folder relative to it, and for the executable,
// beside it (a build tree) and the install tree's folder relative to it; last the build tree
// kiln was built in.
std::vector<fs::path> module_candidates() {
  std::vector<fs::path> dirs;
  if (const char* dir = std::getenv("KILN_MODULE_DIR"); dir && *dir) return {fs::path(dir)};
  std::error_code ec;
  // Code in a shared object is the Python module's: its own folder first (a wheel, the build
  // tree), so that a kiln installed for the python executable's folder does not shadow it.
  // (dladdr names a shared object by the path it was loaded from, the main program by argv[0].)
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&module_candidates), &info) && info.dli_fname &&
      fs::path(info.dli_fname).extension() == ".so") {
    const fs::path here = fs::absolute(info.dli_fname, ec).parent_path();
    dirs.push_back(here);
    dirs.push_back((here / KILN_MODULE_FROM_PYTHON).lexically_normal());
    dirs.emplace_back(KILN_MODULE_BUILD_DIR);
    return dirs;
  }
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    dirs.push_back(exe.parent_path());
    dirs.push_back((exe.parent_path() / KILN_MODULE_RELATIVE_DIR).lexically_normal());
  }
  dirs.emplace_back(KILN_MODULE_BUILD_DIR);
  return dirs;
}

std::string searched() {
  std::string dirs;
  for (const auto& dir : module_candidates()) dirs += concat(dirs.empty() ? "" : ", ", dir.string());
  return concat(dirs, "; KILN_MODULE_DIR names the folder to use");
}

std::string not_installed() {
  return concat("kiln's OpenImageIO module ", kOiioModuleFile, " is not installed (looked in ", searched(), ")");
}

bool module_present() {
  for (const auto& dir : module_candidates()) {
    std::error_code ec;
    if (fs::is_regular_file(dir / kOiioModuleFile, ec)) return true;
  }
  return false;
}

// The module, loaded once per process on first use: a process-wide resource by nature (dlopen
// counts references), so it lives in a function's static, initialised thread-safely.
const OiioModule& oiio(const fs::path& why) {
  static std::string failure;
  static const OiioModule* module = []() -> const OiioModule* {
    for (const auto& dir : module_candidates()) {
      const fs::path file = dir / kOiioModuleFile;
      std::error_code ec;
      if (!fs::is_regular_file(file, ec)) continue;
      // A candidate that does not load, or is of another build, is passed over for the next one.
      void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!handle) {
        failure += concat("; ", file.string(), " does not load: ", ::dlerror());
        continue;
      }
      auto entry = reinterpret_cast<const OiioModule* (*)()>(::dlsym(handle, kOiioModuleEntry));
      const OiioModule* m = entry ? entry() : nullptr;
      if (!m || !(m->stamp == oiio_module_stamp())) {
        failure += concat("; ", file.string(), " is from another build of kiln");
        ::dlclose(handle);
        continue;
      }
      loaded = true;
      return m;  // kept open for the process's life
    }
    failure = failure.empty() ? not_installed()
                              : concat("kiln's OpenImageIO module ", kOiioModuleFile, " is unusable (looked in ",
                                       searched(), ")", failure);
    return nullptr;
  }();
  if (!module) throw Error(ExitCode::IoError, concat("cannot read or write ", why.string(), ": ", failure));
  return *module;
}

// An EXR by content (a .exr path that is no EXR is still read by OpenEXR, to say why it fails).
bool read_as_exr(const fs::path& path) { return exr_extension(path) || is_exr(path); }

}  // namespace

bool exr_extension(const fs::path& path) { return ascii_lower(path.extension().string()) == ".exr"; }

void require_writer_for(const fs::path& path) {
  if (exr_extension(path) || json_path(path) || module_present()) return;
  throw Error(ExitCode::IoError, concat("cannot write ", path.string(), ": ", not_installed()));
}

bool oiio_loaded() { return loaded; }

void require_image_limits(const std::string& what, std::uint64_t width, std::uint64_t height, std::size_t channels,
                          std::uint64_t memory_budget) {
  if (width > kMaxImageSide || height > kMaxImageSide)
    throw Error(ExitCode::Unsupported, concat(what, " is ", width, "x", height, ": kiln reads images of at most ",
                                              kMaxImageSide, " texels a side"));
  const double bytes = double(width) * double(height) * double(channels) * sizeof(float);
  if (memory_budget == 0 || bytes <= double(memory_budget)) return;
  const auto [need, have] = human_bytes_apart(bytes, double(memory_budget));
  throw Error(ExitCode::Unsupported,
              concat(what, " is ", width, "x", height, " with ", channels, " channel", channels == 1 ? "" : "s",
                     ", which takes ", need, " as float, over the memory budget of ", have,
                     "; raise it with --memory-budget (in Python kiln.configure(memory_budget=...); or "
                     "KILN_MEMORY_BUDGET), or read fewer channels"));
}

namespace {

// The most texels a file of another format can hold per byte, from its codec (where one bounds
// it): deflate (PNG, TIFF's zip) expands at most 1032:1 and a texel takes at least one bit; LZW's
// 12-bit codes stand for at most 4096 bytes; PackBits at most 128 bytes in 2; JPEG at least one
// bit per 8x8 block; Radiance's RLE at most 127 bytes in 2, of 4 bytes a texel. 0: no bound
// (JPEG 2000, WebP, TIFF's fax codes, ...): the budget and kiln's limits alone.
double texels_per_byte(const ImageInfo& info) {
  const std::string& f = info.format;
  const std::string c = ascii_lower(info.compression);
  if (f == "png") return 8 * 1032;
  if (f == "hdr") return 64.0 / 4;
  if (f == "jpeg") return 64 * 8;
  if (f == "tiff") {
    if (c.empty() || c == "none") return 8;
    if (c == "zip" || c == "deflate" || c == "adobe_deflate") return 8 * 1032;
    if (c == "lzw") return 8 * 4096.0 / 1.5;
    if (c == "packbits") return 8 * 64;
    if (c == "jpeg") return 64 * 8;
  }
  return 0;
}

// What a file of another format declares, checked before OpenImageIO reads its pixels.
void check_header(const fs::path& path, const ImageInfo& info, std::uint64_t memory_budget) {
  std::error_code ec;
  const std::uint64_t bytes = fs::file_size(path, ec);
  const double texels = double(info.width) * double(info.height);
  if (info.width <= 0 || info.height <= 0 || info.channels.empty())
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": its header declares a ", info.width, "x",
                                          info.height, " image of ", info.channels.size(), " channels"));
  if (const double most = texels_per_byte(info); most > 0 && !ec && texels > most * double(bytes) + 4096)
    throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": its header declares a ", info.width, "x",
                                          info.height, " image, more texels than a ", bytes, "-byte ", info.format,
                                          info.compression.empty() ? "" : concat(" (", info.compression, ")"),
                                          " file can hold: the file is damaged or cut short"));
  require_image_limits(path.string(), std::uint64_t(info.width), std::uint64_t(info.height), info.channels.size(),
                       memory_budget);
}

ImageInfo oiio_info(const fs::path& path) {
  ImageInfo info;
  std::string error;
  if (!oiio(path).image_info(path.c_str(), &info, &error)) throw Error(ExitCode::IoError, error);
  return info;
}

}  // namespace

ImageInfo image_info(const fs::path& path, const ImageSelection& selection, std::uint64_t memory_budget) {
  require_image_file(path);
  if (read_as_exr(path)) return exr_info(path, selection, memory_budget);
  ImageInfo info = oiio_info(path);
  check_header(path, info, memory_budget);
  require_single_image(selection, path.string());
  info.channels = select_channels(info.channels, selection, path.string());
  return info;
}

Image read_image(const fs::path& path, const ImageSelection& selection, std::uint64_t memory_budget) {
  require_image_file(path);
  if (read_as_exr(path)) return read_exr(path, selection, memory_budget);
  const ImageInfo info = oiio_info(path);
  check_header(path, info, memory_budget);
  require_single_image(selection, path.string());
  const std::vector<std::string> channels = select_channels(info.channels, selection, path.string());
  Image image;
  std::string error;
  if (!oiio(path).read_image(path.c_str(), &info, &image, &error)) throw Error(ExitCode::IoError, error);
  return channels == image.channels ? image : with_channels(image, channels);
}

Attributes read_kiln_attributes(const fs::path& path) {
  require_image_file(path);
  if (json_path(path)) return read_json_attributes(path);
  if (read_as_exr(path)) {
    Attributes out;
    for (auto& [k, v] : read_exr_string_attributes(path))
      if (k.rfind("kiln:", 0) == 0) out.emplace_back(std::move(k), std::move(v));
    return out;
  }
  if (auto text = read_text_attributes(path)) return *text;
  Attributes out;
  std::string error;
  if (!oiio(path).read_attributes(path.c_str(), &out, &error)) throw Error(ExitCode::IoError, error);
  return out;
}

std::uint64_t write_integer_image(const fs::path& path, const Image& image, int bits, const Attributes& attributes) {
  const OiioModule& module = oiio(path);
  prepare_output_folder(path);
  TemporaryFile tmp(path);
  std::string error;
  if (!module.write_integer_image(tmp.path().c_str(), path.c_str(), &image, bits, &attributes, &error))
    throw Error(ExitCode::IoError, tmp.named_as_destination(error));
  tmp.commit();
  return fs::file_size(path);
}

}  // namespace kiln::io
