// The noise kernel against an independent double-precision transcription of Perlin's reference.
#include <gtest/gtest.h>

#include <cmath>

#include "gpu_environment.h"
#include "kiln/bakers/noise/noise.h"
#include "kiln/core/text.h"
#include "perlin_reference.h"

using Flags = std::vector<std::pair<std::string, std::string>>;

namespace {

// Octave offsets as docs/CONVENTIONS.md defines them: k times (golden ratio, silver ratio, 37).
double offset(int k, int axis) {
  const double c[3] = {1.6180339887498949, 2.4142135623730951, 37.0};
  return k * c[axis];
}

// fBm (or turbulence, ridged) of the reference, per docs/CONVENTIONS.md's sampling, in double.
double reference_fbm(double x, double y, double z, int octaves, double lacunarity, double gain,
                     const std::string& fractal = "fbm") {
  double sum = 0, amp = 1, scale = 1;
  for (int k = 0; k < octaves; ++k) {
    double n = ref::perlin(scale * x + offset(k, 0), scale * y + offset(k, 1), scale * z + offset(k, 2));
    sum += amp * (fractal == "fbm"          ? n
                  : fractal == "turbulence" ? std::fabs(n)
                                            : (1 - std::fabs(n)) * (1 - std::fabs(n)));
    amp *= gain;
    scale *= lacunarity;
  }
  return sum;
}

struct Grid {
  int w, h;
  double fx, fy, ox, oy, oz;
  double x(int i) const { return ox + (i + 0.5) * fx / w; }
  double y(int j) const { return oy + (j + 0.5) * fy / h; }
};

double max_error(const kiln::io::Image& img, const Grid& g, const std::function<double(double, double)>& f) {
  double worst = 0;
  for (int j = 0; j < g.h; ++j)
    for (int i = 0; i < g.w; ++i) worst = std::max(worst, std::fabs(double(img.at(i, j, 0)) - f(g.x(i), g.y(j))));
  return worst;
}

}  // namespace

// One octave at coordinates that float represents exactly: the only error left is the kernel's
// float32 arithmetic, a few ulp of values of size ~1, so 3e-7 (the bound) holds.
TEST(Noise, MatchesPerlinsReferenceAtFloatExactCoordinates) {
  for (const char* origin : {"0,0,0", "0,0,0.5", "-3.25,-7.5,1.75", "100.5,37.25,-2.125"}) {
    auto img = bake_noise_flags({{"size", "256,128"}, {"frequency", "8,4"}, {"origin", origin}});
    kiln::job::Value v;
    ASSERT_EQ(img.width, 256);
    ASSERT_EQ(img.channels, std::vector<std::string>{"Y"});
    double o[3];
    std::sscanf(origin, "%lf,%lf,%lf", &o[0], &o[1], &o[2]);
    Grid g{256, 128, 8, 4, o[0], o[1], o[2]};
    double err = max_error(img, g, [&](double x, double y) { return ref::perlin(x, y, o[2]); });
    EXPECT_LE(err, 3e-7) << "origin " << origin;
  }
}

// Far from the origin the texel positions are an exact lattice cell plus a small fraction, so
// the error stays at float precision of the fraction (~1e-7 in position, x gradient <= ~2.5).
TEST(Noise, FarOriginsAreAsAccurateAsTheOrigin) {
  for (double far : {1048576.0, 16777216.0}) {
    const double ox = far + 0.1, oy = far - 0.3, oz = 0.7;
    auto img = bake_noise_flags({{"size", "128"}, {"frequency", "5"}, {"origin", kiln::concat(ox, ",", oy, ",", oz)}});
    Grid g{128, 128, 5, 5, ox, oy, oz};
    EXPECT_LE(max_error(img, g, [&](double x, double y) { return ref::perlin(x, y, oz); }), 1e-6) << far;
  }
}

// Origins that float cannot hold, near 2^20 and 2^24 cells, and fractions that are no short binary
// number: the in-cell coordinate is an exact integer cell plus a fraction formed by an exact
// two-float sum, and the fade curve is evaluated about its centre (perlin.glsl), so what is left is
// a few roundings of values below 1, as at float-exact coordinates: the same 3e-7 bound
// (measured 1.05e-6 and 1.27e-6 at the first two with the fade in powers of t; now 2.3e-7).
TEST(Noise, OriginsFloatCannotHoldAreAsExactAsFloatExactOnes) {
  for (const char* origin :
       {"1048576.000003,2097152.0000017,0.25", "16777216.0000153,-16777216.0000305,7.75", "0.1,0.3,0.7"}) {
    auto img = bake_noise_flags({{"size", "256"}, {"frequency", "8"}, {"origin", origin}});
    double o[3];
    std::sscanf(origin, "%lf,%lf,%lf", &o[0], &o[1], &o[2]);
    Grid g{256, 256, 8, 8, o[0], o[1], o[2]};
    const double err = max_error(img, g, [&](double x, double y) { return ref::perlin(x, y, o[2]); });
    std::printf("origin %s: max error %.3g\n", origin, err);
    EXPECT_LE(err, 3e-7) << "origin " << origin;
  }
}

