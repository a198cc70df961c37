#pragma once
// The pixel types and compressions of EXR outputs, named once: the schema offers these words
// (job/), the writer maps the values to OpenEXR's (io/).
#include "kiln/core/enum_table.h"

namespace kiln {

enum class PixelType { Half, Float };
enum class Compression { Auto, None, Rle, Zips, Zip, Piz, Pxr24, B44, B44a, Dwaa, Dwab };

inline const EnumTable<PixelType>& pixel_types() {
  static const EnumTable<PixelType> table = {{"half", PixelType::Half}, {"float", PixelType::Float}};
  return table;
}

inline const EnumTable<Compression>& compressions() {
  static const EnumTable<Compression> table = {
      {"auto", Compression::Auto},   {"none", Compression::None}, {"rle", Compression::Rle},
      {"zips", Compression::Zips},   {"zip", Compression::Zip},   {"piz", Compression::Piz},
      {"pxr24", Compression::Pxr24}, {"b44", Compression::B44},   {"b44a", Compression::B44a},
      {"dwaa", Compression::Dwaa},   {"dwab", Compression::Dwab}};
  return table;
}

// `auto` chosen by measurement (docs/CONVENTIONS.md): float noise barely compresses at several times
// the encode time, so none; half compresses well and piz is the fastest lossless codec that does it.
inline Compression resolved(Compression c, PixelType type) {
  if (c != Compression::Auto) return c;
  return type == PixelType::Half ? Compression::Piz : Compression::None;
}

}  // namespace kiln
