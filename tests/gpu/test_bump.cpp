// The bump baker against analytic derivatives, convergence orders, and the noise's own gradient.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "gpu_environment.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "perlin_reference.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using kiln::test::kPi;
using kiln::test::scratch_dir;
using Flags = std::vector<std::pair<std::string, std::string>>;

namespace {

// A float EXR height map h(u, v) sampled at texel centres.
fs::path height_file(const std::string& name, int w, int h, const std::function<double(double, double)>& f) {
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  img.channels = {"Y"};
  img.pixels.resize(std::size_t(w) * h);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) img.at(i, j, 0) = float(f((i + 0.5) / w, (j + 0.5) / h));
  fs::path p = scratch_dir() / (name + ".exr");
  kiln::io::write_exr(p, img, {});
  return p;
}

kiln::io::Image bump(const fs::path& input, Flags flags) {
  flags.push_back({"input", input.string()});
  return test_session().compute(kiln::oneshot_job("bump", flags, "unused.exr"), "bump");
}

struct Wave {  // A sin(2 pi f u) cos(2 pi g v) and its derivatives per unit u and v
  double a = 0.1, f = 3, g = 2;
  double h(double u, double v) const { return a * std::sin(2 * kPi * f * u) * std::cos(2 * kPi * g * v); }
  double du(double u, double v) const {
    return a * 2 * kPi * f * std::cos(2 * kPi * f * u) * std::cos(2 * kPi * g * v);
  }
  double dv(double u, double v) const {
    return -a * 2 * kPi * g * std::sin(2 * kPi * f * u) * std::sin(2 * kPi * g * v);
  }
};

double wave_error(const std::string& filter, int n) {
  Wave w;
  auto img = bump(height_file(kiln::concat("wave", n), n, n, [&](double u, double v) { return w.h(u, v); }),
                  {{"filter", filter}});
  double worst = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double u = (i + 0.5) / n, v = (j + 0.5) / n;
      worst = std::max({worst, std::fabs(img.at(i, j, 0) - w.du(u, v)), std::fabs(img.at(i, j, 1) - w.dv(u, v))});
    }
  return worst;
}

}  // namespace

// The measured order between 64 and 128 texels: 2 for central differences, 4 for central4
// (the issue's tolerance: within 0.3). At 128 texels the truncation error (~3e-5 for central4)
// is still ~20x the float rounding of the differences, so the order is not masked by rounding.
TEST(Bump, ConvergenceOrderOfEachFilter) {
  for (auto [filter, order] :
       std::vector<std::pair<std::string, double>>{{"central", 2}, {"central4", 4}, {"sobel", 2}, {"scharr", 2}}) {
    double e64 = wave_error(filter, 64), e128 = wave_error(filter, 128);
    double measured = std::log2(e64 / e128);
    EXPECT_NEAR(measured, order, 0.3) << filter << ": " << e64 << " -> " << e128;
  }
}

TEST(Bump, DerivativesArePerUnitTextureCoordinateAtAnyResolution) {
  // h = 0.25 u on a clamped ramp: dD/du = 0.25 * height_scale at every resolution.
  for (int n : {16, 64, 256}) {
    auto img = bump(height_file(kiln::concat("ramp", n), n, n / 2, [](double u, double) { return 0.25 * u; }),
                    {{"wrap", "clamp"}, {"height_scale", "2"}});
    for (int j = 0; j < n / 2; ++j)
      for (int i = 0; i < n; ++i) {
        ASSERT_NEAR(img.at(i, j, 0), 0.5, 2e-5) << n;
        ASSERT_NEAR(img.at(i, j, 1), 0.0, 2e-5) << n;
      }
  }
}

// One-sided stencils at clamped edges keep the true slope; clamped samples would halve it.
TEST(Bump, ClampedLinearRampHasTheSameSlopeAtItsEdgesAsInside) {
  for (const char* filter : {"central", "central4", "sobel", "scharr"}) {
    auto img = bump(height_file("plane", 33, 17, [](double u, double v) { return 3 * u - 2 * v; }),
                    {{"wrap", "clamp"}, {"filter", filter}});
    for (int j = 0; j < 17; ++j)
      for (int i = 0; i < 33; ++i) {
        // float heights up to ~3 differenced and scaled by 33: a few 1e-5.
        ASSERT_NEAR(img.at(i, j, 0), 3.0, 1e-4) << filter << " at " << i << "," << j;
        ASSERT_NEAR(img.at(i, j, 1), -2.0, 1e-4) << filter << " at " << i << "," << j;
      }
  }
}

