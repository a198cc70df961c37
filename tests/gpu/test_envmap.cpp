// The envmap baker against an analytic environment, OpenEXR's own ImfEnvmap functions, its
// exrenvmap tool, and itself only through round trips and seams.
#include <ImathBox.h>
#include <ImfEnvmap.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>

#include "gpu_environment.h"
#include "kiln/bakers/environment/environment.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using kiln::test::kPi;
using kiln::test::normalized;
using kiln::test::scratch_dir;
using kiln::test::Vec3;
using Flags = std::vector<std::pair<std::string, std::string>>;
using kiln::concat;

namespace {

// A smooth environment with detail of about 20 degrees and an HDR spot (peak 100, e^-1 radius
// 3.6 degrees), different in each channel so that swapped channels show. Directions in the GL frame.
using EnvFn = std::function<Vec3(const Vec3&)>;
Vec3 analytic(const Vec3& d0) {
  const Vec3 d = normalized(d0);
  const Vec3 spot_dir = normalized({0.3, 0.5, 0.8});
  const double x = d[0], y = d[1], z = d[2];
  const double base = 1 + 0.5 * x + 0.3 * y * y - 0.2 * z;
  const double detail = 0.1 * std::sin(12 * x) * std::cos(9 * y) * std::sin(7 * z + 1);
  const double s = d[0] * spot_dir[0] + d[1] * spot_dir[1] + d[2] * spot_dir[2];
  const double spot = 100 * std::exp((s - 1) / 2e-3);
  return {base + detail + spot, 0.8 * base - detail + 0.5 * spot, 0.5 + 0.25 * y + 0.25 * spot};
}
Vec3 smooth(const Vec3& d0) {  // no spot: for round trips, whose error the spot's curvature would swamp
  const Vec3 d = normalized(d0);
  return {1 + 0.5 * d[0] + 0.3 * d[1] * d[1], 0.7 - 0.2 * d[2] + 0.1 * d[0] * d[1], 0.4 + 0.25 * d[1]};
}
Vec3 direction_colour(const Vec3& d) { return normalized(d); }  // shows any mirrored or turned face

// docs/CONVENTIONS.md's lat-long (gl), written out here in double precision: lat-long texel centre -> direction.
Vec3 latlong_dir(double i, double j, int w, int h) {
  const double phi = 2 * kPi * ((i + 0.5) / w - 0.5), theta = kPi * (j + 0.5) / h;
  return {std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi)};
}

// The face table of docs/CONVENTIONS.md: face f, sc and tc in [-1, 1] -> the direction whose major axis is f.
Vec3 face_dir(int f, double sc, double tc) {
  switch (f) {
    case 0: return {1, -tc, -sc};    // +X: sc = -rz, tc = -ry
    case 1: return {-1, -tc, sc};    // -X: sc = +rz, tc = -ry
    case 2: return {sc, 1, tc};      // +Y: sc = +rx, tc = +rz
    case 3: return {sc, -1, -tc};    // -Y: sc = +rx, tc = -rz
    case 4: return {sc, -tc, 1};     // +Z: sc = +rx, tc = -ry
    default: return {-sc, -tc, -1};  // -Z: sc = -rx, tc = -ry
  }
}
Vec3 face_texel_dir(int f, int i, int j, int n) { return face_dir(f, (2 * i + 1.0) / n - 1, (2 * j + 1.0) / n - 1); }

// OpenEXR's frame is the GL frame mirrored in x (kiln's choice, docs/CONVENTIONS.md).
Vec3 gl_from_openexr(const Imath::V3f& e) { return {-double(e.x), double(e.y), double(e.z)}; }

kiln::io::Image image_of(int w, int h, const std::function<Vec3(int, int)>& value) {
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  img.channels = {"R", "G", "B"};
  img.pixels.resize(std::size_t(w) * h * 3);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      Vec3 v = value(i, j);
      for (int c = 0; c < 3; ++c) img.at(i, j, c) = float(v[c]);
    }
  return img;
}

