// kiln bench envmap: lat-long to cube conversions at 1, 4 and 16 taps per texel, against the
// analytic environment they sample, beside the memory floor and OpenEXR's exrenvmap.
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>

#include "kiln/bakers/environment/environment.h"
#include "kiln/bench/bench.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/kiln.h"

namespace kiln::bench {

namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

// The environment of tests/gpu/test_envmap.cpp: smooth, ~20-degree detail, an HDR spot of 100;
// alpha 1. Directions in the GL frame.
std::array<double, 4> environment(double x, double y, double z) {
  const double l = std::sqrt(x * x + y * y + z * z);
  x /= l, y /= l, z /= l;
  const double sx = 0.3, sy = 0.5, sz = 0.8, sl = std::sqrt(sx * sx + sy * sy + sz * sz);
  const double base = 1 + 0.5 * x + 0.3 * y * y - 0.2 * z;
  const double detail = 0.1 * std::sin(12 * x) * std::cos(9 * y) * std::sin(7 * z + 1);
  const double spot = 100 * std::exp(((x * sx + y * sy + z * sz) / sl - 1) / 2e-3);
  return {base + detail + spot, 0.8 * base - detail + 0.5 * spot, 0.5 + 0.25 * y + 0.25 * spot, 1.0};
}

io::Image latlong_input(int w) {
  const int h = w / 2;
  io::Image img;
  img.width = w;
  img.height = h;
  img.channels = {"R", "G", "B", "A"};
  img.pixels.resize(std::size_t(w) * h * 4);
  parallel_rows(h, [&](int j) {
    const double theta = kPi * (j + 0.5) / h;
    for (int i = 0; i < w; ++i) {
      const double phi = 2 * kPi * ((i + 0.5) / w - 0.5);
      auto v = environment(std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi));
      for (int c = 0; c < 4; ++c) img.at(i, j, c) = float(v[c]);
    }
  });
  return img;
}

// RMSE of a strip of GL faces (6N x N) against the environment at texel centres, over every
// 4th texel of every 4th row (~400 K texels for 1024^2 faces).
double strip_rmse(const io::Image& strip) {
  const int n = strip.height, stride = std::max(1, n / 256);
  std::vector<double> sums(std::size_t(n), 0.0);
  parallel_rows(n, [&](int j) {
    if (j % stride) return;
    for (int f = 0; f < 6; ++f)
      for (int i = 0; i < n; i += stride) {
        const double sc = (2 * i + 1.0) / n - 1, tc = (2 * j + 1.0) / n - 1;
        const double d[6][3] = {{1, -tc, -sc}, {-1, -tc, sc}, {sc, 1, tc}, {sc, -1, -tc}, {sc, -tc, 1}, {-sc, -tc, -1}};
        auto want = environment(d[f][0], d[f][1], d[f][2]);
        for (int c = 0; c < 3; ++c) {
          const double e = strip.at(f * n + i, j, c) - want[c];
          sums[j] += e * e;
        }
      }
  });
  double total = 0;
  for (double s : sums) total += s;
  const double count = 3.0 * 6 * std::ceil(double(n) / stride) * std::ceil(double(n) / stride);
  return std::sqrt(total / count);
}

}  // namespace

