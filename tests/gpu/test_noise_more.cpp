// Value, cellular, warped and curl noise against double-precision references written here from
// docs/CONVENTIONS.md's definitions (Perlin's hash on his published permutation; the feature point
// of each cell; f(p + A w(p))), a brute-force search over every feature point within three cells,
// central differences, and the curl's divergence as a convergence order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>

#include <unistd.h>

#include "gpu_environment.h"
#include "kiln/core/text.h"
#include "perlin_reference.h"
#include "support/test_support.h"

using Flags = std::vector<std::pair<std::string, std::string>>;
using kiln::concat;
namespace fs = std::filesystem;

namespace {

int P(long i) { return ref::kPerlinPermutation[((i % 256) + 256) % 256]; }
// Perlin's hash of lattice cell (X, Y, Z), each wrapped by its period first (0: none).
int hash(long X, long Y, long Z, long px = 0, long py = 0) {
  if (px) X = ((X % px) + px) % px;
  if (py) Y = ((Y % py) + py) % py;
  return P(P(P(X) + Y) + Z);
}
double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }

// Octave k's lattice point of texture coordinate (u, v), as docs/CONVENTIONS.md samples it.
struct Lattice {
  double fx, fy, ox = 0, oy = 0, oz = 0, lacunarity = 2;
  std::array<double, 3> at(double u, double v, int k) const {
    const double s = std::pow(lacunarity, k);
    return {s * (ox + u * fx) + k * 1.6180339887498949, s * (oy + v * fy) + k * 2.4142135623730951, s * oz + k * 37.0};
  }
};

double value_noise(double x, double y, double z, long px = 0, long py = 0) {
  const long X = long(std::floor(x)), Y = long(std::floor(y)), Z = long(std::floor(z));
  const double fx = x - X, fy = y - Y, fz = z - Z, u = fade(fx), v = fade(fy), w = fade(fz);
  auto c = [&](int a, int b, int d) { return hash(X + a, Y + b, Z + d, px, py) / 127.5 - 1; };
  auto lerp = [](double t, double a, double b) { return a + t * (b - a); };
  auto plane = [&](int d) { return lerp(v, lerp(u, c(0, 0, d), c(1, 0, d)), lerp(u, c(0, 1, d), c(1, 1, d))); };
  return lerp(w, plane(0), plane(1));
}

struct Cells {
  double f1, f2, cell;
};
// Every feature point within three cells of (x, y) on the slice's plane Z, by brute force.
Cells cellular(double x, double y, double z, const std::string& metric, double jitter, long px = 0, long py = 0) {
  const long X = long(std::floor(x)), Y = long(std::floor(y)), Z = long(std::floor(z));
  std::vector<std::pair<double, double>> found;  // (distance, cell value)
  for (long b = -3; b <= 3; ++b)
    for (long a = -3; a <= 3; ++a) {
      const int h = hash(X + a, Y + b, Z, px, py);
      const double qx = X + a + 0.5 + jitter * ((P(h ^ 0x55) + 0.5) / 256 - 0.5);
      const double qy = Y + b + 0.5 + jitter * ((P(h ^ 0xAA) + 0.5) / 256 - 0.5);
      const double dx = std::fabs(x - qx), dy = std::fabs(y - qy);
      const double d = metric == "manhattan" ? dx + dy : metric == "chebyshev" ? std::max(dx, dy) : std::hypot(dx, dy);
      found.push_back({d, h / 127.5 - 1});
    }
  std::sort(found.begin(), found.end());
  return {found[0].first, found[1].first, found[0].second};
}

// fBm of a basis over `octaves` at texture coordinate (u, v).
double fbm(const std::function<double(double, double, double)>& basis, const Lattice& l, double u, double v,
           int octaves) {
  double sum = 0, amp = 1;
  for (int k = 0; k < octaves; ++k) {
    const auto p = l.at(u, v, k);
    sum += amp * basis(p[0], p[1], p[2]);
    amp *= 0.5;
  }
  return sum;
}

double max_abs_difference(const kiln::io::Image& a, const kiln::io::Image& b) {
  double worst = 0;
  for (std::size_t k = 0; k < a.pixels.size(); ++k)
    worst = std::max(worst, double(std::fabs(a.pixels[k] - b.pixels[k])));
  return worst;
}

}  // namespace