fs::path latlong_file(const std::string& name, int w, const EnvFn& f) {
  const int h = w / 2;
  fs::path p = scratch_dir() / (name + ".exr");
  if (!fs::exists(p))
    kiln::io::write_exr(p, image_of(w, h, [&](int i, int j) { return f(latlong_dir(i, j, w, h)); }), {});
  return p;
}

kiln::io::Image envmap(const fs::path& input, Flags flags, const std::string& output = "unused.exr") {
  flags.push_back({"input", input.string()});
  return test_session().compute(kiln::oneshot_job("envmap", flags, output), "envmap");
}

// Face f of a strip (6N x N) result at texel (i, j).
Vec3 strip_texel(const kiln::io::Image& img, int f, int i, int j) {
  const int n = img.height;
  return {img.at(f * n + i, j, 0), img.at(f * n + i, j, 1), img.at(f * n + i, j, 2)};
}

struct Errors {
  double sum2 = 0, worst = 0;
  std::size_t count = 0;
  void add(const Vec3& a, const Vec3& b) {
    for (int c = 0; c < 3; ++c) {
      const double e = a[c] - b[c];
      sum2 += e * e;
      worst = std::max(worst, std::fabs(e));
      ++count;
    }
  }
  double rmse() const { return std::sqrt(sum2 / double(count)); }
};

Errors strip_errors(const kiln::io::Image& strip, const EnvFn& f) {
  Errors e;
  const int n = strip.height;
  for (int face = 0; face < 6; ++face)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) e.add(strip_texel(strip, face, i, j), f(face_texel_dir(face, i, j, n)));
  return e;
}

}  // namespace

// A correct bilinear conversion of 4096x2048 to 1024^2 faces, at each texel-centre direction.
// Bilinear error is h^2/8 |f''|: the spot's curvature dominates (its peak of 100 is 40 texels
// wide); elsewhere the error is ~1e-6. Measured: RMSE 1.9e-4, max 0.025 (2.5e-4 of the peak);
// the bounds leave 1.5x.
TEST(Envmap, AnalyticLatLongToCubeIsAccurateAtTexelCentres) {
  auto strip = envmap(latlong_file("analytic4096", 4096, analytic), {{"layout", "strip"}, {"samples", "1"}});
  ASSERT_EQ(strip.width, 6 * 1024);
  ASSERT_EQ(strip.height, 1024);
  Errors e = strip_errors(strip, analytic);
  RecordProperty("rmse", concat(e.rmse()));
  std::printf("4096x2048 -> 6 x 1024^2, one bilinear tap: RMSE %.3g, max %.3g\n", e.rmse(), e.worst);
  EXPECT_LT(e.rmse(), 3e-4);
  EXPECT_LT(e.worst, 0.04);
  Errors s =
      strip_errors(envmap(latlong_file("smooth4096", 4096, smooth), {{"layout", "strip"}, {"samples", "1"}}), smooth);
  std::printf("  smooth environment: RMSE %.3g, max %.3g\n", s.rmse(), s.worst);
  EXPECT_LT(s.rmse(), 1e-6);  // float rounding of the directions and taps; measured 3.4e-7
}

