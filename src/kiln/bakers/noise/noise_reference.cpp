#include "kiln/bakers/noise/noise_reference.h"

#include <cmath>

namespace kiln::bakers {

namespace {

double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
double fade_d(double t) { return 30 * t * t * (t - 1) * (t - 1); }
double lerp(double t, double a, double b) { return a + t * (b - a); }

void gradient(int h, double g[3]) {
  h &= 15;
  double s1 = (h & 1) ? -1 : 1, s2 = (h & 2) ? -1 : 1;
  g[0] = g[1] = g[2] = 0;
  (h < 8 ? g[0] : g[1]) = s1;
  (h < 4 ? g[1] : (h == 12 || h == 14) ? g[0] : g[2]) += s2;
}

long long wrap(long long v, long long p) { return ((v % p) + p) % p; }

}  // namespace

double reference_noise(const std::array<int, 256>& perm, double x, double y, double z, const long long period[3],
                       double* dx, double* dy) {
  const double c[3] = {std::floor(x), std::floor(y), std::floor(z)};
  const double f[3] = {x - c[0], y - c[1], z - c[2]};
  long long lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = wrap(static_cast<long long>(c[a]), period[a]);
    hi[a] = wrap(lo[a] + 1, period[a]);
  }
  auto P = [&](long long i) { return perm[static_cast<std::size_t>(i & 255)]; };
  double d[8], g[8][3];
  for (int corner = 0; corner < 8; ++corner) {
    int bx = corner & 1, by = (corner >> 1) & 1, bz = (corner >> 2) & 1;
    long long X = bx ? hi[0] : lo[0], Y = by ? hi[1] : lo[1], Z = bz ? hi[2] : lo[2];
    gradient(P(P(P(X) + Y) + Z), g[corner]);
    d[corner] = g[corner][0] * (f[0] - bx) + g[corner][1] * (f[1] - by) + g[corner][2] * (f[2] - bz);
  }
  const double u = fade(f[0]), v = fade(f[1]), w = fade(f[2]);
  auto blend = [&](const double* q) {
    return lerp(w, lerp(v, lerp(u, q[0], q[1]), lerp(u, q[2], q[3])),
                lerp(v, lerp(u, q[4], q[5]), lerp(u, q[6], q[7])));
  };
  if (dx && dy) {
    double gx[8], gy[8], sx[8], sy[8];
    for (int k = 0; k < 8; ++k) gx[k] = g[k][0], gy[k] = g[k][1];
    // Derivative of the blend weights: d/du of lerp(u, a, b) is b - a.
    for (int k = 0; k < 8; k += 2) sx[k] = sx[k + 1] = d[k + 1] - d[k];
    for (int k : {0, 1, 4, 5}) sy[k] = sy[k + 2] = d[k + 2] - d[k];
    double bsx = lerp(w, lerp(v, sx[0], sx[2]), lerp(v, sx[4], sx[6]));
    double bsy = lerp(w, lerp(u, sy[0], sy[1]), lerp(u, sy[4], sy[5]));
    *dx = blend(gx) + fade_d(f[0]) * bsx;
    *dy = blend(gy) + fade_d(f[1]) * bsy;
  }
  return blend(d);
}

double reference_texel(const NoiseSettings& s, int i, int j, double* du, double* dv) {
  double value = 0, sum_du = 0, sum_dv = 0, amp = 1;
  long double scale = 1;
  for (int k = 0; k < s.octaves; ++k) {
    const long double cx = s.frequency_x * scale, cy = s.frequency_y * scale;
    const auto off = octave_offset(k);
    const long long period[3] = {s.tileable ? std::llround(double(cx)) : 256,
                                 s.tileable ? std::llround(double(cy)) : 256, 256};
    // Reduce the origin's integer part by the period first, in long double, as exactly as possible.
    auto coord = [&](double origin, long double cells, int texel, int texels, long long p, double offset) {
      long double oi = std::floor(static_cast<long double>(origin));
      long double base = std::fmod(scale * oi, static_cast<long double>(p)) + scale * (origin - oi) + offset;
      return static_cast<double>(base + (texel + 0.5L) * cells / texels);
    };
    double x = coord(s.origin[0], cx, i, s.width, period[0], off[0]);
    double y = coord(s.origin[1], cy, j, s.height, period[1], off[1]);
    double z = coord(s.origin[2], 0, 0, 1, 256, off[2]);
    double nx = 0, ny = 0;
    double n = reference_noise(s.permutation, x, y, z, period, &nx, &ny);
    nx *= double(cx), ny *= double(cy);
    double sgn = n > 0 ? 1 : n < 0 ? -1 : 0;
    switch (s.fractal) {
      case shader::FRACTAL_FBM: value += amp * n, sum_du += amp * nx, sum_dv += amp * ny; break;
      case shader::FRACTAL_TURBULENCE:
        value += amp * std::fabs(n), sum_du += amp * sgn * nx, sum_dv += amp * sgn * ny;
        break;
      case shader::FRACTAL_RIDGED: {
        double r = 1 - std::fabs(n);
        value += amp * r * r, sum_du += amp * -2 * r * sgn * nx, sum_dv += amp * -2 * r * sgn * ny;
        break;
      }
    }
    amp *= s.gain;
    scale *= s.lacunarity;
  }
  auto [sc, bias] = normalization(s);
  if (du) *du = sum_du * sc;
  if (dv) *dv = sum_dv * sc;
  return value * sc + bias;
}

}  // namespace kiln::bakers
