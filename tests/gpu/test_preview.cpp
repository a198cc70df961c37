// Preview renders against closed forms (a constant or linear environment, the Fresnel equations
// in double precision, total internal reflection's critical angle), against the sphere map the
// envmap baker makes, and the teapot against a CPU evaluation of its Bezier patches.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>

#include "gpu_environment.h"
#include "kiln/bakers/preview/preview.h"
#include "kiln/bakers/preview/teapot.h"
#include "kiln/io/display.h"
#include "support/test_support.h"

using namespace kiln;
using namespace kiln::bakers;
using kiln::test::dot;
using kiln::test::kPi;
using kiln::test::normalized;

namespace {

// A W x W/2 lat-long (convention gl, GL frame) of f at texel centres.
io::Image latlong_of(int w, const std::function<Vec3(const Vec3&)>& f) {
  io::Image img;
  img.width = w;
  img.height = w / 2;
  img.channels = {"R", "G", "B"};
  img.pixels.resize(std::size_t(w) * img.height * 3);
  for (int j = 0; j < img.height; ++j)
    for (int i = 0; i < w; ++i) {
      const double phi = 2 * kPi * ((i + 0.5) / w - 0.5), theta = kPi * (j + 0.5) / img.height;
      const Vec3 v = f({std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi)});
      for (int c = 0; c < 3; ++c) img.at(i, j, c) = float(v[c]);
    }
  return img;
}

Vec3 smooth_sky(const Vec3& d) {
  return {1 + 0.5 * d[0] + 0.3 * d[1] * d[1], 0.7 - 0.2 * d[2] + 0.1 * d[0] * d[1], 0.4 + 0.25 * d[1]};
}

PreviewRender render(const PreviewScene& s, const io::Image& env, const BumpTexels* bump = nullptr,
                     bool gbuffer = false) {
  return render_preview(test_session().gpu(), s, env, latlong_layout(env.width, env.height, false), bump, gbuffer);
}

// A sphere of radius 1 filling a head-on orthographic view from +z.
PreviewScene head_on_sphere(int size) {
  PreviewScene s;
  s.width = s.height = size;
  s.camera.eye = {0, 0, 10};
  s.camera.target = {0, 0, 0};
  s.camera.orthographic = true;
  s.camera.ortho_height = 2;
  return s;
}

// Fresnel reflectance of unpolarised light, double precision (Hecht, Optics, 4.42-4.43).
double fresnel(double cos_i, double n1, double n2) {
  const double sin_t = n1 / n2 * std::sqrt(std::max(0.0, 1 - cos_i * cos_i));
  if (sin_t >= 1) return 1;
  const double cos_t = std::sqrt(1 - sin_t * sin_t);
  const double rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  const double rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

double max_difference(const io::Image& a, const io::Image& b, int channels) {
  double worst = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < channels; ++c) worst = std::max(worst, double(std::abs(a.at(x, y, c) - b.at(x, y, c))));
  return worst;
}

}  // namespace

// A mirror reflects a constant environment as that constant: bilinear taps of equal texels, read
// from a lat-long, a GL cross (taps across face edges) and an OpenEXR cube.
TEST(Preview, MirrorSphereInConstantEnvironmentIsThatConstant) {
  const io::Image env = latlong_of(64, [](const Vec3&) { return Vec3{0.25, 1.5, 3.0}; });
  PreviewScene s = head_on_sphere(64);
  s.camera.orthographic = false;  // every direction of view
  s.camera.eye = {1.5, 2, 3};
  s.camera.fov_degrees = 60;
  const EnvLayout ll = latlong_layout(64, 32, false);
  for (const EnvLayout& layout : {ll, cube_layout(CubeLayout::HCross, 16), cube_layout(CubeLayout::OpenExr, 16)}) {
    const io::Image map =
        layout.mapping == EnvMapping::LatLong ? env : convert_envmap(test_session().gpu(), env, ll, layout, {1}).image;
    const PreviewRender r = render_preview(test_session().gpu(), s, map, layout);
    int hits = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        if (r.colour.at(x, y, 3) < 1) continue;
        ++hits;
        EXPECT_NEAR(r.colour.at(x, y, 0), 0.25, 1e-6);
        EXPECT_NEAR(r.colour.at(x, y, 1), 1.5, 2e-6);
        EXPECT_NEAR(r.colour.at(x, y, 2), 3.0, 4e-6);
      }
    EXPECT_GT(hits, 400) << layout.describe();
  }
}