// At 4:1 and beyond, K x K taps average the footprint; one tap aliases. The reference is the
// solid-angle-weighted mean of f over each output texel by 24 x 24 taps of f itself, in double.
TEST(Envmap, SupersamplingConvergesToTheFootprintAverage) {
  const int w = 2048, n = 64;  // 512 would match the input: 8:1
  const fs::path in = latlong_file("analytic2048", w, analytic);
  std::vector<Vec3> reference(std::size_t(6) * n * n);
  const int r = 24;
  for (int f = 0; f < 6; ++f)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        Vec3 sum{0, 0, 0};
        double weight = 0;
        for (int b = 0; b < r; ++b)
          for (int a = 0; a < r; ++a) {
            const double sc = 2 * (i + (a + 0.5) / r) / n - 1, tc = 2 * (j + (b + 0.5) / r) / n - 1;
            const double wgt = std::pow(1 + sc * sc + tc * tc, -1.5);  // solid angle per unit face area
            Vec3 v = analytic(face_dir(f, sc, tc));
            for (int c = 0; c < 3; ++c) sum[c] += wgt * v[c];
            weight += wgt;
          }
        reference[(std::size_t(f) * n + j) * n + i] = {sum[0] / weight, sum[1] / weight, sum[2] / weight};
      }
  auto error = [&](const std::string& samples) {
    auto strip = envmap(in, {{"layout", "strip"}, {"size", concat(n)}, {"samples", samples}});
    Errors e;
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) e.add(strip_texel(strip, f, i, j), reference[(std::size_t(f) * n + j) * n + i]);
    return e.rmse();
  };
  const double e1 = error("1"), e4 = error("4"), e16 = error("16"), e64 = error("64"), e256 = error("256");
  std::printf("8:1 footprint RMSE: samples 1 %.3g, 4 %.3g, 16 %.3g, 64 %.3g, 256 %.3g\n", e1, e4, e16, e64, e256);
  // Measured 0.022, 0.0049, 7.0e-4, 3.9e-4, 6.5e-4: the error falls until it meets the floor of the
  // input's own bilinear error and of the reference's quadrature of the spot (~5e-4).
  EXPECT_LT(e4, e1 / 3);
  EXPECT_LT(e16, e4 / 3);
  EXPECT_LT(e64, e16);
  EXPECT_LT(e256, 1e-3);
  // auto picks K = round(sqrt(texels in / texels out)) = 9 here (81 taps).
  const double ea = error("auto");
  EXPECT_LT(ea, e16);
}

// Every face's centre texel and an off-centre one, in every layout, see the direction the face table
// gives them (the input's colour is its direction, so a mirrored or turned face cannot hide).
TEST(Envmap, EveryLayoutOrientsEveryFaceAsSpecified) {
  const fs::path in = latlong_file("direction1024", 1024, direction_colour);
  const int n = 64;
  struct Place {
    int x, y;
    bool rotated;
  };
  const std::vector<std::pair<std::string, std::array<Place, 6>>> layouts = {
      {"hcross", {{{2, 1, false}, {0, 1, false}, {1, 0, false}, {1, 2, false}, {1, 1, false}, {3, 1, false}}}},
      {"vcross", {{{2, 1, false}, {0, 1, false}, {1, 0, false}, {1, 2, false}, {1, 1, false}, {1, 3, true}}}},
      {"strip", {{{0, 0, false}, {1, 0, false}, {2, 0, false}, {3, 0, false}, {4, 0, false}, {5, 0, false}}}},
      {"faces", {{{0, 0, false}, {0, 1, false}, {0, 2, false}, {0, 3, false}, {0, 4, false}, {0, 5, false}}}},
  };
  for (const auto& [layout, places] : layouts) {
    auto img =
        envmap(in, {{"layout", layout}, {"size", concat(n)}}, layout == "faces" ? "unused_{face}.exr" : "unused.exr");
    for (int f = 0; f < 6; ++f)
      for (auto [i, j] : {std::pair{n / 2, n / 2}, std::pair{n / 8, n / 4 + 3}}) {
        const Vec3 want = normalized(face_texel_dir(f, i, j, n));
        const Place p = places[f];
        const int x = p.x * n + (p.rotated ? n - 1 - i : i), y = p.y * n + (p.rotated ? n - 1 - j : j);
        for (int c = 0; c < 3; ++c)
          EXPECT_NEAR(img.at(x, y, c), want[c], 2e-3) << layout << " face " << f << " texel " << i << "," << j;
      }
  }
}

