#pragma once
// Small text helpers shared by the job parser, the CLI and the reports.
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kiln {

// Concatenates its arguments with operator<< (doubles at full round-trip precision).
template <typename... Args>
std::string concat(const Args&... args) {
  std::ostringstream s;
  s.precision(17);
  (s << ... << args);
  return s.str();
}

// Shortest decimal form that reads back to the same double ("0.5", "8", "1e-07").
std::string format_double(double v);

// Levenshtein distance, for "did you mean" suggestions.
std::size_t edit_distance(std::string_view a, std::string_view b);

// The candidate nearest to `word`, or "" when none is close enough to be a plausible typo.
std::string nearest(std::string_view word, const std::vector<std::string>& candidates);

std::vector<std::string> split(std::string_view s, char sep);
std::string trim(std::string_view s);
// A-Z to a-z: file extensions compared in any case (inline: the OpenImageIO module links no kiln code).
inline std::string ascii_lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return out;
}
std::string human_bytes(double bytes);  // "1.5 MiB"
// Two sizes to compare in one message ("needs A, over the budget of B"), each with as many digits
// as they need to differ (up to 4 decimals, then their exact bytes too).
std::pair<std::string, std::string> human_bytes_apart(double a, double b);
std::string format_fixed(double v, int decimals = 3);  // "12.500": timings in reports
// "512MiB", "2G", "1000000" -> bytes; exit 1 naming the option on anything else.
std::uint64_t parse_bytes(const std::string& option, const std::string& text);

}  // namespace kiln
