// kiln bench preview: each object and material at 512x512, timed; the sphere's renders against
// closed forms computed here in double precision (the mirror's reflection, the diffuse sphere's
// irradiance, glass by exact refraction through the sphere), averaged over each pixel.
#include <array>
#include <cmath>
#include <functional>

#include "kiln/bakers/preview/preview.h"
#include "kiln/bench/bench.h"
#include "kiln/core/text.h"
#include "kiln/kiln.h"

namespace kiln::bench {

namespace {

using bakers::Vec3;
constexpr double kPi = 3.14159265358979323846;

// A smooth sky of degree 2 in the direction: its irradiance is exact in order-2 harmonics.
Vec3 sky(const Vec3& d) {
  return {1 + 0.5 * d[0] + 0.3 * d[1] * d[1], 0.7 - 0.2 * d[2] + 0.1 * d[0] * d[1], 0.4 + 0.25 * d[1]};
}
// Its irradiance / pi at normal n: the cosine lobe scales degree 1 by 2/3 and degree 2 by 1/4.
Vec3 sky_irradiance(const Vec3& n) {
  const double y2 = 1.0 / 3 + (n[1] * n[1] - 1.0 / 3) / 4;
  return {1 + n[0] / 3 + 0.3 * y2, 0.7 - 0.4 / 3 * n[2] + 0.025 * n[0] * n[1], 0.4 + 0.5 / 3 * n[1]};
}

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 axpy(double a, const Vec3& x, const Vec3& y) { return {a * x[0] + y[0], a * x[1] + y[1], a * x[2] + y[2]}; }
Vec3 reflect(const Vec3& d, const Vec3& n) { return axpy(-2 * dot(d, n), n, d); }
Vec3 refract(const Vec3& d, const Vec3& n, double eta) {  // n against d; no total reflection here
  const double c = -dot(n, d), k = 1 - eta * eta * (1 - c * c);
  return axpy(eta * c - std::sqrt(k), n, Vec3{eta * d[0], eta * d[1], eta * d[2]});
}
double fresnel(double cos_i, double n1, double n2) {
  const double s = n1 / n2 * std::sqrt(std::max(0.0, 1 - cos_i * cos_i));
  if (s >= 1) return 1;
  const double ct = std::sqrt(1 - s * s);
  const double rs = (n1 * cos_i - n2 * ct) / (n1 * cos_i + n2 * ct),
               rp = (n2 * cos_i - n1 * ct) / (n2 * cos_i + n1 * ct);
  return 0.5 * (rs * rs + rp * rp);
}

// What the head-on orthographic view of the unit sphere shows at (x, y), exactly.
Vec3 exact_view(bakers::PreviewMaterial material, double ior, double x, double y) {
  const Vec3 d = {0, 0, -1};
  const double r2 = x * x + y * y;
  if (r2 >= 1) return sky(d);
  const Vec3 n = {x, y, std::sqrt(1 - r2)};
  if (material == bakers::PreviewMaterial::Mirror) return sky(reflect(d, n));
  if (material == bakers::PreviewMaterial::Diffuse) return sky_irradiance(n);
  // Glass: in at n, along the chord to the exact way out, and out; one internal bounce looked up.
  const double f1 = fresnel(n[2], 1, ior);
  const Vec3 t1 = refract(d, n, 1 / ior);
  const Vec3 p2 = axpy(-2 * dot(n, t1), t1, n);
  const double f2 = fresnel(dot(t1, p2), ior, 1);
  const Vec3 out = refract(t1, {-p2[0], -p2[1], -p2[2]}, ior), bounce = reflect(t1, {-p2[0], -p2[1], -p2[2]});
  const Vec3 a = sky(reflect(d, n)), b = sky(out), c = sky(bounce);
  Vec3 v;
  for (int k = 0; k < 3; ++k) v[k] = f1 * a[k] + (1 - f1) * ((1 - f2) * b[k] + f2 * c[k]);
  return v;
}

io::Image sky_latlong(int w) {
  io::Image img;
  img.width = w;
  img.height = w / 2;
  img.channels = {"R", "G", "B"};
  img.pixels.resize(std::size_t(w) * img.height * 3);
  parallel_rows(img.height, [&](int j) {
    const double theta = kPi * (j + 0.5) / img.height;
    for (int i = 0; i < w; ++i) {
      const double phi = 2 * kPi * ((i + 0.5) / w - 0.5);
      const Vec3 v = sky({std::sin(theta) * std::sin(phi), std::cos(theta), std::sin(theta) * std::cos(phi)});
      for (int c = 0; c < 3; ++c) img.at(i, j, c) = float(v[c]);
    }
  });
  return img;
}

}  // namespace

namespace {

std::vector<BenchRow> bench_preview(Session& session, const BenchOptions& options) {
  using namespace bakers;
  const int size = options.quick ? 128 : 512;
  const io::Image env = sky_latlong(2048);
  const EnvLayout layout = latlong_layout(env.width, env.height, false);
  const double view = 2.2;  // the orthographic view's height: the unit sphere and a margin
  // The exact pixel averages, 8 x 8 points per pixel, per material and ior.
  auto reference = [&](PreviewMaterial m, double ior) {
    std::vector<Vec3> ref(std::size_t(size) * size);
    parallel_rows(size, [&](int y) {
      for (int x = 0; x < size; ++x) {
        Vec3 sum = {0, 0, 0};
        for (int sy = 0; sy < 8; ++sy)
          for (int sx = 0; sx < 8; ++sx) {
            const double px = ((x + (sx + 0.5) / 8) / size * 2 - 1) * view / 2,
                         py = (1 - (y + (sy + 0.5) / 8) / size * 2) * view / 2;
            sum = axpy(1.0 / 64, exact_view(m, ior, px, py), sum);
          }
        ref[std::size_t(y) * size + x] = sum;
      }
    });
    return ref;
  };
  auto rmse = [&](const io::Image& img, const std::vector<Vec3>& ref) {
    double s = 0;
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x)
        for (int c = 0; c < 3; ++c) s += std::pow(img.at(x, y, c) - ref[std::size_t(y) * size + x][c], 2);
    return std::sqrt(s / (3.0 * size * size));
  };
  struct Case {
    std::string name;
    PreviewScene scene;
    bool compared;  // else no closed form: the note says what checks it
  };
  std::vector<Case> cases;
  auto sphere = [&](PreviewMaterial m, int spp) {
    PreviewScene s;
    s.width = s.height = size;
    s.samples_per_axis = spp;
    s.material = m;
    s.camera.eye = {0, 0, 10};
    s.camera.orthographic = true;
    s.camera.ortho_height = view;
    return s;
  };
  for (int spp : {1, 2, 4})
    cases.push_back({concat("sphere, mirror, ", spp * spp, " spp"), sphere(PreviewMaterial::Mirror, spp), true});
  cases.push_back({"sphere, diffuse (SH irradiance), 4 spp", sphere(PreviewMaterial::Diffuse, 2), true});
  for (int steps : {0, 2}) {
    PreviewScene g = sphere(PreviewMaterial::Glass, 2);
    g.refine_steps = steps;
    cases.push_back({concat("sphere, glass 1.5, two passes, march + refine ", steps, ", 4 spp"), g, true});
  }
  PreviewScene schlick = sphere(PreviewMaterial::Glass, 2);
  schlick.schlick = true;
  cases.push_back({"sphere, glass 1.5, two passes, Schlick, 4 spp", schlick, true});
  PreviewScene thin = sphere(PreviewMaterial::Glass, 2);
  thin.thickness = GlassThickness::Thin;
  cases.push_back({"sphere, glass 1.5, thin shell, 4 spp", thin, true});
  for (int spp : {1, 2}) {
    PreviewScene t;
    t.object = PreviewObject::Teapot;
    t.material = PreviewMaterial::Glass;
    t.width = t.height = size;
    t.samples_per_axis = spp;
    t.camera.eye = {3.9, 3.9, 9.4};
    t.camera.target = {0.25, 1.3, 0};
    cases.push_back({concat("teapot, glass, ", spp * spp, " spp"), t, false});
    t.material = PreviewMaterial::Mirror;
    cases.push_back({concat("teapot, mirror, ", spp * spp, " spp"), t, false});
  }
  PreviewScene torus;
  torus.object = PreviewObject::Torus;
  torus.width = torus.height = size;
  torus.samples_per_axis = 2;
  torus.camera.eye = {0, 2.5, 3.5};
  cases.push_back({"torus, mirror (sphere-traced), 4 spp", torus, false});

