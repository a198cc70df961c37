#pragma once
// Images as kiln holds them on the host: float32, channels interleaved, rows top to bottom.
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <limits>
#include <new>
#include <string>
#include <vector>

namespace kiln::io {

// Allocates pixel storage without zero-filling it (every texel is written by a bake or a read)
// and, for large images, on transparent huge pages: a 4096^2 x 3 float result otherwise spends
// more time in page faults and memset than in its copy from the device.
template <typename T>
struct PixelAllocator {
  using value_type = T;
  static constexpr std::size_t kHuge = std::size_t(2) << 20;
  PixelAllocator() = default;
  template <typename U>
  PixelAllocator(const PixelAllocator<U>&) {}
  T* allocate(std::size_t n) {
    if (n > (std::size_t(1) << 62) / sizeof(T)) throw std::bad_array_new_length();
    std::size_t bytes = n * sizeof(T);
    if (bytes < kHuge) {
      if (void* p = std::malloc(bytes ? bytes : 1)) return static_cast<T*>(p);
      throw std::bad_alloc();
    }
    bytes = (bytes + kHuge - 1) / kHuge * kHuge;
    void* p = std::aligned_alloc(kHuge, bytes);
    if (!p) throw std::bad_alloc();
    ::madvise(p, bytes, MADV_HUGEPAGE);  // advice only: failure costs speed, not correctness
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;  // default-initialise: no zero fill
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  template <typename U>
  bool operator==(const PixelAllocator<U>&) const {
    return true;
  }
};

using Pixels = std::vector<float, PixelAllocator<float>>;

// An unsigned integer sample (uint8, uint16) as kiln reads it, from an image file and from a
// Python array alike: v / max, the correctly rounded quotient. (OpenImageIO's own conversion
// multiplies by 1/max instead, an ulp away for some values: kiln reads integer files natively and
// converts them here.)
template <typename T>
float unorm_value(T v) {
  static_assert(std::numeric_limits<T>::is_integer && !std::numeric_limits<T>::is_signed);
  return float(v) / float(std::numeric_limits<T>::max());
}

struct Image {
  int width = 0, height = 0;
  std::vector<std::string> channels;  // names, in storage order
  Pixels pixels;                      // width * height * channels.size()
  std::string stored_as = "float";    // the source file's pixel type ("uint8", "half", ...)

  std::size_t channel_count() const { return channels.size(); }
  float& at(int x, int y, int c) { return pixels[(std::size_t(y) * width + x) * channels.size() + c]; }
  float at(int x, int y, int c) const { return pixels[(std::size_t(y) * width + x) * channels.size() + c]; }
};

// Size and channel names from a file's header alone (for planning a bake before reading it).
struct ImageInfo {
  int width = 0, height = 0;
  std::vector<std::string> channels;  // those a read takes (all, or an input's selection)
  int parts = 1, part = 0;            // a multi-part EXR's part count, and the part read
  std::string part_name;              // that part's name attribute ("" if none)
  std::string envmap;                 // OpenEXR's envmap attribute of the part: "latlong", "cube" or ""
  std::string stored_as;              // the pixel type as stored ("half", "uint8", ...)
  std::string format;                 // "openexr", or OpenImageIO's name of the format ("png", "tiff", ...)
  std::string compression;            // OpenImageIO's compression attribute ("lzw", "zip", ...; "" if none)
};

}  // namespace kiln::io
