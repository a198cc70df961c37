// The IBL baker against closed forms (a constant and a linear environment, one spherical
// harmonic) and against double-precision quadratures written here: the BRDF table by a fine
// product rule, the specular levels by a brute-force sum over a fine cube.
#include <ImfEnvmapAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfStandardAttributes.h>
#include <ImfTiledInputFile.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include "gpu_environment.h"
#include "kiln/bakers/ibl/ibl.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using kiln::concat;
using kiln::test::dot;
using kiln::test::kPi;
using kiln::test::normalized;
using kiln::test::scratch_dir;
using kiln::test::Vec3;
using Flags = std::vector<std::pair<std::string, std::string>>;

namespace {

using EnvFn = std::function<Vec3(const Vec3&)>;

// The GL face table (docs/CONVENTIONS.md), written out again here.
Vec3 face_dir(int f, double sc, double tc) {
  switch (f) {
    case 0: return {1, -tc, -sc};
    case 1: return {-1, -tc, sc};
    case 2: return {sc, 1, tc};
    case 3: return {sc, -1, -tc};
    case 4: return {sc, -tc, 1};
    default: return {-sc, -tc, -1};
  }
}
Vec3 texel_dir(int f, int i, int j, int n) {
  return normalized(face_dir(f, (2 * i + 1.0) / n - 1, (2 * j + 1.0) / n - 1));
}

// A lat-long (gl) file of f at texel centres.
fs::path latlong_file(const std::string& name, int w, const EnvFn& f) {
  const int h = w / 2;
  const fs::path p = scratch_dir() / (name + ".exr");
  if (fs::exists(p)) return p;
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  img.channels = {"R", "G", "B"};
  img.pixels.resize(std::size_t(w) * h * 3);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const double phi = 2 * kPi * ((i + 0.5) / w - 0.5), theta = kPi * (j + 0.5) / h;
      const Vec3 v = f({std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi)});
      for (int c = 0; c < 3; ++c) img.at(i, j, c) = float(v[c]);
    }
  kiln::io::write_exr(p, img, {});
  return p;
}

kiln::io::Image ibl(const fs::path* input, Flags flags, const std::string& output = "unused.exr") {
  if (input) flags.push_back({"input", input->string()});
  return test_session().compute(kiln::oneshot_job("ibl", flags, output), "ibl");
}

Vec3 texel(const kiln::io::Image& img, int x, int y) { return {img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)}; }

// Texel (i, j) of face f of specular level m in the stacked result (levels' face stacks one under another).
Vec3 level_texel(const kiln::io::Image& img, int size, int m, int f, int i, int j) {
  int row = 0;
  for (int k = 0; k < m; ++k) row += 6 * std::max(1, size >> k);
  const int n = std::max(1, size >> m);
  return texel(img, i, row + f * n + j);
}

double max_relative(const Vec3& got, const Vec3& want) {
  double worst = 0;
  for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(got[c] - want[c]) / std::abs(want[c]));
  return worst;
}

// ---- The environments.

const Vec3 kConstant = {0.7, 1.3, 2.0};
Vec3 constant(const Vec3&) { return kConstant; }

// L = a + b . d per channel: E(n) / pi = a + (2/3) b . n exactly.
const Vec3 kA = {1.0, 0.8, 0.6};
const std::array<Vec3, 3> kB = {Vec3{0.3, -0.2, 0.1}, Vec3{-0.1, 0.25, 0.2}, Vec3{0.05, 0.1, -0.3}};
Vec3 linear(const Vec3& d) { return {kA[0] + dot(kB[0], d), kA[1] + dot(kB[1], d), kA[2] + dot(kB[2], d)}; }

// Mid-frequency detail and an HDR sun (peak 400, e^-1 radius 2.9 degrees), different per channel.
Vec3 sunny(const Vec3& d0) {
  const Vec3 d = normalized(d0);
  const Vec3 sun = normalized({-0.4, 0.6, 0.5});
  const double x = d[0], y = d[1], z = d[2];
  const double base = 1 + 0.4 * x - 0.3 * y * z + 0.2 * z * z;
  const double detail = 0.25 * std::sin(6 * x + 1) * std::cos(5 * y) * std::sin(4 * z + 0.5);
  const double s = 400 * std::exp((dot(d, sun) - 1) / 1.3e-3);
  return {base + detail + s, 0.9 * base - detail + 0.7 * s, 0.6 + 0.3 * y + 0.4 * s};
}

// ---- References in double precision.

// LD(n, alpha) with v = n: a sum over the texels of an n x n cube of f at texel centres, each
// weighted by D(h) (n.l)+ and its exact solid angle.
Vec3 specular_reference(const EnvFn& f, const Vec3& n, double alpha, int faces) {
  const double a2 = alpha * alpha;
  Vec3 sum{};
  double weight = 0;
  for (int face = 0; face < 6; ++face)
    for (int j = 0; j < faces; ++j)
      for (int i = 0; i < faces; ++i) {
        const Vec3 l = texel_dir(face, i, j, faces);
        const double nol = dot(n, l);
        if (nol <= 0) continue;
        const Vec3 h = normalized({n[0] + l[0], n[1] + l[1], n[2] + l[2]});
        const double noh = dot(n, h), q = noh * noh * (a2 - 1) + 1;
        const double w = a2 / (kPi * q * q) * nol * kiln::bakers::cube_texel_solid_angle(i, j, faces);
        const Vec3 v = f(l);
        for (int c = 0; c < 3; ++c) sum[c] += w * v[c];
        weight += w;
      }
  return {sum[0] / weight, sum[1] / weight, sum[2] / weight};
}

