#include "kiln/plan/recipe.h"

#include <algorithm>
#include <filesystem>

#include "kiln/core/hash.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"

namespace kiln::plan {

namespace {

std::string quoted(const std::string& text) {
  job::Value v;
  v.text = text;
  return v.canonical();  // a String's canonical form: quoted and escaped
}

// A held image's size, channels and pixels, as a file's digest stands for its content.
std::string hash_image(const io::Image& image) {
  Hasher h;
  h.update(concat(image.width, "x", image.height));
  for (const auto& c : image.channels) h.update(concat(" ", c));
  h.update(image.pixels.data(), image.pixels.size() * sizeof(float));
  return h.hex();
}

// An output path as what it makes, not where: its placeholders, in order, and its extension
// ("sky_{face}.exr" and "out/{face}/b.exr" are "{face}.exr"), which choose a layout or a format.
std::string output_form(const std::string& path) {
  const std::string& name = path;  // the whole path: a folder's {face} makes six files too
  std::string form;
  for (std::size_t at = 0; at < name.size();) {
    std::size_t next = std::string::npos, length = 0;
    for (std::string_view p : job::kPlaceholders)
      if (auto found = name.find(p, at); found < next) next = found, length = p.size();
    if (next == std::string::npos) break;
    form += name.substr(next, length);
    at = next + length;
  }
  return form + std::filesystem::path(path).extension().string();
}

// A file input by its name alone: its folder, like the output's name and folder, changes no byte
// of what is baked, and its content is in the recipe by hash.
std::string file_name(const std::filesystem::path& path) { return path.filename().generic_string(); }

std::string recipe_from(const job::Job& job, const job::Entry& e) {
  std::string s = concat("[bake.", e.name, "]\n");
  for (const auto& [key, setting] : e.settings) {
    const job::Value& v = setting.value;
    std::string value = v.canonical();
    if (key == "output" || key == "export")
      value = quoted(output_form(v.text));
    else if (v.type == job::ValueType::Input && !v.word && !job.find(v.text) && !job.held_image(e, key))
      value = quoted(file_name(job.input_path(e, key)));
    s += concat(key, " = ", value, "\n");
  }
  for (const auto& in : e.inputs) s += recipe_from(job, *job.find(in));
  for (const auto& [key, files] : job.file_inputs(e))
    for (const auto& path : files)
      s += concat("# bake.", e.name, ".", key, " ", file_name(path), ": ", kHashName, " ", hash_file(path.string()),
                  "\n");
  for (const auto& [key, setting] : e.settings)
    if (const io::Image* held = setting.value.type == job::ValueType::Input ? job.held_image(e, key) : nullptr)
      s += concat("# bake.", e.name, ".", key, " ", setting.value.text, ": ", kHashName, " ", hash_image(*held), "\n");
  return s;
}

}  // namespace

std::string entry_recipe(const job::Job& job, const job::Entry& e) { return recipe_from(job, e); }

std::string stamped_recipe(const job::Job& job, const job::Entry& e, const std::string& device) {
  return concat(entry_recipe(job, e), "# kiln ", kVersion, " on ", device, "\n");
}

std::string change_reason(const std::string& old_recipe, const std::string& new_recipe, const std::string& name) {
  const auto a = split(old_recipe, '\n'), b = split(new_recipe, '\n');
  // A new version of kiln (or another device) rebakes everything, whatever else its recipes change.
  const auto stamp = [](const std::vector<std::string>& lines) {
    for (const auto& line : lines)
      if (line.rfind("# kiln ", 0) == 0) return line;
    return std::string();
  };
  if (stamp(a) != stamp(b)) return "kiln's version or device changed";
  std::string section;
  for (std::size_t i = 0; i < std::max(a.size(), b.size()); ++i) {
    const std::string& line = i < b.size() ? b[i] : a[i];
    if (!line.empty() && line[0] == '[') section = line.substr(1, line.find(']') - 1);
    if (i < a.size() && i < b.size() && a[i] == b[i]) continue;
    if (line.rfind("# kiln ", 0) == 0) return "kiln's version or device changed";
    if (line.rfind("# bake.", 0) == 0) {  // "# bake.NAME.KEY PATH: HASHNAME DIGEST"
      const auto space = line.find(' ', 2), colon = line.rfind(": ");
      return concat("input ", line.substr(space + 1, colon - space - 1), " changed");
    }
    const std::string entry = section.rfind("bake.", 0) == 0 ? section.substr(5) : section;
    if (entry != name) return concat("entry ", entry, " changed");
    const auto eq = line.find(" = ");
    return eq == std::string::npos ? "its recipe changed" : concat("key ", line.substr(0, eq), " changed");
  }
  return "its recipe hash differs";
}

}  // namespace kiln::plan
