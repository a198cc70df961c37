#include "kiln/core/json.h"

namespace kiln {

namespace {

// ": " and ", " between the parts, as the reports have always been written.
void one_line(const Json& v, std::string& out) {
  if (v.is_object()) {
    out += '{';
    bool first = true;
    for (const auto& [key, member] : v.items()) {
      out += first ? "" : ", ";
      first = false;
      out += Json(key).dump();
      out += ": ";
      one_line(member, out);
    }
    out += '}';
  } else if (v.is_array()) {
    out += '[';
    for (std::size_t i = 0; i < v.size(); ++i) {
      out += i ? ", " : "";
      one_line(v[i], out);
    }
    out += ']';
  } else {
    out += v.dump();
  }
}

}  // namespace

std::string json_line(const Json& value) {
  std::string out;
  one_line(value, out);
  return out;
}

std::string json_lines(const Json& value) {
  if (!value.is_object() && !value.is_array()) return value.dump() + "\n";
  std::string out;
  auto element = [&](const Json& v, const char* indent) {
    const bool rows = v.is_array() && !v.empty() && (v[0].is_object() || v[0].is_array());
    if (!rows) return one_line(v, out);
    out += "[";
    for (std::size_t i = 0; i < v.size(); ++i) {
      out += i ? ",\n" : "\n";
      out += indent;
      out += "  ";
      one_line(v[i], out);
    }
    out += "\n";
    out += indent;
    out += "]";
  };
  if (value.is_array()) {  // a list of rows (kiln devices)
    out += "[";
    for (std::size_t i = 0; i < value.size(); ++i) {
      out += i ? ",\n  " : "\n  ";
      one_line(value[i], out);
    }
    return out + (value.empty() ? "]\n" : "\n]\n");
  }
  out += "{";
  bool first = true;
  for (const auto& [key, member] : value.items()) {
    out += first ? "\n  " : ",\n  ";
    first = false;
    out += Json(key).dump();
    out += ": ";
    element(member, "  ");
  }
  return out + (first ? "}\n" : "\n}\n");
}

}  // namespace kiln
