// The preview baker's CPU math, in double: the teapot's patches cut into cells and boxed for the
// ray caster, the bounding sphere that frames an object, the camera's frame for the kernels, and
// an environment's irradiance as spherical harmonics.
#include <algorithm>
#include <cmath>

#include "kiln/bakers/ibl/ibl.h"
#include "kiln/bakers/preview/math.h"
#include "kiln/bakers/preview/teapot.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

namespace {

constexpr int kCells = shader::TEAPOT_CELLS;

using Cubic = std::array<Vec3, 4>;

// The control points of a cubic restricted to [a, b] (de Casteljau, twice).
Cubic sub_cubic(const Cubic& c, double a, double b) {
  auto split = [](const Cubic& p, double t, bool keep_left) {
    Vec3 p01 = add_scaled(scaled(p[0], 1 - t), p[1], t), p12 = add_scaled(scaled(p[1], 1 - t), p[2], t),
         p23 = add_scaled(scaled(p[2], 1 - t), p[3], t);
    Vec3 p012 = add_scaled(scaled(p01, 1 - t), p12, t), p123 = add_scaled(scaled(p12, 1 - t), p23, t);
    Vec3 mid = add_scaled(scaled(p012, 1 - t), p123, t);
    return keep_left ? Cubic{p[0], p01, p012, mid} : Cubic{mid, p123, p23, p[3]};
  };
  const Cubic left = b < 1 ? split(c, b, true) : c;
  return a > 0 ? split(left, a / b, false) : left;
}

void box_of(const std::vector<Vec3>& points, float* out) {
  Vec3 lo = points[0], hi = points[0];
  for (const auto& p : points)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
  for (int k = 0; k < 3; ++k) {
    const double pad = 1e-4 * (1 + std::abs(lo[k]) + std::abs(hi[k]));  // float rounding of the hull
    out[k] = float(lo[k] - pad);
    out[4 + k] = float(hi[k] + pad);
  }
  out[3] = out[7] = 0;
}

}  // namespace

std::uint64_t teapot_floats() {
  return (kTeapotPatches * 16 + kTeapotPatches * 2 + kTeapotPatches * 4 * 2 + kTeapotPatches * kCells * kCells * 2) * 4;
}

std::vector<float> teapot_buffer() {
  const auto patches = teapot_patches();
  std::vector<float> buf(teapot_floats(), 0.0f);
  float* control = buf.data();
  float* patch_box = control + kTeapotPatches * 16 * 4;
  float* quarter_box = patch_box + kTeapotPatches * 2 * 4;
  float* cell_box = quarter_box + kTeapotPatches * 4 * 2 * 4;
  for (int p = 0; p < kTeapotPatches; ++p) {
    std::vector<Vec3> all(patches[p].begin(), patches[p].end());
    for (int k = 0; k < 16; ++k)
      for (int c = 0; c < 3; ++c) control[(p * 16 + k) * 4 + c] = float(patches[p][k][c]);
    box_of(all, patch_box + p * 8);
    std::array<std::vector<Vec3>, 4> quarter_hulls;
    for (int cv = 0; cv < kCells; ++cv)
      for (int cu = 0; cu < kCells; ++cu) {
        const double u0 = double(cu) / kCells, u1 = double(cu + 1) / kCells;
        const double v0 = double(cv) / kCells, v1 = double(cv + 1) / kCells;
        std::array<Cubic, 4> rows;  // each row cut to [u0, u1]
        for (int i = 0; i < 4; ++i)
          rows[i] = sub_cubic({patches[p][4 * i], patches[p][4 * i + 1], patches[p][4 * i + 2], patches[p][4 * i + 3]},
                              u0, u1);
        std::vector<Vec3> hull;
        for (int j = 0; j < 4; ++j) {
          const Cubic column = sub_cubic({rows[0][j], rows[1][j], rows[2][j], rows[3][j]}, v0, v1);
          hull.insert(hull.end(), column.begin(), column.end());
        }
        // Cells quarter by quarter (compute/preview.glsl walks them so), 4 x 4 to a quarter.
        const int quarter = (cv / 4) * 2 + cu / 4, within = (cv % 4) * 4 + cu % 4;
        box_of(hull, cell_box + (p * kCells * kCells + quarter * 16 + within) * 8);
        quarter_hulls[quarter].insert(quarter_hulls[quarter].end(), hull.begin(), hull.end());
      }
    for (int q = 0; q < 4; ++q) box_of(quarter_hulls[q], quarter_box + (p * 4 + q) * 8);
  }
  return buf;
}