// The openexr layout and convention against OpenEXR's own ImfEnvmap functions: each pixel of the
// N x 6N image sees CubeMap::direction of its face position, for an input laid out by LatLongMap.
TEST(Envmap, OpenExrLayoutMatchesImfEnvmapDirections) {
  const int w = 1024, h = 512, n = 48;
  const Imath::Box2i in_window({0, 0}, {w - 1, h - 1});
  fs::path in = scratch_dir() / "openexr_latlong.exr";
  kiln::io::ExrOptions exr;
  exr.envmap = "latlong";
  kiln::io::write_exr(
      in,
      image_of(w, h,
               [&](int i, int j) {
                 return normalized(gl_from_openexr(Imf::LatLongMap::direction(in_window, Imath::V2f(i, j))));
               }),
      exr);
  auto img = envmap(in, {{"convention", "openexr"}, {"size", concat(n)}});
  ASSERT_EQ(img.width, n);
  ASSERT_EQ(img.height, 6 * n);
  const Imath::Box2i window({0, 0}, {n - 1, 6 * n - 1});
  double worst = 0;
  for (int f = 0; f < 6; ++f)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const auto face = Imf::CubeMapFace(f);
        const Vec3 want = normalized(gl_from_openexr(Imf::CubeMap::direction(face, window, Imath::V2f(i, j))));
        const Imath::V2f pos = Imf::CubeMap::pixelPosition(face, window, Imath::V2f(i, j));
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::fabs(img.at(int(pos.x + 0.5f), int(pos.y + 0.5f), c) - want[c]));
      }
  EXPECT_LT(worst, 2e-3);  // bilinear taps of a linear function of the direction over 1024x512
  // And back: the OpenEXR lat-long of that cube sees LatLongMap::direction at every pixel.
  kiln::io::ExrOptions cube_exr;
  cube_exr.envmap = "cube";
  fs::path cube = scratch_dir() / "openexr_cube.exr";
  kiln::io::write_exr(cube, img, cube_exr);
  auto back = envmap(cube, {{"to", "latlong"}, {"convention", "openexr"}, {"size", "128"}});
  const Imath::Box2i back_window({0, 0}, {127, 63});
  worst = 0;
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 128; ++i) {
      const Vec3 want = normalized(gl_from_openexr(Imf::LatLongMap::direction(back_window, Imath::V2f(i, j))));
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::fabs(back.at(i, j, c) - want[c]));
    }
  EXPECT_LT(worst, 2e-2);  // a 48^2 cube of a non-linear (normalised) function: ~ (pi/2 / 48)^2
}

// kiln's openexr output against OpenEXR's exrenvmap on the same input. With -f 1 1 exrenvmap takes
// one bilinear tap at each pixel's direction, as samples = 1 does; it holds pixels as half, so the
// tolerance is half's relative step 2^-11 of values up to ~2, doubled: 2e-3.
TEST(Envmap, OpenExrCubeMatchesExrenvmap) {
  ASSERT_EQ(std::system("command -v exrenvmap > /dev/null"), 0)
      << "exrenvmap (Debian package openexr) is needed for this test";
  const int w = 512, h = 256, n = 64;
  const Imath::Box2i in_window({0, 0}, {w - 1, h - 1});
  fs::path in = scratch_dir() / "interop_latlong.exr";
  kiln::io::ExrOptions exr;
  exr.envmap = "latlong";
  kiln::io::write_exr(
      in,
      image_of(w, h,
               [&](int i, int j) {
                 return smooth(gl_from_openexr(Imf::LatLongMap::direction(in_window, Imath::V2f(i, j))));
               }),
      exr);
  auto compare = [&](const std::string& filter, const std::string& samples, double tolerance, double rmse_bound) {
    const fs::path out = scratch_dir() / concat("exrenvmap_", samples, ".exr");
    const std::string cmd =
        concat("exrenvmap -c -w ", n, " -f ", filter, " -z none ", in.string(), " ", out.string(), " > /dev/null");
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const kiln::io::Image theirs = kiln::io::read_image(out);
    const kiln::io::Image ours = envmap(in, {{"convention", "openexr"}, {"size", concat(n)}, {"samples", samples}});
    ASSERT_EQ(theirs.width, ours.width);
    ASSERT_EQ(theirs.height, ours.height);
    Errors e;
    for (int y = 0; y < ours.height; ++y)
      for (int x = 0; x < ours.width; ++x) {
        Vec3 a{}, b{};
        for (int c = 0; c < 3; ++c) {
          a[c] = ours.at(x, y, c);
          // exrenvmap writes R, G, B, A; OIIO reads them in that order
          b[c] = theirs.at(x, y, c);
        }
        e.add(a, b);
      }
    std::printf("kiln samples = %s vs exrenvmap -f %s: RMSE %.3g, max %.3g\n", samples.c_str(), filter.c_str(),
                e.rmse(), e.worst);
    EXPECT_LT(e.worst, tolerance);
    EXPECT_LT(e.rmse(), rmse_bound);
  };
  compare("1 1", "1", 2e-3, 1e-3);
  // Its default filter: a 5 x 5 tent over 1.5 output texels, against kiln's 3 x 3 box: both average a
  // smooth function over about a texel, so they differ by its curvature times a texel squared.
  compare("1 5", "9", 1e-2, 3e-3);
}