// Normal incidence gives ((n - 1) / (n + 1))^2, and the whole disc follows the equations at the
// incidence angle the geometry gives (float against double: 2e-6).
TEST(Preview, FresnelReflectanceMatchesTheEquations) {
  const io::Image env = latlong_of(64, smooth_sky);
  for (double ior : {1.33, 1.5, 2.42}) {
    PreviewScene s = head_on_sphere(65);  // odd: the centre pixel looks straight at the pole
    s.material = PreviewMaterial::Glass;
    s.ior = ior;
    s.samples_per_axis = 1;
    const PreviewRender r = render(s, env);
    const double r0 = (ior - 1) * (ior - 1) / ((ior + 1) * (ior + 1));
    EXPECT_NEAR(r.aovs.at(32, 32, 4), r0, 1e-6) << "ior " << ior;
    double worst = 0;
    for (int y = 0; y < 65; ++y)
      for (int x = 0; x < 65; ++x) {
        if (r.colour.at(x, y, 3) < 1) continue;
        const double px = 2 * (x + 0.5) / 65 - 1, py = 1 - 2 * (y + 0.5) / 65;
        const double cos_i = std::sqrt(std::max(0.0, 1 - px * px - py * py));  // n . view for an orthographic view
        if (cos_i < 0.05) continue;  // the rim: float's cos_i there is too coarse to compare
        worst = std::max(worst, std::abs(r.aovs.at(x, y, 4) - fresnel(cos_i, 1, ior)));
      }
    EXPECT_LT(worst, 2e-5) << "ior " << ior;
  }
}

// From inside a glass sphere, light leaving at sin(i) > 1/n is totally reflected: reflectance 1
// exactly there, and the equations' value elsewhere.
TEST(Preview, TotalInternalReflectionWhereTheEquationsSay) {
  const io::Image env = latlong_of(64, smooth_sky);
  PreviewScene s;
  s.width = s.height = 96;
  s.samples_per_axis = 1;
  s.material = PreviewMaterial::Glass;
  s.ior = 1.5;
  s.camera.eye = {0.9, 0, 0};  // inside, off centre: rays leave at sin(i) up to 0.9
  s.camera.target = {0.9, 0, -1};
  s.camera.fov_degrees = 120;
  const PreviewRender r = render(s, env, nullptr, true);
  int total = 0, partial = 0;
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 96; ++x) {
      // The exit point and normal in double: the ray from the eye to the sphere of radius 1.
      const double half = std::tan(60 * kPi / 180);
      const Vec3 d = normalized({(2 * (x + 0.5) / 96 - 1) * half, (1 - 2 * (y + 0.5) / 96) * half, -1});
      const Vec3 o = {0.9, 0, 0};
      const double b = dot(o, d), t = -b + std::sqrt(b * b - dot(o, o) + 1);
      const Vec3 n = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};
      const double cos_i = dot(d, n), sin_i = std::sqrt(std::max(0.0, 1 - cos_i * cos_i));
      const double f = r.aovs.at(x, y, 4);
      if (std::abs(1.5 * sin_i - 1) < 1e-4) continue;  // on the critical angle itself, float may go either way
      if (1.5 * sin_i > 1) {
        EXPECT_EQ(f, 1.0f) << x << "," << y;
        ++total;
      } else {
        // By the critical angle R is steep in cos(i): allow float's 1e-6 in cos(i) there.
        const double steep = std::abs(fresnel(cos_i + 1e-6, 1.5, 1) - fresnel(cos_i - 1e-6, 1.5, 1)) / 2;
        EXPECT_NEAR(f, fresnel(cos_i, 1.5, 1), 2e-5 + steep) << x << "," << y;
        ++partial;
      }
    }
  EXPECT_GT(total, 1000);
  EXPECT_GT(partial, 1000);
}