// fBm sums octaves at lattice offsets the docs define; each octave's coordinate carries one float
// rounding (<= 6e-8 cells) on top of the one-octave error, and amplitudes sum to < 2: 1e-6.
TEST(Noise, FbmTurbulenceAndRidgedMatchTheReferenceSums) {
  for (const char* fractal : {"fbm", "turbulence", "ridged"}) {
    auto img = bake_noise_flags({{"size", "128"},
                                 {"frequency", "4"},
                                 {"octaves", "6"},
                                 {"lacunarity", "2"},
                                 {"gain", "0.5"},
                                 {"fractal", fractal},
                                 {"origin", "0.25,0.5,0.125"}});
    Grid g{128, 128, 4, 4, 0.25, 0.5, 0.125};
    double err = max_error(img, g, [&](double x, double y) { return reference_fbm(x, y, 0.125, 6, 2, 0.5, fractal); });
    EXPECT_LE(err, 1e-6) << fractal;
  }
}

TEST(Noise, NonIntegerLacunarityFollowsTheSameDefinition) {
  auto img =
      bake_noise_flags({{"size", "96"}, {"frequency", "3"}, {"octaves", "4"}, {"lacunarity", "1.7"}, {"gain", "0.6"}});
  Grid g{96, 96, 3, 3, 0, 0, 0};
  EXPECT_LE(max_error(img, g, [&](double x, double y) { return reference_fbm(x, y, 0, 4, 1.7, 0.6); }), 1e-6);
}

TEST(Noise, SeededPermutationMatchesTheReferenceWithThatTable) {
  auto perm = kiln::bakers::seeded_permutation(7);
  int table[256];
  std::copy(perm.begin(), perm.end(), table);
  auto img = bake_noise_flags({{"size", "128"}, {"frequency", "6"}, {"permutation", "7"}, {"origin", "0,0,0.5"}});
  Grid g{128, 128, 6, 6, 0, 0, 0.5};
  EXPECT_LE(max_error(img, g, [&](double x, double y) { return ref::perlin_periodic(table, x, y, 0.5, 256, 256); }),
            3e-7);
  auto reference = bake_noise_flags({{"size", "128"}, {"frequency", "6"}, {"origin", "0,0,0.5"}});
  EXPECT_NE(img.pixels, reference.pixels);
}

TEST(Noise, TileableMatchesThePeriodicReference) {
  int table[256];
  std::copy(ref::kPerlinPermutation, ref::kPerlinPermutation + 256, table);
  auto img = bake_noise_flags({{"size", "128,96"}, {"frequency", "4,3"}, {"tileable", "true"}, {"origin", "0,0,0.5"}});
  Grid g{128, 96, 4, 3, 0, 0, 0.5};
  EXPECT_LE(max_error(img, g, [&](double x, double y) { return ref::perlin_periodic(table, x, y, 0.5, 4, 3); }), 3e-7);
}

// Periods above 256 that are not multiples of 256 wrap where the 256-entry hash table does not:
// the kernel's corner table needs its patch path at the last cell of each period.
TEST(Noise, TileablePeriodsAbove256MatchThePeriodicReference) {
  int table[256];
  std::copy(ref::kPerlinPermutation, ref::kPerlinPermutation + 256, table);
  auto img =
      bake_noise_flags({{"size", "1200,512"}, {"frequency", "300,256"}, {"tileable", "true"}, {"origin", "0,0,0.5"}});
  Grid g{1200, 512, 300, 256, 0, 0, 0.5};
  EXPECT_LE(max_error(img, g, [&](double x, double y) { return ref::perlin_periodic(table, x, y, 0.5, 300, 256); }),
            3e-7);
  // The seam between the last and first column is an ordinary neighbour step.
  double seam = 0, interior = 0;
  for (int j = 0; j < 512; ++j) {
    seam = std::max(seam, double(std::fabs(img.at(0, j, 0) - img.at(1199, j, 0))));
    for (int i = 0; i + 1 < 1200; ++i)
      interior = std::max(interior, double(std::fabs(img.at(i + 1, j, 0) - img.at(i, j, 0))));
  }
  EXPECT_LE(seam, interior);
}