// Lat-long -> cube -> lat-long, and cube -> sphere -> cube on the hemisphere facing the viewer,
// stay close to the analytic values (each step is one bilinear tap of a smooth function).
TEST(Envmap, RoundTripsStayWithinTheirInterpolationError) {
  const fs::path in = latlong_file("smooth1024", 1024, smooth);
  kiln::io::Image cube = envmap(in, {{"layout", "hcross"}});
  fs::path cube_file = scratch_dir() / "roundtrip_cross.exr";
  kiln::io::write_exr(cube_file, cube, {});
  kiln::io::Image back = envmap(cube_file, {{"to", "latlong"}});
  ASSERT_EQ(back.width, 1024);
  ASSERT_EQ(back.height, 512);
  Errors e;
  for (int j = 0; j < 512; ++j)
    for (int i = 0; i < 1024; ++i)
      e.add({back.at(i, j, 0), back.at(i, j, 1), back.at(i, j, 2)}, smooth(latlong_dir(i, j, 1024, 512)));
  std::printf("lat-long -> cube -> lat-long: RMSE %.3g, max %.3g\n", e.rmse(), e.worst);
  EXPECT_LT(e.rmse(), 1.5e-5);  // measured 5.2e-6
  EXPECT_LT(e.worst, 1e-3);     // measured 4.5e-4, next to the poles

  kiln::io::Image sphere = envmap(cube_file, {{"to", "sphere"}, {"size", "1024"}});
  fs::path sphere_file = scratch_dir() / "roundtrip_sphere.exr";
  kiln::io::write_exr(sphere_file, sphere, {});
  kiln::io::Image again = envmap(sphere_file, {{"layout", "strip"}, {"size", "256"}});
  Errors s;
  const int n = 256;
  for (int f = 0; f < 6; ++f)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec3 d = normalized(face_texel_dir(f, i, j, n));
        if (d[2] < 0) continue;  // the sphere map squeezes the far hemisphere towards its rim
        s.add(strip_texel(again, f, i, j), smooth(d));
      }
  std::printf("cube -> sphere -> cube (z >= 0): RMSE %.3g, max %.3g\n", s.rmse(), s.worst);
  EXPECT_LT(s.rmse(), 2e-5);  // measured 6.1e-6
  EXPECT_LT(s.worst, 6e-4);   // measured 2.6e-4
}