// Glass of index 1 bends nothing and reflects nothing: the sphere vanishes into its background.
TEST(Preview, GlassOfIndexOneIsInvisible) {
  const io::Image env = latlong_of(256, smooth_sky);
  PreviewScene s;
  s.width = s.height = 64;
  s.samples_per_axis = 1;
  s.material = PreviewMaterial::Glass;
  s.ior = 1;
  s.camera.eye = {0.5, 1, 3};
  for (auto thickness : {GlassThickness::ViewRay, GlassThickness::Thin}) {
    s.thickness = thickness;
    s.radius = 1;
    const PreviewRender glass = render(s, env);
    s.radius = 1e-6;  // the same view, with the sphere too small to hit any sample
    const PreviewRender background = render(s, env);
    double covered = 0;
    for (int k = 0; k < 64 * 64; ++k) covered += glass.colour.pixels[k * 4 + 3];
    EXPECT_GT(covered, 500);
    EXPECT_LT(max_difference(glass.colour, background.colour, 3), 2e-6);
  }
}

// A bump map of zero height changes nothing, by either method; on a plane Blinn's normal is exact.
TEST(Preview, ZeroHeightBumpIsNoBump) {
  const io::Image env = latlong_of(256, smooth_sky);
  BumpTexels flat;
  flat.width = flat.height = 16;
  flat.d_du_dv.assign(16 * 16 * 3, 0.0f);
  for (auto object : {PreviewObject::Sphere, PreviewObject::Torus, PreviewObject::Teapot}) {
    PreviewScene s;
    s.object = object;
    s.width = s.height = 48;
    s.samples_per_axis = 1;
    s.camera.eye = object == PreviewObject::Teapot ? Vec3{3, 5, 9} : Vec3{1, 1.5, 3};
    s.camera.target = object == PreviewObject::Teapot ? Vec3{0, 1.5, 0} : Vec3{0, 0, 0};
    const PreviewRender plain = render(s, env);
    for (auto method : {BumpMethod::Blinn, BumpMethod::Exact}) {
      s.bump = method;
      const PreviewRender bumped = render(s, env, &flat);
      EXPECT_LT(max_difference(plain.colour, bumped.colour, 4), 1e-5) << int(object) << " " << int(method);
    }
    s.bump = BumpMethod::None;
  }
}

TEST(Preview, BlinnEqualsExactOnAPlane) {
  const io::Image env = latlong_of(256, smooth_sky);
  BumpTexels waves;
  waves.width = waves.height = 32;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const double u = (x + 0.5) / 32, v = (y + 0.5) / 32;
      waves.d_du_dv.insert(waves.d_du_dv.end(),
                           {float(0.02 * std::sin(2 * kPi * u)), float(0.04 * kPi * std::cos(2 * kPi * u)),
                            float(0.1 * std::cos(2 * kPi * v))});
    }
  PreviewScene s;
  s.object = PreviewObject::Plane;
  s.tile_size = {2, 2};
  s.width = s.height = 64;
  s.samples_per_axis = 1;
  s.camera.eye = {0, 2, 2};
  s.bump = BumpMethod::Blinn;
  const PreviewRender blinn = render(s, env, &waves);
  s.bump = BumpMethod::Exact;
  const PreviewRender exact = render(s, env, &waves);
  s.bump = BumpMethod::None;
  const PreviewRender plain = render(s, env);
  EXPECT_LT(max_difference(blinn.colour, exact.colour, 3), 2e-5);
  EXPECT_GT(max_difference(blinn.colour, plain.colour, 3), 1e-2);  // the bump shows
}