// One octave of value noise and a three-octave sum: float32 arithmetic on values of size ~1.
TEST(ValueNoise, MatchesTheReferenceBlendOfCornerValues) {
  for (const char* octaves : {"1", "3"}) {
    const auto img = bake_noise_flags({{"basis", "value"},
                                       {"size", "96,64"},
                                       {"frequency", "6,4"},
                                       {"octaves", octaves},
                                       {"origin", "-3.5,2.25,0.5"}});
    const Lattice l{6, 4, -3.5, 2.25, 0.5};
    double worst = 0;
    for (int j = 0; j < 64; ++j)
      for (int i = 0; i < 96; ++i)
        worst = std::max(
            worst, std::fabs(img.at(i, j, 0) - fbm([](double x, double y, double z) { return value_noise(x, y, z); }, l,
                                                   (i + 0.5) / 96, (j + 0.5) / 64, std::stoi(octaves))));
    std::printf("value noise, %s octaves: max error %.3g\n", octaves, worst);
    EXPECT_LT(worst, 1e-6) << octaves << " octaves";
  }
}

// F1, F2, F2 - F1 and the cell value against the brute force over every point within three
// cells, for each distance and jitters 0, 0.5 and 1: the kernel's pruned 5 x 5 search is exact
// (docs/CONVENTIONS.md), so what is left is float32 rounding of distances of size ~1 (1e-6).
// The cell value is compared where the nearest point is not a near tie (d2 - d1 > 1e-5).
TEST(CellularNoise, MatchesABruteForceSearchOfEveryPointWithinThreeCells) {
  const int w = 80, h = 60;
  const Lattice l{5, 4, 0.3, -1.7, 0};
  for (const char* metric : {"euclidean", "manhattan", "chebyshev"})
    for (const char* jitter : {"0", "0.5", "1"}) {
      std::map<std::string, kiln::io::Image> out;
      for (const char* what : {"f1", "f2", "f2-f1", "cell"})
        out[what] = bake_noise_flags({{"basis", "cellular"},
                                      {"cellular", what},
                                      {"distance", metric},
                                      {"jitter", jitter},
                                      {"size", concat(w, ",", h)},
                                      {"frequency", "5,4"},
                                      {"origin", "0.3,-1.7,0"}});
      double worst = 0;
      int ties = 0;
      for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
          const auto p = l.at((i + 0.5) / w, (j + 0.5) / h, 0);
          const Cells c = cellular(p[0], p[1], p[2], metric, std::stod(jitter));
          worst = std::max({worst, std::fabs(out["f1"].at(i, j, 0) - c.f1), std::fabs(out["f2"].at(i, j, 0) - c.f2),
                            std::fabs(out["f2-f1"].at(i, j, 0) - (c.f2 - c.f1))});
          ASSERT_LE(out["f1"].at(i, j, 0), out["f2"].at(i, j, 0)) << metric << " " << jitter;  // F1 <= F2
          if (c.f2 - c.f1 > 1e-5) {
            EXPECT_FLOAT_EQ(out["cell"].at(i, j, 0), float(c.cell))
                << metric << " " << jitter << " at " << i << "," << j;
          } else {
            ++ties;
          }
        }
      std::printf("cellular %s, jitter %s: max error of F1, F2, F2 - F1 %.3g; %d near ties\n", metric, jitter, worst,
                  ties);
      EXPECT_LT(worst, 2e-6) << metric << ", jitter " << jitter;
      if (std::stod(jitter) > 0) {  // a regular grid (jitter 0) ties on every line between centres
        EXPECT_LT(ties, w * h / 100) << metric << ", jitter " << jitter;
      }
    }
}

