// The ibl baker's CPU math, in double: the SH basis and its projections (of a lat-long's own
// texels, of a stack of faces), cube texels' exact solid angles, Gauss-Legendre nodes, the source
// chain, the irradiance moments, the specular moment tree and its thresholds, and the bright
// texels split off for irradiance. Sums run in row order, whatever the threads: the same bytes on
// every run.
#include <algorithm>
#include <cmath>

#include "kiln/bakers/ibl/math.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

namespace {

// For irradiance, a texel is bright where its largest channel exceeds this many times the
// environment's mean (solid-angle weighted); its excess is summed as points, not through moments.
constexpr double kBrightFactor = 4.0;
constexpr int kBrightFace = 256;  // bright texels are gathered on faces of at most this size
// No texel wider than this (radians: faces of 8 texels) is summed whole, however broad the lobe:
// a sun's share of a wide texel is only as good as f's second-order expansion across it.
constexpr double kTreeWidestTexel = 0.25;
// ... and a texel straddling the horizon, where D(h) (n.l)+ has a kink, while the error estimated
// for the ring of them exceeds this fraction of W.
constexpr double kTreeHorizonError = 2e-4;

}  // namespace

std::array<double, 9> sh_basis(double x, double y, double z) {
  using namespace shader;  // SH_C0 ... SH_C4, written once for the kernels and the host
  return {KILN_SH_BASIS(x, y, z)};
}

double sh_cosine_lobe(int band) { return band == 0 ? kPi : band == 1 ? 2 * kPi / 3 : kPi / 4; }

double cube_texel_solid_angle(int i, int j, int n) {
  // The solid angle of the face rectangle [0, x] x [0, y] at unit distance is atan(xy / sqrt(x^2 + y^2 + 1)).
  auto corner = [](double x, double y) { return std::atan2(x * y, std::sqrt(x * x + y * y + 1)); };
  const double x0 = 2.0 * i / n - 1, x1 = 2.0 * (i + 1) / n - 1, y0 = 2.0 * j / n - 1, y1 = 2.0 * (j + 1) / n - 1;
  return corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0);
}

std::vector<std::pair<double, double>> gauss_legendre_unit(int count) {
  std::vector<std::pair<double, double>> out(count);
  for (int k = 0; k < count; ++k) {
    double x = std::cos(kPi * (k + 0.75) / (count + 0.5)), dp = 1;  // Newton from Tricomi's estimate
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = x;
      for (int m = 2; m <= count; ++m) {
        const double p2 = ((2 * m - 1) * x * p1 - (m - 1) * p0) / m;
        p0 = p1, p1 = p2;
      }
      dp = count * (x * p1 - p0) / (x * x - 1);
      const double dx = p1 / dp;
      x -= dx;
      if (std::abs(dx) < 1e-16) break;
    }
    out[count - 1 - k] = {0.5 * (x + 1), 1.0 / ((1 - x * x) * dp * dp)};  // [-1, 1] -> [0, 1], ascending
  }
  return out;
}

std::array<double, 3> texel_direction(int f, int i, int j, int n) {
  auto d = cube_face_direction(f, (2.0 * i + 1) / n - 1, (2.0 * j + 1) / n - 1);
  const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return {d[0] / len, d[1] / len, d[2] / len};
}

std::array<int, 3> rgb_channels(const io::Image& image) {
  return image.channel_count() >= 3 ? std::array<int, 3>{0, 1, 2} : std::array<int, 3>{0, 0, 0};
}

std::vector<float> rgba_of(const io::Image& image) {
  const std::size_t nc = image.channel_count(), texels = std::size_t(image.width) * image.height;
  const std::array<int, 3> rgb = rgb_channels(image);
  std::vector<float> out(texels * 4, 0.0f);
  for (std::size_t t = 0; t < texels; ++t)
    for (int c = 0; c < 3; ++c) out[t * 4 + c] = image.pixels[t * nc + rgb[c]];
  return out;
}