TEST(Bump, RisingToTheRightGivesPositiveSlopeAndANormalLeaningLeft) {
  fs::path ramp = height_file("rise", 32, 32, [](double u, double) { return u; });
  auto d = bump(ramp, {{"wrap", "clamp"}});
  EXPECT_GT(d.at(16, 16, 0), 0.0f);
  auto gl = bump(ramp, {{"wrap", "clamp"}, {"map", "normal"}, {"tile_size", "2"}});
  ASSERT_EQ(gl.channels, (std::vector<std::string>{"R", "G", "B"}));
  // n = normalize(-D_u / L, 0, 1) with D_u = 1 and L = 2.
  EXPECT_NEAR(gl.at(16, 16, 0), -0.5 / std::sqrt(1.25), 1e-6);
  EXPECT_NEAR(gl.at(16, 16, 1), 0.0, 1e-6);
  EXPECT_NEAR(gl.at(16, 16, 2), 1.0 / std::sqrt(1.25), 1e-6);
}

TEST(Bump, OpenGLAndDirectXNormalsDifferOnlyInGreen) {
  Wave w;
  fs::path wave = height_file("wave_gldx", 64, 64, [&](double u, double v) { return w.h(u, v); });
  auto gl = bump(wave, {{"map", "normal"}, {"green", "gl"}});
  auto dx = bump(wave, {{"map", "normal"}, {"green", "dx"}});
  auto unorm = bump(wave, {{"map", "normal"}, {"green", "gl"}, {"encoding", "unorm"}});
  int flipped = 0;
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 64; ++i) {
      ASSERT_EQ(gl.at(i, j, 0), dx.at(i, j, 0));
      ASSERT_EQ(gl.at(i, j, 1), -dx.at(i, j, 1));
      ASSERT_EQ(gl.at(i, j, 2), dx.at(i, j, 2));
      flipped += gl.at(i, j, 1) != 0;
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(unorm.at(i, j, c), gl.at(i, j, c) * 0.5 + 0.5, 1e-7);
      // gl: +Y towards the top row, so a height rising downwards (dD/dv > 0) tilts green up.
      const float dv = float(w.dv((i + 0.5) / 64, (j + 0.5) / 64));
      if (std::fabs(dv) > 0.1f) {
        ASSERT_EQ(gl.at(i, j, 1) > 0, dv > 0);
      }
    }
  EXPECT_GT(flipped, 1000);
}

TEST(Bump, RepeatWrappedTileableMapHasNoSeam) {
  // A periodic wave: the edge columns' derivatives are as exact as the interior's.
  Wave w;
  const int n = 96;
  auto img = bump(height_file("wave_seam", n, n, [&](double u, double v) { return w.h(u, v); }), {{"wrap", "repeat"}});
  double edge = 0, interior = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double e = std::fabs(img.at(i, j, 0) - w.du((i + 0.5) / n, (j + 0.5) / n)) +
                 std::fabs(img.at(i, j, 1) - w.dv((i + 0.5) / n, (j + 0.5) / n));
      bool at_edge = i < 2 || i >= n - 2 || j < 2 || j >= n - 2;
      (at_edge ? edge : interior) = std::max(at_edge ? edge : interior, e);
    }
  EXPECT_LE(edge, 1.5 * interior + 1e-6);
}

