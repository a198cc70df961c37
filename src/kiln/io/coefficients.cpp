#include "kiln/io/coefficients.h"

#include <charconv>
#include <fstream>
#include <sstream>

#include "kiln/core/error.h"
#include "kiln/core/json.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::io {

namespace fs = std::filesystem;

namespace {

// The shortest decimal that reads back to the same float, as a double that JSON writes so.
double shortest(float v) {
  char buf[32];
  const std::string text(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
  return std::stod(text);
}

}  // namespace

bool json_path(const fs::path& path) { return ascii_lower(path.extension().string()) == ".json"; }

std::uint64_t write_coefficients_json(const fs::path& path, const Image& c, const Attributes& attributes) {
  Json j = {{"order", c.width == 9 ? 2 : c.width == 4 ? 1 : 0}, {"coefficients", Json::array()}};
  const std::size_t nc = c.channel_count();
  for (int k = 0; k < c.width; ++k) {
    Json row = Json::array();
    for (std::size_t ch = 0; ch < nc; ++ch) row.push_back(shortest(c.pixels[k * nc + ch]));
    j["coefficients"].push_back(row);
  }
  for (const auto& [k, v] : attributes) j[k] = v;
  const std::string text = json_lines(j);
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
  const Json j = Json::parse(buffer.str(), nullptr, false);
  if (!j.is_object()) throw Error(ExitCode::IoError, concat("cannot read ", path.string(), ": not a JSON object"));
  Attributes out;  // the top object's "kiln:..." members that are strings, in the file's order
  for (const auto& [key, value] : j.items())
    if (key.rfind("kiln:", 0) == 0 && value.is_string()) out.emplace_back(key, value.get<std::string>());
  return out;
}

}  // namespace kiln::io