Chain build_chain(std::vector<float> rgba, int face, int coarsest) {
  Chain chain;
  chain.texels = std::move(rgba);
  chain.levels.push_back({0, face});
  while (chain.levels.back().second > coarsest) {
    const auto [first, n] = chain.levels.back();
    const int m = std::max(1, n / 2);
    const std::size_t at = chain.texels.size() / 4;
    chain.texels.resize((at + std::size_t(6) * m * m) * 4);
    const float* src = chain.texels.data() + std::size_t(first) * 4;
    float* dst = chain.texels.data() + at * 4;
    const int r = n / m;  // 2, or 1 where n is odd and 1 (its last level)
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i)
          for (int c = 0; c < 4; ++c) {
            double sum = 0;
            for (int b = 0; b < r; ++b)
              for (int a = 0; a < r; ++a) sum += src[((std::size_t(f) * n + j * r + b) * n + i * r + a) * 4 + c];
            dst[((std::size_t(f) * m + j) * m + i) * 4 + c] = float(sum / (r * r));
          }
    chain.levels.push_back({int(at), m});
  }
  return chain;
}

io::Image rgb_image(const float* rgba, int n) {
  io::Image image;
  image.width = n;
  image.height = 6 * n;
  image.channels = {"R", "G", "B"};
  image.pixels.resize(std::size_t(n) * 6 * n * 3);
  for (std::size_t t = 0; t < std::size_t(n) * 6 * n; ++t)
    for (int c = 0; c < 3; ++c) image.pixels[t * 3 + c] = rgba[t * 4 + c];
  return image;
}

// ---- Quadratures on the host, in double.

namespace {

// The exact solid angle of each texel (i, j) of an n x n face, the same on every face.
std::vector<double> face_solid_angles(int n) {
  std::vector<double> omega(std::size_t(n) * n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) omega[std::size_t(j) * n + i] = cube_texel_solid_angle(i, j, n);
  return omega;
}

// sh_basis is a polynomial of degree 2 in (x, y, z): Y_i(d) = a_i + b_i . d + d^T C_i d. Its
// coefficients, read off it (at 0, +-e_k and e_k + e_l), so that integrating it over a region
// needs only the region's moments int 1, int d, int d d^T.
struct ShQuadratic {
  std::array<double, 9> a{};
  std::array<std::array<double, 3>, 9> b{};
  std::array<std::array<std::array<double, 3>, 3>, 9> c{};
};

const ShQuadratic& sh_quadratic() {
  static const ShQuadratic quadratic = [] {
    ShQuadratic q;
    auto at = [](double x, double y, double z) { return sh_basis(x, y, z); };
    const auto zero = at(0, 0, 0);
    std::array<std::array<double, 9>, 3> plus, minus;
    for (int k = 0; k < 3; ++k) {
      double e[3] = {0, 0, 0};
      e[k] = 1;
      plus[k] = at(e[0], e[1], e[2]);
      minus[k] = at(-e[0], -e[1], -e[2]);
    }
    for (int i = 0; i < 9; ++i) {
      q.a[i] = zero[i];
      for (int k = 0; k < 3; ++k) {
        q.b[i][k] = (plus[k][i] - minus[k][i]) / 2;
        q.c[i][k][k] = (plus[k][i] + minus[k][i]) / 2 - zero[i];
      }
      for (int k = 0; k < 3; ++k)
        for (int l = k + 1; l < 3; ++l) {
          double e[3] = {0, 0, 0};
          e[k] = e[l] = 1;
          const double both = at(e[0], e[1], e[2])[i];
          const double cross = (both - zero[i] - q.b[i][k] - q.b[i][l] - q.c[i][k][k] - q.c[i][l][l]) / 2;
          q.c[i][k][l] = q.c[i][l][k] = cross;
        }
    }
    return q;
  }();
  return quadratic;
}

// W = int D(h) (n.l)+ dl at v = n: with xi GGX's CDF, int D (n.h) dh = 1 and dl = 4 (n.h) dh, so
// W = int_0^1 4 (2 c^2 - 1)+ dxi, c^2 = 1 / (1 + alpha^2 xi / (1 - xi)), which is smooth up to
// where 2 c^2 = 1, at xi = 1 / (1 + alpha^2).
double specular_norm(double alpha) {
  const double a2 = alpha * alpha, top = 1 / (1 + a2);
  double w = 0;
  for (const auto& [x, weight] : gauss_legendre_unit(64)) {
    const double xi = x * top, c2 = 1 / (1 + a2 * xi / (1 - xi));
    w += weight * top * 4 * (2 * c2 - 1);
  }
  return w;
}

}  // namespace