  std::vector<BenchRow> rows;
  std::vector<Vec3> mirror_ref, diffuse_ref, glass_ref;
  for (const auto& c : cases) {
    std::vector<double> wall, device;
    PreviewRender r;
    for (int k = 0; k < options.repeats; ++k) {
      wall.push_back(time_ms([&] { r = render_preview(session.gpu(), c.scene, env, layout); }));
      device.push_back(r.gpu_ms);
    }
    BenchRow row;
    row.workload = concat(size, "x", size, " ", c.name);
    row.implementation = "kiln";
    row.gpu_ms = median(device);
    row.wall_ms = median(wall);
    row.msamples_per_s =
        double(size) * size * c.scene.samples_per_axis * c.scene.samples_per_axis / (row.wall_ms * 1e3);
    if (c.compared) {
      std::vector<Vec3>& ref = c.scene.material == PreviewMaterial::Mirror    ? mirror_ref
                               : c.scene.material == PreviewMaterial::Diffuse ? diffuse_ref
                                                                              : glass_ref;
      if (ref.empty()) ref = reference(c.scene.material, 1.5);
      row.max_error = rmse(r.colour, ref);
    } else {
      row.note = c.scene.object == PreviewObject::Teapot ? "no closed form; tests check its points against the patches"
                                                         : "no closed form";
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

BenchSuite preview_bench() { return {"preview", "rmse", bench_preview}; }

}  // namespace kiln::bench