// The notes' point: a sphere map is the image of a mirror ball. Seen orthographically along -z it
// equals the sphere map the envmap baker makes, texel for texel; from a far perspective camera,
// within what the view's spread of directions (half a degree) moves the reflections.
TEST(Preview, MirrorBallEqualsTheSphereMap) {
  const io::Image env = latlong_of(1024, smooth_sky);
  const int n = 128;
  const EnvmapResult map =
      convert_envmap(test_session().gpu(), env, latlong_layout(1024, 512, false), sphere_layout(n), {1});
  PreviewScene s = head_on_sphere(n);
  const PreviewRender ortho = render(s, env);
  s.camera.orthographic = false;
  s.camera.eye = {0, 0, 200};
  s.camera.fov_degrees = 2 * std::asin(1.0 / 200) * 180 / kPi;  // the ball's silhouette fills the view
  const PreviewRender far = render(s, env);
  double worst_inner = 0, worst_rim = 0, worst_far = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double px = 2 * (x + 0.5) / n - 1, py = 1 - 2 * (y + 0.5) / n, r = std::hypot(px, py);
      if (r > 0.98) continue;  // samples by the rim: the silhouette, where the ball covers part of a pixel
      for (int c = 0; c < 3; ++c) {
        const double d = std::abs(ortho.colour.at(x, y, c) - map.image.at(x, y, c));
        (r < 0.9 ? worst_inner : worst_rim) = std::max(r < 0.9 ? worst_inner : worst_rim, d);
        if (r < 0.9) worst_far = std::max(worst_far, double(std::abs(far.colour.at(x, y, c) - map.image.at(x, y, c))));
      }
    }
  EXPECT_LT(worst_inner, 2e-5);  // the same directions up to float rounding (values ~1)
  EXPECT_LT(worst_rim, 5e-4);    // near the rim, b turns fast with n: float rounding of n shows more
  EXPECT_LT(worst_far, 2e-2);    // the view's directions differ by up to 0.29 degrees from parallel
  std::printf("mirror ball vs sphere map: orthographic max %.2e (r < 0.9), %.2e (0.9..0.98); far perspective %.2e\n",
              worst_inner, worst_rim, worst_far);
}

// Irradiance of a linear environment L = 1 + 0.5 y is exact in order-2 harmonics: a white diffuse
// surface shows E / pi = 1 + n_y / 3 (its cosine lobe halves and thirds the terms). The unit sphere
// seen head-on by an orthographic camera 2 units tall: pixel (x, y) looks at ndc (X, Y) =
// (2 (x + 0.5) / 64 - 1, 1 - 2 (y + 0.5) / 64), where the normal is (X, Y, sqrt(1 - X^2 - Y^2)).
TEST(Preview, DiffuseShowsTheIrradianceOfALinearSky) {
  const io::Image env = latlong_of(512, [](const Vec3& d) { return Vec3{1 + 0.5 * d[1], 2 - d[0], 1 + 0.3 * d[2]}; });
  PreviewScene s = head_on_sphere(64);
  s.material = PreviewMaterial::Diffuse;
  s.samples_per_axis = 1;
  const PreviewRender r = render(s, env);
  double worst = 0;
  int inside = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const double X = 2 * (x + 0.5) / 64 - 1, Y = 1 - 2 * (y + 0.5) / 64, rr = X * X + Y * Y;
      if (rr > 1.01) {
        EXPECT_EQ(r.colour.at(x, y, 3), 0.0f) << x << ", " << y;
      }
      if (rr > 0.99) continue;  // the rim: a sample's hit or miss turns on float rounding
      ++inside;
      EXPECT_EQ(r.colour.at(x, y, 3), 1.0f) << x << ", " << y;
      const Vec3 n = {X, Y, std::sqrt(1 - rr)};
      const Vec3 expected = {1 + n[1] / 3.0, 2 - 2 * n[0] / 3.0, 1 + 0.2 * n[2]};
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(r.colour.at(x, y, c) - expected[c]));
    }
  EXPECT_GT(inside, 3000);  // pi 32^2 = 3217 pixels
  EXPECT_LT(worst, 1e-3);   // the lat-long's quadrature (256 x 128 texels) and its bilinear resampling
}

