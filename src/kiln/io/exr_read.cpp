// Reading EXR inputs through OpenEXR: every header checked against the file before OpenEXR
// allocates anything for it, then the part, view and channels an input selects (io/selection.h).
#include <ImfChannelList.h>
#include <ImfEnvmapAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfMultiView.h>
#include <ImfPartType.h>
#include <ImfRgbaFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStdIO.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>
#include <ImfTileDescription.h>
#include <ImfVersion.h>
#include <fcntl.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>

#include "kiln/core/error.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "kiln/io/selection.h"

namespace kiln::io {

namespace fs = std::filesystem;

namespace {

// OpenImageIO 2.4's order of a file's channels, which kiln keeps (a `channel = 0` means what it
// meant): layer by layer (the unlayered channels first); in a layer, R G B, then Y, A, depth Z;
// where the layer holds X with Y or Z, R G B, then X Y Z, then A and depth; the rest by name.
// (tests/unit/test_exr_channels.cpp holds it to what oiiotool 2.4.7 printed.)
std::vector<std::string> presented(std::vector<std::string> names) {
  auto layer_dot = [](const std::string& n) { return n.substr(0, n.find_last_of('.') + 1); };
  auto same = [](const std::string& a, const char* b) { return strcasecmp(a.c_str(), b) == 0; };
  std::map<std::string, bool> vector_layer;  // holds X and (Y or Z)
  for (const auto& n : names) {
    bool x = false, yz = false;
    for (const auto& m : names)
      if (layer_dot(m) == layer_dot(n)) {
        x = x || same(suffix_of(m), "X");
        yz = yz || same(suffix_of(m), "Y") || same(suffix_of(m), "Z");
      }
    vector_layer[layer_dot(n)] = x && yz;
  }
  // OpenImageIO 2.4's ranks; a layer that holds X and Y or Z is a vector, whose X, Y, Z come
  // after the colours and before alpha (its Z no depth, its Y no luminance).
  auto rank = [&](const std::string& n) {
    static const char* const colour[] = {"R",     "Red", "G",  "Green", "B",  "Blue", "Y",  "real", "imag",  "A",
                                         "Alpha", "AR",  "RA", "AG",    "GA", "AB",   "BA", "Z",    "Depth", "Zback"};
    static const char* const vector[] = {"R", "Red",   "G",  "Green", "B",  "Blue", "X",  "Y",  "Z",     "real", "imag",
                                         "A", "Alpha", "AR", "RA",    "AG", "GA",   "AB", "BA", "Depth", "Zback"};
    const std::string suffix = suffix_of(n);
    const bool is_vector = vector_layer.at(layer_dot(n));
    const auto& list = is_vector ? vector : colour;
    const int count = is_vector ? 21 : 20;
    for (int i = 0; i < count; ++i)
      if (same(suffix, list[i])) return i;
    return 10000;
  };
  std::stable_sort(names.begin(), names.end(), [&](const std::string& a, const std::string& b) {
    if (layer_dot(a) != layer_dot(b)) return layer_dot(a) < layer_dot(b);
    if (rank(a) != rank(b)) return rank(a) < rank(b);
    return suffix_of(a) < suffix_of(b);
  });
  return names;
}

[[noreturn]] void unreadable(const fs::path& path, const std::string& why) {
  throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": ", why));
}

// Text as a message may show it: a damaged header's bytes are not text (at most `most` of them).
std::string printable(const std::string& s, std::size_t most = 64) {
  std::string out;
  for (unsigned char c : s.substr(0, most)) out += c >= 0x20 && c < 0x7f ? std::string(1, char(c)) : "?";
  return s.size() > most ? out + "..." : out;
}

// What OpenEXR said, without the file's name it repeats ("... image file \"PATH\". why").
std::string openexr_said(const std::exception& e, const fs::path& path) {
  std::string what = e.what();
  for (const std::string& named : {concat(" from image file \"", path.string(), "\""),
                                   concat(" image file \"", path.string(), "\""), concat(" \"", path.string(), "\"")})
    for (auto at = what.find(named); at != std::string::npos; at = what.find(named)) what.erase(at, named.size());
  return printable(what, 400);
}

// ---- The file's structure, checked before OpenEXR reads it.