// A bump map of a noise entry takes the noise's analytic gradient in the noise's own pass. It
// must agree with fourth-order differences of the baked noise at fine spacing (1/1024 of the
// texture: truncation ~ (k h)^4 / 30, below 1e-3 of the slope for 4 cells across).
TEST(Bump, NoiseInputUsesTheAnalyticGradientAndMatchesDifferences) {
  const std::string job_text =
      "[bake.n]\nkind = \"noise\"\nsize = 1024\nfrequency = 4\noctaves = 2\ntileable = true\noutput = \"n.exr\"\n"
      "[bake.fused]\nkind = \"bump\"\ninput = \"n\"\nheight_scale = 0.5\n";
  fs::path dir = scratch_dir() / "fused";
  fs::create_directories(dir);
  { std::ofstream(dir / "job.toml") << job_text; }
  // The noise's file, differenced, from another job (within one, a file an entry writes is read
  // through the entry).
  {
    std::ofstream(dir / "file.toml") << "[bake.differenced]\nkind = \"bump\"\ninput = \"n.exr\"\nheight_scale = 0.5\n";
  }
  auto job = kiln::load_job(dir / "job.toml", {});
  auto report = test_session().bake(job, {"n"});
  auto fused = test_session().compute(job, "fused");
  auto differenced = test_session().compute(kiln::load_job(dir / "file.toml", {}), "differenced");
  ASSERT_EQ(fused.channels, (std::vector<std::string>{"dDdu", "dDdv"}));
  double worst = 0, largest = 0;
  for (std::size_t k = 0; k < fused.pixels.size(); ++k) {
    worst = std::max(worst, double(std::fabs(fused.pixels[k] - differenced.pixels[k])));
    largest = std::max(largest, double(std::fabs(fused.pixels[k])));
  }
  EXPECT_GT(largest, 1.0);
  EXPECT_LE(worst, 1e-3 * largest);
  // The fused bake does not bake the noise's height first: the report says so.
  kiln::BakeOptions again;
  again.force = true;  // its output is there and up to date: bake it anyway
  auto only_fused = test_session().bake(kiln::load_job(dir / "job.toml", {}), {"fused"}, again);
  EXPECT_EQ(only_fused.tasks[0].status, kiln::TaskStatus::Skipped);
  EXPECT_EQ(only_fused.tasks[0].action, kiln::plan::Action::Fused);
  EXPECT_EQ(only_fused.tasks[0].reason, "bake.fused evaluates it in its own pass");
}

TEST(Bump, NaNInTheHeightMapIsInvalidInputNamingTheTexel) {
  fs::path bad = height_file("nan", 8, 8, [](double u, double v) {
    return (std::fabs(u - 3.5 / 8) < 1e-9 && std::fabs(v - 5.5 / 8) < 1e-9) ? std::nan("") : u;
  });
  try {
    bump(bad, {});
    FAIL() << "a NaN height was accepted";
  } catch (const kiln::Error& e) {
    EXPECT_EQ(e.code(), kiln::ExitCode::InvalidInput);
    EXPECT_NE(std::string(e.what()).find("texel (3, 5)"), std::string::npos) << e.what();
  }
}

