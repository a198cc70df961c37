#pragma once
// `kiln bench noise`: run time and error side by side, kiln's kernel against CPU noise libraries.
#include <string>
#include <vector>

namespace kiln {
class Session;
}

namespace kiln::bench {

struct BenchRow {
  std::string workload;     // "A: 4096^2 fBm 8 octaves" ...
  std::string implementation;
  double gpu_ms = -1;       // device time (kiln only); -1 = not applicable
  double wall_ms = 0;       // median wall time of the bake (host side, no EXR write)
  double msamples_per_s = 0;  // texel-octave evaluations per second / 1e6
  double max_error = -1;    // max |kiln - double reference| over a sample of texels; -1 = not comparable
};

struct BenchOptions {
  int repeats = 3;
  bool quick = false;  // smaller sizes, for a smoke run
};

std::vector<BenchRow> bench_noise(Session& session, const BenchOptions& options);

std::string bench_table(const std::vector<BenchRow>& rows);  // aligned text
std::string bench_csv(const std::vector<BenchRow>& rows);
std::string bench_svg(const std::vector<BenchRow>& rows);   // time against error, log-log

}  // namespace kiln::bench