// The brute force at points chosen where ring 2 matters: near a cell's edge with jitter 1, where
// the own cell's point can sit in its far corner.
TEST(CellularNoise, TheSearchIsExactWhereTheNearestPointIsTwoCellsAway) {
  const int w = 256, h = 256;
  const Lattice l{16, 16};
  const auto img = bake_noise_flags({{"basis", "cellular"}, {"cellular", "f2"}, {"size", "256"}, {"frequency", "16"}});
  int far = 0;
  double worst = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const auto p = l.at((i + 0.5) / w, (j + 0.5) / h, 0);
      const Cells c = cellular(p[0], p[1], p[2], "euclidean", 1);
      worst = std::max(worst, std::fabs(img.at(i, j, 0) - c.f2));
      far += c.f2 > 1.0;  // beyond the gap to ring 2 from a cell edge: ring 2 was in play
    }
  EXPECT_GT(far, 0);
  EXPECT_LT(worst, 2e-6);
}

// Tileable: the feature points and corner values wrap with the period, so a texture whose origin
// moves by whole periods is bit for bit the same, and its seam is an ordinary neighbour step.
TEST(NoiseBases, TileableTexturesRepeatWithTheirPeriodAndHaveNoSeam) {
  const std::vector<Flags> kinds = {{{"basis", "value"}},
                                    {{"basis", "cellular"}},
                                    {{"basis", "cellular"}, {"cellular", "f2-f1"}, {"distance", "manhattan"}},
                                    {{"warp_amplitude", "0.7"}, {"warp_frequency", "3"}, {"warp_octaves", "2"}},
                                    {{"basis", "cellular"}, {"warp_amplitude", "0.5"}}};
  for (const Flags& kind : kinds) {
    Flags base = {{"size", "96"}, {"frequency", "4"}, {"octaves", "3"}, {"tileable", "true"}};
    base.insert(base.end(), kind.begin(), kind.end());
    const auto a = bake_noise_flags(base);
    Flags shifted = base;
    shifted.push_back({"origin", "4,-8,0"});
    EXPECT_EQ(a.pixels, bake_noise_flags(shifted).pixels) << kind[0].second;
    double interior = 0, seam = 0;
    for (int k = 0; k < 96; ++k) {
      for (int m = 0; m + 1 < 96; ++m)
        interior = std::max({interior, double(std::fabs(a.at(m + 1, k, 0) - a.at(m, k, 0))),
                             double(std::fabs(a.at(k, m + 1, 0) - a.at(k, m, 0)))});
      seam = std::max(
          {seam, double(std::fabs(a.at(0, k, 0) - a.at(95, k, 0))), double(std::fabs(a.at(k, 0, 0) - a.at(k, 95, 0)))});
    }
    EXPECT_GT(interior, 0.0);
    EXPECT_LE(seam, interior) << kind[0].second;
  }
  // Periodic cellular noise against the reference with wrapped cells.
  const auto img = bake_noise_flags({{"basis", "cellular"}, {"size", "60"}, {"frequency", "3"}, {"tileable", "true"}});
  const Lattice l{3, 3};
  double worst = 0;
  for (int j = 0; j < 60; ++j)
    for (int i = 0; i < 60; ++i) {
      const auto p = l.at((i + 0.5) / 60, (j + 0.5) / 60, 0);
      worst = std::max(worst, std::fabs(img.at(i, j, 0) - cellular(p[0], p[1], p[2], "euclidean", 1, 3, 3).f1));
    }
  EXPECT_LT(worst, 2e-6);
}