namespace {

// docs/CONVENTIONS.md's torus (major R, minor r): p = (c cos phi, -c sin phi, -r sin psi) with
// c = R + r cos psi, phi = 2 pi u, psi = 2 pi v; outward normal (cos psi cos phi, -cos psi sin phi, -sin psi).
struct Vec {
  double x, y, z;
  Vec operator+(Vec o) const { return {x + o.x, y + o.y, z + o.z}; }
  Vec operator-(Vec o) const { return {x - o.x, y - o.y, z - o.z}; }
  Vec operator*(double s) const { return {x * s, y * s, z * s}; }
};
Vec cross(Vec a, Vec b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double dot(Vec a, Vec b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec unit(Vec a) { return a * (1 / std::sqrt(dot(a, a))); }

Vec torus_point(double u, double v, double R, double r) {
  double phi = 2 * kPi * u, psi = 2 * kPi * v, c = R + r * std::cos(psi);
  return {c * std::cos(phi), -c * std::sin(phi), -r * std::sin(psi)};
}
Vec torus_normal(double u, double v) {
  double phi = 2 * kPi * u, psi = 2 * kPi * v;
  return {std::cos(psi) * std::cos(phi), -std::cos(psi) * std::sin(phi), -std::sin(psi)};
}

double angle_degrees(Vec a, Vec b) {
  return std::atan2(std::sqrt(dot(cross(a, b), cross(a, b))), dot(a, b)) * 180 / kPi;
}

}  // namespace

// The exact normal of a displaced torus against the normal of p + D n by central differences of
// the displaced surface itself, in double: within 1e-4 degrees (the issue's bound). Float trig
// of 2 pi u (~5e-7 rad) and fourth-order differences at 512 x 256 (~1e-7) stay well inside it.
TEST(Bump, ExactTorusNormalsMatchTheDisplacedSurface) {
  const double R = 1, r = 0.25, scale = 0.02;
  auto h = [](double u, double v) { return std::sin(2 * kPi * 2 * u) * std::cos(2 * kPi * 3 * v); };
  fs::path file = height_file("torus", 512, 256, h);
  auto img = bump(file, {{"surface", "torus"},
                         {"radius", "1"},
                         {"minor_radius", "0.25"},
                         {"map", "object_normal"},
                         {"height_scale", "0.02"},
                         {"angle", "true"}});
  auto displaced = [&](double u, double v) { return torus_point(u, v, R, r) + torus_normal(u, v) * (scale * h(u, v)); };
  double worst = 0, blinn_gap = 0;
  const double d = 1e-5;
  for (int j = 0; j < 256; j += 3)
    for (int i = 0; i < 512; i += 5) {
      double u = (i + 0.5) / 512, v = (j + 0.5) / 256;
      Vec pu = (displaced(u + d, v) - displaced(u - d, v)) * (0.5 / d);
      Vec pv = (displaced(u, v + d) - displaced(u, v - d)) * (0.5 / d);
      Vec ref = unit(cross(pu, pv));
      Vec got{img.at(i, j, 0), img.at(i, j, 1), img.at(i, j, 2)};
      worst = std::max(worst, angle_degrees(unit(got), ref));
      blinn_gap = std::max(blinn_gap, double(img.at(i, j, 3)));
    }
  EXPECT_LE(worst, 1e-4);
  EXPECT_GT(blinn_gap, 0.01);  // Blinn's normal is measurably wrong here, so the test can tell
}

// Blinn's error for a slope s = |D_v| / |p_v| along a direction of curvature k is
// atan(s) - atan(s / (1 + D k)), which is |D k| s / (1 + s^2) to first order in D k.
TEST(Bump, BlinnErrorMatchesItsFirstOrderSize) {
  const double r = 0.25, scale = 0.005;
  auto h = [](double, double v) { return std::cos(2 * kPi * 3 * v); };
  fs::path file = height_file("torus_v", 64, 512, h);
  auto img = bump(file, {{"surface", "torus"},
                         {"minor_radius", "0.25"},
                         {"map", "object_normal"},
                         {"height_scale", "0.005"},
                         {"angle", "true"}});
  int checked = 0;
  for (int j = 0; j < 512; ++j) {
    double v = (j + 0.5) / 512;
    double D = scale * h(0, v), Dv = -scale * 2 * kPi * 3 * std::sin(2 * kPi * 3 * v);
    double s = std::fabs(Dv) / (2 * kPi * r), Dk = D / r;
    double predicted = std::fabs(Dk) * s / (1 + s * s) * 180 / kPi;
    if (predicted < 1e-3) continue;
    EXPECT_NEAR(img.at(7, j, 3), predicted, 0.05 * predicted + 1e-5) << "row " << j;
    ++checked;
  }
  EXPECT_GT(checked, 200);
}

// On a sphere, rows next to a pole take their neighbour across it from the same row half a turn
// away; their error is then no larger than elsewhere. Without that (a plane's repeat) it spikes.
TEST(Bump, SphereRowsNextToThePoleHaveNoErrorSpike) {
  const int w = 256, hgt = 128;
  auto h = [](double u, double v) { return std::sin(kPi * v) * std::cos(2 * kPi * u); };  // x of the direction
  fs::path file = height_file("sphere_x", w, hgt, h);
  auto error_rows = [&](const kiln::io::Image& img) {
    double pole = 0, interior = 0;
    for (int j = 0; j < hgt; ++j)
      for (int i = 0; i < w; ++i) {
        double u = (i + 0.5) / w, v = (j + 0.5) / hgt;
        double e = std::fabs(img.at(i, j, 1) - kPi * std::cos(kPi * v) * std::cos(2 * kPi * u));
        (j < 2 || j >= hgt - 2 ? pole : interior) = std::max(j < 2 || j >= hgt - 2 ? pole : interior, e);
      }
    return std::pair{pole, interior};
  };
  auto [pole, interior] = error_rows(bump(file, {{"surface", "sphere"}}));
  EXPECT_LE(pole, 2 * interior);
  auto [plane_pole, plane_interior] = error_rows(bump(file, {{"surface", "plane"}, {"wrap", "repeat"}}));
  EXPECT_GT(plane_pole, 100 * plane_interior);
}

TEST(Bump, SphereFoldsWhereTheDisplacementPassesItsCentre) {
  fs::path flat = height_file("flat1", 32, 16, [](double, double) { return 1.0; });
  auto folded = bump(flat, {{"surface", "sphere"}, {"map", "normal"}, {"height_scale", "-2"}, {"fold", "true"}});
  auto fine = bump(flat, {{"surface", "sphere"}, {"map", "normal"}, {"height_scale", "-0.2"}, {"fold", "true"}});
  ASSERT_EQ(folded.channels, (std::vector<std::string>{"R", "G", "B", "fold"}));
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 32; ++i) {
      ASSERT_EQ(folded.at(i, j, 3), 1.0f);
      ASSERT_EQ(fine.at(i, j, 3), 0.0f);
    }
}

TEST(Bump, DisplacedPositionsAreThePointPlusDAlongTheNormal) {
  // A constant height on a sphere of radius 2: every displaced point lies at radius 2 + D, and
  // the object-space normal is radial.
  fs::path flat = height_file("flat05", 64, 32, [](double, double) { return 0.5; });
  auto pos = bump(flat, {{"surface", "sphere"}, {"radius", "2"}, {"map", "position"}, {"height_scale", "0.5"}});
  auto nrm = bump(flat, {{"surface", "sphere"}, {"radius", "2"}, {"map", "object_normal"}, {"height_scale", "0.5"}});
  ASSERT_EQ(pos.channels, (std::vector<std::string>{"X", "Y", "Z"}));
  for (int j = 0; j < 32; ++j)
    for (int i = 0; i < 64; ++i) {
      Vec p{pos.at(i, j, 0), pos.at(i, j, 1), pos.at(i, j, 2)};
      Vec n{nrm.at(i, j, 0), nrm.at(i, j, 1), nrm.at(i, j, 2)};
      ASSERT_NEAR(std::sqrt(dot(p, p)), 2.25, 2e-6);
      ASSERT_LE(angle_degrees(unit(p), n), 1e-3);
    }
}

// Integer exports round: 8-bit stores round(v * 255), 16-bit round(v * 65535), of n * 0.5 + 0.5.
TEST(Bump, NormalMapExportsRoundToEightAndSixteenBits) {
  Wave w;
  fs::path dir = scratch_dir() / "export";
  fs::create_directories(dir);
  height_file("export_wave", 48, 40, [&](double u, double v) { return w.h(u, v); });
  {
    std::ofstream(dir / "job.toml") << "[bake.n8]\nkind = \"bump\"\ninput = \"../export_wave.exr\"\nmap = \"normal\"\n"
                                       "output = \"n8.exr\"\nexport = \"n8.png\"\nexport_bits = 8\n"
                                       "[bake.n16]\nkind = \"bump\"\ninput = \"../export_wave.exr\"\nmap = \"normal\"\n"
                                       "output = \"n16.exr\"\nexport = \"n16.tif\"\n";
  }
  test_session().bake(kiln::load_job(dir / "job.toml", {}), {});
  auto exr = kiln::io::read_image(dir / "n8.exr");
  for (auto [file, top] : std::vector<std::pair<std::string, double>>{{"n8.png", 255.0}, {"n16.tif", 65535.0}}) {
    auto png = kiln::io::read_image(dir / file);
    ASSERT_EQ(png.pixels.size(), exr.pixels.size()) << file;
    int halves_up = 0;
    for (std::size_t k = 0; k < png.pixels.size(); ++k) {
      double scaled = double(exr.pixels[k] * 0.5f + 0.5f) * top;  // the unorm value is formed in float
      ASSERT_EQ(std::lround(png.pixels[k] * top), std::lround(std::floor(scaled + 0.5))) << file << " value " << k;
      halves_up += (scaled - std::floor(scaled)) > 0.5;  // where truncation would differ
    }
    EXPECT_GT(halves_up, 100) << file;
  }
}

// Spectral differentiation is exact for every frequency below Nyquist: what is left is float32
// rounding, chiefly the heights' own (ulp(0.1) ~ 7e-9), which differentiating exactly amplifies by
// up to pi N: ~6e-6 at N = 256, hence 1e-5. At 64 texels, where central4's truncation error
// still dominates, spectral is more than 10x better.
TEST(Bump, SpectralFilterReachesFloatPrecision) {
  Wave w;
  for (int n : {64, 256}) {
    auto img =
        bump(height_file(kiln::concat("wave_spectral", n), n, n / 2, [&](double u, double v) { return w.h(u, v); }),
             {{"filter", "spectral"}});
    double worst = 0;
    for (int j = 0; j < n / 2; ++j)
      for (int i = 0; i < n; ++i) {
        double u = (i + 0.5) / n, v = (j + 0.5) / (n / 2);
        worst = std::max({worst, std::fabs(img.at(i, j, 0) - w.du(u, v)), std::fabs(img.at(i, j, 1) - w.dv(u, v))});
      }
    EXPECT_LE(worst, 1e-5) << n;
    if (n == 64) {
      EXPECT_LT(worst, wave_error("central4", n) / 10);
    }
  }
  try {
    bump(height_file("wave_odd", 48, 32, [&](double u, double v) { return w.h(u, v); }), {{"filter", "spectral"}});
    FAIL() << "spectral accepted a width of 48";
  } catch (const kiln::Error& e) {
    EXPECT_EQ(e.code(), kiln::ExitCode::Unsupported);
  }
}

// Mirrored repeat extends a map evenly about its edges: a height even about u = 0 and u = 1
// (cos 2 pi u) then differentiates at its edge columns as exactly as inside.
TEST(Bump, MirrorWrapIsExactForAMapEvenAboutItsEdges) {
  const int n = 64;
  auto h = [](double u, double v) { return 0.1 * std::cos(2 * kPi * u) * std::cos(2 * kPi * v); };
  auto img = bump(height_file("mirror_cos", n, n, h), {{"wrap", "mirror"}});
  double edge = 0, interior = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double u = (i + 0.5) / n, v = (j + 0.5) / n;
      double e = std::fabs(img.at(i, j, 0) - (-0.1 * 2 * kPi * std::sin(2 * kPi * u) * std::cos(2 * kPi * v)));
      bool at_edge = i < 2 || i >= n - 2;
      (at_edge ? edge : interior) = std::max(at_edge ? edge : interior, e);
    }
  EXPECT_LE(edge, 1.5 * interior + 1e-7);
  // The same map under repeat is also periodic; a ramp under mirror is not smooth at its edges.
  auto ramp = bump(height_file("mirror_ramp", n, n, [](double u, double) { return u; }), {{"wrap", "mirror"}});
  EXPECT_LT(ramp.at(0, 5, 0), 0.9f);  // the mirrored extension flattens the slope at the edge
  EXPECT_NEAR(ramp.at(n / 2, 5, 0), 1.0f, 1e-4);
}

