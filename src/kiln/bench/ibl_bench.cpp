// kiln bench ibl: each IBL map's time against its error, beside native C++ (double precision, every
// core) computing the same integral: the BRDF table by the same quadrature, the specular levels
// and irradiance by brute-force sums over a fine cube, the SH by a projection of the analytic
// environment itself.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>

#include "kiln/bakers/environment/environment.h"
#include "kiln/bakers/ibl/ibl.h"
#include "kiln/bench/bench.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/kiln.h"

namespace kiln::bench {

namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
using Vec3 = std::array<double, 3>;

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 unit(Vec3 d) {
  const double l = std::sqrt(dot(d, d));
  return {d[0] / l, d[1] / l, d[2] / l};
}

// Detail of about 30 degrees and an HDR sun (peak 1000, e^-1 radius 2.3 degrees).
Vec3 environment(const Vec3& d0) {
  const Vec3 d = unit(d0);
  const Vec3 sun = unit({0.5, 0.7, -0.3});
  const double base = 0.8 + 0.3 * d[1] + 0.2 * d[0] * d[2];
  const double detail = 0.2 * std::sin(5 * d[0] + 0.3) * std::cos(4 * d[1]) * std::sin(6 * d[2]);
  const double s = 1000 * std::exp((dot(d, sun) - 1) / 8e-4);
  return {base + detail + s, base - 0.5 * detail + 0.8 * s, 0.7 + 0.2 * d[1] + 0.6 * s};
}

Vec3 texel_dir(int f, int i, int j, int n) {
  return unit(bakers::cube_face_direction(f, (2 * i + 1.0) / n - 1, (2 * j + 1.0) / n - 1));
}

// The environment on a fine cube, at texel centres, with each texel's solid angle: the quadrature
// of the brute-force references.
struct FineCube {
  int n = 0;
  std::vector<Vec3> dir, value;
  std::vector<double> omega;
};
FineCube fine_cube(int n) {
  FineCube c;
  c.n = n;
  const std::size_t texels = std::size_t(6) * n * n;
  c.dir.resize(texels), c.value.resize(texels), c.omega.resize(texels);
  parallel_rows(6 * n, [&](int row) {
    const int f = row / n, j = row % n;
    for (int i = 0; i < n; ++i) {
      const std::size_t t = std::size_t(row) * n + i;
      c.dir[t] = texel_dir(f, i, j, n);
      c.value[t] = environment(c.dir[t]);
      c.omega[t] = bakers::cube_texel_solid_angle(i, j, n);
    }
  });
  return c;
}

Vec3 specular_reference(const FineCube& c, const Vec3& n, double a2) {
  Vec3 sum{};
  double weight = 0;
  for (std::size_t t = 0; t < c.dir.size(); ++t) {
    const double nol = dot(n, c.dir[t]);
    if (nol <= 0) continue;
    const double noh2 = 0.5 * (1 + nol), q = noh2 * (a2 - 1) + 1;
    const double w = a2 / (kPi * q * q) * nol * c.omega[t];
    for (int k = 0; k < 3; ++k) sum[k] += w * c.value[t][k];
    weight += w;
  }
  return {sum[0] / weight, sum[1] / weight, sum[2] / weight};
}

Vec3 irradiance_reference(const FineCube& c, const Vec3& n) {
  Vec3 e{};
  for (std::size_t t = 0; t < c.dir.size(); ++t) {
    const double nol = dot(n, c.dir[t]);
    if (nol <= 0) continue;
    for (int k = 0; k < 3; ++k) e[k] += c.value[t][k] * nol * c.omega[t] / kPi;
  }
  return e;
}

// The split-sum terms by kiln's quadrature (docs/CONVENTIONS.md), in double, `nodes` per axis.
std::array<double, 2> brdf_native(double nov, double r, const std::vector<std::pair<double, double>>& gl) {
  const double a2 = r * r * r * r, vx = std::sqrt(1 - nov * nov);
  const double t_max = std::tan(kPi / 4 + std::acos(nov) / 2), u_max = 1 - std::sqrt(a2 / (a2 + t_max * t_max));
  double scale = 0, bias = 0;
  for (const auto& [x, w] : gl) {
    const double u = x * u_max, rest = 1 - u, t2 = a2 * u * (2 - u) / (rest * rest);
    const double ch = 1 / std::sqrt(1 + t2), sh = std::sqrt(t2) * ch;
    const double lowest = std::max(nov * (1 - 2 * ch * ch) / (2 * vx * sh * ch), -nov * ch / (vx * sh));
    if (!(lowest < 1)) continue;
    const double phi_max = std::acos(std::max(lowest, -1.0));
    double rs = 0, rb = 0;
    for (const auto& [y, wy] : gl) {
      const double phi = y * phi_max, voh = vx * sh * std::cos(phi) + nov * ch;
      const double nol = std::max(0.0, 2 * voh * ch - nov);
      const double vis =
          0.5 / (nol * std::sqrt(nov * nov * (1 - a2) + a2) + nov * std::sqrt(nol * nol * (1 - a2) + a2));
      const double g = 4 * vis * nol * voh / ch, fc = std::pow(std::max(0.0, 1 - voh), 5);
      rs += wy * phi_max * (1 - fc) * g;
      rb += wy * phi_max * fc * g;
    }
    scale += w * u_max * 2 * rest * rs;
    bias += w * u_max * 2 * rest * rb;
  }
  return {scale / kPi, bias / kPi};
}

std::size_t level_texels(int size, int levels) {
  std::size_t texels = 0;
  for (int m = 0; m < levels; ++m) texels += std::size_t(6) * std::max(1, size >> m) * std::max(1, size >> m);
  return texels;
}

std::vector<BenchRow> bench_ibl(Session& session, const BenchOptions& options) {
  std::vector<BenchRow> rows;
  const fs::path dir = fs::temp_directory_path() / concat("kiln-bench-ibl-", ::getpid());
  fs::create_directories(dir);
  const int w = options.quick ? 512 : 1024;
  {
    io::Image img;
    img.width = w, img.height = w / 2, img.channels = {"R", "G", "B"};
    img.pixels.resize(std::size_t(w) * w / 2 * 3);
    parallel_rows(w / 2, [&](int j) {
      const double theta = kPi * (j + 0.5) / (w / 2);
      for (int i = 0; i < w; ++i) {
        const double phi = 2 * kPi * ((i + 0.5) / w - 0.5);
        const Vec3 v = environment({std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi)});
        for (int c = 0; c < 3; ++c) img.at(i, j, c) = float(v[c]);
      }
    });
    io::write_exr(dir / "pano.exr", img, {});
  }
  const std::string pano = (dir / "pano.exr").string();
  // One map baked `repeats` times in this process (its pipeline warm after the first).
  auto bake = [&](const std::vector<std::pair<std::string, std::string>>& flags, const std::string& output,
                  double& gpu_ms, double& wall_ms) {
    io::Image image;
    std::vector<double> walls;
    for (int r = 0; r < std::max(1, options.repeats); ++r)
      walls.push_back(time_ms([&] { image = session.compute(oneshot_job("ibl", flags, dir / output), "ibl"); }));
    wall_ms = median(walls);
    gpu_ms = -1;  // session.compute reports no device time: the wall time is the figure
    return image;
  };
  const std::string source = concat(w, "x", w / 2, " lat-long, detail and a sun of peak 1000");