// Analytic derivatives against central differences (step 1e-6 in u) of the double references:
// value noise everywhere; cellular F1 where the stencil stays inside one Voronoi cell (its
// gradient jumps at borders: docs/CONVENTIONS.md). Float32 sums of slopes up to ~30 per unit:
// 5e-5 absolute.
TEST(NoiseBases, AnalyticDerivativesMatchCentralDifferencesOfTheReferences) {
  const int n = 64;
  const double step = 1e-6;
  {
    const auto img = bake_noise_flags({{"basis", "value"},
                                       {"size", "64"},
                                       {"frequency", "4"},
                                       {"octaves", "2"},
                                       {"derivatives", "true"},
                                       {"origin", "0.5,0.25,0.3"}});
    const Lattice l{4, 4, 0.5, 0.25, 0.3};
    auto f = [&](double u, double v) {
      return fbm([](double x, double y, double z) { return value_noise(x, y, z); }, l, u, v, 2);
    };
    double worst = 0, largest = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double u = (i + 0.5) / n, v = (j + 0.5) / n;
        const double du = (f(u + step, v) - f(u - step, v)) / (2 * step),
                     dv = (f(u, v + step) - f(u, v - step)) / (2 * step);
        worst = std::max({worst, std::fabs(img.at(i, j, 1) - du), std::fabs(img.at(i, j, 2) - dv)});
        largest = std::max(largest, std::fabs(du));
      }
    EXPECT_GT(largest, 3.0);
    EXPECT_LT(worst, 5e-5) << "value";
  }
  for (const char* metric : {"euclidean", "manhattan", "chebyshev"}) {
    const auto img = bake_noise_flags({{"basis", "cellular"},
                                       {"distance", metric},
                                       {"size", "64"},
                                       {"frequency", "4"},
                                       {"derivatives", "true"},
                                       {"origin", "0.1,0.2,0"}});
    const Lattice l{4, 4, 0.1, 0.2, 0};
    auto f = [&](double u, double v) {
      const auto p = l.at(u, v, 0);
      return cellular(p[0], p[1], p[2], metric, 1).f1;
    };
    int checked = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double u = (i + 0.5) / n, v = (j + 0.5) / n;
        const double a = (f(u + step, v) - f(u, v)) / step, b = (f(u, v) - f(u - step, v)) / step;
        if (std::fabs(a - b) > 1e-3) continue;  // a border (or chebyshev's diagonal) inside the stencil
        EXPECT_NEAR(img.at(i, j, 1), (a + b) / 2, 5e-5) << metric << " at " << i << "," << j;
        ++checked;
      }
    EXPECT_GT(checked, n * n * 9 / 10) << metric;
  }
}

// f(p + A w(p)) with w = (fBm Perlin noise on hash planes z + 101 and z + 211, warp_frequency
// cells across, warp_octaves octaves), in double through Perlin's reference; and its derivatives
// by the chain rule against central differences.
TEST(WarpedNoise, MatchesTheReferenceCompositionAndItsChainRule) {
  const int n = 64;
  const double amplitude = 0.8;
  const Lattice main{4, 4, 0, 0, 0.5}, wx{3, 3, 0, 0, 101.5}, wy{3, 3, 0, 0, 211.5};
  auto perlin = [](double x, double y, double z) { return ref::perlin(x, y, z); };
  auto f = [&](double u, double v) {
    const double dx = amplitude * fbm(perlin, wx, u, v, 2), dy = amplitude * fbm(perlin, wy, u, v, 2);
    double sum = 0, amp = 1;
    for (int k = 0; k < 3; ++k) {
      const auto p = main.at(u, v, k);
      const double s = std::pow(2.0, k);
      sum += amp * value_noise(p[0] + s * dx, p[1] + s * dy, p[2]);
      amp *= 0.5;
    }
    return sum;
  };
  const auto img = bake_noise_flags({{"basis", "value"},
                                     {"size", "64"},
                                     {"frequency", "4"},
                                     {"octaves", "3"},
                                     {"origin", "0,0,0.5"},
                                     {"warp_amplitude", "0.8"},
                                     {"warp_frequency", "3"},
                                     {"warp_octaves", "2"},
                                     {"derivatives", "true"}});
  const double step = 1e-6;
  double worst = 0, worst_d = 0, largest = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double u = (i + 0.5) / n, v = (j + 0.5) / n;
      worst = std::max(worst, std::fabs(img.at(i, j, 0) - f(u, v)));
      const double du = (f(u + step, v) - f(u - step, v)) / (2 * step),
                   dv = (f(u, v + step) - f(u, v - step)) / (2 * step);
      worst_d = std::max({worst_d, std::fabs(img.at(i, j, 1) - du), std::fabs(img.at(i, j, 2) - dv)});
      largest = std::max(largest, std::fabs(du));
    }
  std::printf("warped value noise: max error %.3g, derivatives %.3g (largest %.3g)\n", worst, worst_d, largest);
  EXPECT_LT(worst, 1e-5);  // the warped point in float: its fraction carries ~1e-7 x (2^k A |w|)
  EXPECT_GT(largest, 3.0);
  EXPECT_LT(worst_d, 2e-4 * largest);
}