// The split-sum terms at (NoV, r) by the midpoint rule over the GGX sample space: in u, where
// xi = 1 - (1 - u)^2 (f / pdf grows as (1 - xi)^-1/2 where h nears the horizon, which this absorbs),
// and for each u in phi over the arc where l lies above the horizon (found here by bisection on
// NoL and VoH themselves). Fine enough (rows x columns nodes) that its own error is below 1e-5.
std::array<double, 2> brdf_reference(double nov, double r, int rows, int columns) {
  const double a2 = r * r * r * r;
  const Vec3 v = {std::sqrt(1 - nov * nov), 0, nov};
  double scale = 0, bias = 0;
  for (int a = 0; a < rows; ++a) {
    const double u = (a + 0.5) / rows, xi = u * (2 - u);
    const double t2 = a2 * xi / ((1 - u) * (1 - u)), c = 1 / std::sqrt(1 + t2), s = std::sqrt(t2) * c;
    auto visible = [&](double phi) {
      const Vec3 h = {s * std::cos(phi), s * std::sin(phi), c};
      const double voh = dot(v, h);
      return voh > 0 && 2 * voh * h[2] - v[2] > 0;
    };
    if (!visible(0)) continue;  // NoL and VoH fall as |phi| grows: phi = 0 is the most visible
    double lo = 0, hi = kPi;
    if (visible(kPi)) {
      lo = kPi;
    } else {
      for (int it = 0; it < 60; ++it) (visible(0.5 * (lo + hi)) ? lo : hi) = 0.5 * (lo + hi);
    }
    const double phi_max = lo;
    double row_scale = 0, row_bias = 0;
    for (int b = 0; b < columns; ++b) {
      const double phi = phi_max * (b + 0.5) / columns;
      const Vec3 h = {s * std::cos(phi), s * std::sin(phi), c};
      const double voh = dot(v, h), nol = std::max(0.0, 2 * voh * h[2] - v[2]);
      const double vis =
          0.5 / (nol * std::sqrt(nov * nov * (1 - a2) + a2) + nov * std::sqrt(nol * nol * (1 - a2) + a2));
      const double g = 4 * vis * nol * voh / h[2], fc = std::pow(1 - voh, 5);
      row_scale += (1 - fc) * g;
      row_bias += fc * g;
    }
    // (1 / 2 pi) over phi in [-pi, pi]: twice the arc [0, phi_max]; dxi = 2 (1 - u) du.
    const double w = 2 * (1 - u) * phi_max / columns / kPi;
    scale += row_scale * w;
    bias += row_bias * w;
  }
  return {scale / rows, bias / rows};
}

}  // namespace

// ---- Closed forms.

TEST(Ibl, AConstantEnvironmentGivesThatConstantInEveryMap) {
  const fs::path in = latlong_file("constant", 256, constant);
  // 5 levels, down to 1x1. Each level is a sum normalised by the same sum for L = 1, so a constant
  // comes back but for float rounding over the few hundred texels each sum adds (measured 2.2e-6).
  const kiln::io::Image spec = ibl(&in, {{"size", "16"}}, "unused_{mip}.exr");
  for (int m = 0; m < 5; ++m)
    for (int f = 0; f < 6; ++f) {
      const int n = std::max(1, 16 >> m);
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          EXPECT_LT(max_relative(level_texel(spec, 16, m, f, i, j), kConstant), 1e-5) << "level " << m;
    }
  // Irradiance: texels wholly above the horizon add exactly n . m; the straddling ones are approximated.
  const kiln::io::Image irr = ibl(&in, {{"map", "irradiance"}, {"size", "8"}});
  for (int y = 0; y < irr.height; ++y)
    for (int x = 0; x < irr.width; ++x) EXPECT_LT(max_relative(texel(irr, x, y), kConstant), 1e-3) << x << "," << y;
  const kiln::io::Image sh = ibl(&in, {{"map", "sh"}}, "unused.json");
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(sh.at(0, 0, c), kConstant[c] * 2 * std::sqrt(kPi), 1e-5 * kConstant[c]);  // L int Y00 = L sqrt(4 pi)
    for (int k = 1; k < 9; ++k) EXPECT_NEAR(sh.at(k, 0, c), 0, 1e-5) << "coefficient " << k;
  }
}

TEST(Ibl, ALinearEnvironmentHasIrradianceAPlusTwoThirdsBDotN) {
  const fs::path in = latlong_file("linear", 512, linear);
  for (const char* method : {"exact", "sh"}) {
    const kiln::io::Image irr = ibl(&in, {{"map", "irradiance"}, {"size", "16"}, {"method", method}});
    double worst = 0;
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < 16; ++j)
        for (int i = 0; i < 16; ++i) {
          const Vec3 n = texel_dir(f, i, j, 16);
          const Vec3 want = {kA[0] + 2.0 / 3 * dot(kB[0], n), kA[1] + 2.0 / 3 * dot(kB[1], n),
                             kA[2] + 2.0 / 3 * dot(kB[2], n)};
          worst = std::max(worst, max_relative(texel(irr, i, f * 16 + j), want));
        }
    // The issue's bound for irradiance; the lat-long's bilinear reading of a linear function is exact
    // to float rounding, so what is left is the quadrature.
    EXPECT_LT(worst, 1e-3) << method;
    std::printf("irradiance (%s) of a linear environment: max relative error %.3g\n", method, worst);
  }
}

