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

ImageInfo image_info(const fs::path& path) {
  require_image_file(path);
  if (read_as_exr(path)) return exr_info(path);
  ImageInfo info;
  std::string error;
  if (!oiio(path).image_info(path.c_str(), &info, &error)) throw Error(ExitCode::IoError, error);
  return info;
}

Image read_image(const fs::path& path) {
  require_image_file(path);
  if (read_as_exr(path)) return read_exr(path);
  Image image;
  std::string error;
  if (!oiio(path).read_image(path.c_str(), &image, &error)) throw Error(ExitCode::IoError, error);
  return image;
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