// Texels on either side of every face edge differ by no more than neighbours inside a face do:
// found by stepping one texel past the edge on the face's plane and asking the face table which
// texel of which face that direction hits.
TEST(Envmap, FacesAreContinuousAcrossEveryEdge) {
  const int n = 128;
  auto strip = envmap(latlong_file("analytic2048", 2048, analytic), {{"layout", "strip"}, {"size", concat(n)}});
  auto value = [&](int f, int i, int j) { return strip_texel(strip, f, i, j); };
  auto diff = [](const Vec3& a, const Vec3& b) {
    return std::max({std::fabs(a[0] - b[0]), std::fabs(a[1] - b[1]), std::fabs(a[2] - b[2])});
  };
  auto locate = [&](const Vec3& d, int& f, int& i, int& j) {  // the major-axis rule
    const double ax = std::fabs(d[0]), ay = std::fabs(d[1]), az = std::fabs(d[2]);
    double sc, tc, ma;
    if (ax >= ay && ax >= az)
      f = d[0] > 0 ? 0 : 1, ma = ax, sc = d[0] > 0 ? -d[2] : d[2], tc = -d[1];
    else if (ay >= az)
      f = d[1] > 0 ? 2 : 3, ma = ay, sc = d[0], tc = d[1] > 0 ? d[2] : -d[2];
    else
      f = d[2] > 0 ? 4 : 5, ma = az, sc = d[2] > 0 ? d[0] : -d[0], tc = -d[1];
    i = std::clamp(int(std::floor((sc / ma + 1) / 2 * n)), 0, n - 1);
    j = std::clamp(int(std::floor((tc / ma + 1) / 2 * n)), 0, n - 1);
  };
  double seam = 0, interior = 0;
  for (int f = 0; f < 6; ++f)
    for (int k = 0; k < n; ++k)
      for (auto [i, j, di, dj] :
           {std::array{0, k, -1, 0}, std::array{n - 1, k, 1, 0}, std::array{k, 0, 0, -1}, std::array{k, n - 1, 0, 1}}) {
        int g, gi, gj;
        locate(face_dir(f, (2 * (i + di) + 1.0) / n - 1, (2 * (j + dj) + 1.0) / n - 1), g, gi, gj);
        ASSERT_NE(g, f);
        seam = std::max(seam, diff(value(f, i, j), value(g, gi, gj)));
        interior = std::max(interior, diff(value(f, i, j), value(f, i - di, j - dj)));
      }
  std::printf("largest step across an edge %.3g, inside a face next to it %.3g\n", seam, interior);
  EXPECT_LT(seam, 1.5 * interior);
}

// rotate = 90 moves a lat-long's content a quarter turn right; mirror flips it about its centre.
TEST(Envmap, RotateAndMirrorMoveTheContentAsDocumented) {
  const int w = 512, h = 256;
  const fs::path in = latlong_file("smooth512", w, smooth);
  const kiln::io::Image src = kiln::io::read_image(in);
  const kiln::io::Image turned = envmap(in, {{"to", "latlong"}, {"rotate", "90"}});
  const kiln::io::Image mirrored = envmap(in, {{"to", "latlong"}, {"mirror", "true"}});
  double worst_turned = 0, worst_mirrored = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)
      for (int c = 0; c < 3; ++c) {
        worst_turned =
            std::max(worst_turned, double(std::fabs(turned.at(i, j, c) - src.at((i - w / 4 + w) % w, j, c))));
        worst_mirrored = std::max(worst_mirrored, double(std::fabs(mirrored.at(i, j, c) - src.at(w - 1 - i, j, c))));
      }
  EXPECT_LT(worst_turned, 1e-4);  // taps land on texel centres up to float rounding of the angles
  EXPECT_LT(worst_mirrored, 1e-4);
}

// The sphere map's centre sees +z (the viewer), its rim -z; right is +x and up is +y.
TEST(Envmap, SphereMapFollowsTheGlFormula) {
  const fs::path in = latlong_file("direction1024", 1024, direction_colour);
  const int n = 256;
  auto img = envmap(in, {{"to", "sphere"}, {"size", concat(n)}});
  for (auto [i, j] : {std::pair{n / 2, n / 2}, std::pair{200, 40}, std::pair{30, 150}}) {
    const double s = (i + 0.5) / n, t = 1 - (j + 0.5) / n;
    const double x = 2 * s - 1, y = 2 * t - 1, z = std::sqrt(1 - x * x - y * y);
    const Vec3 want = {2 * z * x, 2 * z * y, 2 * z * z - 1};  // b = 2 (c . n) n - c, c = +z
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.at(i, j, c), want[c], 2e-3) << i << "," << j;
  }
  EXPECT_EQ(img.at(2, 2, 0), 0.0f);  // outside the disc
}