// For L = a + b.d the specular lobe's mean direction is n: LD(n) = a + R(alpha) b.n, with
// R = int t f dl / int f dl, f = D(h) t and t = n.l; in GGX's sample variable xi (c^2 = (n.h)^2 =
// 1 / (1 + alpha^2 xi / (1 - xi)), t = 2 c^2 - 1, dl = 4 c dh) R = int t^2 dxi / int t dxi over
// t > 0, smooth, by the midpoint rule in double here.
double linear_specular_ratio(double alpha) {
  const double a2 = alpha * alpha, top = 1 / (1 + a2);
  double num = 0, den = 0;
  const int nodes = 200000;
  for (int k = 0; k < nodes; ++k) {
    const double xi = (k + 0.5) / nodes * top, c2 = 1 / (1 + a2 * xi / (1 - xi)), t = 2 * c2 - 1;
    num += t * t, den += t;
  }
  return num / den;
}

// What is left is the tree's quadrature of the lobe itself (second order in each texel, the
// horizon's ring refined to an estimated 2e-4 of W, r < 1/4 on a coarser tree): measured 1.8e-5
// to 1.3e-4 relative at most over every texel of every level; held to 5e-4. The lat-long's
// reading of a linear function is exact to rounding.
TEST(Ibl, ALinearEnvironmentHasSpecularLevelsAPlusRBDotN) {
  const fs::path in = latlong_file("linear", 1024, linear);
  const int size = 32, mips = 6;
  const kiln::io::Image spec = ibl(&in, {{"size", concat(size)}}, "unused_{mip}.exr");
  for (int m = 1; m < mips; ++m) {
    const int n = size >> m;
    const double r = double(m) / (mips - 1), ratio = linear_specular_ratio(r * r);
    double worst = 0;
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const Vec3 d = texel_dir(f, i, j, n);
          const Vec3 want = {kA[0] + ratio * dot(kB[0], d), kA[1] + ratio * dot(kB[1], d),
                             kA[2] + ratio * dot(kB[2], d)};
          worst = std::max(worst, max_relative(level_texel(spec, size, m, f, i, j), want));
        }
    std::printf("specular level %d (r %.2f, R %.4f) of a linear environment: max relative error %.3g\n", m, r, ratio,
                worst);
    EXPECT_LT(worst, 5e-4) << "level " << m;
  }
}

// With a sun, against the cosine convolution summed in double over a 128^2-face cube: the sun's
// texels are taken out and summed as points, so none straddles a horizon coarsely (before they
// were, the error was 5e-3 here). Measured 4.7e-4; the issue's bound is 1e-3.
TEST(Ibl, IrradianceWithASunAgreesWithABruteForceConvolution) {
  const fs::path in = latlong_file("sunny", 2048, sunny);
  const kiln::io::Image irr = ibl(&in, {{"map", "irradiance"}, {"size", "8"}});
  const int faces = 128;
  std::vector<Vec3> dir, value;
  std::vector<double> omega;
  for (int f = 0; f < 6; ++f)
    for (int j = 0; j < faces; ++j)
      for (int i = 0; i < faces; ++i) {
        dir.push_back(texel_dir(f, i, j, faces));
        value.push_back(sunny(dir.back()));
        omega.push_back(kiln::bakers::cube_texel_solid_angle(i, j, faces));
      }
  double worst = 0;
  for (int f = 0; f < 6; ++f)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        const Vec3 n = texel_dir(f, i, j, 8);
        Vec3 want{};
        for (std::size_t t = 0; t < dir.size(); ++t) {
          const double nol = dot(n, dir[t]);
          if (nol > 0)
            for (int c = 0; c < 3; ++c) want[c] += value[t][c] * nol * omega[t] / kPi;
        }
        worst = std::max(worst, max_relative(texel(irr, i, f * 8 + j), want));
      }
  std::printf("irradiance with a sun: max relative error %.3g\n", worst);
  EXPECT_LT(worst, 1e-3);
}

TEST(Ibl, AnEnvironmentOfOneHarmonicHasThatCoefficientAlone) {
  for (int k : {1, 6, 8}) {
    const fs::path in = latlong_file(concat("harmonic", k), 1024, [k](const Vec3& d) {
      const double y = kiln::bakers::sh_basis(d[0], d[1], d[2])[k];
      return Vec3{y, 2 * y, -y};
    });
    for (const bool convolve : {false, true}) {
      const kiln::io::Image sh = ibl(&in, {{"map", "sh"}, {"convolve", convolve ? "true" : "false"}}, "unused.json");
      const double band = k == 0 ? 0 : k < 4 ? 1 : 2;
      const double a = convolve ? kiln::bakers::sh_cosine_lobe(int(band)) : 1.0;
      for (int i = 0; i < 9; ++i)
        for (int c = 0; c < 3; ++c) {
          const double want = i == k ? a * (c == 1 ? 2 : c == 0 ? 1 : -1) : 0;
          // The issue's bound, 1e-4 of c0, taken against the channel's amplitude (1, 2, 1) as c0 is 0
          // here: what is left is the lat-long's bilinear interpolation (texels of 0.35 degrees).
          const double amplitude = c == 1 ? 2 : 1;
          EXPECT_NEAR(sh.at(i, 0, c), want, 1e-4 * amplitude)
              << "Y" << k << " -> coefficient " << i << " channel " << c;
        }
    }
  }
}