// Second-order one-sided stencils are exact on quadratics (and the fourth-order ones too), so a
// clamped quadratic bowl differentiates exactly at every texel, edges and corners included.
TEST(Bump, ClampedQuadraticIsExactAtEveryTexel) {
  const int w = 40, h = 24;
  auto bowl = [](double u, double v) { return 0.2 * u * u + 0.5 * v * v; };
  fs::path file = height_file("bowl", w, h, bowl);
  for (const char* filter : {"central", "central4", "sobel", "scharr"}) {
    auto img = bump(file, {{"wrap", "clamp"}, {"filter", filter}});
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < w; ++i) {
        double u = (i + 0.5) / w, v = (j + 0.5) / h;
        ASSERT_NEAR(img.at(i, j, 0), 0.4 * u, 1e-5) << filter << " at " << i << "," << j;
        ASSERT_NEAR(img.at(i, j, 1), 1.0 * v, 1e-5) << filter << " at " << i << "," << j;
      }
  }
}

namespace {

// docs/CONVENTIONS.md's cylinder (radius R, length L) and sphere (radius R), in double.
Vec cylinder_point(double u, double v, double R, double L) {
  double phi = 2 * kPi * u;
  return {R * std::cos(phi), -R * std::sin(phi), L * (0.5 - v)};
}
Vec cylinder_normal(double u, double) { return {std::cos(2 * kPi * u), -std::sin(2 * kPi * u), 0}; }
Vec sphere_normal(double u, double v) {
  double phi = 2 * kPi * u, theta = kPi * v;
  return {std::sin(theta) * std::cos(phi), -std::sin(theta) * std::sin(phi), std::cos(theta)};
}

// Worst angle between kiln's exact object-space normal and the normal of the displaced surface
// p + D n by central differences in double, over a strided sample of texels.
double worst_exact_normal_error(const kiln::io::Image& img, const std::function<Vec(double, double)>& displaced) {
  double worst = 0;
  const double d = 1e-5;
  for (int j = 0; j < img.height; j += 3)
    for (int i = 0; i < img.width; i += 5) {
      double u = (i + 0.5) / img.width, v = (j + 0.5) / img.height;
      Vec pu = (displaced(u + d, v) - displaced(u - d, v)) * (0.5 / d);
      Vec pv = (displaced(u, v + d) - displaced(u, v - d)) * (0.5 / d);
      Vec got{img.at(i, j, 0), img.at(i, j, 1), img.at(i, j, 2)};
      worst = std::max(worst, angle_degrees(unit(got), unit(cross(pu, pv))));
    }
  return worst;
}

}  // namespace