TEST(Noise, TileableTextureShiftedByOnePeriodIsIdentical) {
  Flags base = {{"size", "128,96"}, {"frequency", "4,3"}, {"octaves", "3"}, {"tileable", "true"}};
  auto a = bake_noise_flags(base);
  for (const char* shift : {"4,0,0", "0,3,0", "-8,6,0"}) {
    Flags shifted = base;
    shifted.push_back({"origin", shift});
    auto b = bake_noise_flags(shifted);
    EXPECT_EQ(a.pixels, b.pixels) << "shift " << shift;
  }
}

TEST(Noise, TileableSeamIsNoLargerThanInteriorSteps) {
  auto img = bake_noise_flags({{"size", "128"}, {"frequency", "5"}, {"octaves", "4"}, {"tileable", "true"}});
  double interior = 0, seam = 0;
  for (int j = 0; j < 128; ++j)
    for (int i = 0; i < 128; ++i) {
      if (i + 1 < 128) interior = std::max(interior, double(std::fabs(img.at(i + 1, j, 0) - img.at(i, j, 0))));
      if (j + 1 < 128) interior = std::max(interior, double(std::fabs(img.at(i, j + 1, 0) - img.at(i, j, 0))));
    }
  for (int k = 0; k < 128; ++k) {
    seam = std::max(seam, double(std::fabs(img.at(0, k, 0) - img.at(127, k, 0))));
    seam = std::max(seam, double(std::fabs(img.at(k, 0, 0) - img.at(k, 127, 0))));
  }
  EXPECT_GT(interior, 0.0);
  EXPECT_LE(seam, interior);
  // A non-tileable texture of the same frequency does not wrap: its seam is a jump.
  auto open = bake_noise_flags({{"size", "128"}, {"frequency", "5.5"}, {"octaves", "4"}});
  double open_seam = 0;
  for (int k = 0; k < 128; ++k)
    open_seam = std::max(open_seam, double(std::fabs(open.at(0, k, 0) - open.at(127, k, 0))));
  EXPECT_GT(open_seam, 2 * interior);
}

// Analytic derivatives against central differences of the double reference, step 1e-5 in u:
// truncation ~ h^2 |f'''| / 6 < 5e-6 here, and the kernel's float32 sum of terms up to
// ~12 cells/unit x gradient ~3 rounds to ~1e-5; tolerance 3e-5 absolute (values reach ~20).
TEST(Noise, AnalyticDerivativesMatchCentralDifferencesOfTheReference) {
  const int n = 64;
  auto img = bake_noise_flags(
      {{"size", "64"}, {"frequency", "4"}, {"octaves", "3"}, {"derivatives", "true"}, {"origin", "0.5,0.25,0.3"}});
  ASSERT_EQ(img.channels, (std::vector<std::string>{"Y", "dYdu", "dYdv"}));
  const double h = 1e-5;
  auto f = [&](double u, double v) { return reference_fbm(0.5 + 4 * u, 0.25 + 4 * v, 0.3, 3, 2, 0.5); };
  double worst = 0, largest = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double u = (i + 0.5) / n, v = (j + 0.5) / n;
      double du = (f(u + h, v) - f(u - h, v)) / (2 * h), dv = (f(u, v + h) - f(u, v - h)) / (2 * h);
      worst = std::max({worst, std::fabs(img.at(i, j, 1) - du), std::fabs(img.at(i, j, 2) - dv)});
      largest = std::max({largest, std::fabs(du), std::fabs(dv)});
    }
  EXPECT_GT(largest, 5.0);  // the test would be vacuous on a flat field
  EXPECT_LE(worst, 3e-5);
  // Turning derivatives on leaves the value channel bit-identical.
  auto plain = bake_noise_flags({{"size", "64"}, {"frequency", "4"}, {"octaves", "3"}, {"origin", "0.5,0.25,0.3"}});
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) ASSERT_EQ(img.at(i, j, 0), plain.at(i, j, 0));
}

TEST(Noise, DerivativesOfTurbulenceAndRidgedFollowTheChainRule) {
  for (const char* fractal : {"turbulence", "ridged"}) {
    const int n = 48;
    auto img = bake_noise_flags({{"size", "48"},
                                 {"frequency", "3"},
                                 {"octaves", "2"},
                                 {"fractal", fractal},
                                 {"derivatives", "true"},
                                 {"origin", "0.1,0.2,0.3"}});
    const double h = 1e-6;
    auto f = [&](double u, double v) { return reference_fbm(0.1 + 3 * u, 0.2 + 3 * v, 0.3, 2, 2, 0.5, fractal); };
    int checked = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        double u = (i + 0.5) / n, v = (j + 0.5) / n;
        // |n| has a kink where n = 0; skip texels whose stencil could straddle one.
        double d1 = (f(u + h, v) - f(u, v)) / h, d2 = (f(u, v) - f(u - h, v)) / h;
        if (std::fabs(d1 - d2) > 1e-3) continue;
        double du = (f(u + h, v) - f(u - h, v)) / (2 * h);
        EXPECT_NEAR(img.at(i, j, 1), du, 3e-5) << fractal << " at " << i << "," << j;
        ++checked;
      }
    EXPECT_GT(checked, n * n * 9 / 10);
  }
}