TEST(Ibl, ShBasisIsOrthonormalOnTheSphere) {
  // An independent check of the basis constants: a product rule over (theta, phi).
  double gram[9][9] = {};
  const int nt = 200, np = 400;
  for (int a = 0; a < nt; ++a)
    for (int b = 0; b < np; ++b) {
      const double t = kPi * (a + 0.5) / nt, p = 2 * kPi * (b + 0.5) / np;
      const auto y = kiln::bakers::sh_basis(std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t));
      const double w = std::sin(t) * (kPi / nt) * (2 * kPi / np);
      for (int i = 0; i < 9; ++i)
        for (int j = 0; j < 9; ++j) gram[i][j] += y[i] * y[j] * w;
    }
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) EXPECT_NEAR(gram[i][j], i == j ? 1 : 0, 1e-4) << i << "," << j;
}

// ---- Quadratures.

TEST(Ibl, BrdfTableAgreesWithADoublePrecisionQuadratureAtTexelCentres) {
  const int n = 32;
  const kiln::io::Image table = ibl(nullptr, {{"map", "brdf"}, {"size", concat(n)}});
  ASSERT_EQ(table.width, n);
  ASSERT_EQ(table.channel_count(), 2u);
  double worst = 0;
  for (int j : {0, 5, 15, 31})
    for (int i : {0, 1, 7, 16, 31}) {
      const auto want = brdf_reference((i + 0.5) / n, (j + 0.5) / n, 20000, 300);
      for (int c = 0; c < 2; ++c) {
        const double e = std::abs(table.at(i, j, c) - want[c]);
        worst = std::max(worst, e);
        EXPECT_LT(e, 2e-4) << "NoV " << (i + 0.5) / n << ", r " << (j + 0.5) / n << ", channel " << c;
      }
    }
  std::printf("BRDF table: max absolute error %.3g\n", worst);
  // A smooth mirror reflects everything at normal incidence: scale + bias = 1 as r -> 0, NoV -> 1.
  EXPECT_NEAR(table.at(n - 1, 0, 0) + table.at(n - 1, 0, 1), 1.0, 2e-3);
}

// The brute-force reference sums a 128^2-face cube of the analytic function (the sun spans about
// 8 of its texels). Measured, r = 1/3 .. 1: relative RMS 2.1e-6 to 9.9e-5, max 4.8e-6 to 6.7e-4;
// the issue's bound is 2e-3 RMS and 1e-2 max for r >= 0.25. r = 1/6 (a coarser tree, below that
// bound): RMS 7.7e-4, max 5.7e-3.
struct LevelErrors {
  double rms = 0, worst = 0;
};
LevelErrors specular_errors(const EnvFn& env, int faces, const kiln::io::Image& spec, int size, int mips, int m) {
  const int n = size >> m;
  const double r = double(m) / (mips - 1);
  double sum2 = 0, worst = 0;
  int count = 0;
  for (int f = 0; f < 6; ++f)
    for (int j = 0; j < n; j += std::max(1, n / 4))
      for (int i = 0; i < n; i += std::max(1, n / 4)) {
        const Vec3 want = specular_reference(env, texel_dir(f, i, j, n), r * r, faces);
        const Vec3 got = level_texel(spec, size, m, f, i, j);
        for (int c = 0; c < 3; ++c) {
          const double e = (got[c] - want[c]) / want[c];
          sum2 += e * e, worst = std::max(worst, std::abs(e)), ++count;
        }
      }
  const LevelErrors out = {std::sqrt(sum2 / count), worst};
  std::printf("specular level %d (r %.3f): relative RMS %.3g, max %.3g over %d values\n", m, r, out.rms, worst, count);
  return out;
}

TEST(Ibl, SpecularLevelsAgreeWithABruteForceIntegral) {
  const fs::path in = latlong_file("sunny", 2048, sunny);
  const int size = 64, mips = 7;  // r = 0, 1/6, ..., 1
  const kiln::io::Image spec = ibl(&in, {{"size", concat(size)}}, "unused_{mip}.exr");
  for (int m = 1; m < mips; ++m) {
    const LevelErrors e = specular_errors(sunny, 128, spec, size, mips, m);
    EXPECT_LT(e.rms, m == 1 ? 2e-3 : 1e-3) << "level " << m;  // the bound is 2e-3 for r >= 1/4
    EXPECT_LT(e.worst, m == 1 ? 1e-2 : 5e-3) << "level " << m;
  }
}