// warp_amplitude = 0 is no warp: the same bytes as the entry without warp keys, for every basis.
TEST(WarpedNoise, ZeroAmplitudeGivesTheUnwarpedNoiseBitForBit) {
  for (const Flags& basis : std::vector<Flags>{{}, {{"basis", "value"}}, {{"basis", "cellular"}}}) {
    Flags plain = {{"size", "64"}, {"frequency", "4"}, {"octaves", "3"}, {"derivatives", "true"}};
    plain.insert(plain.end(), basis.begin(), basis.end());
    Flags zero = plain;
    zero.push_back({"warp_amplitude", "0"});
    EXPECT_EQ(bake_noise_flags(plain).pixels, bake_noise_flags(zero).pixels);
  }
  // ... and a small amplitude moves it a little, a larger one more (the warp is on).
  Flags base = {{"size", "64"}, {"frequency", "4"}};
  const auto plain = bake_noise_flags(base);
  Flags small = base, large = base;
  small.push_back({"warp_amplitude", "0.01"});
  large.push_back({"warp_amplitude", "0.1"});
  const double a = max_abs_difference(plain, bake_noise_flags(small)),
               b = max_abs_difference(plain, bake_noise_flags(large));
  EXPECT_GT(a, 0.0);
  EXPECT_GT(b, 5 * a);
}

// The curl (dpsi/dv, -dpsi/du) is divergence-free by construction; its divergence by central
// differences on the texel grid is the stencil's truncation, O(h^2): halving h quarters it.
// Also X and Y are the potential's derivatives, rotated.
TEST(CurlNoise, ItsDiscreteDivergenceFallsAsTheStencilsOrder) {
  auto divergence = [](int n) {
    const auto c = bake_noise_flags(
        {{"curl", "true"}, {"size", concat(n)}, {"frequency", "3"}, {"octaves", "2"}, {"tileable", "true"}});
    EXPECT_EQ(c.channels, (std::vector<std::string>{"X", "Y"}));
    double worst = 0, largest = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {  // tileable: neighbours wrap
        const int ip = (i + 1) % n, im = (i + n - 1) % n, jp = (j + 1) % n, jm = (j + n - 1) % n;
        const double dxdu = (c.at(ip, j, 0) - c.at(im, j, 0)) * n / 2, dydv = (c.at(i, jp, 1) - c.at(i, jm, 1)) * n / 2;
        worst = std::max(worst, std::fabs(dxdu + dydv));
        largest = std::max(largest, std::fabs(dxdu));
      }
    return std::pair{worst, largest};
  };
  const auto [coarse, scale] = divergence(128);
  const auto [fine, scale_fine] = divergence(256);
  std::printf("curl divergence: %.3g at 128^2, %.3g at 256^2 (field derivatives up to %.3g)\n", coarse, fine, scale);
  EXPECT_GT(scale, 10.0);
  EXPECT_LT(coarse, 0.05 * scale);
  EXPECT_NEAR(coarse / fine, 4.0, 0.6);  // second order
  const auto d = bake_noise_flags({{"derivatives", "true"}, {"size", "32"}, {"frequency", "3"}, {"octaves", "2"}});
  const auto c = bake_noise_flags({{"curl", "true"}, {"size", "32"}, {"frequency", "3"}, {"octaves", "2"}});
  for (int j = 0; j < 32; ++j)
    for (int i = 0; i < 32; ++i) {
      ASSERT_EQ(c.at(i, j, 0), d.at(i, j, 2));
      ASSERT_EQ(c.at(i, j, 1), -d.at(i, j, 1));
    }
  // Value noise and warped noise have curls too (noise_field.comp): divergence-free likewise.
  for (const Flags& extra : std::vector<Flags>{{{"basis", "value"}}, {{"warp_amplitude", "0.5"}}}) {
    Flags flags = {{"curl", "true"}, {"size", "128"}, {"frequency", "3"}, {"tileable", "true"}};
    flags.insert(flags.end(), extra.begin(), extra.end());
    const auto v = bake_noise_flags(flags);
    double worst = 0, largest = 0;
    for (int j = 0; j < 128; ++j)
      for (int i = 0; i < 128; ++i) {
        const int ip = (i + 1) % 128, im = (i + 127) % 128, jp = (j + 1) % 128, jm = (j + 127) % 128;
        const double dxdu = (v.at(ip, j, 0) - v.at(im, j, 0)) * 64, dydv = (v.at(i, jp, 1) - v.at(i, jm, 1)) * 64;
        worst = std::max(worst, std::fabs(dxdu + dydv));
        largest = std::max(largest, std::fabs(dxdu));
      }
    EXPECT_LT(worst, 0.05 * largest) << extra[0].first;
  }
}