ShCoefficients project_sh(const float* rgba, int n) {
  const int rows = 6 * n;
  const std::vector<double> omega = face_solid_angles(n);
  std::vector<std::array<std::array<double, 3>, 9>> per_row(rows);
  parallel_for(std::size_t(rows), [&](std::size_t begin, std::size_t end) {
    for (std::size_t row = begin; row < end; ++row) {
      const int f = int(row) / n, j = int(row) % n;
      auto& acc = per_row[row];
      acc = {};
      for (int i = 0; i < n; ++i) {
        const auto d = texel_direction(f, i, j, n);
        const auto y = sh_basis(d[0], d[1], d[2]);
        const double w = omega[std::size_t(j) * n + i];
        const float* l = rgba + (row * n + i) * 4;
        for (int k = 0; k < 9; ++k)
          for (int c = 0; c < 3; ++c) acc[k][c] += y[k] * w * l[c];
      }
    }
  });
  ShCoefficients sum{};
  for (const auto& r : per_row)  // in row order, whatever the threads: the same bytes every run
    for (int k = 0; k < 9; ++k)
      for (int c = 0; c < 3; ++c) sum[k][c] += r[k][c];
  return sum;
}

ShCoefficients project_sh_latlong(const io::Image& image, const EnvLayout& layout, const std::array<int, 3>& channels,
                                  const EnvmapOptions& options) {
  const int w = layout.width, h = layout.height;
  const std::size_t nc = image.channel_count();
  if (image.width != w || image.height != h ||
      (layout.mapping != EnvMapping::LatLong && layout.mapping != EnvMapping::LatLongOpenExr))
    throw Error(ExitCode::InvalidInput,
                concat("internal: a ", image.width, "x", image.height, " image projected as ", layout.describe()));
  // Each texel stands for a cell of the sphere: a band of polar angle theta (from +y) by an arc
  // of longitude phi (atan2(x, z)). A gl texel is a cell of the W x H grid; an OpenEXR pixel is a
  // sample on the poles-to-poles, seam-to-seam grid, its cell reaching halfway to its neighbours
  // (half a cell at the poles' rows and at columns 0 and W-1, one meridian), mirrored in x
  // (phi = -lon). With d = (sin t sin p, cos t, sin t cos p) and dOmega = sin t dt dp, the cell's
  // moments int 1, int d, int d d^T are products of a row's integrals in t and a column's in p,
  // exact: the SH of a texel of constant radiance, whatever its size (a constant environment's
  // are exactly c0's), with the cell's exact solid angle dp (cos t0 - cos t1).
  const bool openexr = layout.mapping == EnvMapping::LatLongOpenExr;
  enum { kOne, kSin, kCos, kSinSin, kSinCos, kCosCos };  // column integrals of 1, sin p, cos p, ...
  std::vector<std::array<double, 6>> column(w);
  for (int i = 0; i < w; ++i) {
    const double step = openexr ? 2 * kPi / (w - 1) : 2 * kPi / w;
    const double centre = openexr ? 2 * kPi * (double(i) / (w - 1) - 0.5) : 2 * kPi * ((i + 0.5) / w - 0.5);
    const double p0 = openexr && i == 0 ? centre : centre - step / 2;
    const double p1 = openexr && i == w - 1 ? centre : centre + step / 2;
    auto span = [&](auto f) { return f(p1) - f(p0); };
    column[i] = {p1 - p0,
                 span([](double p) { return -std::cos(p); }),
                 span([](double p) { return std::sin(p); }),
                 span([](double p) { return (p - std::sin(p) * std::cos(p)) / 2; }),
                 span([](double p) { return std::sin(p) * std::sin(p) / 2; }),
                 span([](double p) { return (p + std::sin(p) * std::cos(p)) / 2; })};
  }
  // Row integrals of sin t times 1, sin t, cos t, sin t cos t, sin^2 t, cos^2 t (u = cos t).
  enum { kS, kSS, kSC, kSSC, kSSS, kSCC };
  std::vector<std::array<double, 6>> row(h);
  for (int j = 0; j < h; ++j) {
    const double step = openexr ? kPi / (h - 1) : kPi / h;
    const double centre = openexr ? j * step : (j + 0.5) * step;
    const double t0 = std::max(0.0, centre - step / 2), t1 = std::min(kPi, centre + step / 2);
    auto span = [&](auto f) { return f(t1) - f(t0); };
    row[j] = {span([](double t) { return -std::cos(t); }),
              span([](double t) { return (t - std::sin(t) * std::cos(t)) / 2; }),
              span([](double t) { return std::sin(t) * std::sin(t) / 2; }),
              span([](double t) { return std::pow(std::sin(t), 3) / 3; }),
              span([](double t) {
                const double u = std::cos(t);
                return u * u * u / 3 - u;
              }),
              span([](double t) { return -std::pow(std::cos(t), 3) / 3; })};
  }
  // Per row and channel, sum L m over its texels of the moments m: 1, x, y, z, xx, yy, zz, xy, xz, yz.
  using Moments = std::array<std::array<double, 10>, 3>;
  std::vector<Moments> per_row(h);
  parallel_for(std::size_t(h), [&](std::size_t begin, std::size_t end) {
    for (std::size_t j = begin; j < end; ++j) {
      Moments& acc = per_row[j];
      acc = {};
      const auto& t = row[j];
      for (int i = 0; i < w; ++i) {
        const auto& p = column[i];
        const double m[10] = {t[kS] * p[kOne],      t[kSS] * p[kSin],  t[kSC] * p[kOne],     t[kSS] * p[kCos],
                              t[kSSS] * p[kSinSin], t[kSCC] * p[kOne], t[kSSS] * p[kCosCos], t[kSSC] * p[kSin],
                              t[kSSS] * p[kSinCos], t[kSSC] * p[kCos]};
        const float* l = image.pixels.data() + (j * w + i) * nc;
        for (int c = 0; c < 3; ++c) {
          if (channels[c] < 0) continue;
          const double v = l[channels[c]];
          for (int k = 0; k < 10; ++k) acc[c][k] += v * m[k];
        }
      }
    }
  });
  Moments sum{};
  for (const auto& r : per_row)  // in row order, whatever the threads: the same bytes every run
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 10; ++k) sum[c][k] += r[c][k];
  // A texel in direction d is seen at d' = T^T d (T = envmap_turn): its moments int d' = T^T int d
  // and int d' d'^T = T^T (int d d^T) T; then each Y_i is a + b . d' + d'^T C d'.
  const Turn turn = envmap_turn(options);
  const ShQuadratic& q = sh_quadratic();
  ShCoefficients out{};
  for (int c = 0; c < 3; ++c) {
    const auto& s = sum[c];
    const double first[3] = {s[1], s[2], s[3]};
    const double second[3][3] = {{s[4], s[7], s[8]}, {s[7], s[5], s[9]}, {s[8], s[9], s[6]}};
    double v[3] = {}, mm[3][3] = {};
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) v[r] += turn[k][r] * first[k];
    for (int r = 0; r < 3; ++r)
      for (int u = 0; u < 3; ++u)
        for (int k = 0; k < 3; ++k)
          for (int l = 0; l < 3; ++l) mm[r][u] += turn[k][r] * second[k][l] * turn[l][u];
    for (int i = 0; i < 9; ++i) {
      double y = q.a[i] * s[0];
      for (int r = 0; r < 3; ++r) y += q.b[i][r] * v[r];
      for (int r = 0; r < 3; ++r)
        for (int u = 0; u < 3; ++u) y += q.c[i][r][u] * mm[r][u];
      out[i][c] = y;
    }
  }
  return out;
}