// Texels on either side of each of the cube's 12 edges see directions one texel apart: their
// difference stays within a few times the interior's steps, at every level.
TEST(Ibl, SpecularLevelsAgreeAcrossCubeEdges) {
  const fs::path in = latlong_file("sunny_small", 512, sunny);
  const int size = 32, mips = 6;
  const kiln::io::Image spec = ibl(&in, {{"size", concat(size)}}, "unused_{mip}.exr");
  for (int m = 0; m < mips - 1; ++m) {
    const int n = size >> m;
    double seam = 0, interior = 0;
    // Across every edge: the texel at the edge of one face and the texel its outward neighbour's
    // direction falls in on the adjacent face.
    for (int f = 0; f < 6; ++f)
      for (int k = 0; k < n; ++k)
        for (int side = 0; side < 4; ++side) {
          const int i = side == 0 ? 0 : side == 1 ? n - 1 : k, j = side == 2 ? 0 : side == 3 ? n - 1 : k;
          const int di = side == 0 ? -1 : side == 1 ? 1 : 0, dj = side == 2 ? -1 : side == 3 ? 1 : 0;
          const Vec3 out = face_dir(f, (2 * (i + di) + 1.0) / n - 1, (2 * (j + dj) + 1.0) / n - 1);
          // The face and texel that direction hits.
          const Vec3 a = {std::abs(out[0]), std::abs(out[1]), std::abs(out[2])};
          int g = 0;
          double sc = 0, tc = 0, ma = 0;
          if (a[0] >= a[1] && a[0] >= a[2]) {
            g = out[0] > 0 ? 0 : 1, ma = a[0], sc = out[0] > 0 ? -out[2] : out[2], tc = -out[1];
          } else if (a[1] >= a[2]) {
            g = out[1] > 0 ? 2 : 3, ma = a[1], sc = out[0], tc = out[1] > 0 ? out[2] : -out[2];
          } else {
            g = out[2] > 0 ? 4 : 5, ma = a[2], sc = out[2] > 0 ? out[0] : -out[0], tc = -out[1];
          }
          const int ii = std::clamp(int((sc / ma + 1) / 2 * n), 0, n - 1),
                    jj = std::clamp(int((tc / ma + 1) / 2 * n), 0, n - 1);
          const Vec3 p = level_texel(spec, size, m, f, i, j), q = level_texel(spec, size, m, g, ii, jj);
          const Vec3 inner = level_texel(spec, size, m, f, std::clamp(i - di, 0, n - 1), std::clamp(j - dj, 0, n - 1));
          for (int c = 0; c < 3; ++c) {
            seam = std::max(seam, std::abs(p[c] - q[c]));
            interior = std::max(interior, std::abs(p[c] - inner[c]));
          }
        }
    std::printf("level %d: largest step across an edge %.4g, next to it inside the face %.4g\n", m, seam, interior);
    EXPECT_LT(seam, 3 * interior + 1e-6) << "level " << m;
  }
}

TEST(Ibl, EveryMapIsTheSameBytesOnEveryRun) {
  const fs::path in = latlong_file("sunny_small", 512, sunny);
  const std::vector<std::pair<Flags, std::string>> maps = {{{{"size", "16"}}, "unused_{mip}.exr"},
                                                           {{{"map", "irradiance"}, {"size", "8"}}, "unused.exr"},
                                                           {{{"map", "sh"}}, "unused.json"}};
  for (const auto& [flags, output] : maps) {
    const kiln::io::Image a = ibl(&in, flags, output), b = ibl(&in, flags, output);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)), 0) << output;
  }
  const kiln::io::Image a = ibl(nullptr, {{"map", "brdf"}, {"size", "16"}}),
                        b = ibl(nullptr, {{"map", "brdf"}, {"size", "16"}});
  EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)), 0) << "brdf";
}

// The whole chain as one tiled, mip-mapped OpenEXR cube: its levels are the per-level files
// (layout openexr, {mip}) bit for bit, then 1x3 and 1x1 levels averaging the 1x6 one, with
// envmap = cube, as OpenImageIO's texture system reads it.
TEST(Ibl, TheChainAsOneMipMappedOpenExrCubeHoldsEveryLevel) {
  const fs::path dir = kiln::test::fresh_dir("chain_file");
  const fs::path in = latlong_file("sunny_small", 512, sunny);
  std::ofstream(dir / "job.toml") << concat("[bake.one]\nkind = \"ibl\"\ninput = \"", in.string(),
                                            "\"\nsize = 16\nlayout = \"openexr\"\noutput = \"chain.exr\"\n"
                                            "[bake.each]\nkind = \"ibl\"\ninput = \"",
                                            in.string(),
                                            "\"\nsize = 16\nlayout = \"openexr\"\noutput = \"level_{mip}.exr\"\n");
  test_session().bake(kiln::load_job(dir / "job.toml", {}), {});
  Imf::TiledInputFile file((dir / "chain.exr").c_str());
  ASSERT_TRUE(Imf::hasEnvmap(file.header()));
  EXPECT_EQ(Imf::envmap(file.header()), Imf::ENVMAP_CUBE);
  ASSERT_EQ(file.numLevels(), 7);  // 16x96 8x48 4x24 2x12 1x6 1x3 1x1
  std::vector<std::vector<float>> levels;
  for (int k = 0; k < file.numLevels(); ++k) {
    const int w = file.levelWidth(k), h = file.levelHeight(k);
    EXPECT_EQ(w, std::max(1, 16 >> k));
    EXPECT_EQ(h, std::max(1, 96 >> k));
    std::vector<float> px(std::size_t(w) * h * 3);
    Imf::FrameBuffer fb;
    for (int c = 0; c < 3; ++c)
      fb.insert(std::string(1, "RGB"[c]), Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data() + c),
                                                     3 * sizeof(float), std::size_t(w) * 3 * sizeof(float)));
    file.setFrameBuffer(fb);
    file.readTiles(0, file.numXTiles(k) - 1, 0, file.numYTiles(k) - 1, k);
    levels.push_back(px);
    if (k < 5) {
      const kiln::io::Image each = kiln::io::read_exr(dir / concat("level_", k, ".exr"));
      ASSERT_EQ(each.pixels.size(), px.size()) << "level " << k;
      EXPECT_EQ(std::memcmp(each.pixels.data(), px.data(), px.size() * sizeof(float)), 0) << "level " << k;
    }
  }
  for (int c = 0; c < 3; ++c) {
    float mean6 = 0;
    for (int y = 0; y < 6; ++y) mean6 += levels[4][y * 3 + c] / 6;
    EXPECT_NEAR(levels[6][c], mean6, 1e-5 * std::abs(mean6));
  }
}