TEST(Noise, UnitNormalisationMapsFbmIntoZeroToOne) {
  auto raw = bake_noise_flags({{"size", "64"}, {"octaves", "4"}});
  auto unit = bake_noise_flags({{"size", "64"}, {"octaves", "4"}, {"normalize", "unit"}});
  const float total = 1 + 0.5f + 0.25f + 0.125f;
  for (std::size_t k = 0; k < raw.pixels.size(); ++k) {
    EXPECT_NEAR(unit.pixels[k], 0.5f + 0.5f * raw.pixels[k] / total, 1e-6f);
    EXPECT_GE(unit.pixels[k], 0.0f);
    EXPECT_LE(unit.pixels[k], 1.0f);
  }
}

// 2560 x 2560 x 3 floats in bands of at most 16 MiB: 546 rows of 30 KiB each (a multiple of the
// 256-byte band alignment), five bands. Rows on both sides of every band boundary must be as exact
// as any (float-exact coordinates: 10 cells / 2560 texels).
TEST(Noise, BandBoundariesAreSeamless) {
  const kiln::job::Job job = kiln::oneshot_job(
      "noise", {{"size", "2560"}, {"frequency", "10"}, {"derivatives", "true"}, {"origin", "0,0,0.5"}}, "unused.exr");
  auto img = banded_session(16u << 20).compute(job, "noise");
  Grid g{2560, 2560, 10, 10, 0, 0, 0.5};
  const int rows_per_band = int((16u << 20) / (2560u * 3 * 4));
  double worst = 0;
  int boundaries = 0;
  for (int edge = rows_per_band; edge < 2560; edge += rows_per_band, ++boundaries)
    for (int j : {edge - 1, edge})
      for (int i = 0; i < 2560; i += 3)
        worst = std::max(worst, std::fabs(img.at(i, j, 0) - ref::perlin(g.x(i), g.y(j), 0.5)));
  EXPECT_EQ(boundaries, 4);
  EXPECT_LE(worst, 3e-7);
}

// Stress (docs/HARDENING.md): origins out to +-2^30 cells, on every axis, stay at float precision
// of the fraction (1e-6 against the double reference, as near the origin) and never NaN.
TEST(NoiseStress, OriginsOutToTwoToTheThirtyStayExact) {
  for (double far : {1073741824.0, -1073741824.0, 1073741823.0}) {
    const double ox = far + 0.375, oy = -far + 0.125, oz = far + 0.5;
    auto img = bake_noise_flags({{"size", "64"}, {"frequency", "3"}, {"origin", kiln::concat(ox, ",", oy, ",", oz)}});
    Grid g{64, 64, 3, 3, ox, oy, oz};
    for (float v : img.pixels) ASSERT_TRUE(std::isfinite(v)) << far;
    EXPECT_LE(max_error(img, g, [&](double x, double y) { return ref::perlin(x, y, oz); }), 1e-6) << far;
  }
}

// Octaves up to where float runs out: the last octave that kiln accepts (2^23 lattice cells
// across; one more is refused, with the octave named, by the CLI test) is finite everywhere and
// still matches the double reference: its coordinates reach float's 2^-24 relative spacing,
// yet the split into an exact lattice cell and a float fraction keeps every octave at the
// fraction's precision (measured 4e-7; bound 2e-6).
TEST(NoiseStress, OctavesToTheFloatLimitStayFiniteAndBounded) {
  auto img = bake_noise_flags({{"size", "64"},
                               {"frequency", "4"},
                               {"octaves", "21"},
                               {"lacunarity", "2"},
                               {"gain", "0.5"},
                               {"origin", "0.25,0.5,0.125"}});
  Grid g{64, 64, 4, 4, 0.25, 0.5, 0.125};
  double most = 0;
  for (float v : img.pixels) {
    ASSERT_TRUE(std::isfinite(v));
    most = std::max(most, double(std::fabs(v)));
  }
  EXPECT_LT(most, 2.0);  // |noise| <= ~1 per octave, amplitudes sum below 2
  const double err = max_error(img, g, [&](double x, double y) { return reference_fbm(x, y, 0.125, 21, 2, 0.5); });
  std::printf("21 octaves: max |value| %.3f, max error against the double reference %.2e\n", most, err);
  EXPECT_LE(err, 2e-6);
}
