// kiln bench bump: each filter on an 8192^2 height map, against the analytic derivative and
// beside a plain C++ loop of the same fourth-order stencil on every core.
#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <optional>

#include "kiln/bakers/bump/bump.h"
#include "kiln/bench/bench.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/kiln.h"

namespace kiln::bench {

namespace {

constexpr double kPi = 3.14159265358979323846;

// h = A sin(2 pi f u) cos(2 pi g v): periodic, with derivatives known in closed form.
struct Wave {
  double a = 0.05, f = 8, g = 6;
  double h(double u, double v) const { return a * std::sin(2 * kPi * f * u) * std::cos(2 * kPi * g * v); }
  double du(double u, double v) const {
    return a * 2 * kPi * f * std::cos(2 * kPi * f * u) * std::cos(2 * kPi * g * v);
  }
  double dv(double u, double v) const {
    return -a * 2 * kPi * g * std::sin(2 * kPi * f * u) * std::sin(2 * kPi * g * v);
  }
};

io::Image wave_image(int n, const Wave& w) {
  io::Image img;
  img.width = img.height = n;
  img.channels = {"Y"};
  img.pixels.resize(std::size_t(n) * n);
  parallel_rows(n, [&](int j) {
    for (int i = 0; i < n; ++i) img.at(i, j, 0) = float(w.h((i + 0.5) / n, (j + 0.5) / n));
  });
  return img;
}

// Max error of (dDdu, dDdv) against the wave over a strided sample of ~2^20 texels.
double wave_error(const io::Image& d, const Wave& w) {
  const int n = d.width, stride = std::max(1, n / 1024);
  double worst = 0;
  for (int j = 0; j < n; j += stride)
    for (int i = 0; i < n; i += stride) {
      double u = (i + 0.5) / n, v = (j + 0.5) / n;
      worst = std::max({worst, std::fabs(d.at(i, j, 0) - w.du(u, v)), std::fabs(d.at(i, j, 1) - w.dv(u, v))});
    }
  return worst;
}

// The same repeat-wrapped fourth-order stencil as compute/bump.comp, as a native loop.
void native_central4(const io::Image& h, io::Image& out) {
  const int n = h.width;
  const float su = float(n) / 12.0f, sv = float(n) / 12.0f;
  parallel_rows(n, [&](int j) {
    const float* r0 = &h.pixels[std::size_t(j) * n];
    const float* rm1 = &h.pixels[std::size_t((j + n - 1) % n) * n];
    const float* rm2 = &h.pixels[std::size_t((j + n - 2) % n) * n];
    const float* rp1 = &h.pixels[std::size_t((j + 1) % n) * n];
    const float* rp2 = &h.pixels[std::size_t((j + 2) % n) * n];
    float* o = &out.pixels[std::size_t(j) * n * 2];
    for (int i = 0; i < n; ++i) {
      const int im2 = (i + n - 2) % n, im1 = (i + n - 1) % n, ip1 = (i + 1) % n, ip2 = (i + 2) % n;
      o[2 * i] = (r0[im2] - 8 * r0[im1] + 8 * r0[ip1] - r0[ip2]) * su;
      o[2 * i + 1] = (rm2[i] - 8 * rm1[i] + 8 * rp1[i] - rp2[i]) * sv;
    }
  });
}

}  // namespace

namespace {

std::vector<BenchRow> bench_bump(Session& session, const BenchOptions& options) {
  const int n = options.quick ? 1024 : 8192;
  const Wave wave;
  const io::Image heights = wave_image(n, wave);
  const std::string workload = concat(n, "^2 height, A sin(16 pi u) cos(12 pi v)");
  gpu::Context& ctx = session.gpu();
  std::vector<BenchRow> rows;
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / concat("kiln-bench-bump-", ::getpid(), ".exr");
  for (const char* name : {"central", "central4", "sobel", "scharr", "spectral"}) {
    bakers::BumpSettings s;
    s.filter = bakers::bump_filters().value(name);
    // The spectral filter takes power-of-two sizes up to 4096: it runs on a 4096^2 map of the same wave.
    const bool smaller = s.filter == shader::FILTER_SPECTRAL && n > 4096;
    const io::Image small = smaller ? wave_image(4096, wave) : io::Image{};
    const io::Image& input = smaller ? small : heights;
    const std::string load = smaller ? concat("4096^2 height, A sin(16 pi u) cos(12 pi v)") : workload;
    const double samples = double(input.width) * input.height;
    BenchRow row{load, concat("kiln ", name)};
    std::optional<bakers::TaskResult> result;
    result.emplace(bakers::bump_from_heights(ctx, input, 0, s));  // compiles the pipeline once
    std::vector<double> walls, gpus, ends;
    for (int r = 0; r < options.repeats; ++r) {
      result.reset();
      walls.push_back(time_ms([&] { result.emplace(bakers::bump_from_heights(ctx, input, 0, s)); }));
      gpus.push_back(result->gpu_ms);
      io::ExrOptions exr;  // float, no compression: the default for float outputs
      ends.push_back(walls.back() + time_ms([&] { io::write_exr(out, result->image, exr); }));
    }
    row.gpu_ms = median(gpus);
    row.wall_ms = median(walls);
    row.msamples_per_s = samples / (row.wall_ms * 1e3);
    row.max_error = wave_error(result->image, wave);
    rows.push_back(row);
    BenchRow end{load, concat("kiln ", name, ", end to end with the EXR write")};
    end.wall_ms = median(ends);
    end.msamples_per_s = samples / (end.wall_ms * 1e3);
    end.max_error = row.max_error;
    rows.push_back(end);
  }
  std::filesystem::remove(out);

  io::Image native;
  native.width = native.height = n;
  native.channels = {"dDdu", "dDdv"};
  native.pixels.resize(std::size_t(n) * n * 2);
  native_central4(heights, native);
  std::vector<double> walls;
  for (int r = 0; r < options.repeats; ++r) walls.push_back(time_ms([&] { native_central4(heights, native); }));
  BenchRow row{workload, "C++ -O3 loop, central4, all cores"};
  row.wall_ms = median(walls);
  row.msamples_per_s = double(n) * n / (row.wall_ms * 1e3);
  row.max_error = wave_error(native, wave);
  rows.push_back(row);
  return rows;
}

}  // namespace

BenchSuite bump_bench() { return {"bump", "max error", bench_bump}; }

}  // namespace kiln::bench