// A pbr preview in a constant environment L: the split sum and the brute force both give
// L ((1 - metallic) base + F0 scale + bias), scale and bias the BRDF table's integrals at the
// pixel's NoV (here by this file's own quadrature). An orthographic camera on +z sees the sphere's
// normal n at each pixel (the AOVs), with v = +z.
TEST(Ibl, APbrPreviewInAConstantEnvironmentMatchesTheClosedFormOnBothHalves) {
  const fs::path dir = kiln::test::fresh_dir("pbr_constant");
  const fs::path in = latlong_file("constant", 256, constant);
  const std::string env = in.string();
  std::ofstream(dir / "job.toml") << concat(
      "[bake.spec]\nkind = \"ibl\"\ninput = \"", env, "\"\nsize = 32\n",
      "[bake.irr]\nkind = \"ibl\"\nmap = \"irradiance\"\ninput = \"", env, "\"\nsize = 8\n",
      "[bake.brdf]\nkind = \"ibl\"\nmap = \"brdf\"\nsize = 64\n", "[bake.ball]\nkind = \"preview\"\ninput = \"", env,
      "\"\nmaterial = \"pbr\"\ntint = [0.9, 0.5, 0.2]\nmetallic = 0.3\nroughness = 0.6\n",
      "ibl_specular = \"spec\"\nibl_irradiance = \"irr\"\nibl_brdf = \"brdf\"\nprojection = \"orthographic\"\n",
      "camera = [0, 0, 5]\ntarget = [0, 0, 0]\nsize = 24\nsamples = 1\naovs = true\noutput = \"ball.exr\"\n");
  test_session().bake(kiln::load_job(dir / "job.toml", {}), {});
  const kiln::io::Image img = kiln::io::read_exr(dir / "ball.exr");
  ASSERT_EQ(img.width, 48);
  const Vec3 base = {0.9, 0.5, 0.2};
  const double metallic = 0.3, r = 0.6;
  auto channel = [&](const char* name) {
    for (std::size_t c = 0; c < img.channel_count(); ++c)
      if (img.channels[c] == name) return int(c);
    ADD_FAILURE() << "no channel " << name;
    return 0;
  };
  const int cr = channel("R"), cg = channel("G"), cb = channel("B"), ca = channel("A"), cz = channel("N.Z");
  const int rgb[3] = {cr, cg, cb};
  int checked = 0;
  double worst[2] = {0, 0};
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 24; ++x) {
      if (img.at(x, y, ca) < 1) continue;   // coverage
      const double nov = img.at(x, y, cz);  // n . v with v = +z
      if (nov < 0.2) continue;              // the grazing rim: both rules are least accurate there
      const auto ab = brdf_reference(nov, r, 1000, 100);
      for (int side = 0; side < 2; ++side) {
        const int px = x + side * 24;
        ASSERT_NEAR(img.at(px, y, cz), nov, 1e-5);
        for (int c = 0; c < 3; ++c) {
          const double f0 = 0.04 * (1 - metallic) + base[c] * metallic;
          const double want = kConstant[c] * ((1 - metallic) * base[c] + f0 * ab[0] + ab[1]);
          worst[side] = std::max(worst[side], std::abs(img.at(px, y, rgb[c]) - want) / want);
        }
      }
      ++checked;
    }
  std::printf("pbr in a constant environment: split sum max relative error %.3g, brute force %.3g (%d pixels)\n",
              worst[0], worst[1], checked);
  for (float v : img.pixels) ASSERT_TRUE(std::isfinite(v));
  EXPECT_GT(checked, 200);
  EXPECT_LT(worst[0], 2e-3);  // the table read bilinearly, the irradiance's straddling texels
  EXPECT_LT(worst[1], 5e-3);  // 1024 Hammersley samples of the BRDF
}

