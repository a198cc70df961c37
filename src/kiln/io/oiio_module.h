#pragma once
// The contract between the kiln library and its OpenImageIO module (kiln-oiio.so, built from
// oiio_module.cpp). OpenImageIO brings some 250 shared libraries into a process, so kiln loads it
// with dlopen only when an image is read or written in a format other than EXR; `kiln --version`,
// `check`, `plan` and EXR-only bakes never load it. Both sides are built together: the module
// returns errors as text and throws nothing across the boundary.
#include <cstdint>
#include <string>

#include "kiln/core/version.h"
#include "kiln/io/image.h"
#include "kiln/io/text_attributes.h"

namespace kiln::io {

// Types cross the boundary as C++ objects, so a module of another build must be refused, not
// called: both sides compare this stamp of kiln's version and the layouts they share.
inline constexpr int kOiioModuleAbi = 2;  // bump on any change to OiioModule
struct OiioModuleStamp {
  int abi = kOiioModuleAbi;
  std::uint32_t sizes[4] = {sizeof(Image), sizeof(ImageInfo), sizeof(Attributes), sizeof(std::string)};
  char version[16] = {};
};
inline OiioModuleStamp oiio_module_stamp() {
  OiioModuleStamp stamp;
  for (int i = 0; i < 15 && kVersion[i]; ++i) stamp.version[i] = kVersion[i];
  return stamp;
}
inline bool operator==(const OiioModuleStamp& a, const OiioModuleStamp& b) {
  if (a.abi != b.abi) return false;
  for (int i = 0; i < 4; ++i)
    if (a.sizes[i] != b.sizes[i]) return false;
  for (int i = 0; i < 16; ++i)
    if (a.version[i] != b.version[i]) return false;
  return true;
}
inline constexpr const char* kOiioModuleFile = "kiln-oiio.so";
inline constexpr const char* kOiioModuleEntry = "kiln_oiio_module";

struct OiioModule {
  OiioModuleStamp stamp;
  // Each returns false with *error set (one line, the file named) when it fails.
  // The header: size, every channel, format, compression and pixel type.
  bool (*image_info)(const char* path, ImageInfo* info, std::string* error);
  // Every channel's pixels, of a file whose header is still `expected` (which kiln has checked
  // against the file's size and its budget before this allocates anything for it).
  bool (*read_image)(const char* path, const ImageInfo* expected, Image* image, std::string* error);
  // kiln:* string attributes of any format (EXR, PNG, TIFF, ...).
  bool (*read_attributes)(const char* path, Attributes* attributes, std::string* error);
  // Writes `image` to `path` as 8- or 16-bit integers in the format of `format_from`'s extension.
  bool (*write_integer_image)(const char* path, const char* format_from, const Image* image, int bits,
                              const Attributes* attributes, std::string* error);
};

}  // namespace kiln::io

// The module's one exported symbol (kOiioModuleEntry).
extern "C" const kiln::io::OiioModule* kiln_oiio_module();