std::pair<Vec3, double> bounding_sphere(const PreviewScene& s) {
  switch (s.object) {
    case PreviewObject::Sphere: return {{0, 0, 0}, s.radius};
    case PreviewObject::Torus: return {{0, 0, 0}, s.radius + s.minor_radius};
    case PreviewObject::Plane: return {{0, 0, 0}, 0.5 * std::hypot(s.tile_size[0], s.tile_size[1])};
    default: return {{0.2625, 1.575, 0}, 3.6};  // the published teapot: x -3..3.525, height 3.15
  }
}

shader::PreviewParams scene_params(const PreviewScene& s, int grid_w, int grid_h) {
  shader::PreviewParams b{};
  const PreviewCamera& cam = s.camera;
  Vec3 f = sub(cam.target, cam.eye);
  const double distance = length(f);
  if (!(distance > 0)) throw Error(ExitCode::InvalidInput, "the camera stands on its target: no view direction");
  f = scaled(f, 1 / distance);
  Vec3 r = cross(f, cam.up);
  if (length(r) < 1e-9)
    throw Error(ExitCode::InvalidInput, "the camera looks along its up vector: no image orientation; set up");
  r = scaled(r, 1 / length(r));
  const Vec3 u = cross(r, f);
  const double aspect = double(grid_w) / grid_h;
  const double half = cam.orthographic ? 0.5 * cam.ortho_height : std::tan(0.5 * cam.fov_degrees * kPi / 180);
  put(b.eye, cam.eye, cam.orthographic ? 1 : 0);
  put(b.forward, f);
  put(b.right, scaled(r, half * aspect));
  put(b.up, scaled(u, half));
  put(b.shape,
      s.object == PreviewObject::Plane ? Vec3{s.tile_size[0], s.tile_size[1], 0} : Vec3{s.radius, s.minor_radius, 0});
  put(b.optics, {s.ior, s.bump_scale, 2 * bounding_sphere(s).second / 40});  // the march crosses the object in 40 steps
  put(b.tint, s.tint);
  put(b.background, s.background.value_or(Vec3{0, 0, 0}), s.background ? 1 : 0);
  put(b.uv_repeat, {s.uv_repeat[0], s.uv_repeat[1], 0});
  const double a = -s.env_rotate_degrees * kPi / 180;  // as envmap's rotate: content moves to +longitude
  const double turn[3][3] = {{std::cos(a), 0, std::sin(a)}, {0, 1, 0}, {-std::sin(a), 0, std::cos(a)}};
  for (int i = 0; i < 3; ++i) put(b.turn[i], {turn[i][0], turn[i][1], turn[i][2]});
  b.grid[0] = grid_w;
  b.grid[1] = grid_h;
  return b;
}

std::array<Vec3, 9> irradiance_coefficients(const io::Image& latlong, const EnvLayout& layout) {
  // R, G, B as the preview reads an environment's texels (rgba_texels): one channel grey, else
  // the first three, a missing one zero.
  const int nc = static_cast<int>(latlong.channel_count());
  const std::array<int, 3> rgb = {0, nc == 1 ? 0 : 1, nc == 1 ? 0 : nc >= 3 ? 2 : -1};
  const ShCoefficients c = project_sh_latlong(latlong, layout, rgb, {});
  // E / pi = sum (A_l / pi) L_lm Y_lm with the cosine lobe's A_l (ibl.h).
  std::array<Vec3, 9> L{};
  for (int k = 0; k < 9; ++k) L[k] = scaled(c[k], sh_cosine_lobe(sh_band(k)) / kPi);
  return L;
}

std::string vec_text(const Vec3& v) {
  return concat("(", format_double(v[0]), ", ", format_double(v[1]), ", ", format_double(v[2]), ")");
}

}  // namespace kiln::bakers