// The same check as the torus's for the cylinder (open ends: its v is clamped by default) and the
// sphere, with a height that is smooth on the sphere (a function of the direction, single-valued
// at the poles): within 1e-4 degrees.
TEST(Bump, ExactCylinderAndSphereNormalsMatchTheDisplacedSurface) {
  const double scale = 0.02;
  auto hc = [](double u, double v) { return std::sin(2 * kPi * 2 * u) * std::cos(kPi * 3 * v); };
  auto cyl = bump(height_file("cylinder", 512, 256, hc), {{"surface", "cylinder"},
                                                          {"radius", "0.5"},
                                                          {"length", "2"},
                                                          {"map", "object_normal"},
                                                          {"height_scale", "0.02"}});
  EXPECT_LE(worst_exact_normal_error(cyl,
                                     [&](double u, double v) {
                                       return cylinder_point(u, v, 0.5, 2) + cylinder_normal(u, v) * (scale * hc(u, v));
                                     }),
            1e-4);
  auto hs = [](double u, double v) {
    Vec n = sphere_normal(u, v);
    return n.x * n.z + 0.5 * n.y;
  };
  auto sph = bump(height_file("sphere_smooth", 512, 256, hs),
                  {{"surface", "sphere"}, {"radius", "1.5"}, {"map", "object_normal"}, {"height_scale", "0.02"}});
  EXPECT_LE(
      worst_exact_normal_error(sph, [&](double u, double v) { return sphere_normal(u, v) * (1.5 + scale * hs(u, v)); }),
      1e-4);
}

