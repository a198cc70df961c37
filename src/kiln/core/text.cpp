#include "kiln/core/text.h"

#include "kiln/core/error.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace kiln {

std::string format_double(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string nearest(std::string_view word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = ~std::size_t(0);
  for (const auto& c : candidates) {
    std::size_t d = edit_distance(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  // A typo is at most a third of the word away; beyond that a suggestion only confuses.
  return best_d <= std::max<std::size_t>(2, word.size() / 3) ? best : std::string();
}

std::vector<std::string> split(std::string_view s, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    std::size_t p = s.find(sep, start);
    out.emplace_back(s.substr(start, p == std::string_view::npos ? s.npos : p - start));
    if (p == std::string_view::npos) break;
    start = p + 1;
  }
  return out;
}

std::string trim(std::string_view s) {
  std::size_t b = s.find_first_not_of(" \t\r\n");
  if (b == s.npos) return {};
  std::size_t e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

std::string human_bytes(double bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int u = 0;
  while (bytes >= 1024.0 && u < 4) bytes /= 1024.0, ++u;
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", bytes, units[u]);
  return buf;
}

namespace {
std::string bytes_with(double bytes, int decimals) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int u = 0;
  while (bytes >= 1024.0 && u < 4) bytes /= 1024.0, ++u;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f %s", u == 0 ? 0 : decimals, bytes, units[u]);
  return buf;
}
}  // namespace

std::pair<std::string, std::string> human_bytes_apart(double a, double b) {
  for (int decimals = 1; decimals <= 4; ++decimals)
    if (bytes_with(a, decimals) != bytes_with(b, decimals)) return {bytes_with(a, decimals), bytes_with(b, decimals)};
  if (a == b) return {human_bytes(a), human_bytes(b)};
  return {concat(human_bytes(a), " (", std::uint64_t(a), " bytes)"),
          concat(human_bytes(b), " (", std::uint64_t(b), " bytes)")};
}

std::string format_fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::uint64_t parse_bytes(const std::string& option, const std::string& text) {
  const std::string t = trim(text);
  auto refuse = [&](const std::string& why) {
    return Error(ExitCode::BadUsage,
                 concat(option, option.ends_with('=') ? "'" : " ", text, option.ends_with('=') ? "'" : "", ": ", why));
  };
  // A decimal number as people write one ("512", "1.5"): not stod's hex, exponents or infinities.
  std::size_t end = 0;
  while (end < t.size() && std::isdigit((unsigned char)t[end])) ++end;
  if (end > 0 && end + 1 < t.size() && t[end] == '.' && std::isdigit((unsigned char)t[end + 1]))
    for (++end; end < t.size() && std::isdigit((unsigned char)t[end]);) ++end;
  if (end == 0) throw refuse("expected a number and a unit, such as 512MiB, 1.5GiB or 8GiB");
  const double v = std::stod(t.substr(0, end));
  const std::string unit = trim(t.substr(end));
  double mult = 0;
  if (unit.empty() || unit == "B")
    mult = 1;
  else if (unit == "K" || unit == "KiB" || unit == "k")
    mult = 1024.0;
  else if (unit == "M" || unit == "MiB")
    mult = 1024.0 * 1024;
  else if (unit == "G" || unit == "GiB")
    mult = 1024.0 * 1024 * 1024;
  else if (unit == "T" || unit == "TiB")
    mult = 1024.0 * 1024 * 1024 * 1024;
  else if (unit == "KB")
    mult = 1e3;
  else if (unit == "MB")
    mult = 1e6;
  else if (unit == "GB")
    mult = 1e9;
  else if (unit == "TB")
    mult = 1e12;
  if (mult == 0)
    throw refuse(concat("unknown unit '", unit, "' (B, K or KiB, M or MiB, G or GiB, T or TiB, KB, MB, GB, TB)"));
  // Under one byte ("0.5") would be 0, which means "no bound" where sizes bound things.
  if (mult == 1 && v != std::floor(v)) throw refuse("a fraction of a byte");
  if (!(v * mult >= 1)) throw refuse("under one byte");
  if (v * mult >= 0x1p63) throw refuse("2^63 bytes or more");
  return static_cast<std::uint64_t>(v * mult);
}

}  // namespace kiln
