#include "kiln/bench/noise_bench.h"

#define STB_PERLIN_IMPLEMENTATION
#include <stb/stb_perlin.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <unistd.h>

#include <filesystem>
#include <glm/gtc/noise.hpp>
#include <thread>

#include "kiln/bakers/noise.h"
#include "kiln/bakers/noise_reference.h"
#include "kiln/core/text.h"
#include "kiln/kiln.h"

namespace kiln::bench {

namespace {

using bakers::NoiseSettings;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double time_ms(F&& f) {
  auto t = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// Runs rows [0, height) of `row` on every core, as a native CPU library would be used.
void parallel_rows(int height, const std::function<void(int)>& row) {
  unsigned n = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < n; ++t)
    pool.emplace_back([&, t] {
      for (int j = static_cast<int>(t); j < height; j += static_cast<int>(n)) row(j);
    });
  for (auto& th : pool) th.join();
}

double max_error_vs_reference(const NoiseSettings& s, const io::Pixels& pixels) {
  // A strided sample of about 2^18 texels keeps the double reference to a fraction of a second.
  const int stride = std::max(1, static_cast<int>(std::sqrt(double(s.width) * s.height / 262144.0)));
  const int channels = s.derivatives ? 3 : 1;
  double worst = 0;
  for (int j = 0; j < s.height; j += stride)
    for (int i = 0; i < s.width; i += stride) {
      double ref = bakers::reference_texel(s, i, j);
      worst = std::max(worst, std::fabs(ref - pixels[(std::size_t(j) * s.width + i) * channels]));
    }
  return worst;
}

struct Workload {
  std::string name;
  NoiseSettings settings;
};

}  // namespace

std::vector<BenchRow> bench_noise(Session& session, const BenchOptions& options) {
  std::vector<Workload> workloads(2);
  workloads[0].name = "A: 4096^2 fBm, 8 octaves";
  workloads[0].settings.width = workloads[0].settings.height = options.quick ? 512 : 4096;
  workloads[0].settings.octaves = 8;
  workloads[1].name = "B: 2048^2, 1 octave";
  workloads[1].settings.width = workloads[1].settings.height = options.quick ? 256 : 2048;
  for (auto& w : workloads) {
    w.settings.frequency_x = w.settings.frequency_y = 8;
    w.settings.permutation = bakers::reference_permutation();
    if (options.quick) w.name += " (quick: smaller size)";
  }

  std::vector<BenchRow> rows;
  gpu::Context& ctx = session.gpu();
  for (const auto& w : workloads) {
    const NoiseSettings& s = w.settings;
    const double samples = double(s.width) * s.height * s.octaves;
    struct Variant {
      const char* name;
      bool derivatives;
      double z;
    };
    // z = 0 is the default slice (on a lattice plane: 4 corners per sample); z = 0.5 is a general
    // slice (8 corners), as an animated or offset texture would take.
    for (const Variant& variant : {Variant{"kiln, slice z=0", false, 0.0}, Variant{"kiln, slice z=0.5", false, 0.5},
                                   Variant{"kiln, slice z=0, value + derivatives", true, 0.0}}) {
      NoiseSettings sd = s;
      sd.derivatives = variant.derivatives;
      sd.origin[2] = variant.z;
      bakers::TaskResult warm = bakers::bake_noise(ctx, sd);  // compiles the pipeline once
      std::vector<double> walls, gpus;
      std::optional<bakers::TaskResult> result;
      for (int r = 0; r < options.repeats; ++r) {
        result.reset();  // freeing the previous result is not part of the bake
        walls.push_back(time_ms([&] { result.emplace(bakers::bake_noise(ctx, sd)); }));
        gpus.push_back(result->gpu_ms);
      }
      BenchRow row{w.name, variant.name};
      row.gpu_ms = median(gpus);
      row.wall_ms = median(walls);
      row.msamples_per_s = samples / (row.wall_ms * 1e3);
      row.max_error = max_error_vs_reference(sd, warm.image.pixels);
      rows.push_back(row);
    }

    std::vector<float> out(std::size_t(s.width) * s.height);
    auto cpu_row = [&](const std::string& name, const std::function<float(float, float)>& f) {
      std::vector<double> walls;
      for (int r = 0; r < options.repeats; ++r)
        walls.push_back(time_ms([&] {
          parallel_rows(s.height, [&](int j) {
            for (int i = 0; i < s.width; ++i)
              out[std::size_t(j) * s.width + i] = f((i + 0.5f) * 8.0f / s.width, (j + 0.5f) * 8.0f / s.height);
          });
        }));
      BenchRow row{w.name, name};
      row.wall_ms = median(walls);
      row.msamples_per_s = samples / (row.wall_ms * 1e3);
      rows.push_back(row);
    };
    const int octaves = s.octaves;
    cpu_row("stb_perlin (libstb-dev), all cores", [octaves](float x, float y) {
      return octaves == 1 ? stb_perlin_noise3(x, y, 0.0f, 0, 0, 0)
                          : stb_perlin_fbm_noise3(x, y, 0.0f, 2.0f, 0.5f, octaves);
    });
    cpu_row("glm::perlin (libglm-dev), all cores", [octaves](float x, float y) {
      float sum = 0, amp = 1, f = 1;
      for (int k = 0; k < octaves; ++k, amp *= 0.5f, f *= 2.0f) sum += amp * glm::perlin(glm::vec3(x * f, y * f, 0.0f));
      return sum;
    });
  }
  // C: what a warm `kiln noise --size 256 -o x.exr` does, in process: open the device, compile
  // the pipeline (from Mesa's shader cache once warm), bake, write the EXR.
  {
    const std::filesystem::path out =
        std::filesystem::temp_directory_path() / cat("kiln-bench-", ::getpid(), ".exr");
    job::Job job = oneshot_job("noise", {{"size", "256"}}, out);
    std::vector<double> walls;
    for (int r = 0; r < options.repeats + 1; ++r) {
      walls.push_back(time_ms([&] {
        SessionOptions o;
        o.log.level = Verbosity::Quiet;
        Session fresh(o);
        fresh.bake(job, {});
      }));
    }
    walls.erase(walls.begin());  // the first run warms the shader cache
    std::filesystem::remove(out);
    BenchRow row{"C: 256^2 end to end", "kiln: new device + bake + EXR write"};
    row.wall_ms = median(walls);
    row.msamples_per_s = 256.0 * 256 / (row.wall_ms * 1e3);
    rows.push_back(row);
  }
  return rows;
}

std::string bench_table(const std::vector<BenchRow>& rows) {
  std::string s = cat("| workload | implementation | device ms | wall ms | Msamples/s | max error |\n",
                      "|---|---|---:|---:|---:|---:|\n");
  char buf[512], device[32], error[32];
  for (const auto& r : rows) {
    std::snprintf(device, sizeof device, r.gpu_ms < 0 ? "-" : "%.1f", r.gpu_ms);
    const bool kiln_row = r.implementation.rfind("kiln", 0) == 0;
    std::snprintf(error, sizeof error, r.max_error >= 0 ? "%.2e" : kiln_row ? "-" : "n/a (other noise)", r.max_error);
    std::snprintf(buf, sizeof buf, "| %s | %s | %s | %.1f | %.0f | %s |\n", r.workload.c_str(), r.implementation.c_str(),
                  device, r.wall_ms, r.msamples_per_s, error);
    s += buf;
  }
  return s;
}

std::string bench_csv(const std::vector<BenchRow>& rows) {
  std::string s = "workload,implementation,gpu_ms,wall_ms,msamples_per_s,max_error\n";
  for (const auto& r : rows)
    s += cat("\"", r.workload, "\",\"", r.implementation, "\",", r.gpu_ms, ",", r.wall_ms, ",", r.msamples_per_s, ",",
             r.max_error, "\n");
  return s;
}

std::string bench_svg(const std::vector<BenchRow>& rows) {
  // Wall time (log x) against max error (log y). Libraries without a comparable error sit on the
  // bottom axis, marked as such.
  const double W = 720, H = 420, L = 70, R = 20, T = 30, B = 60;
  double tmin = 1e300, tmax = 0;
  for (const auto& r : rows) tmin = std::min(tmin, r.wall_ms), tmax = std::max(tmax, r.wall_ms);
  double lt0 = std::floor(std::log10(tmin)), lt1 = std::ceil(std::log10(tmax));
  if (lt1 <= lt0) lt1 = lt0 + 1;
  const double le0 = -9, le1 = -4;
  auto X = [&](double ms) { return L + (std::log10(ms) - lt0) / (lt1 - lt0) * (W - L - R); };
  auto Y = [&](double e) { return T + (le1 - std::log10(std::max(e, 1e-9))) / (le1 - le0) * (H - T - B); };
  std::string s = cat("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", W, "\" height=\"", H,
                      "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
  s += cat("<text x=\"", L, "\" y=\"18\" font-size=\"13\">kiln bench noise: wall time against max error</text>\n");
  for (double lt = lt0; lt <= lt1; ++lt)
    s += cat("<line x1=\"", X(std::pow(10, lt)), "\" y1=\"", T, "\" x2=\"", X(std::pow(10, lt)), "\" y2=\"", H - B,
             "\" stroke=\"#ddd\"/><text x=\"", X(std::pow(10, lt)), "\" y=\"", H - B + 14, "\" text-anchor=\"middle\">",
             std::pow(10, lt), " ms</text>\n");
  for (double le = le0; le <= le1; ++le)
    s += cat("<line x1=\"", L, "\" y1=\"", Y(std::pow(10, le)), "\" x2=\"", W - R, "\" y2=\"", Y(std::pow(10, le)),
             "\" stroke=\"#ddd\"/><text x=\"", L - 4, "\" y=\"", Y(std::pow(10, le)) + 4, "\" text-anchor=\"end\">1e", le,
             "</text>\n");
  s += cat("<text x=\"", (W + L) / 2, "\" y=\"", H - 20, "\" text-anchor=\"middle\">wall time (ms, log)</text>\n");
  int n = 0;
  for (const auto& r : rows) {
    bool comparable = r.max_error >= 0;
    double x = X(r.wall_ms), y = comparable ? Y(r.max_error) : H - B;
    const char* colour = r.workload.rfind("A", 0) == 0 ? "#c0392b" : "#2471a3";
    s += cat("<circle cx=\"", x, "\" cy=\"", y, "\" r=\"4\" fill=\"", comparable ? colour : "none", "\" stroke=\"", colour,
             "\"/><text x=\"", x + 6, "\" y=\"", y - 6 - 11 * (n++ % 2), "\">", r.workload.substr(0, 1), " ", r.implementation,
             comparable ? "" : " (other noise)", "</text>\n");
  }
  return s + "</svg>\n";
}

}  // namespace kiln::bench