// Every surface point the first pass finds is on the teapot (its patch evaluated here in double at
// the (u, v) found) and on the pixel's ray, with the patch's normal; and the silhouette has no
// holes (a missed sample whose four neighbours all hit).
TEST(Preview, TeapotPointsAndNormalsMatchItsBezierPatches) {
  const io::Image env = latlong_of(64, smooth_sky);
  PreviewScene s;
  s.object = PreviewObject::Teapot;
  s.width = 160;
  s.height = 120;
  s.samples_per_axis = 1;
  s.material = PreviewMaterial::Glass;  // the far crossings too
  s.camera.eye = {4, 5, 9};
  s.camera.target = {0.2, 1.4, 0};
  s.camera.fov_degrees = 40;
  const PreviewRender r = render(s, env, nullptr, true);
  const auto patches = teapot_patches();
  auto bern = [](double t, int i) {
    const double c[4] = {1, 3, 3, 1};
    return c[i] * std::pow(t, i) * std::pow(1 - t, 3 - i);
  };
  auto dbern = [](double t, int i) {
    const double c[4] = {1, 3, 3, 1};
    return c[i] * ((i ? i * std::pow(t, i - 1) : 0) * std::pow(1 - t, 3 - i) -
                   (3 - i ? (3 - i) * std::pow(1 - t, 2 - i) : 0) * std::pow(t, i));
  };
  // The camera's rays in double, as src/kiln/bakers/preview/math.cpp's scene_params builds them.
  const Vec3 f = normalized({s.camera.target[0] - 4, s.camera.target[1] - 5, s.camera.target[2] - 9});
  const Vec3 right = normalized({f[1] * 0 - f[2] * 1, f[2] * 0 - f[0] * 0, f[0] * 1 - f[1] * 0});
  const Vec3 up = {right[1] * f[2] - right[2] * f[1], right[2] * f[0] - right[0] * f[2],
                   right[0] * f[1] - right[1] * f[0]};
  const double ty = std::tan(20 * kPi / 180), tx = ty * 160 / 120;
  int hits = 0, holes = 0;
  double worst_point = 0, worst_normal = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const float* g = &r.gbuffer.front[(std::size_t(y) * 160 + x) * 4];
      const float* uvp = &r.gbuffer.surface[(std::size_t(y) * 160 + x) * 4];
      if (g[3] < 0) {
        auto hit = [&](int xx, int yy) { return r.gbuffer.front[(std::size_t(yy) * 160 + xx) * 4 + 3] >= 0; };
        if (x > 0 && y > 0 && x < 159 && y < 119 && hit(x - 1, y) && hit(x + 1, y) && hit(x, y - 1) && hit(x, y + 1))
          ++holes;
        continue;
      }
      ++hits;
      const int p = int(uvp[2]);
      const double u = uvp[0], v = uvp[1];
      Vec3 point{0, 0, 0}, pu{0, 0, 0}, pv{0, 0, 0};
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
          for (int c = 0; c < 3; ++c) {
            point[c] += bern(u, j) * bern(v, i) * patches[p][4 * i + j][c];
            pu[c] += dbern(u, j) * bern(v, i) * patches[p][4 * i + j][c];
            pv[c] += bern(u, j) * dbern(v, i) * patches[p][4 * i + j][c];
          }
      const double ndx = (2 * (x + 0.5) / 160 - 1) * tx, ndy = (1 - 2 * (y + 0.5) / 120) * ty;
      const Vec3 d = normalized({f[0] + ndx * right[0] + ndy * up[0], f[1] + ndx * right[1] + ndy * up[1],
                                 f[2] + ndx * right[2] + ndy * up[2]});
      const Vec3 on_ray = {4 + g[3] * d[0], 5 + g[3] * d[1], 9 + g[3] * d[2]};
      worst_point =
          std::max(worst_point, std::sqrt(std::pow(on_ray[0] - point[0], 2) + std::pow(on_ray[1] - point[1], 2) +
                                          std::pow(on_ray[2] - point[2], 2)));
      Vec3 n = {pu[1] * pv[2] - pu[2] * pv[1], pu[2] * pv[0] - pu[0] * pv[2], pu[0] * pv[1] - pu[1] * pv[0]};
      if (std::sqrt(dot(n, n)) < 1e-3) continue;  // by a collapsed edge the normal is a limit: skip
      n = normalized(n);
      worst_normal = std::max(
          worst_normal, std::sqrt(std::pow(g[0] - n[0], 2) + std::pow(g[1] - n[1], 2) + std::pow(g[2] - n[2], 2)));
    }
  std::printf("teapot: %d hits, %d holes; point off the ray and patch %.2e, normal %.2e\n", hits, holes, worst_point,
              worst_normal);
  EXPECT_GT(hits, 2500);
  EXPECT_LE(holes, hits / 1000);
  EXPECT_LT(worst_point, 1e-4);   // Newton stops at 1e-5 from both planes of the ray; ~11 units from the eye
  EXPECT_LT(worst_normal, 1e-3);  // float evaluation of the tangents
}

