#include "kiln/job/schema.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "kiln/core/formats.h"
#include "kiln/core/text.h"

namespace kiln::job {

namespace {

// Why a value is refused, without its location; empty when it is accepted.
using Refusal = std::optional<std::string>;

std::string quote(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string range_text(const KeyDef& k) {
  auto num = [](double v) { return format_double(v); };
  bool lo = std::isfinite(k.min), hi = std::isfinite(k.max);
  if (lo && hi) return concat(num(k.min), "..", num(k.max));
  if (lo) return concat(">= ", num(k.min));
  if (hi) return concat("<= ", num(k.max));
  return "";
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

Refusal check_range(const KeyDef& k, double v) {
  if (!std::isfinite(v)) return concat("must be a finite number (got ", format_double(v), ")");
  if (v < k.min || v > k.max) return concat("must be ", k.allowed(), " (got ", format_double(v), ")");
  return std::nullopt;
}

bool parse_double(std::string_view s, double& out) {
  std::string t = trim(s);
  if (t.empty()) return false;
  const char* b = t.data();
  if (*b == '+') ++b;
  auto r = std::from_chars(b, t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

bool parse_integer(std::string_view s, double& out) {
  std::string t = trim(s);
  long long v = 0;
  const char* b = t.data();
  if (!t.empty() && *b == '+') ++b;
  auto r = std::from_chars(b, t.data() + t.size(), v);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size() || t.empty()) return false;
  out = static_cast<double>(v);
  return std::fabs(out) <= 9007199254740992.0;  // exact in a double
}

// Shared by both front ends once the raw components are known.
Refusal finish_numbers(const KeyDef& k, std::vector<double> nums, Value& out) {
  out.type = k.type;
  if (k.type == ValueType::Size) {
    if (nums.size() == 1) nums.push_back(nums[0]);
    if (nums.size() != 2) return concat("must be N or W,H (got ", nums.size(), " numbers)");
  } else if (k.type == ValueType::Vector) {
    if (nums.empty() || int(nums.size()) > k.max_len)
      return concat("takes 1 to ", k.max_len, " numbers (got ", nums.size(), ")");
    // One value stands for all; a part of them (two of R,G,B) is more likely a slip than a wish.
    if (std::isnan(k.pad) && nums.size() != 1 && int(nums.size()) != k.max_len)
      return concat("takes 1 number (for all) or ", k.max_len, " numbers (got ", nums.size(), ")");
    while (int(nums.size()) < k.max_len && !std::isinf(k.pad)) nums.push_back(std::isnan(k.pad) ? nums.back() : k.pad);
  }
  for (double v : nums)
    if (auto e = check_range(k, v)) return e;
  out.numbers = std::move(nums);
  return std::nullopt;
}

Refusal finish_words(const KeyDef& k, std::vector<std::string> words, Value& out) {
  if (words.empty() || int(words.size()) > k.max_len)
    return concat("takes 1 to ", k.max_len, " of ", join(k.choices, " | "), " (got ", words.size(), ")");
  for (const auto& w : words) {
    if (std::find(k.choices.begin(), k.choices.end(), w) == k.choices.end()) {
      std::string near = nearest(w, k.choices);
      return concat("must be ", k.allowed(), " (got '", w, "')",
                    near.empty() ? "" : concat("; did you mean '", near, "'?"));
    }
  }
  while (int(words.size()) < k.max_len) words.push_back(words.back());
  out.type = k.type;
  out.words = std::move(words);
  return std::nullopt;
}

Refusal finish_names(const KeyDef& k, std::vector<std::string> names, Value& out) {
  if (names.empty() || int(names.size()) > k.max_len)
    return concat("takes 1 to ", k.max_len, " names (got ", names.size(), ")");
  for (const auto& n : names)
    if (n.empty()) return "takes names, and an empty one names nothing";
  out.type = k.type;
  out.words = std::move(names);
  return std::nullopt;
}

Refusal check_choice(const KeyDef& k, const std::string& s, Value& out) {
  for (const auto& c : k.choices)
    if (c == s) {
      out.type = k.type;
      out.text = s;
      return std::nullopt;
    }
  std::string near = nearest(s, k.choices);
  return concat("must be ", k.allowed(), " (got '", s, "')",
                near.empty() ? "" : concat("; did you mean '", near, "'?"));
}

}  // namespace

std::string Value::canonical() const {
  switch (type) {
    case ValueType::Int: return concat(static_cast<long long>(numbers.at(0)));
    case ValueType::Number: return format_double(numbers.at(0));
    case ValueType::Bool: return numbers.at(0) != 0 ? "true" : "false";
    case ValueType::WordOrInt: return text.empty() ? concat(static_cast<long long>(numbers.at(0))) : quote(text);
    case ValueType::Size:
      return concat("[", static_cast<long long>(numbers.at(0)), ", ", static_cast<long long>(numbers.at(1)), "]");
    case ValueType::Vector: {
      std::string s = "[";
      for (std::size_t i = 0; i < numbers.size(); ++i) s += (i ? ", " : "") + format_double(numbers[i]);
      return s + "]";
    }
    case ValueType::Words:
    case ValueType::Names: {
      std::string s = "[";
      for (std::size_t i = 0; i < words.size(); ++i) s += (i ? ", " : "") + quote(words[i]);
      return s + "]";
    }
    case ValueType::NameOrIndex: return text.empty() ? concat(static_cast<long long>(numbers.at(0))) : quote(text);
    default: return quote(text);
  }
}

std::string KeyDef::allowed() const {
  switch (type) {
    case ValueType::Int: return concat("an integer ", range_text(*this));
    case ValueType::Number: return concat("a number ", range_text(*this));
    case ValueType::Bool: return "true or false";
    case ValueType::Enum: return concat("one of ", join(choices, " | "));
    case ValueType::String: return "a string";
    case ValueType::Input:
      return choices.empty() ? "an entry name or an image path"
                             : concat(join(choices, " | "), ", an entry name or an image path");
    case ValueType::Words: return concat("1 to ", max_len, " of ", join(choices, " | "));
    case ValueType::Size: return concat("N or W,H with integers ", range_text(*this));
    case ValueType::Vector:
      return std::isnan(pad) && max_len > 2 ? concat("1 or ", max_len, " numbers ", range_text(*this))
                                            : concat("1 to ", max_len, " numbers ", range_text(*this));
    case ValueType::WordOrInt: return concat("\"", choices.at(0), "\" or an integer ", range_text(*this));
    case ValueType::Names: return concat("1 to ", max_len, " names");
    case ValueType::NameOrIndex: return concat("a name or an index ", range_text(*this));
  }
  return "";
}

namespace {

Refusal read_text(const KeyDef& k, std::string_view raw, Value& out) {
  std::string text = trim(raw);
  // A word written as in TOML, quotes and all (--set 'a.permutation="reference"').
  const bool word_key = k.type == ValueType::String || k.type == ValueType::Input || k.type == ValueType::Enum ||
                        k.type == ValueType::WordOrInt || k.type == ValueType::NameOrIndex;
  if (word_key && text.size() >= 2 && text.front() == '"' && text.back() == '"') text = text.substr(1, text.size() - 2);
  out = Value{};
  out.type = k.type;
  switch (k.type) {
    case ValueType::Int: {
      double v;
      if (!parse_integer(text, v)) return concat("must be ", k.allowed(), " (got '", text, "')");
      return finish_numbers(k, {v}, out);
    }
    case ValueType::Number: {
      double v;
      if (!parse_double(text, v)) return concat("must be ", k.allowed(), " (got '", text, "')");
      return finish_numbers(k, {v}, out);
    }
    case ValueType::Bool: {
      if (text == "true" || text == "1" || text == "yes" || text == "on")
        out.numbers = {1};
      else if (text == "false" || text == "0" || text == "no" || text == "off")
        out.numbers = {0};
      else
        return concat("must be true or false (got '", text, "')");
      return std::nullopt;
    }
    case ValueType::Enum: return check_choice(k, text, out);
    case ValueType::String:
    case ValueType::Input:
      if (text.empty()) return "must not be empty";
      out.text = text;
      out.word = k.type == ValueType::Input && std::find(k.choices.begin(), k.choices.end(), text) != k.choices.end();
      return std::nullopt;
    case ValueType::Size:
    case ValueType::Vector: {
      std::string t = trim(text);
      if (t.size() >= 2 && t.front() == '[' && t.back() == ']') t = t.substr(1, t.size() - 2);  // as in TOML
      if (k.type == ValueType::Size)
        for (char& c : t)
          if (c == 'x' || c == 'X') c = ',';
      std::vector<double> nums;
      for (const auto& part : split(t, ',')) {
        double v;
        bool ok = k.type == ValueType::Size ? parse_integer(part, v) : parse_double(part, v);
        if (!ok) return concat("must be ", k.allowed(), " (got '", text, "')");
        nums.push_back(v);
      }
      return finish_numbers(k, std::move(nums), out);
    }
    case ValueType::Words:
    case ValueType::Names: {
      std::vector<std::string> words;
      std::string t = trim(text);
      if (t.size() >= 2 && t.front() == '[' && t.back() == ']') t = t.substr(1, t.size() - 2);  // as in TOML
      for (const auto& w : split(t, ',')) {
        std::string word = trim(w);
        if (word.size() >= 2 && word.front() == '"' && word.back() == '"') word = word.substr(1, word.size() - 2);
        words.push_back(word);
      }
      return k.type == ValueType::Names ? finish_names(k, std::move(words), out)
                                        : finish_words(k, std::move(words), out);
    }
    case ValueType::NameOrIndex: {
      double v;
      if (parse_integer(text, v)) return finish_numbers(k, {v}, out);
      if (text.empty()) return "must not be empty";
      out.text = text;
      return std::nullopt;
    }
    case ValueType::WordOrInt: {
      if (text == k.choices.at(0)) {
        out.text = text;
        return std::nullopt;
      }
      double v;
      if (!parse_integer(text, v)) return concat("must be ", k.allowed(), " (got '", text, "')");
      return finish_numbers(k, {v}, out);
    }
  }
  return "unsupported key type";
}

Refusal read_toml(const KeyDef& k, const toml::node& node, Value& out) {
  out = Value{};
  out.type = k.type;
  auto type_name = [&]() -> std::string {
    switch (node.type()) {
      case toml::node_type::string: return "a string";
      case toml::node_type::integer: return "an integer";
      case toml::node_type::floating_point: return "a float";
      case toml::node_type::boolean: return "a boolean";
      case toml::node_type::array: return "an array";
      case toml::node_type::table: return "a table";
      default: return "a date or time";
    }
  };
  auto wrong = [&] { return concat("must be ", k.allowed(), " (got ", type_name(), ")"); };
  auto number_of = [&](const toml::node& n, bool integer, double& v) -> bool {
    if (auto i = n.as_integer()) {
      v = static_cast<double>(i->get());
      return true;
    }
    if (auto f = n.as_floating_point(); f && !integer) {
      v = f->get();
      return true;
    }
    return false;
  };
  switch (k.type) {
    case ValueType::Int: {
      double v;
      if (!number_of(node, true, v)) return wrong();
      return finish_numbers(k, {v}, out);
    }
    case ValueType::Number: {
      double v;
      if (!number_of(node, false, v)) return wrong();
      return finish_numbers(k, {v}, out);
    }
    case ValueType::Bool:
      if (auto b = node.as_boolean()) {
        out.numbers = {b->get() ? 1.0 : 0.0};
        return std::nullopt;
      }
      return wrong();
    case ValueType::Enum:
      if (auto s = node.as_string()) return check_choice(k, s->get(), out);
      return wrong();
    case ValueType::String:
    case ValueType::Input:
      if (auto s = node.as_string()) {
        if (s->get().empty()) return "must not be empty";
        out.text = s->get();
        out.word =
            k.type == ValueType::Input && std::find(k.choices.begin(), k.choices.end(), out.text) != k.choices.end();
        return std::nullopt;
      }
      return wrong();
    case ValueType::Size:
    case ValueType::Vector: {
      const bool integer = k.type == ValueType::Size;
      std::vector<double> nums;
      double v;
      if (number_of(node, integer, v)) {
        nums.push_back(v);
      } else if (auto arr = node.as_array()) {
        for (const auto& el : *arr) {
          if (!number_of(el, integer, v)) return wrong();
          nums.push_back(v);
        }
      } else {
        return wrong();
      }
      return finish_numbers(k, std::move(nums), out);
    }
    case ValueType::Words:
    case ValueType::Names: {
      std::vector<std::string> words;
      if (auto s = node.as_string()) {
        words.push_back(s->get());
      } else if (auto arr = node.as_array()) {
        for (const auto& el : *arr) {
          auto w = el.as_string();
          if (!w) return wrong();
          words.push_back(w->get());
        }
      } else {
        return wrong();
      }
      return k.type == ValueType::Names ? finish_names(k, std::move(words), out)
                                        : finish_words(k, std::move(words), out);
    }
    case ValueType::NameOrIndex: {
      if (auto s = node.as_string()) {  // spaces around a name are dropped, as a flag's are
        if (trim(s->get()).empty()) return "must not be empty";
        out.text = trim(s->get());
        return std::nullopt;
      }
      double v;
      if (!number_of(node, true, v)) return wrong();
      return finish_numbers(k, {v}, out);
    }
    case ValueType::WordOrInt: {
      if (auto s = node.as_string()) {
        if (s->get() == k.choices.at(0)) {
          out.text = s->get();
          return std::nullopt;
        }
        return concat("must be ", k.allowed(), " (got '", s->get(), "')");
      }
      double v;
      if (!number_of(node, true, v)) return wrong();
      return finish_numbers(k, {v}, out);
    }
  }
  return "unsupported key type";
}

}  // namespace

Parsed parse_text(const KeyDef& key, std::string_view text) {
  Parsed p;
  if (Refusal why = read_text(key, text, p.value)) p.error = *why;
  return p;
}

Parsed parse_toml(const KeyDef& key, const toml::node& node) {
  Parsed p;
  if (Refusal why = read_toml(key, node, p.value)) p.error = *why;
  return p;
}

namespace {

// Shared by entries and the [job] table, which gives every entry its defaults.
KeyDef format_key() {
  return {.name = "format",
          .type = ValueType::Enum,
          .help = "pixel type of the output EXR",
          .default_text = "float",
          .choices = pixel_types().words()};
}

KeyDef compression_key() {
  return {.name = "compression",
          .type = ValueType::Enum,
          .help = "EXR compression; auto = none for float (zip saves ~5% at ~5x the time), piz for half",
          .default_text = "auto",
          .choices = compressions().words()};
}

}  // namespace

std::vector<KeyDef> kind_keys(const KindSchema& schema) {
  std::vector<KeyDef> keys = {
      {.name = "kind", .type = ValueType::String, .help = "what this entry bakes"},
      {.name = "output",
       .type = ValueType::String,
       .help = "output EXR path, relative to output_dir; an entry without one is an intermediate"},
      format_key(),
      compression_key(),
  };
  keys.insert(keys.end(), schema.keys.begin(), schema.keys.end());
  return keys;
}

const std::vector<KeyDef>& job_table_keys() {
  static const std::vector<KeyDef> keys = {
      {.name = "output_dir",
       .type = ValueType::String,
       .help = "folder for outputs, relative to the job file",
       .default_text = "."},
      format_key(),
      compression_key(),
  };
  return keys;
}

std::vector<KeyDef> export_keys(const std::string& what, int default_bits) {
  return {
      {.name = "export",
       .type = ValueType::String,
       .help = concat("also write ", what, "; a .png or .tif path, relative to output_dir")},
      {.name = "export_bits",
       .type = ValueType::Int,
       .help = "bits per channel of the export: 8 or 16 (values are rounded, not truncated)",
       .default_text = concat(default_bits),
       .min = 8,
       .max = 16},
  };
}

const KeyDef* find_key(const std::vector<KeyDef>& keys, std::string_view name) {
  for (const auto& k : keys)
    if (k.name == name) return &k;
  return nullptr;
}

std::string suggest(std::string_view name, const std::vector<KeyDef>& keys) {
  std::vector<std::string> names;
  for (const auto& k : keys) names.push_back(k.name);
  std::string near = nearest(name, names);
  return near.empty() ? concat("; valid keys: ", join(names, ", ")) : concat(" (did you mean '", near, "'?)");
}

}  // namespace kiln::job