// Stress (docs/HARDENING.md): directions exactly on cube edges, corners and the poles. OpenEXR's
// layouts are edge-aligned: an OpenEXR cube's border pixels lie exactly on the edges, its corner
// pixels on the corners, and an OpenEXR lat-long's first and last rows on the poles. Read from a
// lat-long and from a GL cross: nothing is NaN, every direction that several border pixels share
// (an edge: 2 faces, a corner: 3) has one value within 1e-5 (a seam no wider than rounding), each
// pole row is one value within 1e-5, and all are within 2e-3 of the function they sample.
TEST(EnvmapStress, EdgesCornersAndPolesAreFiniteAndSeamless) {
  using namespace kiln::bakers;
  auto& ctx = test_session().gpu();
  const int w = 256, h = 128;
  const auto latlong = image_of(w, h, [&](int i, int j) { return smooth(latlong_dir(i, j, w, h)); });
  const EnvLayout ll = latlong_layout(w, h, false), cross = cube_layout(CubeLayout::HCross, 64);
  const auto cross_img = convert_envmap(ctx, latlong, ll, cross, {1}).image;
  struct Source {
    const kiln::io::Image* image;
    EnvLayout layout;
    const char* what;
  };
  for (const Source& src : {Source{&latlong, ll, "lat-long"}, Source{&cross_img, cross, "GL cross"}}) {
    const int n = 33;
    const auto cube = convert_envmap(ctx, *src.image, src.layout, cube_layout(CubeLayout::OpenExr, n), {1}).image;
    for (float v : cube.pixels) ASSERT_TRUE(std::isfinite(v)) << src.what;
    const Imath::Box2i window({0, 0}, {n - 1, 6 * n - 1});
    std::map<std::array<long, 3>, std::vector<Vec3>> shared;  // border directions, rounded to 1e-6
    double worst_value = 0;
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          if (i != 0 && j != 0 && i != n - 1 && j != n - 1) continue;
          const auto face = Imf::CubeMapFace(f);
          const Vec3 d = normalized(gl_from_openexr(Imf::CubeMap::direction(face, window, Imath::V2f(i, j))));
          const Imath::V2f pos = Imf::CubeMap::pixelPosition(face, window, Imath::V2f(i, j));
          const Vec3 v = {cube.at(int(pos.x + 0.5f), int(pos.y + 0.5f), 0),
                          cube.at(int(pos.x + 0.5f), int(pos.y + 0.5f), 1),
                          cube.at(int(pos.x + 0.5f), int(pos.y + 0.5f), 2)};
          shared[{std::lround(d[0] * 1e6), std::lround(d[1] * 1e6), std::lround(d[2] * 1e6)}].push_back(v);
          const Vec3 want = smooth(d);
          for (int c = 0; c < 3; ++c) worst_value = std::max(worst_value, std::fabs(v[c] - want[c]));
        }
    double worst_seam = 0;
    int corners = 0;
    for (const auto& [dir, values] : shared) {
      corners += values.size() == 3;
      for (const auto& v : values)
        for (int c = 0; c < 3; ++c) worst_seam = std::max(worst_seam, std::fabs(v[c] - values[0][c]));
    }
    EXPECT_EQ(corners, 8) << src.what;
    EXPECT_LT(worst_seam, 1e-5) << src.what;
    EXPECT_LT(worst_value, 2e-3) << src.what;

    const auto poles = convert_envmap(ctx, *src.image, src.layout, latlong_layout(65, 33, true), {1}).image;
    for (float v : poles.pixels) ASSERT_TRUE(std::isfinite(v)) << src.what;
    for (int row : {0, 32}) {
      const Vec3 want = smooth({0, row == 0 ? 1.0 : -1.0, 0});
      for (int i = 0; i < 65; ++i)
        for (int c = 0; c < 3; ++c) {
          EXPECT_NEAR(poles.at(i, row, c), poles.at(0, row, c), 1e-5) << src.what << " pole row " << row;
          EXPECT_NEAR(poles.at(i, row, c), want[c], 2e-3) << src.what << " pole row " << row;
        }
    }
  }
}