// A normal map of a noise entry, through the fused path: against Perlin's reference noise,
// differentiated in double, turned into n = normalize(-D_u / L, +D_v / L, 1) (OpenGL green).
// The noise's float derivatives (~3e-5 of slopes up to ~20) set the bound: 1e-5 per component.
TEST(Bump, FusedNoiseNormalMapMatchesTheReferenceGradient) {
  fs::path dir = scratch_dir() / "fused_normal";
  fs::create_directories(dir);
  {
    std::ofstream(dir / "job.toml") << "[bake.n]\nkind = \"noise\"\nsize = 128\nfrequency = 4\norigin = [0, 0, 0.5]\n"
                                       "[bake.normals]\nkind = \"bump\"\ninput = \"n\"\nmap = \"normal\"\n"
                                       "height_scale = 0.01\ntile_size = 0.5\n";
  }
  auto img = test_session().compute(kiln::load_job(dir / "job.toml", {}), "normals");
  const double d = 1e-6, scale = 0.01, tile = 0.5;
  auto D = [&](double u, double v) { return scale * ref::perlin(4 * u, 4 * v, 0.5); };
  double worst = 0;
  for (int j = 0; j < 128; ++j)
    for (int i = 0; i < 128; ++i) {
      double u = (i + 0.5) / 128, v = (j + 0.5) / 128;
      double du = (D(u + d, v) - D(u - d, v)) / (2 * d), dv = (D(u, v + d) - D(u, v - d)) / (2 * d);
      Vec n = unit({-du / tile, dv / tile, 1.0});
      worst = std::max({worst, std::fabs(img.at(i, j, 0) - n.x), std::fabs(img.at(i, j, 1) - n.y),
                        std::fabs(img.at(i, j, 2) - n.z)});
    }
  EXPECT_LE(worst, 1e-5);
}