std::vector<float> irradiance_moments(const float* rgba, int n_fine, int n_coarse) {
  const int r = n_fine / n_coarse;
  const std::vector<double> omega = face_solid_angles(n_fine);
  std::vector<float> out(std::size_t(6) * n_coarse * n_coarse * 12, 0.0f);
  parallel_for(std::size_t(6) * n_coarse, [&](std::size_t begin, std::size_t end) {
    for (std::size_t row = begin; row < end; ++row) {
      const int f = int(row) / n_coarse, jc = int(row) % n_coarse;
      for (int ic = 0; ic < n_coarse; ++ic) {
        double m[3][3] = {};
        for (int j = jc * r; j < (jc + 1) * r; ++j)
          for (int i = ic * r; i < (ic + 1) * r; ++i) {
            const auto d = texel_direction(f, i, j, n_fine);
            const double w = omega[std::size_t(j) * n_fine + i] / kPi;
            const float* l = rgba + ((std::size_t(f) * n_fine + j) * n_fine + i) * 4;
            for (int c = 0; c < 3; ++c)
              for (int a = 0; a < 3; ++a) m[c][a] += l[c] * w * d[a];
          }
        float* o = out.data() + (row * n_coarse + ic) * 12;
        for (int c = 0; c < 3; ++c)
          for (int a = 0; a < 3; ++a) o[c * 4 + a] = float(m[c][a]);
      }
    }
  });
  return out;
}