// Numerical stress: a sun of 1e6 over a sky of 1e-6 (12 decades), the smallest sizes (1x1 faces,
// one level; a 2x2 chain), and the BRDF table at its corners (NoV and r at 1/(2N) and 1 - 1/(2N)).
TEST(IblStress, TwelveDecadesAndTheSmallestSizesStayFiniteAndBounded) {
  const fs::path in = latlong_file("extreme", 512, [](const Vec3& d0) {
    const Vec3 d = normalized(d0);
    const double s = 1e6 * std::exp((dot(d, normalized({0.2, 0.9, 0.3})) - 1) / 1e-3);
    return Vec3{1e-6 + s, 1e-6 + 0.5 * s, 1e-6 + 0.1 * s};
  });
  double most = 0;
  for (const auto& [flags, output] : std::vector<std::pair<Flags, std::string>>{
           {{{"size", "1"}}, "unused.exr"},
           {{{"size", "2"}}, "unused_{mip}.exr"},
           {{{"size", "16"}}, "unused_{mip}.exr"},
           {{{"map", "irradiance"}, {"size", "1"}}, "unused.exr"},
           {{{"map", "irradiance"}, {"size", "4"}, {"method", "sh"}}, "unused.exr"},
           {{{"map", "sh"}, {"convolve", "true"}}, "unused.json"}}) {
    const kiln::io::Image img = ibl(&in, flags, output);
    for (float v : img.pixels) {
      ASSERT_TRUE(std::isfinite(v)) << output << " " << flags[0].second;
      most = std::max(most, double(v));
    }
    if (output != "unused.json" && flags[0].second != "irradiance") {  // radiance: never negative
      for (float v : img.pixels) EXPECT_GE(v, 0.0f) << output;
    }
  }
  EXPECT_LT(most, 1.01e6);  // no filtered value exceeds the brightest texel
  // The table: both terms in [0, 1] and their sum (the directional albedo at F0 = 1) at most 1.
  const kiln::io::Image table = ibl(nullptr, {{"map", "brdf"}, {"size", "128"}});
  for (int j = 0; j < 128; ++j)
    for (int i = 0; i < 128; ++i) {
      const double a = table.at(i, j, 0), b = table.at(i, j, 1);
      ASSERT_TRUE(std::isfinite(a) && std::isfinite(b));
      EXPECT_GE(a, 0);
      EXPECT_GE(b, 0);
      EXPECT_LE(a + b, 1 + 1e-4) << i << "," << j;
    }
}

// The order-2 SH of a lat-long are those of its own texels (docs/CONVENTIONS.md), here in double
// two ways. A gl texel (i, j) of a W x H map is the cell phi in 2pi (i / W - 1/2) + [0, 2pi / W],
// theta in pi [j, j + 1] / H (d = (sin theta sin phi, cos theta, sin theta cos phi), solid angle
// 2pi / W (cos theta_j - cos theta_j+1)); an OpenEXR pixel is the sample at (lon, lat) =
// (-2pi (x / (W-1) - 1/2), -pi (y / (H-1) - 1/2)), mirrored in x, whose cell reaches halfway to its
// neighbours (half a cell at the poles' rows and at the seam's two columns, one meridian).
// rotate = a moves the content towards +longitude: a texel at phi is seen at phi + a.
// - exact: int over each cell of L Y_i, by a 3 x 3 Gauss-Legendre rule in (theta, phi) (its error
//   is of order (pi / H)^6: nil here). What kiln computes; measured 4.1e-8 of c0 (the rounding of
//   the float result).
// - centres: L Y_i(centre) times the cell's exact solid angle, the issue's form, which differs
//   from the exact integral by the midpoint rule's error (measured 8.2e-6 of c0: the sun's texels).
// Both within 1e-5 of c0, the issue's bound. Before, the coefficients were taken after resampling
// the input to cube faces (512^2): up to 5.0e-5 of c0 off (1.0e-4 read as OpenEXR's; 2.8e-5 for
// the irradiance by SH).
TEST(Ibl, ShOfALatLongAreItsOwnTexelsQuadrature) {
  const fs::path in = fs::path(KILN_SOURCE_DIR) / "samples" / "courtyard.exr";
  const kiln::io::Image pano = kiln::io::read_exr(in);
  const int w = pano.width, h = pano.height;
  const double node[3] = {-std::sqrt(0.6), 0, std::sqrt(0.6)}, weight[3] = {5.0 / 9, 8.0 / 9, 5.0 / 9};
  struct Case {
    const char* convention;
    double rotate;
  };
  for (const Case& c : {Case{"gl", 0}, Case{"gl", 90}, Case{"openexr", 0}}) {
    const bool openexr = std::string(c.convention) == "openexr";
    std::array<Vec3, 9> exact{}, centres{};
    auto add = [](std::array<Vec3, 9>& sum, double theta, double phi, double l[3], double solid) {
      const auto y =
          kiln::bakers::sh_basis(std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi));
      for (int k = 0; k < 9; ++k)
        for (int ch = 0; ch < 3; ++ch) sum[k][ch] += l[ch] * y[k] * solid;
    };
    for (int j = 0; j < h; ++j) {
      const double dt = openexr ? kPi / (h - 1) : kPi / h, theta = openexr ? j * dt : (j + 0.5) * dt;
      const double t0 = std::max(0.0, theta - dt / 2), t1 = std::min(kPi, theta + dt / 2);
      for (int i = 0; i < w; ++i) {
        // OpenEXR's longitude at pixel x, in the GL frame (x mirrored): phi = -lon.
        const double dp = openexr ? 2 * kPi / (w - 1) : 2 * kPi / w;
        const double phi =
            (openexr ? 2 * kPi * (double(i) / (w - 1) - 0.5) : 2 * kPi * ((i + 0.5) / w - 0.5)) + c.rotate * kPi / 180;
        const double p0 = openexr && i == 0 ? phi : phi - dp / 2, p1 = openexr && i == w - 1 ? phi : phi + dp / 2;
        double l[3];
        for (int ch = 0; ch < 3; ++ch) l[ch] = pano.at(i, j, ch);
        add(centres, theta, phi, l, (p1 - p0) * (std::cos(t0) - std::cos(t1)));
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) {
            const double t = (t0 + t1) / 2 + node[a] * (t1 - t0) / 2, p = (p0 + p1) / 2 + node[b] * (p1 - p0) / 2;
            add(exact, t, p, l, weight[a] * weight[b] * (t1 - t0) * (p1 - p0) / 4 * std::sin(t));
          }
      }
    }
    const Flags flags = {{"map", "sh"}, {"convention", c.convention}, {"rotate", concat(c.rotate)}};
    const kiln::io::Image sh = ibl(&in, flags, "unused.json");
    for (int ch = 0; ch < 3; ++ch)
      for (int k = 0; k < 9; ++k) {
        const std::string what = concat(c.convention, " rotate ", c.rotate, ", coefficient ", k, ", channel ", ch);
        EXPECT_NEAR(sh.at(k, 0, ch), exact[k][ch], 1e-5 * exact[0][ch]) << what;
        EXPECT_NEAR(sh.at(k, 0, ch), centres[k][ch], 1e-5 * centres[0][ch]) << what << " (centres)";
      }
    // The irradiance by SH evaluates the same coefficients: E(n) / pi = sum A_l / pi c_i Y_i(n).
    if (c.rotate != 0 || openexr) continue;
    const kiln::io::Image irradiance = ibl(&in, {{"map", "irradiance"}, {"method", "sh"}, {"size", "8"}});
    for (int f = 0; f < 6; ++f) {
      const Vec3 n = texel_dir(f, 3, 5, 8);
      const auto y = kiln::bakers::sh_basis(n[0], n[1], n[2]);
      for (int ch = 0; ch < 3; ++ch) {
        double e = 0;
        for (int k = 0; k < 9; ++k)
          e += kiln::bakers::sh_cosine_lobe(kiln::bakers::sh_band(k)) / kPi * exact[k][ch] * y[k];
        EXPECT_NEAR(irradiance.at(3, f * 8 + 5, ch), e, 1e-5 * exact[0][ch]) << "face " << f << ", channel " << ch;
      }
    }
  }
}