  // BRDF: kiln's table against the same quadrature in double at twice the nodes (converged to ~1e-6).
  {
    const int n = options.quick ? 32 : 128;
    double gpu = 0, wall = 0;
    const io::Image table = bake({{"map", "brdf"}, {"size", concat(n)}}, "brdf.exr", gpu, wall);
    const auto fine = bakers::gauss_legendre_unit(96), same = bakers::gauss_legendre_unit(48);
    std::vector<double> worst_kiln(n, 0), worst_native(n, 0);
    std::vector<std::array<double, 2>> native(std::size_t(n) * n);
    const double native_ms = time_ms([&] {
      parallel_rows(n, [&](int j) {
        for (int i = 0; i < n; ++i) native[std::size_t(j) * n + i] = brdf_native((i + 0.5) / n, (j + 0.5) / n, same);
      });
    });
    parallel_rows(n, [&](int j) {
      for (int i = 0; i < n; ++i) {
        const auto want = brdf_native((i + 0.5) / n, (j + 0.5) / n, fine);
        for (int c = 0; c < 2; ++c) {
          worst_kiln[j] = std::max(worst_kiln[j], std::abs(table.at(i, j, c) - want[c]));
          worst_native[j] = std::max(worst_native[j], std::abs(native[std::size_t(j) * n + i][c] - want[c]));
        }
      }
    });
    const std::string workload = concat("BRDF table ", n, "^2 (48 x 48 Gauss-Legendre per texel)");
    BenchRow k{workload, "kiln"};
    k.wall_ms = wall, k.msamples_per_s = double(n) * n / (wall * 1e3);
    k.max_error = *std::max_element(worst_kiln.begin(), worst_kiln.end());
    rows.push_back(k);
    BenchRow nat{workload, "native C++, the same quadrature in double, every core"};
    nat.wall_ms = native_ms, nat.msamples_per_s = double(n) * n / (native_ms * 1e3);
    nat.max_error = *std::max_element(worst_native.begin(), worst_native.end());
    rows.push_back(nat);
  }

