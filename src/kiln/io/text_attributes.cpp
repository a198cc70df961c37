#include "kiln/io/text_attributes.h"

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace kiln::io {

namespace {

constexpr const char* kPackedHeader = "kiln attributes\n";

std::uint32_t big_endian32(const unsigned char* p) {
  return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | p[3];
}

// PNG: the signature, then chunks of LENGTH (4, big-endian) TYPE (4) DATA CRC (4). kiln's
// attributes are tEXt chunks "KEY\0VALUE" (OpenImageIO writes them so); pixel data comes after.
std::optional<Attributes> png_text(std::ifstream& in) {
  Attributes out;
  for (;;) {
    unsigned char head[8];
    if (!in.read(reinterpret_cast<char*>(head), 8)) return out;  // cut short: what was found
    const std::uint32_t length = big_endian32(head);
    const std::string type(reinterpret_cast<char*>(head + 4), 4);
    if (type == "IDAT" || type == "IEND") return out;  // text before the pixels is all kiln writes
    if (type != "tEXt" || length > (64u << 20)) {
      in.seekg(std::streamoff(length) + 4, std::ios::cur);
      continue;
    }
    std::string data(length, '\0');
    if (!in.read(data.data(), length)) return out;
    in.seekg(4, std::ios::cur);
    const std::size_t zero = data.find('\0');
    if (zero != std::string::npos && data.rfind("kiln:", 0) == 0)
      out.emplace_back(data.substr(0, zero), data.substr(zero + 1));
  }
}

// TIFF: "II*\0" or "MM\0*", the first directory's offset, then 12-byte entries; tag 270
// (ImageDescription, ASCII) holds kiln's packed attributes.
std::optional<Attributes> tiff_description(std::ifstream& in, bool little) {
  auto number = [&](const unsigned char* p, int bytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= std::uint64_t(p[little ? i : bytes - 1 - i]) << (8 * i);
    return v;
  };
  unsigned char word[4];
  if (!in.seekg(4) || !in.read(reinterpret_cast<char*>(word), 4)) return std::nullopt;
  in.seekg(std::streamoff(number(word, 4)));
  unsigned char count_bytes[2];
  if (!in.read(reinterpret_cast<char*>(count_bytes), 2)) return std::nullopt;
  const std::uint64_t entries = number(count_bytes, 2);
  for (std::uint64_t e = 0; e < entries; ++e) {
    unsigned char entry[12];
    if (!in.read(reinterpret_cast<char*>(entry), 12)) return std::nullopt;
    if (number(entry, 2) != 270 || number(entry + 2, 2) != 2) continue;  // ImageDescription, ASCII
    const std::uint64_t length = number(entry + 4, 4);
    if (length > (64u << 20)) return std::nullopt;
    std::string text(length, '\0');
    if (length <= 4) {
      std::memcpy(text.data(), entry + 8, length);
    } else {
      in.seekg(std::streamoff(number(entry + 8, 4)));
      if (!in.read(text.data(), std::streamsize(length))) return std::nullopt;
    }
    while (!text.empty() && text.back() == '\0') text.pop_back();
    return unpacked_attributes(text);
  }
  return Attributes{};
}

}  // namespace

std::string packed_attributes(const Attributes& attributes) {
  std::string s = kPackedHeader;
  for (const auto& [k, v] : attributes) s += k + " " + std::to_string(v.size()) + "\n" + v + "\n";
  return s;
}

Attributes unpacked_attributes(const std::string& text) {
  Attributes out;
  if (text.rfind(kPackedHeader, 0) != 0) return out;
  std::size_t at = std::strlen(kPackedHeader);
  while (at < text.size()) {
    const std::size_t space = text.find(' ', at), newline = text.find('\n', at);
    if (space == std::string::npos || newline == std::string::npos || space > newline) break;
    const std::string key = text.substr(at, space - at);
    // The length is untrusted: parsed strictly, and compared without overflow.
    errno = 0;
    char* end = nullptr;
    const unsigned long long length = std::strtoull(text.c_str() + space + 1, &end, 10);
    if (errno == ERANGE || end != text.c_str() + newline || length > text.size() - (newline + 1)) break;
    out.emplace_back(key, text.substr(newline + 1, length));
    at = newline + 1 + length + 1;
  }
  return out;
}

std::optional<Attributes> read_text_attributes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char magic[8] = {};
  if (!in.read(reinterpret_cast<char*>(magic), 8)) return std::nullopt;
  static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::memcmp(magic, png, 8) == 0) return png_text(in);
  if (magic[0] == 'I' && magic[1] == 'I' && magic[2] == 42 && magic[3] == 0) return tiff_description(in, true);
  if (magic[0] == 'M' && magic[1] == 'M' && magic[2] == 0 && magic[3] == 42) return tiff_description(in, false);
  return std::nullopt;
}

}  // namespace kiln::io