// A real HDRI (samples/courtyard.exr, CC0: a sun, sky through openings, sharp high-contrast
// edges): each specular level against the brute-force sum over the same panorama resampled to
// 128^2 faces (kiln's envmap conversion, 16 solid-angle-weighted taps per texel) with the exact
// GGX weight of every texel; the reference is converged (64^2, 128^2 and 256^2 faces agree to
// 1e-4). Before the moment tree, 512 GGX samples per texel (with the bright texels summed
// exactly) were 1.8e-2 to 2.9e-2 RMS here, max 0.115.
TEST(Ibl, SpecularLevelsOfARealHdriAgreeWithABruteForceSum) {
  const fs::path in = fs::path(KILN_SOURCE_DIR) / "samples" / "courtyard.exr";
  const int faces = 128;
  const kiln::io::Image strip = test_session().compute(
      kiln::oneshot_job("envmap",
                        {{"input", in.string()}, {"layout", "strip"}, {"size", concat(faces)}, {"samples", "16"}},
                        "unused.exr"),
      "envmap");
  const EnvFn cube = [&](const Vec3& d) {  // the strip's texel whose centre is d (every d asked is one)
    const Vec3 a = {std::abs(d[0]), std::abs(d[1]), std::abs(d[2])};
    int f = 0;
    double sc = 0, tc = 0, ma = 0;
    if (a[0] >= a[1] && a[0] >= a[2]) {
      f = d[0] > 0 ? 0 : 1, ma = a[0], sc = d[0] > 0 ? -d[2] : d[2], tc = -d[1];
    } else if (a[1] >= a[2]) {
      f = d[1] > 0 ? 2 : 3, ma = a[1], sc = d[0], tc = d[1] > 0 ? d[2] : -d[2];
    } else {
      f = d[2] > 0 ? 4 : 5, ma = a[2], sc = d[2] > 0 ? d[0] : -d[0], tc = -d[1];
    }
    const int i = std::clamp(int((sc / ma + 1) / 2 * faces), 0, faces - 1);
    const int j = std::clamp(int((tc / ma + 1) / 2 * faces), 0, faces - 1);
    return texel(strip, f * faces + i, j);
  };
  const int size = 64, mips = 7;
  const kiln::io::Image spec = ibl(&in, {{"size", concat(size)}}, "unused_{mip}.exr");
  for (int m = 1; m < mips; ++m) {
    const LevelErrors e = specular_errors(cube, faces, spec, size, mips, m);
    // The issue's bound for r >= 1/4 (measured: RMS 1.8e-4 to 6.9e-4, max 4.3e-4 to 2.5e-3); r = 1/6
    // takes the coarser tree (measured: RMS 3.5e-3, max 2.9e-2).
    EXPECT_LT(e.rms, m == 1 ? 7e-3 : 2e-3) << "level " << m;
    EXPECT_LT(e.worst, m == 1 ? 5e-2 : 1e-2) << "level " << m;
  }
}
