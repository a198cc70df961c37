#include "kiln/io/coefficients.h"

#include <charconv>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "kiln/core/error.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::io {

namespace fs = std::filesystem;

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += char(c);
        }
    }
  }
  return out + "\"";
}

// The JSON string starting at text[at] (a quote); `at` moves past it. False where it is malformed.
bool read_string(const std::string& text, std::size_t& at, std::string& out) {
  out.clear();
  for (++at; at < text.size(); ++at) {
    const char c = text[at];
    if (c == '"') {
      ++at;
      return true;
    }
    if (c != '\\') {
      out += c;
      continue;
    }
    if (++at >= text.size()) return false;
    switch (text[at]) {
      case 'n': out += '\n'; break;
      case 't': out += '\t'; break;
      case 'r': out += '\r'; break;
      case 'b': out += '\b'; break;
      case 'f': out += '\f'; break;
      case 'u': {
        if (at + 4 >= text.size()) return false;
        const unsigned code = unsigned(std::stoul(text.substr(at + 1, 4), nullptr, 16));
        at += 4;
        if (code < 0x80) {
          out += char(code);
        } else if (code < 0x800) {
          out += char(0xC0 | (code >> 6)), out += char(0x80 | (code & 0x3F));
        } else {
          out += char(0xE0 | (code >> 12)), out += char(0x80 | ((code >> 6) & 0x3F)), out += char(0x80 | (code & 0x3F));
        }
        break;
      }
      default: out += text[at];
    }
  }
  return false;
}

// The shortest decimal that reads back to the same float.
std::string shortest(float v) {
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

}  // namespace

bool json_path(const fs::path& path) { return ascii_lower(path.extension().string()) == ".json"; }

std::uint64_t write_coefficients_json(const fs::path& path, const Image& c, const Attributes& attributes) {
  std::ostringstream out;
  out << "{\n  \"order\": " << (c.width == 9 ? 2 : c.width == 4 ? 1 : 0) << ",\n  \"coefficients\": [";
  const std::size_t nc = c.channel_count();
  for (int k = 0; k < c.width; ++k) {
    out << (k ? ",\n    [" : "\n    [");
    for (std::size_t ch = 0; ch < nc; ++ch) out << (ch ? ", " : "") << shortest(c.pixels[k * nc + ch]);
    out << "]";
  }
  out << "\n  ]";
  for (const auto& [k, v] : attributes) out << ",\n  " << quoted(k) << ": " << quoted(v);
  out << "\n}\n";
  const std::string text = out.str();
  prepare_output_folder(path);
  TemporaryFile tmp(path);
  {
    std::ofstream file(tmp.path(), std::ios::binary);
    file << text;
    file.close();
    if (!file) throw Error(ExitCode::IoError, concat("cannot write ", path.string()));
  }
  tmp.commit();
  return text.size();
}

Attributes read_json_attributes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(ExitCode::IoError, concat("cannot read ", path.string()));
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  Attributes out;
  std::string key, value;
  for (std::size_t at = 0; at < text.size();) {
    if (text[at] != '"') {
      ++at;
      continue;
    }
    if (!read_string(text, at, key)) break;
    std::size_t next = text.find_first_not_of(" \t\r\n", at);
    if (next == std::string::npos || text[next] != ':') continue;  // a value, not a key
    if (key.rfind("kiln:", 0) != 0) continue;
    next = text.find_first_not_of(" \t\r\n", next + 1);
    if (next == std::string::npos || text[next] != '"') continue;
    at = next;
    if (!read_string(text, at, value)) break;
    out.emplace_back(key, value);
  }
  return out;
}

}  // namespace kiln::io