// A bump map of a cellular or warped noise entry takes its analytic gradient in the noise's own
// pass, as for Perlin noise: the same derivatives as the noise's own (times height_scale).
TEST(NoiseBases, BumpMapsOfCellularAndWarpedEntriesUseTheirAnalyticGradient) {
  for (const char* extra : {"basis = \"cellular\"\n", "warp_amplitude = 0.6\nbasis = \"value\"\n"}) {
    const std::string text = concat("[bake.n]\nkind = \"noise\"\nsize = 64\nfrequency = 4\n", extra,
                                    "[bake.nd]\nkind = \"noise\"\nsize = 64\nfrequency = 4\nderivatives = true\n",
                                    extra, "[bake.b]\nkind = \"bump\"\ninput = \"n\"\nheight_scale = 0.5\n");
    const fs::path dir = kiln::test::fresh_dir("bump_of_noise");
    { std::ofstream(dir / "job.toml") << text; }
    const auto job = kiln::load_job(dir / "job.toml", {});
    const auto bump = test_session().compute(job, "b");
    const auto noise = test_session().compute(job, "nd");
    ASSERT_EQ(bump.channels, (std::vector<std::string>{"dDdu", "dDdv"}));
    for (int j = 0; j < 64; ++j)
      for (int i = 0; i < 64; ++i) {
        ASSERT_FLOAT_EQ(bump.at(i, j, 0), 0.5f * noise.at(i, j, 1)) << extra;
        ASSERT_FLOAT_EQ(bump.at(i, j, 1), 0.5f * noise.at(i, j, 2)) << extra;
      }
  }
}

// Far from the origin and under a violent warp: cellular noise at +-2^30 cells is as exact as at
// the origin (the point's cell and fraction are split on the host), and a warp of 30 cells over
// eight octaves (7200 cells at the last, near the 8192 kiln allows: fractions carried into cells
// far away) stays finite and within its bound.
TEST(NoiseStress, FarCellularAndViolentWarpsStayExactAndBounded) {
  const auto far = bake_noise_flags({{"basis", "cellular"},
                                     {"cellular", "f2"},
                                     {"size", "64"},
                                     {"frequency", "4"},
                                     {"origin", "1073741824.25,-1073741824.5,7"}});
  const Lattice l{4, 4, 1073741824.25, -1073741824.5, 7};
  double worst = 0;
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 64; ++i) {
      const auto p = l.at((i + 0.5) / 64, (j + 0.5) / 64, 0);
      worst = std::max(worst, std::fabs(far.at(i, j, 0) - cellular(p[0], p[1], p[2], "euclidean", 1).f2));
    }
  EXPECT_LT(worst, 2e-6);
  for (const char* basis : {"perlin", "value", "cellular"}) {
    const auto v = bake_noise_flags({{"basis", basis},
                                     {"size", "128"},
                                     {"frequency", "4"},
                                     {"octaves", "8"},
                                     {"warp_amplitude", "30"},
                                     {"warp_octaves", "4"},
                                     {"derivatives", "true"},
                                     {"tileable", "true"}});
    for (float x : v.pixels) ASSERT_TRUE(std::isfinite(x)) << basis;
    double bound = 0;
    for (std::size_t k = 0; k < v.pixels.size(); k += 3) bound = std::max(bound, double(std::fabs(v.pixels[k])));
    EXPECT_LT(bound, std::string(basis) == "cellular" ? 2 * 1.6 : 2 * 1.1) << basis;  // sum 0.5^k < 2
  }
}