// Displaced positions of a torus against p + D n in double (float32 positions of size ~1.3:
// a few 1e-7).
TEST(Bump, TorusPositionsArePPlusDN) {
  auto h = [](double u, double v) { return std::cos(2 * kPi * 3 * u) * std::sin(2 * kPi * v); };
  auto img = bump(height_file("torus_pos", 96, 48, h), {{"surface", "torus"},
                                                        {"radius", "1"},
                                                        {"minor_radius", "0.3"},
                                                        {"map", "position"},
                                                        {"height_scale", "0.05"},
                                                        {"mid_level", "0.2"}});
  double worst = 0;
  for (int j = 0; j < 48; ++j)
    for (int i = 0; i < 96; ++i) {
      double u = (i + 0.5) / 96, v = (j + 0.5) / 48;
      Vec p = torus_point(u, v, 1, 0.3) + torus_normal(u, v) * (0.05 * (h(u, v) - 0.2));
      Vec got{img.at(i, j, 0), img.at(i, j, 1), img.at(i, j, 2)};
      Vec e = got - p;
      worst = std::max(worst, std::sqrt(dot(e, e)));
    }
  EXPECT_LE(worst, 2e-6);
}

// Stress (docs/HARDENING.md): a flat map has derivatives exactly 0 and normals exactly (0, 0, 1)
// with every filter and wrap, at any height scale.
TEST(BumpStress, AFlatMapIsExactlyFlatWithEveryFilter) {
  const fs::path flat = height_file("flat", 64, 64, [](double, double) { return 0.7; });
  for (const char* filter : {"central", "central4", "sobel", "scharr", "spectral"})
    for (const char* wrap : {"repeat", "clamp", "mirror"}) {
      if (std::string(filter) == "spectral" && std::string(wrap) != "repeat") continue;  // periodic only
      for (const char* scale : {"1", "1e9"}) {
        auto d = bump(flat, {{"filter", filter}, {"wrap", wrap}, {"height_scale", scale}});
        for (float v : d.pixels) ASSERT_EQ(v, 0.0f) << filter << " " << wrap << " " << scale;
        auto n = bump(flat, {{"filter", filter}, {"wrap", wrap}, {"height_scale", scale}, {"map", "normal"}});
        for (std::size_t k = 0; k < n.pixels.size(); ++k) ASSERT_EQ(n.pixels[k], k % 3 == 2 ? 1.0f : 0.0f) << filter;
      }
    }
}

// Extreme height scales: derivatives scale linearly (to float rounding, 2e-6 relative) from 1e-9
// to 1e9, and normals stay finite unit vectors, nearly flat at one end and nearly horizontal at
// the other.
TEST(BumpStress, ExtremeHeightScalesScaleLinearlyAndNormalsStayUnit) {
  Wave w;
  const fs::path map = height_file("stress_wave", 64, 64, [&](double u, double v) { return w.h(u, v); });
  const auto unit = bump(map, {});
  for (double scale : {1e-9, 1e-3, 1e3, 1e9}) {
    const auto d = bump(map, {{"height_scale", kiln::concat(scale)}});
    double worst = 0, largest = 0;
    for (std::size_t k = 0; k < d.pixels.size(); ++k) {
      ASSERT_TRUE(std::isfinite(d.pixels[k]));
      worst = std::max(worst, std::fabs(d.pixels[k] - scale * unit.pixels[k]));
      largest = std::max(largest, std::fabs(scale * unit.pixels[k]));
    }
    EXPECT_LE(worst, 2e-6 * largest) << scale;
    const auto n = bump(map, {{"height_scale", kiln::concat(scale)}, {"map", "normal"}});
    double worst_length = 0;
    for (std::size_t k = 0; k < n.pixels.size(); k += 3) {
      const double x = n.pixels[k], y = n.pixels[k + 1], z = n.pixels[k + 2];
      ASSERT_TRUE(std::isfinite(x) && std::isfinite(y) && std::isfinite(z)) << scale;
      worst_length = std::max(worst_length, std::fabs(std::sqrt(x * x + y * y + z * z) - 1));
      ASSERT_GE(z, 0.0) << scale;
    }
    EXPECT_LE(worst_length, 1e-6) << scale;
  }
}
