#pragma once
// `kiln bench`: each baker's run time and error side by side (not tests), as text, CSV and SVG.
#include <functional>
#include <string>
#include <vector>

namespace kiln {
class Session;
}

namespace kiln::bench {

struct BenchRow {
  std::string workload;  // "A: 4096^2 fBm, 8 octaves" ...
  std::string implementation;
  double gpu_ms = -1;         // device time (kiln only); -1 = not applicable
  double wall_ms = 0;         // median wall time
  double msamples_per_s = 0;  // samples per second / 1e6 (what a sample is, the workload says)
  double max_error = -1;      // max |result - reference| (or the bench's metric); -1 = not comparable
  std::string note;           // e.g. why a row has no figures
};

struct BenchOptions {
  int repeats = 3;
  bool quick = false;  // smaller sizes, for a smoke run
};

// One baker's benchmark: `kiln bench NAME`.
struct BenchSuite {
  std::string name;    // the baker's kind
  std::string metric;  // what BenchRow::max_error holds: "max error", "rmse", "max difference"
  std::function<std::vector<BenchRow>(Session&, const BenchOptions&)> run;
};

// Each baker's suite, defined beside its benchmark code; all_benches() lists them in --help order.
BenchSuite noise_bench();
BenchSuite bump_bench();
BenchSuite envmap_bench();
BenchSuite ibl_bench();
BenchSuite rd_bench();
BenchSuite preview_bench();
const std::vector<BenchSuite>& all_benches();

// `metric` names what BenchRow::max_error holds for these rows ("max error", "rmse").
std::string bench_table(const std::vector<BenchRow>& rows, const std::string& metric = "max error");  // Markdown
std::string bench_csv(const std::vector<BenchRow>& rows, const std::string& metric = "max error");
std::string csv_field(const std::string& text);  // quoted, inner quotes doubled (RFC 4180)
std::string bench_svg(const std::vector<BenchRow>& rows, const std::string& title,
                      const std::string& metric = "max error");  // time against error, log-log

// Median of a few timings, and the wall time of a call in milliseconds.
double median(std::vector<double> v);
double time_ms(const std::function<void()>& f);
// Runs rows [0, height) of `row` on every core, as a native CPU implementation would.
void parallel_rows(int height, const std::function<void(int)>& row);

}  // namespace kiln::bench