// Thumbnails: signed data in blue-white-red, HDR tonemapped, always within [0, 1].
TEST(Display, ThumbnailsShowSignedDataInFalseColour) {
  io::Image img;
  img.width = 3;
  img.height = 1;
  img.channels = {"D"};
  img.pixels = {-2.0f, 0.0f, 2.0f};
  std::string how;
  const io::Image t = io::thumbnail(img, 8, true, &how);
  EXPECT_EQ(how, "false colour (signed)");
  const float expected[3][3] = {{0, 0, 1}, {1, 1, 1}, {1, 0, 0}};
  for (int x = 0; x < 3; ++x)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(t.at(x, 0, c), expected[x][c], 1e-6);
  img.pixels = {0.5f, 4.0f, 100.0f};
  const io::Image h = io::thumbnail(img, 8, true, &how);
  EXPECT_EQ(how, "tonemapped (HDR)");
  EXPECT_LT(h.at(0, 0, 0), h.at(1, 0, 0));
  EXPECT_LT(h.at(1, 0, 0), h.at(2, 0, 0));
  EXPECT_LE(h.at(2, 0, 0), 1.0f);
  // Radiance is not signed by nature: a panorama's tiny negative values (courtyard.exr reaches
  // -0.003) are shown as black, never in false colour.
  img.pixels = {-0.003f, 0.5f, 4.0f};
  const io::Image r = io::thumbnail(img, 8, false, &how);
  EXPECT_EQ(how, "tonemapped (HDR)");
  EXPECT_EQ(r.at(0, 0, 0), 0.0f);
  EXPECT_LT(r.at(1, 0, 0), r.at(2, 0, 0));
}

// The glass thickness model against exact refraction through a sphere, computed here in double:
// in at the sample, along the true chord, out at the true normal, with the same Fresnel weights and
// one internal bounce. What remains is the model's way out (and the environment's texture):
// measured RMSE 1.2-2.4e-3 by ring inside r = 0.9, 5.0e-3 in the outer tenth (bounds 4e-3, 1e-2).
TEST(Preview, GlassSphereMatchesExactRefraction) {
  const io::Image env = latlong_of(1024, smooth_sky);
  const int n = 128;
  PreviewScene s = head_on_sphere(n);
  s.camera.ortho_height = 2.2;
  s.material = PreviewMaterial::Glass;
  const PreviewRender r = render(s, env);
  auto reflect = [](const Vec3& d, const Vec3& m) {
    const double k = 2 * dot(d, m);
    return Vec3{d[0] - k * m[0], d[1] - k * m[1], d[2] - k * m[2]};
  };
  auto refract = [](const Vec3& d, const Vec3& m, double eta) {
    const double c = -dot(m, d), k = 1 - eta * eta * (1 - c * c), a = eta * c - std::sqrt(k);
    return Vec3{eta * d[0] + a * m[0], eta * d[1] + a * m[1], eta * d[2] + a * m[2]};
  };
  double inner = 0, outer = 0;
  int inner_n = 0, outer_n = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double px = ((x + 0.5) / n * 2 - 1) * 1.1, py = (1 - (y + 0.5) / n * 2) * 1.1, r2 = px * px + py * py;
      if (r2 >= 1) continue;
      const Vec3 d = {0, 0, -1}, m = {px, py, std::sqrt(1 - r2)};
      const Vec3 t1 = refract(d, m, 1 / 1.5);
      const double chord = -2 * dot(m, t1);
      const Vec3 p2 = {m[0] + chord * t1[0], m[1] + chord * t1[1], m[2] + chord * t1[2]},
                 inward = {-p2[0], -p2[1], -p2[2]};
      const double f1 = fresnel(m[2], 1, 1.5), f2 = fresnel(dot(t1, p2), 1.5, 1);
      const Vec3 a = smooth_sky(reflect(d, m)), b = smooth_sky(refract(t1, inward, 1.5)),
                 c = smooth_sky(reflect(t1, inward));
      for (int k = 0; k < 3; ++k) {
        const double want = f1 * a[k] + (1 - f1) * ((1 - f2) * b[k] + f2 * c[k]);
        const double e = std::pow(r.colour.at(x, y, k) - want, 2);
        if (r2 < 0.81)
          inner += e, ++inner_n;
        else
          outer += e, ++outer_n;
      }
    }
  const double inner_rmse = std::sqrt(inner / inner_n), outer_rmse = std::sqrt(outer / outer_n);
  std::printf("glass sphere vs exact refraction: RMSE %.2e inside r = 0.9, %.2e outside\n", inner_rmse, outer_rmse);
  EXPECT_LT(inner_rmse, 4e-3);
  EXPECT_LT(outer_rmse, 1e-2);
}
