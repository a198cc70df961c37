#include "kiln/bench/bench.h"

#define STB_PERLIN_IMPLEMENTATION
#include <stb/stb_perlin.h>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>

#include <filesystem>
#include <glm/gtc/noise.hpp>
#include <thread>

#ifdef KILN_HAVE_LIBNOISE
#include <libnoise/noise.h>
#endif

#include "kiln/bakers/noise/noise.h"
#include "kiln/bakers/noise/noise_reference.h"
#include "kiln/bench/native_peers.h"
#include "kiln/core/text.h"
#include "kiln/kiln.h"

namespace kiln::bench {

namespace {

using bakers::NoiseSettings;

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

namespace {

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
                                   Variant{"kiln, slice z=0, Y + derivatives", true, 0.0}}) {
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
  // D: cellular F1 beside the native loop of the same definition and search on every core (both
  // against a double brute force over every point within three cells), and libnoise's Voronoi
  // (a 3D search over 5 x 5 x 5 cells, its own points: timed, not compared).
  {
    NoiseSettings s;
    s.width = s.height = options.quick ? 256 : 2048;
    s.frequency_x = s.frequency_y = 16;
    s.basis = shader::BASIS_CELLULAR;
    s.permutation = bakers::reference_permutation();
    const std::string workload = concat("D: ", s.width, "^2 cellular F1 (euclidean, jitter 1), 16 cells across",
                                        options.quick ? " (quick)" : "");
    const double samples = double(s.width) * s.height;
    const auto table = bakers::cell_hashes(s.permutation, bakers::prepare_octaves(s));
    // F1 in double over the 7 x 7 cells around the point, from the same table.
    auto f1_reference = [&](int i, int j) {
      const double x = (i + 0.5) * 16.0 / s.width, y = (j + 0.5) * 16.0 / s.height;
      const int cx = int(std::floor(x)), cy = int(std::floor(y));
      double best = 1e30;
      for (int b = -3; b <= 3; ++b)
        for (int a = -3; a <= 3; ++a) {
          const std::uint32_t word = table[((cx + a) & 255) + 256 * ((cy + b) & 255)];
          const double qx = cx + a + (((word >> 16) & 255u) + 0.5) / 256, qy = cy + b + ((word >> 24) + 0.5) / 256;
          best = std::min(best, std::hypot(x - qx, y - qy));
        }
      return best;
    };
    auto max_error = [&](const float* pixels) {
      const int stride = std::max(1, s.width / 512);
      double worst = 0;
      for (int j = 0; j < s.height; j += stride)
        for (int i = 0; i < s.width; i += stride)
          worst = std::max(worst, std::fabs(f1_reference(i, j) - pixels[std::size_t(j) * s.width + i]));
      return worst;
    };
    bakers::TaskResult warm = bakers::bake_noise(ctx, s);
    std::vector<double> walls, gpus;
    std::optional<bakers::TaskResult> result;
    for (int r = 0; r < options.repeats; ++r) {
      result.reset();
      walls.push_back(time_ms([&] { result.emplace(bakers::bake_noise(ctx, s)); }));
      gpus.push_back(result->gpu_ms);
    }
    BenchRow k{workload, "kiln"};
    k.gpu_ms = median(gpus), k.wall_ms = median(walls), k.msamples_per_s = samples / (k.wall_ms * 1e3);
    k.max_error = max_error(warm.image.pixels.data());
    rows.push_back(k);

    std::vector<float> out(std::size_t(s.width) * s.height);
    std::vector<double> native;
    for (int r = 0; r < options.repeats; ++r)
      native.push_back(time_ms([&] {
        on_every_core(
            s.height, 1,
            [&](int y0, int y1) {
              for (int y = y0; y < y1; ++y) cellular_f1_row(table.data(), s.width, s.height, 16.0f, y, out.data());
            },
            [] {});
      }));
    BenchRow n{workload, "native C++, the same definition and search, -O3 per instruction set, every core"};
    n.wall_ms = median(native), n.msamples_per_s = samples / (n.wall_ms * 1e3);
    n.max_error = max_error(out.data());
    rows.push_back(n);
#ifdef KILN_HAVE_LIBNOISE
    noise::module::Voronoi voronoi;
    voronoi.SetFrequency(1.0);
    voronoi.SetDisplacement(0.0);
    voronoi.EnableDistance(true);
    std::vector<double> lib;
    for (int r = 0; r < options.repeats; ++r)
      lib.push_back(time_ms([&] {
        parallel_rows(s.height, [&](int j) {
          for (int i = 0; i < s.width; ++i)
            out[std::size_t(j) * s.width + i] =
                float(voronoi.GetValue((i + 0.5) * 16.0 / s.width, (j + 0.5) * 16.0 / s.height, 0.0));
        });
      }));
    BenchRow v{workload, "libnoise Voronoi (libnoise-dev; 3D, 5 x 5 x 5 cells searched), every core"};
    v.wall_ms = median(lib), v.msamples_per_s = samples / (v.wall_ms * 1e3);
    v.note = "(its own points: not compared)";
    rows.push_back(v);
#endif
  }
  // C: what a warm `kiln noise --size 256 -o x.exr` does, in process: open the device, compile
  // the pipeline (from Mesa's shader cache once warm), bake, write the EXR.
  {
    const std::filesystem::path out =
        std::filesystem::temp_directory_path() / concat("kiln-bench-", ::getpid(), ".exr");
    job::Job job = oneshot_job("noise", {{"size", "256"}}, out);
    std::vector<double> walls;
    for (int r = 0; r < options.repeats + 1; ++r) {
      walls.push_back(time_ms([&] {
        SessionOptions o;
        o.log.level = Verbosity::Quiet;
        Session fresh(o);
        fresh.bake(job, {}, {.force = true});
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

}  // namespace

BenchSuite noise_bench() { return {"noise", "max error", bench_noise}; }

}  // namespace kiln::bench