  const FineCube cube = fine_cube(options.quick ? 64 : 128);
  // Specular: relative RMS over the levels with r >= 0.25, at every 4th texel of each face.
  {
    const int size = options.quick ? 32 : 128;
    int levels = 1;
    while ((size >> (levels - 1)) > 1) ++levels;
    {
      double gpu = 0, wall = 0;
      const io::Image spec = bake({{"input", pano}, {"size", concat(size)}}, "spec_{mip}.exr", gpu, wall);
      double sum2 = 0, ref_ms = 0;
      int count = 0, texels = 0, row = 0;
      for (int m = 0; m < levels; ++m) {
        const int n = std::max(1, size >> m);
        const double r = double(m) / (levels - 1);
        if (r >= 0.25) {
          std::vector<std::array<int, 3>> picks;
          for (int f = 0; f < 6; ++f)
            for (int j = 0; j < n; j += std::max(1, n / 4))
              for (int i = 0; i < n; i += std::max(1, n / 4)) picks.push_back({f, i, j});
          std::vector<double> e2(picks.size());
          ref_ms += time_ms([&] {
            parallel_rows(int(picks.size()), [&](int k) {
              const auto [f, i, j] = picks[k];
              const Vec3 want = specular_reference(cube, texel_dir(f, i, j, n), r * r * r * r);
              double s = 0;
              for (int c = 0; c < 3; ++c) {
                const double e = (spec.at(i, row + f * n + j, c) - want[c]) / want[c];
                s += e * e;
              }
              e2[k] = s;
            });
          });
          for (double s : e2) sum2 += s;
          count += 3 * int(picks.size());
          texels += int(picks.size());
        }
        row += 6 * n;
      }
      const std::string workload = concat("specular ", size, "^2, ", levels, " levels, from a ", source);
      BenchRow k{workload, "kiln, moment tree (relative RMS, r >= 0.25)"};
      k.wall_ms = wall, k.msamples_per_s = double(level_texels(size, levels)) / (wall * 1e3);
      k.max_error = std::sqrt(sum2 / count);
      rows.push_back(k);
      {
        BenchRow nat{workload, concat("native C++ brute force over a ", cube.n, "^2-face cube, double, every core")};
        nat.wall_ms = ref_ms / texels * double(level_texels(size, levels));
        nat.msamples_per_s = double(level_texels(size, levels)) / (nat.wall_ms * 1e3);
        nat.note = concat("(the reference; ", texels, " texels timed, scaled to all)");
        rows.push_back(nat);
      }
    }
  }

  // Irradiance: both methods against the brute-force cosine convolution, every texel.
  {
    const int n = options.quick ? 8 : 32;
    std::vector<Vec3> want(std::size_t(6) * n * n);
    const double ref_ms = time_ms([&] {
      parallel_rows(6 * n, [&](int row) {
        for (int i = 0; i < n; ++i)
          want[std::size_t(row) * n + i] = irradiance_reference(cube, texel_dir(row / n, i, row % n, n));
      });
    });
    const std::string workload = concat("irradiance ", n, "^2 faces, from a ", source);
    for (const char* method : {"exact", "sh"}) {
      double gpu = 0, wall = 0;
      const io::Image irr =
          bake({{"input", pano}, {"map", "irradiance"}, {"size", concat(n)}, {"method", method}}, "irr.exr", gpu, wall);
      double worst = 0;
      for (int y = 0; y < 6 * n; ++y)
        for (int x = 0; x < n; ++x)
          for (int c = 0; c < 3; ++c)
            worst = std::max(
                worst, std::abs(irr.at(x, y, c) - want[std::size_t(y) * n + x][c]) / want[std::size_t(y) * n + x][c]);
      BenchRow k{workload, concat("kiln, method ", method, " (max relative error)")};
      k.wall_ms = wall, k.msamples_per_s = 6.0 * n * n / (wall * 1e3);
      k.max_error = worst;
      rows.push_back(k);
    }
    BenchRow nat{workload, concat("native C++ brute force over a ", cube.n, "^2-face cube, double, every core")};
    nat.wall_ms = ref_ms, nat.msamples_per_s = 6.0 * n * n / (ref_ms * 1e3);
    nat.note = "(the reference)";
    rows.push_back(nat);
  }

  // SH: against the projection of the analytic environment on a finer cube, in units of c0.
  {
    std::array<std::array<double, 3>, 9> want{};
    const FineCube fine = options.quick ? cube : fine_cube(512);
    const double ref_ms = time_ms([&] {
      for (std::size_t t = 0; t < fine.dir.size(); ++t) {
        const auto y = bakers::sh_basis(fine.dir[t][0], fine.dir[t][1], fine.dir[t][2]);
        for (int k = 0; k < 9; ++k)
          for (int c = 0; c < 3; ++c) want[k][c] += y[k] * fine.value[t][c] * fine.omega[t];
      }
    });
    double gpu = 0, wall = 0;
    const io::Image sh = bake({{"input", pano}, {"map", "sh"}}, "sh.json", gpu, wall);
    double worst = 0;
    for (int k = 0; k < 9; ++k)
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(sh.at(k, 0, c) - want[k][c]) / want[0][c]);
    const std::string workload = concat("SH order 2, from a ", source);
    BenchRow k{workload, "kiln (max error / c0)"};
    k.wall_ms = wall, k.msamples_per_s = 9 / (wall * 1e3);
    k.max_error = worst;
    rows.push_back(k);
    BenchRow nat{workload, concat("native C++ projection over a ", fine.n, "^2-face cube of the analytic function")};
    nat.wall_ms = ref_ms, nat.msamples_per_s = 9 / (ref_ms * 1e3);
    nat.note = "(the reference; one thread)";
    rows.push_back(nat);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return rows;
}

}  // namespace

BenchSuite ibl_bench() { return {"ibl", "error (see each row)", bench_ibl}; }

}  // namespace kiln::bench