namespace {

std::vector<BenchRow> bench_envmap(Session& session, const BenchOptions& options) {
  std::vector<BenchRow> rows;
  gpu::Context& ctx = session.gpu();
  const fs::path dir = fs::temp_directory_path() / concat("kiln-bench-envmap-", ::getpid());
  fs::create_directories(dir);
  const bool have_exrenvmap = std::system("command -v exrenvmap > /dev/null 2>&1") == 0;
  const std::vector<int> widths = options.quick ? std::vector<int>{1024} : std::vector<int>{4096, 8192};
  for (int w : widths) {
    const int n = w / 4;
    const io::Image input = latlong_input(w);
    const std::string workload = concat(w, "x", w / 2, " RGBA float lat-long -> 6 x ", n, "^2");
    const double texels = 6.0 * n * n;
    const bakers::EnvLayout from = bakers::latlong_layout(w, w / 2, false);
    const bakers::EnvLayout to = bakers::cube_layout(bakers::CubeLayout::Strip, n);

    // The floor: reading the input and writing the output once, at this machine's copy bandwidth.
    {
      io::Image out;
      out.pixels.resize(std::size_t(6) * n * n * 4);
      io::Pixels scratch(input.pixels.size());
      parallel_copy(scratch.data(), input.pixels.data(), input.pixels.size() * 4);  // touch the pages first
      parallel_copy(out.pixels.data(), input.pixels.data(), out.pixels.size() * 4);
      std::vector<double> t;
      for (int r = 0; r < options.repeats; ++r)
        t.push_back(time_ms([&] { parallel_copy(scratch.data(), input.pixels.data(), input.pixels.size() * 4); }) *
                        0.5 +  // a copy reads and writes: half of it is one pass over the input
                    time_ms([&] { parallel_copy(out.pixels.data(), input.pixels.data(), out.pixels.size() * 4); }) *
                        0.5);
      BenchRow floor{workload, "memory floor: read the input + write the faces once (memcpy bandwidth)"};
      floor.wall_ms = median(t);
      floor.msamples_per_s = texels / (floor.wall_ms * 1e3);
      floor.note = "(a bound, no output)";
      rows.push_back(floor);
    }

    const fs::path in_file = dir / concat("latlong", w, ".exr");
    io::write_exr(in_file, input, {});
    for (int taps : {1, 2, 4}) {
      bakers::EnvmapOptions o;
      o.taps_per_axis = taps;
      std::optional<bakers::EnvmapResult> result;
      result.emplace(bakers::convert_envmap(ctx, input, from, to, o));  // compiles the pipeline once
      std::vector<double> walls, gpus;
      for (int r = 0; r < options.repeats; ++r) {
        result.reset();
        walls.push_back(time_ms([&] { result.emplace(bakers::convert_envmap(ctx, input, from, to, o)); }));
        gpus.push_back(result->gpu_ms);
      }
      BenchRow row{workload, concat("kiln, samples ", taps * taps)};
      row.gpu_ms = median(gpus);
      row.wall_ms = median(walls);
      row.msamples_per_s = texels / (row.wall_ms * 1e3);
      row.max_error = strip_rmse(result->image);
      rows.push_back(row);

      // End to end in this process: read the EXR, convert, write half PIZ faces (warm pipeline).
      const std::string samples = concat(taps * taps);
      std::vector<double> ends;
      for (int r = 0; r < options.repeats; ++r) {
        job::Job job = oneshot_job(
            "envmap", {{"input", in_file.string()}, {"layout", "strip"}, {"samples", samples}, {"format", "half"}},
            dir / "faces.exr");
        ends.push_back(time_ms([&] { session.bake(job, {}, {.force = true}); }));
      }
      BenchRow end{workload, concat("kiln, samples ", samples, ", end to end (read EXR, convert, write half PIZ)")};
      end.wall_ms = median(ends);
      end.msamples_per_s = texels / (end.wall_ms * 1e3);
      end.max_error = row.max_error;
      rows.push_back(end);
    }

    BenchRow theirs{workload, "exrenvmap -c (5x5 tent, half; openexr convention), end to end"};
    if (have_exrenvmap) {
      const std::string cmd = concat("exrenvmap -li -c -w ", n, " ", in_file.string(), " ",
                                     (dir / "exrenvmap.exr").string(), " > /dev/null 2>&1");
      std::vector<double> t;
      for (int r = 0; r < std::min(options.repeats, 2); ++r)
        t.push_back(time_ms([&] {
          if (std::system(cmd.c_str()) != 0) throw Error(ExitCode::DeviceFailure, concat("bench: failed: ", cmd));
        }));
      theirs.wall_ms = median(t);
      theirs.msamples_per_s = texels / (theirs.wall_ms * 1e3);
      theirs.note = "n/a (other convention)";
    } else {
      theirs.note = "not installed (Debian package openexr)";
    }
    rows.push_back(theirs);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return rows;
}

}  // namespace

BenchSuite envmap_bench() { return {"envmap", "rmse", bench_envmap}; }

}  // namespace kiln::bench