// The file through pread: each read says whether the file held all its bytes.
class RawFile {
 public:
  explicit RawFile(const fs::path& path) : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {
    struct stat st {};
    if (fd_ < 0 || ::fstat(fd_, &st) != 0) unreadable(path, std::strerror(errno));
    size_ = std::uint64_t(st.st_size);
  }
  ~RawFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawFile(const RawFile&) = delete;
  RawFile& operator=(const RawFile&) = delete;
  std::uint64_t size() const { return size_; }
  // Up to n bytes at `at` (fewer at the end of the file).
  std::string bytes(std::uint64_t at, std::size_t n) const {
    std::string out(at >= size_ ? 0 : std::min<std::uint64_t>(n, size_ - at), '\0');
    std::size_t done = 0;
    while (done < out.size()) {
      const ssize_t got = ::pread(fd_, out.data() + done, out.size() - done, off_t(at + done));
      if (got <= 0) break;
      done += std::size_t(got);
    }
    out.resize(done);
    return out;
  }

 private:
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

std::uint32_t le32(const char* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | std::uint8_t(p[i]);
  return v;
}
std::uint64_t le64(const char* p) { return std::uint64_t(le32(p)) | (std::uint64_t(le32(p + 4)) << 32); }

// Lines per chunk of a scanline part, by compression (OpenEXR's compressors).
int lines_per_chunk(Imf::Compression c) {
  switch (c) {
    case Imf::ZIP_COMPRESSION:
    case Imf::PXR24_COMPRESSION: return 16;
    case Imf::PIZ_COMPRESSION:
    case Imf::B44_COMPRESSION:
    case Imf::B44A_COMPRESSION:
    case Imf::DWAA_COMPRESSION: return 32;
    case Imf::DWAB_COMPRESSION: return 256;
    default: return 1;  // none, rle, zips
  }
}

// The most a chunk's pixels, as stored, can exceed its bytes in the file: a bound from each
// codec's format (generous, so that no valid file is refused): stored data is never larger than
// its pixels (OpenEXR keeps a chunk raw where a codec would grow it); RLE codes at most 128 bytes
// in 2; deflate (zip, zips, pxr24's 24-bit floats) at most 258 bytes per 2 bits, 1032:1; piz's
// Huffman runs at most 256 16-bit symbols in 10 bits; b44 16 halves in 3 bytes; dwa's cosine
// transform and deflate together some 64 x 1032.
double compression_bound(Imf::Compression c) {
  switch (c) {
    case Imf::NO_COMPRESSION: return 1;
    case Imf::RLE_COMPRESSION: return 64;
    case Imf::ZIPS_COMPRESSION:
    case Imf::ZIP_COMPRESSION: return 1100;
    case Imf::PIZ_COMPRESSION: return 1024;
    case Imf::PXR24_COMPRESSION: return 1500;
    case Imf::B44_COMPRESSION:
    case Imf::B44A_COMPRESSION: return 11;
    default: return 131072;  // dwaa, dwab
  }
}

const char* compression_name(Imf::Compression c) {
  static const char* const names[] = {"none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab"};
  return c >= 0 && c < Imf::NUM_COMPRESSION_METHODS ? names[c] : "an unknown compression";
}

std::uint64_t pixel_bytes(Imf::PixelType t) { return t == Imf::HALF ? 2 : 4; }

// OpenEXR's level sizes and counts (ImfTiledMisc.cpp), in 64 bits.
std::int64_t level_size(std::int64_t size, int level, Imf::LevelRoundingMode mode) {
  std::int64_t s = size >> level;
  if (mode == Imf::ROUND_UP && (s << level) < size) ++s;
  return std::max<std::int64_t>(s, 1);
}
int level_count(std::int64_t size, Imf::LevelRoundingMode mode) {
  int log = 0;
  if (mode == Imf::ROUND_DOWN) {
    while ((size >> (log + 1)) > 0) ++log;
  } else {
    while ((std::int64_t(1) << log) < size) ++log;
  }
  return log + 1;
}

struct ExrPart {
  Imf::Header header;
  std::string type;  // scanlineimage, tiledimage, deepscanline, deeptile
  std::uint64_t chunks = 0;
  bool deep() const { return Imf::isDeepData(type); }
  bool tiled() const { return Imf::isTiled(type); }
  std::string name() const { return header.hasName() ? header.name() : std::string(); }
};

struct ExrFile {
  std::uint64_t bytes = 0;
  bool multipart = false;
  std::vector<ExrPart> parts;
};

// The chunk count of a part: its scanline blocks, or its tiles over all levels.
std::uint64_t chunk_count(const ExrPart& part) {
  const Imath::Box2i& dw = part.header.dataWindow();
  const std::int64_t w = std::int64_t(dw.max.x) - dw.min.x + 1, h = std::int64_t(dw.max.y) - dw.min.y + 1;
  if (!part.tiled()) {
    const int lines = lines_per_chunk(part.header.compression());
    return std::uint64_t((h + lines - 1) / lines);
  }
  const Imf::TileDescription& t = part.header.tileDescription();
  auto tiles = [](std::int64_t size, unsigned tile) { return std::uint64_t((size + tile - 1) / tile); };
  const std::uint64_t cap = std::uint64_t(1) << 62;  // past any file's chunk table: saturate there
  switch (t.mode) {
    case Imf::ONE_LEVEL: return std::min(cap, tiles(w, t.xSize) * tiles(h, t.ySize));
    case Imf::MIPMAP_LEVELS: {
      std::uint64_t n = 0;
      for (int l = 0; l < level_count(std::max(w, h), t.roundingMode); ++l)
        n = std::min(cap, n + tiles(level_size(w, l, t.roundingMode), t.xSize) *
                                  tiles(level_size(h, l, t.roundingMode), t.ySize));
      return n;
    }
    default: {  // RIPMAP_LEVELS: every pair of x and y levels
      std::uint64_t x = 0, y = 0;
      for (int l = 0; l < level_count(w, t.roundingMode); ++l) x += tiles(level_size(w, l, t.roundingMode), t.xSize);
      for (int l = 0; l < level_count(h, t.roundingMode); ++l) y += tiles(level_size(h, l, t.roundingMode), t.ySize);
      return x > cap / std::max<std::uint64_t>(y, 1) ? cap : x * y;
    }
  }
}

// Every header attribute's name, type and size, read without interpreting a value, so that no
// size a damaged header declares is allocated before it is known to lie within the file.
// Returns where each header ends, the last after the empty header that ends a multi-part
// file's list (where the chunk tables begin).
std::vector<std::uint64_t> scan_headers(const RawFile& file, const fs::path& path, bool multipart) {
  std::vector<std::uint64_t> ends;
  std::uint64_t at = 8;
  auto text = [&](const char* what) {
    const std::string chunk = file.bytes(at, 256);
    const auto end = chunk.find('\0');
    if (end == std::string::npos) {
      if (chunk.size() < 256)
        unreadable(path, concat("its header is cut short: the file ends at byte ", file.size(), ", inside ", what));
      unreadable(path, concat("its header holds ", what,
                              " of more than 255 characters, which OpenEXR's format "
                              "does not allow"));
    }
    at += end + 1;
    return chunk.substr(0, end);
  };
  for (int part = 0;; ++part) {
    int attributes = 0;
    for (;; ++attributes) {
      const std::string name = text("an attribute's name");
      if (name.empty()) break;
      text(concat("the type of attribute \"", printable(name), "\"").c_str());
      const std::string size = file.bytes(at, 4);
      if (size.size() < 4)
        unreadable(path, concat("its header is cut short: the file ends at byte ", file.size(), ", inside attribute \"",
                                printable(name), "\""));
      const std::int32_t bytes = std::int32_t(le32(size.data()));
      at += 4;
      if (bytes < 0 || std::uint64_t(bytes) > file.size() - at)
        unreadable(path, concat("its header attribute \"", printable(name), "\" declares ", bytes,
                                " bytes, but the file has ", file.size() - std::min(at, file.size()),
                                " bytes after it (the file is cut short or damaged)"));
      at += std::uint64_t(bytes);
    }
    ends.push_back(at);
    if (!multipart) return ends;
    if (attributes == 0) {  // the empty header that ends the list
      if (part == 0) unreadable(path, "it is a multi-part file without parts");
      return ends;
    }
  }
}

// Where each part's chunks lie, checked: the chunk tables within the file, each chunk starting
// inside it with the header its part's type gives it, holding no more bytes than the file has
// left or its pixels could fill, and all of a part's chunks together no fewer than its pixels
// need under its compression's best ratio.
void check_chunks(const RawFile& file, const fs::path& path, ExrFile& exr, std::uint64_t tables_at) {
  std::uint64_t total = 0;
  for (auto& p : exr.parts) total += p.chunks;
  const std::uint64_t table_bytes = 8 * total;
  if (total > file.size() / 8 || tables_at + table_bytes > file.size())
    unreadable(path, concat("its chunk table", exr.parts.size() > 1 ? "s" : "", " (", total, " chunks of 8 bytes, for ",
                            exr.parts.size() == 1 ? "its data window" : "its parts' data windows",
                            ") run past the end of the file (", file.size(),
                            " bytes): the file is cut short, or its header is damaged"));
  const std::string table = file.bytes(tables_at, std::size_t(table_bytes));
  const std::uint64_t data_from = tables_at + table_bytes;
  std::uint64_t index = 0;
  for (std::size_t p = 0; p < exr.parts.size(); ++p) {
    const ExrPart& part = exr.parts[p];
    const std::string which = exr.parts.size() > 1 ? concat(" of part ", p) : "";
    const Imath::Box2i& dw = part.header.dataWindow();
    const std::uint64_t w = std::uint64_t(std::int64_t(dw.max.x) - dw.min.x + 1);
    const std::uint64_t h = std::uint64_t(std::int64_t(dw.max.y) - dw.min.y + 1);
    // The bytes a pixel, one row of pixels and the part's whole level 0 take as stored.
    std::uint64_t pixel = 0, row = 0, stored = 0;
    for (auto c = part.header.channels().begin(); c != part.header.channels().end(); ++c) {
      const auto& ch = c.channel();
      pixel += pixel_bytes(ch.type);
      row += pixel_bytes(ch.type) * ((w + ch.xSampling - 1) / ch.xSampling);
      stored +=
          pixel_bytes(ch.type) * ((w + ch.xSampling - 1) / ch.xSampling) * ((h + ch.ySampling - 1) / ch.ySampling);
    }
    const int lines = lines_per_chunk(part.header.compression());
    std::uint64_t data = 0;
    const std::uint64_t head = (exr.multipart ? 4 : 0) + (part.tiled() ? 16 : 4) + (part.deep() ? 24 : 4);
    for (std::uint64_t k = 0; k < part.chunks; ++k, ++index) {
      const std::uint64_t offset = le64(table.data() + 8 * index);
      if (offset < data_from || offset > file.size() || file.size() - offset < head)
        unreadable(path, concat("chunk ", k, " of ", part.chunks, which, " is listed at byte ", offset,
                                ", outside the file's pixel data (bytes ", data_from, " to ", file.size(),
                                "): the file is incomplete (cut short, or never finished) or damaged"));
      const std::string bytes = file.bytes(offset, std::size_t(head));
      const char* at = bytes.data();
      if (exr.multipart) {
        if (std::int32_t(le32(at)) != std::int32_t(p))
          unreadable(path, concat("chunk ", k, which, " says it belongs to part ", std::int32_t(le32(at)),
                                  ": the file is damaged"));
        at += 4;
      }
      std::uint64_t size = 0;
      double most = 0;     // the bytes the chunk's pixels take as stored, at most
      if (part.tiled()) {  // (tiles are never subsampled)
        const Imf::TileDescription& t = part.header.tileDescription();
        at += 16;
        most = double(pixel) * double(t.xSize) * double(t.ySize);
      } else {
        const std::int64_t y = std::int32_t(le32(at)), want = std::int64_t(dw.min.y) + std::int64_t(k) * lines;
        if (y != want)
          unreadable(path, concat("chunk ", k, which, " holds rows from y = ", y,
                                  ", where its place in the table says ", want, ": the file is damaged"));
        at += 4;
        most = double(row) * lines;
      }
      if (part.deep()) {  // the sample count table and the packed data; their unpacked size is not stored here
        size = le64(at) + le64(at + 8);
        if (le64(at) > file.size() || le64(at + 8) > file.size()) size = file.size();
        most = double(file.size());
      } else {
        const std::int32_t s = std::int32_t(le32(at));
        size = s < 0 ? file.size() : std::uint64_t(s);
      }
      if (size > file.size() - offset - head)
        unreadable(path, concat("chunk ", k, which, " at byte ", offset, " declares ", size,
                                " bytes of data, past the end of the file (", file.size(),
                                " bytes): the file is cut short or damaged"));
      if (double(size) > most)
        unreadable(path, concat("chunk ", k, which, " declares ", size, " bytes of data, more than its pixels take (",
                                std::uint64_t(most), " bytes): the file is damaged"));
      data += size;
    }
    if (!part.deep() && double(stored) > double(data) * compression_bound(part.header.compression()))
      unreadable(path, concat("its header", which, " declares a ", w, "x", h, " image of ", stored,
                              " bytes as stored, but its chunks hold ", data, " bytes, less than ",
                              compression_name(part.header.compression()), " compression could expand to (at most ",
                              compression_bound(part.header.compression()), ":1): the header or the file is damaged"));
  }
}

// The file's headers and chunk tables, checked against its size and OpenEXR's rules before
// OpenEXR opens it (exit 2, saying what is wrong). OpenEXR sizes its tables and buffers from the
// header alone: without these checks an 85-byte file can make it allocate 24 GB.
ExrFile inspect(const fs::path& path) {
  require_image_file(path);
  RawFile file(path);
  const std::string magic = file.bytes(0, 8);
  if (magic.size() < 8 || le32(magic.data()) != std::uint32_t(Imf::MAGIC))
    unreadable(path, magic.size() < 4 ? concat("it is ", file.size(), " bytes long, too short for an OpenEXR file")
                                      : "it is no OpenEXR file (its first four bytes are not OpenEXR's magic number)");
  const int version = int(le32(magic.data() + 4));
  if (Imf::getVersion(version) != Imf::EXR_VERSION)
    unreadable(path, concat("it is in OpenEXR's file format version ", Imf::getVersion(version), ", not ",
                            Imf::EXR_VERSION, " (the one OpenEXR 3 writes)"));
  if (!Imf::supportsFlags(Imf::getFlags(version)))
    unreadable(path, concat("its version field sets flags no OpenEXR format defines (", version,
                            "): the file is damaged or from a later version of the format"));
  ExrFile exr;
  exr.bytes = file.size();
  exr.multipart = Imf::isMultiPart(version);
  const std::vector<std::uint64_t> ends = scan_headers(file, path, exr.multipart);
  const std::uint64_t headers_end = ends.back();
  try {
    Imf::StdISStream in;
    in.str(file.bytes(8, std::size_t(headers_end - 8)));
    for (;;) {
      ExrPart part;
      int v = version;
      part.header.readFrom(in, v);
      // OpenEXR reads a value of a known type by its type, whatever size the file gives it: where
      // the two disagree, the sizes were damaged, and OpenEXR and the chunk tables part ways.
      if (std::uint64_t(in.tellg()) + 8 != ends[exr.parts.size()])
        unreadable(path, concat("its header", exr.multipart ? concat(" of part ", exr.parts.size()) : "",
                                " ends at byte ", std::uint64_t(in.tellg()) + 8, " by its values but at byte ",
                                ends[exr.parts.size()], " by the sizes it gives them: the header is damaged"));
      if (part.header.readsNothing()) {  // the end of a multi-part file's list
        if (exr.parts.empty()) unreadable(path, "its header is empty (it has no attributes)");
        break;
      }
      if (part.header.hasType())
        part.type = part.header.type();
      else if (exr.multipart)
        unreadable(path, concat("part ", exr.parts.size(), " has no type attribute, which a multi-part file needs"));
      else
        part.type = Imf::isTiled(version)      ? Imf::TILEDIMAGE
                    : Imf::isNonImage(version) ? Imf::DEEPSCANLINE
                                               : Imf::SCANLINEIMAGE;
      if (!Imf::isSupportedType(part.type))
        unreadable(path, concat("part ", exr.parts.size(), " is of type \"", printable(part.type),
                                "\", which OpenEXR does not define"));
      part.header.sanityCheck(part.tiled(), exr.multipart);
      part.chunks = chunk_count(part);
      if (part.header.hasChunkCount() && std::uint64_t(std::max(0, part.header.chunkCount())) != part.chunks)
        unreadable(path, concat("part ", exr.parts.size(), "'s chunkCount attribute says ", part.header.chunkCount(),
                                " chunks, but its data window and ", part.tiled() ? "tiles" : "compression", " make ",
                                part.chunks, ": the header is damaged"));
      exr.parts.push_back(std::move(part));
      if (!exr.multipart) break;
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    unreadable(path, concat("its header is damaged (OpenEXR: ", openexr_said(e, path), ")"));
  }
  check_chunks(file, path, exr, headers_end);
  return exr;
}

// ---- The part, the view and the channels an input reads.

// A channel as a selection names it, and as the file does.
struct Channel {
  std::string name, stored;
};

// The part a selection chooses, by name or index; the first by default.
std::size_t chosen_part(const ExrFile& exr, const ImageSelection& s, const fs::path& path) {
  // "has 2 parts, 0 to 1: 0 "beauty" (view left), 1 "extra"", or "has one part, 0 (unnamed)"
  auto parts = [&] {
    std::string list = exr.parts.size() == 1
                           ? "has one part, 0"
                           : concat("has ", exr.parts.size(), " parts, 0 to ", exr.parts.size() - 1, ":");
    for (std::size_t p = 0; p < exr.parts.size(); ++p) {
      const ExrPart& part = exr.parts[p];
      if (exr.parts.size() > 1) list += concat(p ? ", " : " ", p);
      list += part.name().empty() ? (exr.parts.size() == 1 ? " (unnamed)" : "")
                                  : concat(" \"", printable(part.name()), "\"");
      if (part.header.hasView()) list += concat(" (view ", printable(part.header.view()), ")");
    }
    return list;
  };
  std::size_t index = 0;
  if (!s.part_name.empty()) {
    auto at =
        std::find_if(exr.parts.begin(), exr.parts.end(), [&](const ExrPart& p) { return p.name() == s.part_name; });
    if (at == exr.parts.end())
      throw SelectionError(SelectionField::Part,
                           concat(path.string(), " has no part named \"", s.part_name, "\": it ", parts()));
    index = std::size_t(at - exr.parts.begin());
  } else if (s.part_index) {
    if (*s.part_index < 0 || std::size_t(*s.part_index) >= exr.parts.size())
      throw SelectionError(SelectionField::Part,
                           concat(path.string(), " has no part ", *s.part_index, ": it ", parts()));
    index = std::size_t(*s.part_index);
  }
  const ExrPart& part = exr.parts[index];
  // Like a wrong channel count, a deep image is data of a shape no baker can use (exit 3).
  if (part.deep())
    throw Error(
        ExitCode::InvalidInput,
        concat(path.string(), exr.parts.size() > 1 ? concat(" part ", index) : "", " is a deep image (", part.type,
               ": any number of samples per pixel); deep images are not supported: kiln reads "
               "flat ones; flatten it first (oiiotool ",
               path.filename().string(), " --flatten -o flat.exr)",
               exr.parts.size() > 1 ? concat(", or choose a flat part: ", parts()) : ""));
  return index;
}

// The part's channels in the selection's view (the default view: the first of its multiView),
// named without the view (left.R is R of view left; channels of no view belong to every view),
// in presented order.
std::vector<Channel> view_channels(const ExrPart& part, const ImageSelection& s, const fs::path& path) {
  std::vector<std::string> stored;
  for (auto c = part.header.channels().begin(); c != part.header.channels().end(); ++c) stored.push_back(c.name());
  const Imf::StringVector* views = !s.whole && Imf::hasMultiView(part.header) ? &Imf::multiView(part.header) : nullptr;
  if (views && views->empty()) views = nullptr;
  if (!views) {
    if (!s.view.empty() && !s.whole)
      throw SelectionError(SelectionField::View,
                           concat(path.string(), " holds no views (no multiView attribute)",
                                  part.header.hasView() ? concat("; this part is view \"", part.header.view(),
                                                                 "\" of a multi-part file: choose its part")
                                                        : ""));
    std::vector<Channel> out;
    for (const auto& n : presented(stored)) out.push_back({n, n});
    return out;
  }
  const std::string view = s.view.empty() ? Imf::defaultViewName(*views) : s.view;
  if (std::find(views->begin(), views->end(), view) == views->end())
    throw SelectionError(SelectionField::View,
                         concat(path.string(), " has no view \"", view, "\"; its views are ", listed(*views)));
  std::map<std::string, std::string> stored_as;  // a name in the view -> in the file
  for (const auto& n : stored) {
    const std::string of = Imf::viewFromChannelName(n, *views);
    if (of == view)
      stored_as[Imf::removeViewName(n, view)] = n;
    else if (of.empty())
      stored_as.emplace(n, n);  // of no view: the view's own channel of that name comes first
  }
  std::vector<std::string> names;
  for (const auto& [name, from] : stored_as) names.push_back(name);
  std::vector<Channel> out;
  for (const auto& n : presented(names)) out.push_back({n, stored_as.at(n)});
  return out;
}

// A luminance-chroma image (Y, RY, BY, usually with subsampled chroma) in the chosen layer, which
// OpenEXR's RGBA interface converts to R, G, B (and A), as OpenImageIO presents it: the stored
// names' common prefix ("" or "left."), or nothing.
std::optional<std::string> luminance_chroma(const std::vector<Channel>& channels, const std::string& layer) {
  const std::string dot = layer.empty() ? "" : layer + ".";
  auto stored = [&](const char* suffix) -> const Channel* {
    for (const auto& c : channels)
      if (c.name == dot + suffix) return &c;
    return nullptr;
  };
  const Channel *y = stored("Y"), *ry = stored("RY"), *by = stored("BY");
  if (!y || !ry || !by) return std::nullopt;
  const std::string prefix = y->stored.substr(0, y->stored.size() - 1);
  if (ry->stored != prefix + "RY" || by->stored != prefix + "BY") return std::nullopt;
  return prefix;
}

// What an input reads of the file: the part, its channels (as named and as stored), luminance-chroma
// conversion, and the part's data window.
struct ExrPlan {
  std::size_t part = 0;
  std::size_t parts = 1;
  std::vector<Channel> channels;          // the selection's, in its order
  std::optional<std::string> lum_chroma;  // stored prefix of a luminance-chroma layer read as RGB(A)
  Imath::Box2i window;
  std::string stored_as;
  std::string envmap;
};

ExrPlan plan_read(const ExrFile& exr, const fs::path& path, const ImageSelection& s, std::uint64_t budget) {
  ExrPlan plan;
  plan.parts = exr.parts.size();
  plan.part = chosen_part(exr, s.whole ? ImageSelection{} : s, path);
  const ExrPart& part = exr.parts[plan.part];
  plan.window = part.header.dataWindow();
  if (Imf::hasEnvmap(part.header)) plan.envmap = Imf::envmap(part.header) == Imf::ENVMAP_CUBE ? "cube" : "latlong";
  std::vector<Channel> all = view_channels(part, s, path);
  // A luminance-chroma layer presents R, G, B (and A) in place of Y, RY, BY.
  const std::string layer = s.whole ? "" : s.layer;
  plan.lum_chroma = luminance_chroma(all, layer);
  if (plan.lum_chroma) {
    const std::string dot = layer.empty() ? "" : layer + ".";
    std::vector<Channel> rgb;
    for (const auto& c : all)
      if (c.name != dot + "Y" && c.name != dot + "RY" && c.name != dot + "BY" && c.name != dot + "A") rgb.push_back(c);
    for (const char* n : {"R", "G", "B"}) rgb.push_back({dot + n, ""});
    for (const auto& c : all)
      if (c.name == dot + "A") rgb.push_back({dot + "A", ""});
    all = std::move(rgb);
    if (plan.part != 0)
      throw Error(ExitCode::Unsupported, concat(path.string(), " part ", plan.part,
                                                " holds luminance and chroma (Y, RY, BY), which kiln converts to RGB "
                                                "in a file's first part only"));
  }
  std::vector<std::string> names;
  for (const auto& c : all) names.push_back(c.name);
  std::string what = path.string();
  if (exr.parts.size() > 1) what += concat(" part ", plan.part);
  if (!s.whole && Imf::hasMultiView(part.header) && !Imf::multiView(part.header).empty())
    what += concat(" view ", s.view.empty() ? Imf::defaultViewName(Imf::multiView(part.header)) : s.view);
  for (const auto& n : select_channels(names, s, what))
    plan.channels.push_back(*std::find_if(all.begin(), all.end(), [&](const Channel& c) { return c.name == n; }));
  // A luminance-chroma read takes its R, G, B, A whole; any other channel of the layer is left out.
  if (plan.lum_chroma)
    for (const auto& c : plan.channels)
      if (!c.stored.empty())
        throw SelectionError(SelectionField::Channels,
                             concat(what, " holds luminance and chroma: read its R, G, B, A alone (not ", c.name, ")"));
  bool all_half = true, any_uint = false;
  for (const auto& c : plan.channels) {
    if (c.stored.empty()) continue;  // converted from luminance and chroma: half
    const Imf::Channel& ch = *part.header.channels().findChannel(c.stored);
    if (ch.xSampling != 1 || ch.ySampling != 1)
      unreadable(path, concat("channel ", printable(c.stored), " is subsampled (", ch.xSampling, "x", ch.ySampling,
                              "), which kiln reads only as the chroma of luminance-chroma images"));
    all_half = all_half && ch.type == Imf::HALF;
    any_uint = any_uint || ch.type == Imf::UINT;
  }
  plan.stored_as = any_uint ? "uint" : all_half ? "half" : "float";
  const std::uint64_t w = std::uint64_t(std::int64_t(plan.window.max.x) - plan.window.min.x + 1);
  const std::uint64_t h = std::uint64_t(std::int64_t(plan.window.max.y) - plan.window.min.y + 1);
  require_image_limits(what, w, h, plan.channels.size(), budget);
  return plan;
}

Image read_lum_chroma(const fs::path& path, const ExrPlan& plan) {
  Imf::RgbaInputFile file(path.c_str(), *plan.lum_chroma, Imf::globalThreadCount());
  const Imath::Box2i window = file.dataWindow();
  Image image;
  image.width = window.max.x - window.min.x + 1;
  image.height = window.max.y - window.min.y + 1;
  const bool alpha = file.channels() & Imf::WRITE_A;
  image.channels = {"R", "G", "B"};
  if (alpha) image.channels.emplace_back("A");
  image.stored_as = "half";
  std::vector<Imf::Rgba> rgba(std::size_t(image.width) * image.height);
  file.setFrameBuffer(rgba.data() - window.min.x - std::ptrdiff_t(window.min.y) * image.width, 1, image.width);
  file.readPixels(window.min.y, window.max.y);
  image.pixels.resize(rgba.size() * image.channels.size());
  const std::size_t nc = image.channels.size();
  for (std::size_t k = 0; k < rgba.size(); ++k) {
    image.pixels[k * nc] = rgba[k].r;
    image.pixels[k * nc + 1] = rgba[k].g;
    image.pixels[k * nc + 2] = rgba[k].b;
    if (alpha) image.pixels[k * nc + 3] = rgba[k].a;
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

ImageInfo exr_info(const fs::path& path, const ImageSelection& selection, std::uint64_t budget) {
  const ExrFile exr = inspect(path);
  const ExrPlan plan = plan_read(exr, path, selection, budget);
  ImageInfo info;
  info.width = plan.window.max.x - plan.window.min.x + 1;
  info.height = plan.window.max.y - plan.window.min.y + 1;
  for (const auto& c : plan.channels) info.channels.push_back(c.name);
  info.parts = int(plan.parts);
  info.part = int(plan.part);
  info.part_name = exr.parts[plan.part].name();
  info.envmap = plan.envmap;
  info.stored_as = plan.stored_as;
  info.format = "openexr";
  return info;
}

Image read_exr(const fs::path& path, const ImageSelection& selection, std::uint64_t budget) {
  const ExrFile exr = inspect(path);
  const ExrPlan plan = plan_read(exr, path, selection, budget);
  try {
    if (plan.lum_chroma) {
      Image rgba = read_lum_chroma(path, plan);
      std::vector<std::string> names;
      for (const auto& c : plan.channels) names.push_back(suffix_of(c.name));
      Image out = with_channels(rgba, names);
      for (std::size_t c = 0; c < names.size(); ++c) out.channels[c] = plan.channels[c].name;
      return out;
    }
    // Chunk tables were checked: OpenEXR must not rebuild a damaged one by scanning the file.
    Imf::MultiPartInputFile file(path.c_str(), Imf::globalThreadCount(), false);
    Imf::InputPart part(file, int(plan.part));
    const Imath::Box2i& window = plan.window;
    Image image;
    image.width = window.max.x - window.min.x + 1;
    image.height = window.max.y - window.min.y + 1;
    for (const auto& c : plan.channels) image.channels.push_back(c.name);
    image.stored_as = plan.stored_as;
    const std::size_t nc = image.channels.size(), xstride = nc * sizeof(float), ystride = xstride * image.width;
    image.pixels.resize(std::size_t(image.width) * image.height * nc);
    // OpenEXR addresses the frame buffer by absolute pixel coordinates: the data window's corner
    // lands on the first texel.
    char* origin = reinterpret_cast<char*>(image.pixels.data()) - std::ptrdiff_t(window.min.x) * xstride -
                   std::ptrdiff_t(window.min.y) * ystride;
    Imf::FrameBuffer fb;
    for (std::size_t c = 0; c < nc; ++c)
      fb.insert(plan.channels[c].stored, Imf::Slice(Imf::FLOAT, origin + c * sizeof(float), xstride, ystride));
    part.setFrameBuffer(fb);
    part.readPixels(window.min.y, window.max.y);
    return image;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    unreadable(path, concat("its pixel data is damaged (OpenEXR: ", openexr_said(e, path), ")"));
  }
}

std::vector<std::pair<std::string, std::string>> read_exr_string_attributes(const fs::path& path) {
  const ExrFile exr = inspect(path);
  std::vector<std::pair<std::string, std::string>> out;
  const Imf::Header& header = exr.parts.at(0).header;
  for (auto it = header.begin(); it != header.end(); ++it)
    if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
      out.emplace_back(it.name(), s->value());
  return out;
}

}  // namespace kiln::io