std::vector<float> moment_tree(const float* rgba, int n, int levels) {
  const int fine = 1 << (levels - 1);
  // Per texel: weights 1, L_r, L_g, L_b (w), each with int w, int w l (3), int w l l^T (6: xx yy zz xy xz yz).
  struct Sums {
    double m[4][10] = {};
    void add(const Sums& o) {
      for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 10; ++k) m[c][k] += o.m[c][k];
    }
  };
  std::vector<std::vector<Sums>> tree(levels);
  for (int k = 0; k < levels; ++k) tree[k].resize(stack_texels(1 << k));
  const std::vector<double> omega = face_solid_angles(n);
  parallel_for(std::size_t(6) * fine, [&](std::size_t begin, std::size_t end) {
    for (std::size_t row = begin; row < end; ++row) {
      const int f = int(row) / fine, jt = int(row) % fine;
      for (int j = (jt * n + fine - 1) / fine; j < ((jt + 1) * n + fine - 1) / fine; ++j)
        for (int i = 0; i < n; ++i) {
          Sums& t = tree[levels - 1][row * fine + std::size_t(i) * fine / n];
          const auto d = texel_direction(f, i, j, n);
          const double basis[10] = {1,           d[0],        d[1],        d[2],        d[0] * d[0],
                                    d[1] * d[1], d[2] * d[2], d[0] * d[1], d[0] * d[2], d[1] * d[2]};
          const double w = omega[std::size_t(j) * n + i];
          const float* l = rgba + ((std::size_t(f) * n + j) * n + i) * 4;
          const double weights[4] = {w, w * l[0], w * l[1], w * l[2]};
          for (int c = 0; c < 4; ++c)
            for (int k = 0; k < 10; ++k) t.m[c][k] += weights[c] * basis[k];
        }
    }
  });
  for (int k = levels - 2; k >= 0; --k) {
    const int m = 1 << k;
    for (int f = 0; f < 6; ++f)
      for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i)
          for (int b = 0; b < 2; ++b)
            for (int a = 0; a < 2; ++a)
              tree[k][(std::size_t(f) * m + j) * m + i].add(
                  tree[k + 1][(std::size_t(f) * 2 * m + 2 * j + b) * 2 * m + 2 * i + a]);
  }
  std::vector<float> out;
  out.reserve(2 * ((std::size_t(1) << (2 * levels)) - 1) * 4 * shader::IBL_TREE_TEXEL);
  for (const auto& level : tree)
    for (const Sums& t : level) {
      const double area = t.m[0][0];
      double c[3];
      for (int a = 0; a < 3; ++a) c[a] = area > 0 ? t.m[0][1 + a] / area : 0;
      // About the centroid: first moments int w (l - c), second int w (l - c)(l - c)^T.
      double first[4][3], second[4][6];
      const int pair[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
      for (int w = 0; w < 4; ++w) {
        const double p = t.m[w][0];
        for (int a = 0; a < 3; ++a) first[w][a] = t.m[w][1 + a] - p * c[a];
        for (int k = 0; k < 6; ++k) {
          const int x = pair[k][0], y = pair[k][1];
          second[w][k] = t.m[w][4 + k] - c[x] * t.m[w][1 + y] - c[y] * t.m[w][1 + x] + p * c[x] * c[y];
        }
      }
      out.insert(out.end(), {float(c[0]), float(c[1]), float(c[2]), float(area)});
      out.insert(out.end(), {float(t.m[1][0]), float(t.m[2][0]), float(t.m[3][0])});
      for (int w = 1; w < 4; ++w)
        for (int a = 0; a < 3; ++a) out.push_back(float(first[w][a]));
      for (int half = 0; half < 2; ++half)  // the diagonals (r, g, b, 1), then the rest
        for (int w : {1, 2, 3, 0})
          for (int k = 3 * half; k < 3 * half + 3; ++k) out.push_back(float(second[w][k]));
    }
  return out;
}

