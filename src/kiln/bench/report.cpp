#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "kiln/bench/bench.h"
#include "kiln/core/text.h"

namespace kiln::bench {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double time_ms(const std::function<void()>& f) {
  auto t = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

void parallel_rows(int height, const std::function<void(int)>& row) {
  unsigned n = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < n; ++t)
    pool.emplace_back([&, t] {
      for (int j = static_cast<int>(t); j < height; j += static_cast<int>(n)) row(j);
    });
  for (auto& th : pool) th.join();
}

std::string bench_table(const std::vector<BenchRow>& rows, const std::string& metric) {
  std::string s = concat("| workload | implementation | device ms | wall ms | Msamples/s | ", metric, " |\n",
                         "|---|---|---:|---:|---:|---:|\n");
  char buf[512], device[32], error[96];
  for (const auto& r : rows) {
    std::snprintf(device, sizeof device, r.gpu_ms < 0 ? "-" : "%.1f", r.gpu_ms);
    const bool kiln_row = r.implementation.rfind("kiln", 0) == 0;
    std::snprintf(error, sizeof error, r.max_error >= 0 ? "%.2e" : kiln_row ? "-" : "n/a (other noise)", r.max_error);
    if (r.max_error < 0 && !r.note.empty()) std::snprintf(error, sizeof error, "%s", r.note.c_str());
    std::snprintf(buf, sizeof buf, "| %s | %s | %s | %.1f | %.0f | %s |\n", r.workload.c_str(),
                  r.implementation.c_str(), device, r.wall_ms, r.msamples_per_s, error);
    s += buf;
  }
  return s;
}

std::string csv_field(const std::string& text) {
  std::string s = "\"";
  for (char c : text) s += c == '"' ? std::string("\"\"") : std::string(1, c);
  return s + "\"";
}

std::string bench_csv(const std::vector<BenchRow>& rows, const std::string& metric) {
  std::string s = concat("workload,implementation,gpu_ms,wall_ms,msamples_per_s,",
                         metric == "max error" ? "max_error" : metric, "\n");
  // 6 significant digits; an empty field where the table shows "-" or "n/a" (a -1 would average).
  auto number = [](double v) {
    if (v < 0) return std::string();
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return std::string(buf);
  };
  for (const auto& r : rows)
    s += concat(csv_field(r.workload), ",", csv_field(r.implementation), ",", number(r.gpu_ms), ",", number(r.wall_ms),
                ",", number(r.msamples_per_s), ",", number(r.max_error), "\n");
  return s;
}

std::string bench_svg(const std::vector<BenchRow>& rows, const std::string& title, const std::string& metric) {
  // Wall time (log x) against max error (log y). Libraries without a comparable error sit on the
  // bottom axis, marked as such.
  const double W = 720, H = 420, L = 70, R = 20, T = 30, B = 60;
  std::vector<BenchRow> timed;  // rows that did not run have no point on a log axis
  for (const auto& r : rows)
    if (r.wall_ms > 0) timed.push_back(r);
  if (timed.empty()) return "<svg xmlns=\"http://www.w3.org/2000/svg\"/>\n";
  double tmin = 1e300, tmax = 0;
  for (const auto& r : timed) tmin = std::min(tmin, r.wall_ms), tmax = std::max(tmax, r.wall_ms);
  double lt0 = std::floor(std::log10(tmin)), lt1 = std::ceil(std::log10(tmax));
  if (lt1 <= lt0) lt1 = lt0 + 1;
  const double le0 = -9, le1 = -4;
  auto X = [&](double ms) { return L + (std::log10(ms) - lt0) / (lt1 - lt0) * (W - L - R); };
  auto Y = [&](double e) { return T + (le1 - std::log10(std::max(e, 1e-9))) / (le1 - le0) * (H - T - B); };
  std::string s = concat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", W, "\" height=\"", H,
      "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
  s += concat("<text x=\"", L, "\" y=\"18\" font-size=\"13\">", title, ": wall time against ", metric, "</text>\n");
  for (double lt = lt0; lt <= lt1; ++lt)
    s += concat("<line x1=\"", X(std::pow(10, lt)), "\" y1=\"", T, "\" x2=\"", X(std::pow(10, lt)), "\" y2=\"", H - B,
                "\" stroke=\"#ddd\"/><text x=\"", X(std::pow(10, lt)), "\" y=\"", H - B + 14,
                "\" text-anchor=\"middle\">", std::pow(10, lt), " ms</text>\n");
  for (double le = le0; le <= le1; ++le)
    s += concat("<line x1=\"", L, "\" y1=\"", Y(std::pow(10, le)), "\" x2=\"", W - R, "\" y2=\"", Y(std::pow(10, le)),
                "\" stroke=\"#ddd\"/><text x=\"", L - 4, "\" y=\"", Y(std::pow(10, le)) + 4,
                "\" text-anchor=\"end\">1e", le, "</text>\n");
  s += concat("<text x=\"", (W + L) / 2, "\" y=\"", H - 20, "\" text-anchor=\"middle\">wall time (ms, log)</text>\n");
  int n = 0;
  for (const auto& r : timed) {
    bool comparable = r.max_error >= 0;
    double x = X(r.wall_ms), y = comparable ? Y(r.max_error) : H - B;
    const char* colour = r.workload.rfind("A", 0) == 0 ? "#c0392b" : "#2471a3";
    s += concat("<circle cx=\"", x, "\" cy=\"", y, "\" r=\"4\" fill=\"", comparable ? colour : "none", "\" stroke=\"",
                colour, "\"/><text x=\"", x + 6, "\" y=\"", y - 6 - 11 * (n++ % 2), "\">", r.workload.substr(0, 1), " ",
                r.implementation, comparable ? "" : " (other noise)", "</text>\n");
  }
  return s + "</svg>\n";
}

const std::vector<BenchSuite>& all_benches() {
  static const std::vector<BenchSuite> suites = {noise_bench(), bump_bench(), envmap_bench(),
                                                 ibl_bench(),   rd_bench(),   preview_bench()};
  return suites;
}

}  // namespace kiln::bench