void tree_thresholds(double alpha, int levels, shader::IblSpecularPush& push) {
  const double a2 = alpha * alpha, kink = 4 * a2 / (kPi * (1 + a2) * (1 + a2)), w = specular_norm(alpha);
  const TreeTolerance tolerance = tree_tolerance(alpha);
  for (int k = 0; k < shader::IBL_TREE_LEVELS; ++k) {
    const double n = double(1 << k), width = 2 / n, radius = std::atan(std::sqrt(2.0) / n);
    const bool narrow = k + 1 < levels && width > std::min(tolerance.near * 2 * alpha, kTreeWidestTexel);
    push.refine_cos[k / 4][k % 4] = narrow ? float(std::cos(std::min(kPi, width / tolerance.far + radius))) : 2.0f;
    // A straddling texel's kink costs about f'(0) radius^3 / 8 over a ring of 2 pi / radius of them.
    const bool kinked = k + 1 < levels && kink * radius * radius * 0.8 > kTreeHorizonError * w;
    push.horizon_sin[k / 4][k % 4] = kinked ? float(std::sin(radius)) : 0.0f;
  }
}

std::vector<float> split_bright(std::vector<float>& rgba, int n) {
  const int g = std::min(n, kBrightFace), r = n / g;
  double mean = 0;
  const std::vector<double> omega = face_solid_angles(n);
  for (std::size_t t = 0; t < stack_texels(n); ++t) {
    const float* l = rgba.data() + t * 4;
    mean += std::max({l[0], l[1], l[2]}) * omega[t % (std::size_t(n) * n)];
  }
  mean /= 4 * kPi;
  for (double threshold = kBrightFactor * std::max(mean, 1e-30);; threshold *= 2) {
    std::vector<float> list;
    std::vector<std::size_t> cells;  // the gathered texels with any excess, in order
    for (int f = 0; f < 6; ++f)
      for (int jc = 0; jc < g; ++jc)
        for (int ic = 0; ic < g; ++ic) {
          double power[3] = {}, weight = 0, dir[3] = {};
          for (int j = jc * r; j < (jc + 1) * r; ++j)
            for (int i = ic * r; i < (ic + 1) * r; ++i) {
              const float* l = rgba.data() + ((std::size_t(f) * n + j) * n + i) * 4;
              const double m = std::max({l[0], l[1], l[2]});
              if (m <= threshold) continue;
              const double w = omega[std::size_t(j) * n + i], keep = threshold / m;
              const auto d = texel_direction(f, i, j, n);
              for (int c = 0; c < 3; ++c) power[c] += l[c] * (1 - keep) * w;
              for (int a = 0; a < 3; ++a) dir[a] += (m - threshold) * w * d[a];
              weight += (m - threshold) * w;
            }
          if (weight <= 0) continue;
          const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
          list.insert(list.end(), {float(dir[0] / len), float(dir[1] / len), float(dir[2] / len), 0.0f, float(power[0]),
                                   float(power[1]), float(power[2]), 0.0f});
        }
    if (list.size() / 8 > std::size_t(shader::IBL_MAX_BRIGHT)) continue;
    for (std::size_t t = 0; t < stack_texels(n); ++t) {
      float* l = rgba.data() + t * 4;
      const double m = std::max({l[0], l[1], l[2]});
      if (m > threshold)
        for (int c = 0; c < 3; ++c) l[c] = float(l[c] * (threshold / m));
    }
    return list;
  }
}

io::Image sh_irradiance(const std::array<std::array<double, 3>, 9>& c, int n) {
  io::Image image;
  image.width = n;
  image.height = 6 * n;
  image.channels = {"R", "G", "B"};
  image.pixels.resize(stack_texels(n) * 3);
  for (int f = 0; f < 6; ++f)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const auto d = texel_direction(f, i, j, n);
        const auto y = sh_basis(d[0], d[1], d[2]);
        for (int ch = 0; ch < 3; ++ch) {
          double e = 0;
          for (int k = 0; k < 9; ++k) e += sh_cosine_lobe(sh_band(k)) / kPi * c[k][ch] * y[k];
          image.pixels[((std::size_t(f) * n + j) * n + i) * 3 + ch] = float(e);
        }
      }
  return image;
}

}  // namespace kiln::bakers
