#include "kiln/bakers/ibl.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "kiln/bakers/environment/environment.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/coefficients.h"

namespace kiln::bakers {

using job::KeyDef;
using job::ValueType;

namespace {

constexpr double kPi = 3.14159265358979323846;
// For irradiance, a texel is bright where its largest channel exceeds this many times the
// environment's mean (solid-angle weighted); its excess is summed as points, not through moments.
constexpr double kBrightFactor = 4.0;
constexpr int kBrightFace = 256;  // bright texels are gathered on faces of at most this size
// The moment tree (ibl_specular.comp) refines a texel while it is wider than `near` times the
// lobe's width (2 alpha) and, near n, `far` times its distance from n: from 0.5 to 0.25 the error
// fell 10x, the time rose 4x (docs/BENCHMARKS.md). Lobes below r = 1/4 (at most a quarter of a chain's levels,
// not bound by the accuracy goal, but most of its texels) take a coarser tree.
struct TreeTolerance {
  double near, far;
};
TreeTolerance tree_tolerance(double alpha) { return alpha >= 0.0625 ? TreeTolerance{0.4, 0.4} : TreeTolerance{1, 1}; }
// No texel wider than this (radians: faces of 8 texels) is summed whole, however broad the lobe:
// a sun's share of a wide texel is only as good as f's second-order expansion across it.
constexpr double kTreeWidestTexel = 0.25;
// ... and a texel straddling the horizon, where D(h) (n.l)+ has a kink, while the error estimated
// for the ring of them exceeds this fraction of W.
constexpr double kTreeHorizonError = 2e-4;
constexpr int kIrradianceSourceFace = 32;  // the exact convolution's source: 6 x 32^2 texels
constexpr int kMaxSourceFace = 1024;       // the finest level read from the input for a specular chain
constexpr int kMaxQuadratureFace = 512;    // ... for irradiance and SH: 1.5 M texels integrated in double

}  // namespace

const EnumTable<IblMap>& ibl_maps() {
  static const EnumTable<IblMap> table = {
      {"specular", IblMap::Specular}, {"irradiance", IblMap::Irradiance}, {"sh", IblMap::Sh}, {"brdf", IblMap::Brdf}};
  return table;
}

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

namespace {

std::array<double, 3> texel_direction(int f, int i, int j, int n) {
  auto d = cube_face_direction(f, (2.0 * i + 1) / n - 1, (2.0 * j + 1) / n - 1);
  const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return {d[0] / len, d[1] / len, d[2] / len};
}

std::size_t stack_texels(int n) { return std::size_t(6) * n * n; }

int floor_log2(long long v) {
  int k = 0;
  while ((2LL << k) <= v) ++k;
  return k;
}

struct IblSettings : EnvironmentSettings {
  IblMap map = IblMap::Specular;
  std::optional<int> size_key, mips_key;  // keys size and mips, where given
  bool sh_irradiance = false;             // method = "sh"
  bool convolve = false;
  std::optional<CubeLayout> layout_key;  // key layout, where given
  // What the keys come to:
  int size = 0;  // face size (or the BRDF table's N)
  int mips = 1;  // specular levels
  CubeLayout layout = CubeLayout::HCross;
  bool one_file = false;  // the whole specular chain as one tiled, mip-mapped OpenEXR cube
  int source_face = 0;    // the finest source level, GL faces
};

int default_size(IblMap map) { return map == IblMap::Specular ? 256 : map == IblMap::Brdf ? 128 : 32; }

const job::SettingsKeys<IblSettings>& ibl_keys();

IblSettings ibl_settings(const job::Entry& e) {
  IblSettings s = ibl_keys().read(e);
  s.size = s.size_key.value_or(default_size(s.map));
  s.mips = s.mips_key.value_or(floor_log2(s.size) + 1);
  if (s.map == IblMap::Specular || s.map == IblMap::Irradiance)
    s.layout = output_cube_layout(e, s.layout_key, s.openexr);
  s.one_file = s.map == IblMap::Specular && s.layout == CubeLayout::OpenExr && s.mips > 1 && e.has("output") &&
               !job::holds(e.text("output"), job::kMipPlaceholder);
  return s;
}

int level_face(const IblSettings& s, int m) { return std::max(1, s.size >> m); }

// Whether the map is made from the environment's spherical harmonics alone.
bool uses_sh(const IblSettings& s) { return s.map == IblMap::Sh || (s.map == IblMap::Irradiance && s.sh_irradiance); }

double level_roughness(const IblSettings& s, int m) { return s.mips > 1 ? double(m) / (s.mips - 1) : 0.0; }

// The finest source level: for a specular chain, the output's face times a power of two, about as
// fine as the input (at least the output); otherwise twice the input's resolution, from 32 to 512.
int source_face(const IblSettings& s, const EnvLayout& from) {
  double texels = double(from.width) * from.height;
  if (from.mapping == EnvMapping::Cube || from.mapping == EnvMapping::CubeOpenExr)
    texels = 6.0 * from.face * from.face;
  else if (from.mapping == EnvMapping::Sphere)
    texels *= kPi / 4;
  const double input_face = std::sqrt(texels / 6);
  if (s.map == IblMap::Specular) {
    int n = s.size;
    while (2 * n <= std::min<double>(input_face * 1.25, kMaxSourceFace)) n *= 2;
    return n;
  }
  // Quadratures over the sphere: twice as fine as the input, so that the rule's own error stays
  // below the input's interpolation error.
  int n = 32;
  while (n < std::min<double>(2 * input_face, kMaxQuadratureFace)) n *= 2;
  return n;
}

// ---- The source chain: GL faces stacked (N x 6N), RGBA, each level the 2x2 box of the one above.

struct Chain {
  std::vector<float> texels;                // 4 floats per texel, level after level
  std::vector<std::pair<int, int>> levels;  // (first texel, face size)
  const float* level(int l) const { return texels.data() + std::size_t(levels[l].first) * 4; }
};

// The channels an environment's R, G, B are: its first three, or its first as grey.
std::array<int, 3> rgb_channels(const io::Image& image) {
  return image.channel_count() >= 3 ? std::array<int, 3>{0, 1, 2} : std::array<int, 3>{0, 0, 0};
}

// Each texel as RGB (rgb_channels), A = 0.
std::vector<float> rgba_of(const io::Image& image) {
  const std::size_t nc = image.channel_count(), texels = std::size_t(image.width) * image.height;
  const std::array<int, 3> rgb = rgb_channels(image);
  std::vector<float> out(texels * 4, 0.0f);
  for (std::size_t t = 0; t < texels; ++t)
    for (int c = 0; c < 3; ++c) out[t * 4 + c] = image.pixels[t * nc + rgb[c]];
  return out;
}

// The chain of a stack of n x n RGBA faces, down to faces of `coarsest` texels.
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

// A stack of six faces (N x 6N, RGBA) as an RGB image.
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

// c_i = sum over texels of L Y_i(d) dOmega: the order-2 coefficients of a stack of faces.
// The exact solid angle of each texel (i, j) of an n x n face, the same on every face.
std::vector<double> face_solid_angles(int n) {
  std::vector<double> omega(std::size_t(n) * n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) omega[std::size_t(j) * n + i] = cube_texel_solid_angle(i, j, n);
  return omega;
}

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

}  // namespace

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

namespace {

// The first moments m_c = int L_c(l) l dl / pi of each texel of an n_coarse face stack, from the
// texels of a finer stack (n_fine a multiple of n_coarse): 3 vec4 per coarse texel.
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

// The moment tree (ibl_shared.h, IblTreePush) of a stack of n x n RGBA faces with `levels` levels:
// each texel of the finest (faces of F = 2^(levels - 1) <= n) gathers the texels of `rgba` whose
// centres it holds, each a point with its exact solid angle; each coarser texel its four children.
// Sums are raw (int l, int l l^T, ...) until the end, where they are taken about the centroid.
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

// The moment tree's levels for a chain: its finest faces (at most the source's, at most
// 2^(IBL_TREE_LEVELS - 1)) as fine as the narrowest lobe's tolerance asks, and at least 64 (what
// the horizon's refinement reaches for broad lobes).
int tree_levels(const IblSettings& s) {
  const double r = level_roughness(s, 1), alpha = std::max(r * r, 1e-6);
  const double finest = std::max(64.0, 1 / (tree_tolerance(alpha).near * alpha));
  int levels = 1;
  while (levels < shader::IBL_TREE_LEVELS && (1 << levels) <= s.source_face && (1 << (levels - 1)) < finest) ++levels;
  return levels;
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

// The refinement thresholds of the tree for a lobe of roughness alpha.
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

// The bright part of the environment, split off in place: each texel's excess over a threshold
// (its colour scaled so that its largest channel falls to the threshold) is removed from `rgba`
// and gathered, texel power and power-weighted direction, on faces of at most kBrightFace; the
// list holds (direction, 0), (power r, g, b, 0) per gathered texel with any. The threshold starts
// at kBrightFactor times the mean and doubles until the list fits IBL_MAX_BRIGHT.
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

// ---- The plan.

struct IblPlan {
  IblSettings settings;
  EnvLayout from;
  EnvmapOptions options;                     // the input's turn (rotate)
  std::optional<ConversionPlan> conversion;  // the input to GL faces at settings.source_face; none
                                             // where SH are projected from a lat-long's own texels
  gpu::BufferList work;                      // the second phase: the kernels
  gpu::BufferList::Id bright = 0, moments = 0, irradiance = 0, nodes = 0, tree = 0;
  std::vector<gpu::BufferList::Id> levels;  // specular levels 1.. (0 is the source's)
  std::vector<ConversionPlan> openexr;      // per level: GL faces -> OpenEXR's cube
  int tree_levels = 0;                      // of the specular moment tree
};

// The rows of level m in the specular result, which stacks the levels' face stacks, each level in
// the first max(1, size >> m) columns.
int level_first_row(const IblSettings& s, int m) {
  int row = 0;
  for (int k = 0; k < m; ++k) row += 6 * level_face(s, k);
  return row;
}

constexpr int kBrdfNodes = 48;  // per axis

TaskResult run_ibl(gpu::Context& ctx, const job::Entry& e, const IblPlan& plan, const BakeInputs& in, const Log& log);

BakePlan prepare_ibl(const job::Entry& e, const PlanInputs& in) {
  IblPlan plan;
  IblSettings& s = plan.settings;
  s = ibl_settings(e);
  BakePlan out;
  const auto& device = in.device;
  if (s.map == IblMap::Brdf) {
    plan.nodes = plan.work.add("BRDF quadrature nodes", sizeof(shader::IblBrdfNodes), gpu::Memory::Upload);
    plan.work.set_result(gpu::plan_bands(device.limits, device.band_bytes, std::uint64_t(s.size) * 8, s.size),
                         "BRDF table band");
    out.result = {s.size, s.size, {"R", "G"}};
    out.phases = {plan.work};
    bind_run(out, e, std::move(plan), run_ibl);
    return out;
  }
  const InputInfo input = in.input(e, "input");
  plan.from = environment_layout(e, input, in.log);
  s.source_face = source_face(s, plan.from);
  plan.options.rotate_degrees = s.rotate_degrees;
  const bool latlong = plan.from.mapping == EnvMapping::LatLong || plan.from.mapping == EnvMapping::LatLongOpenExr;
  if (!(latlong && uses_sh(s)))  // a lat-long's SH are its own texels' (project_sh_latlong)
    plan.conversion = plan_conversion(device, plan.from, cube_layout(CubeLayout::Faces, s.source_face),
                                      int(input.shape.channels.size()), plan.options);
  const std::vector<std::string> rgb = {"R", "G", "B"};
  if (s.map == IblMap::Sh) {
    out.result = {9, 1, rgb};
  } else if (s.map == IblMap::Irradiance) {
    out.result = {s.size, 6 * s.size, rgb};
    if (!s.sh_irradiance) {
      const int nc = std::min(kIrradianceSourceFace, s.source_face);
      plan.moments = plan.work.add("irradiance source moments", stack_texels(nc) * 48, gpu::Memory::Upload);
      plan.bright = plan.work.add("bright texels", std::uint64_t(shader::IBL_MAX_BRIGHT) * 32, gpu::Memory::Upload);
      plan.irradiance = plan.work.add("irradiance cube", stack_texels(s.size) * 16);
    }
  } else {
    plan.tree_levels = tree_levels(s);
    plan.tree = plan.work.add("moment tree",
                              2 * ((std::uint64_t(1) << (2 * plan.tree_levels)) - 1) * 16 * shader::IBL_TREE_TEXEL,
                              gpu::Memory::Upload);
    for (int m = 1; m < s.mips; ++m)
      plan.levels.push_back(plan.work.add(concat("specular level ", m), stack_texels(level_face(s, m)) * 16));
    out.result = {s.size, level_first_row(s, s.mips), rgb};
  }
  if (s.layout == CubeLayout::OpenExr && s.map != IblMap::Sh)
    for (int m = 0; m < (s.map == IblMap::Specular ? s.mips : 1); ++m) {
      const int n = level_face(s, m);
      EnvmapOptions copy;
      copy.taps_per_axis = 1;
      plan.openexr.push_back(
          plan_conversion(device, cube_layout(CubeLayout::Faces, n), cube_layout(CubeLayout::OpenExr, n), 3, copy));
    }
  if (plan.conversion) out.phases.push_back(plan.conversion->buffers);
  out.phases.push_back(plan.work);
  for (const auto& c : plan.openexr) out.phases.push_back(c.buffers);
  // Cube outputs are written as they are made (level after level, in their layout).
  for (std::size_t p = 0; p < output_parts(e).size(); ++p) out.parts.push_back({0, -1, s.map != IblMap::Sh});
  bind_run(out, e, std::move(plan), run_ibl);
  return out;
}

// ---- Writing cube levels in their layout.

// One level (a stack of six RGB faces, GL orientation) in a GL layout.
io::Image in_layout(const io::Image& stack, const EnvLayout& layout) {
  const int n = stack.width;
  io::Image image;
  image.width = layout.width;
  image.height = layout.height;
  image.channels = stack.channels;
  image.pixels.assign(std::size_t(layout.width) * layout.height * 3, 0.0f);
  for (int f = 0; f < 6; ++f) {
    const FacePlace& p = layout.faces[f];
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int x = p.rotated ? n - 1 - i : i, y = p.rotated ? n - 1 - j : j;
        const float* src = stack.pixels.data() + ((std::size_t(f) * n + j) * n + i) * 3;
        float* dst = image.pixels.data() + (std::size_t(p.y + y) * layout.width + p.x + x) * 3;
        std::copy(src, src + 3, dst);
      }
  }
  return image;
}

const char* kCubeAxes =
    "cube, GL faces (docs/CONVENTIONS.md's face table): s rightwards, t down the rows, texel centres at "
    "(2i + 1) / N - 1";

// Writes level `level` (a stack of faces) as its parts: six face files, or one image in the layout.
void write_level(gpu::Context& ctx, const IblPlan& plan, const io::Image& stack, int level, std::size_t first_part,
                 const Header& header, OutputSink& sink) {
  const IblSettings& s = plan.settings;
  const int n = stack.width;
  if (s.layout == CubeLayout::Faces) {
    for (int f = 0; f < 6; ++f) {
      io::Image face;
      face.width = face.height = n;
      face.channels = stack.channels;
      const auto begin = stack.pixels.begin() + std::ptrdiff_t(f) * n * n * 3;
      face.pixels.assign(begin, begin + std::ptrdiff_t(n) * n * 3);
      sink.write(first_part + f, face, header, nullptr);
    }
    return;
  }
  if (s.layout == CubeLayout::OpenExr) {
    EnvmapResult r = run_conversion(ctx, plan.openexr.at(level), stack);
    Header h = header;
    h[0].second =
        "cube, OpenEXR CubeMap: faces +X -X +Y -Y +Z -Z stacked top to bottom, each oriented and "
        "edge-aligned as ImfEnvmap.cpp defines";
    sink.write(first_part, r.image, h, nullptr, "cube");
    return;
  }
  sink.write(first_part, in_layout(stack, cube_layout(s.layout, n)), header, nullptr);
}

std::size_t parts_per_level(const IblSettings& s) { return s.layout == CubeLayout::Faces ? 6 : 1; }

// `read` says how the input was read ("read as GL faces of N x N texels").
Header cube_header(const EnvLayout& from, const std::string& input, const std::string& read, const std::string& what) {
  return {{"kiln:axes", kCubeAxes},
          {"kiln:channels", concat("R, G, B: ", what)},
          {"kiln:source", concat(from.describe(), " from ", input, ", ", read)}};
}

// ---- Running each map.

TaskResult run_brdf(gpu::Context& ctx, const IblPlan& plan) {
  const IblSettings& s = plan.settings;
  TaskResult result;
  result.image.width = result.image.height = s.size;
  result.image.channels = {"R", "G"};
  result.image.pixels.resize(std::size_t(s.size) * s.size * 2);
  gpu::Workspace ws(ctx, plan.work, result.image.pixels.data());
  shader::IblBrdfNodes nodes{};
  const auto gl = gauss_legendre_unit(kBrdfNodes);
  for (int k = 0; k < kBrdfNodes; ++k) {
    nodes.nodes[k / 2][(k % 2) * 2] = float(gl[k].first);
    nodes.nodes[k / 2][(k % 2) * 2 + 1] = float(gl[k].second);
  }
  ws.upload(plan.nodes, &nodes, sizeof nodes);
  using gpu::Binding;
  static const gpu::KernelDesc<shader::IblBrdfPush> desc = {
      "ibl_brdf", {Binding::Uniform, Binding::Storage}, shader::IBL_GROUP_SIZE};
  const gpu::Kernel<shader::IblBrdfPush> kernel(ctx, desc);
  const gpu::BandLayout& bands = ws.bands();
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  for (int b = 0; b < bands.count(); ++b) {
    const shader::IblBrdfPush push = {s.size, bands.first_row(b), bands.rows_in(b), kBrdfNodes};
    const gpu::Buffer* bind[] = {&ws[plan.nodes], &ws.result_band(b)};
    rec.dispatch(kernel, bind, push, std::uint32_t(s.size), std::uint32_t(push.rows));
  }
  result.gpu_ms = rec.submit_and_wait();
  ws.finish();
  result.header = {
      {"kiln:axes",
       "column i: NoV = (i + 0.5) / N rightwards; row j: perceptual roughness r = (j + 0.5) / N "
       "downwards (row 0 at the top); alpha = r^2"},
      {"kiln:channels",
       "R: scale = int D V (1 - Fc) NoL dl, G: bias = int D V Fc NoL dl, Fc = (1 - VoH)^5 "
       "(GGX D, Smith height-correlated V; specular = F0 scale + F90 bias)"},
      {"kiln:quadrature", concat(kBrdfNodes, " x ", kBrdfNodes,
                                 " Gauss-Legendre nodes: xi of the GGX CDF over [0, 1], phi over the arc where l is "
                                 "above the horizon")}};
  return result;
}

io::Image sh_image(const std::array<std::array<double, 3>, 9>& c, const IblSettings& s) {
  io::Image image;
  image.width = 9;
  image.height = 1;
  image.channels = {"R", "G", "B"};
  for (int k = 0; k < 9; ++k) {
    const double a = s.convolve ? sh_cosine_lobe(sh_band(k)) : 1.0;
    for (int ch = 0; ch < 3; ++ch) image.pixels.push_back(float(c[k][ch] * a));
  }
  return image;
}

// E(n) / pi from the order-2 coefficients at each texel centre of an n x 6n stack (RGB).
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

TaskResult run_ibl(gpu::Context& ctx, const job::Entry& e, const IblPlan& plan, const BakeInputs& in, const Log&) {
  const IblSettings& s = plan.settings;
  if (s.map == IblMap::Brdf) return run_brdf(ctx, plan);
  TaskResult result;
  std::vector<float> fine;           // the input as RGBA GL faces of source_face texels
  std::optional<ShCoefficients> sh;  // or, for a lat-long's SH, its own texels' projection
  {
    const EnvSource src = read_environment(e, "input", in);
    require_finite(src.image(), -1, src.what,
                   "an environment map must be finite (kiln never clamps, and cannot filter NaN or infinity)");
    if (plan.conversion) {
      EnvmapResult r = run_conversion(ctx, *plan.conversion, src.image());
      result.gpu_ms += r.gpu_ms;
      fine = rgba_of(r.image);
    } else {
      sh = project_sh_latlong(src.image(), plan.from, rgb_channels(src.image()), plan.options);
    }
  }
  const auto coefficients = [&] { return sh ? *sh : project_sh(fine.data(), s.source_face); };
  const std::string& input = e.text("input");
  const std::string faces_read = concat("GL faces of ", s.source_face, "x", s.source_face, " texels");
  const std::string own_read =
      concat("its own ", plan.from.width, "x", plan.from.height, " texels, each with its exact solid angle");
  const std::string read = sh ? "its spherical harmonics integrated over " + own_read : "read as " + faces_read;
  if (s.map == IblMap::Sh) {
    result.image = sh_image(coefficients(), s);
    result.header = {
        {"kiln:axes",
         "the order-2 real orthonormal spherical harmonics of the GL world's x, y, z: Y00, Y1-1 (y), "
         "Y10 (z), Y11 (x), Y2-2 (xy), Y2-1 (yz), Y20 (3z^2 - 1), Y21 (xz), Y22 (x^2 - y^2)"},
        {"kiln:channels", s.convolve ? "R, G, B: irradiance coefficients A_l c_lm (A = pi, 2pi/3, pi/4), so that "
                                       "E(n) = sum A_l c_lm Y_lm(n)"
                                     : "R, G, B: radiance coefficients c_lm = int L(l) Y_lm(l) dl"},
        {"kiln:source",
         concat(plan.from.describe(), " from ", input, ", integrated over ", sh ? own_read : faces_read)}};
    return result;
  }
  Header header;
  if (s.map == IblMap::Irradiance) {
    io::Image cube;
    if (s.sh_irradiance) {
      cube = sh_irradiance(coefficients(), s.size);
    } else {
      const int nc = std::min(kIrradianceSourceFace, s.source_face);
      std::vector<float> rest = fine;
      const std::vector<float> bright = split_bright(rest, s.source_face);
      const std::vector<float> moments = irradiance_moments(rest.data(), s.source_face, nc);
      gpu::Workspace ws(ctx, plan.work);
      ws.upload(plan.moments, moments.data(), moments.size() * 4);
      if (!bright.empty()) ws.upload(plan.bright, bright.data(), bright.size() * 4);
      using gpu::Binding;
      static const gpu::KernelDesc<shader::IblIrradiancePush> desc = {
          "ibl_irradiance", {Binding::Storage, Binding::Storage, Binding::Storage}, shader::IBL_GROUP_SIZE};
      const gpu::Kernel<shader::IblIrradiancePush> kernel(ctx, desc);
      gpu::CommandRecorder rec(ctx, 1);
      const shader::IblIrradiancePush push = {s.size, 0, 6 * s.size, int(stack_texels(nc)), int(bright.size() / 8),
                                              0,      0, 0};
      const gpu::Buffer* bind[] = {&ws[plan.moments], &ws[plan.bright], &ws[plan.irradiance]};
      rec.dispatch(kernel, bind, push, std::uint32_t(s.size), std::uint32_t(6 * s.size));
      result.gpu_ms += rec.submit_and_wait();
      cube = rgb_image(static_cast<const float*>(ws[plan.irradiance].data()), s.size);
    }
    header = cube_header(plan.from, input, read,
                         s.sh_irradiance ? "E(n) / pi from the order-2 spherical harmonics of the environment"
                                         : "E(n) / pi = (1 / pi) int L(l) (n.l)+ dl, the exact cosine convolution");
    if (in.sink) write_level(ctx, plan, cube, 0, 0, header, *in.sink);
    result.image = std::move(cube);
    result.header = header;
    return result;
  }
  // Specular: level 0 is the environment itself, each other level a sum over its moment tree.
  const int tree_face = 1 << (plan.tree_levels - 1);
  const Chain whole = build_chain(fine, s.source_face, std::min(s.size, 4 * tree_face));
  auto whole_level = [&](int face) {  // the whole chain's level of faces `face`, or its finest
    int l = 0;
    while (l + 1 < int(whole.levels.size()) && whole.levels[l + 1].second >= face) ++l;
    return l;
  };
  // The tree's finest texels each gather 4 x 4 texels (or all there are): points whose own
  // spread, left out of the second moments, is 1/16 of theirs.
  const int tree_from = whole_level(4 * tree_face);
  const std::vector<float> tree = moment_tree(whole.level(tree_from), whole.levels[tree_from].second, plan.tree_levels);
  gpu::Workspace ws(ctx, plan.work);
  ws.upload(plan.tree, tree.data(), tree.size() * 4);
  result.image.width = s.size;
  result.image.height = level_first_row(s, s.mips);
  result.image.channels = {"R", "G", "B"};
  result.image.pixels.assign(std::size_t(result.image.width) * result.image.height * 3, 0.0f);
  using gpu::Binding;
  static const gpu::KernelDesc<shader::IblSpecularPush> desc = {
      "ibl_specular", {Binding::Vec4Texels, Binding::Storage}, shader::IBL_GROUP_SIZE};
  const gpu::Kernel<shader::IblSpecularPush> kernel(ctx, desc);
  gpu::CommandRecorder rec(ctx, std::uint32_t(std::max(1, s.mips - 1)));
  for (int m = 1; m < s.mips; ++m) {
    const double r = level_roughness(s, m), alpha = r * r;
    const int n = level_face(s, m);
    shader::IblSpecularPush push = {n, 0, 6 * n, float(alpha * alpha), plan.tree_levels, 0, 0, 0, {}, {}};
    tree_thresholds(alpha, plan.tree_levels, push);
    const gpu::Buffer* bind[] = {&ws[plan.tree], &ws[plan.levels[m - 1]]};
    if (m > 1) rec.barrier();
    rec.dispatch(kernel, bind, push, std::uint32_t(n), std::uint32_t(6 * n));
  }
  if (s.mips > 1) result.gpu_ms += rec.submit_and_wait();
  std::vector<io::Image> exr_levels;  // one_file: the levels in OpenEXR's layout
  for (int m = 0; m < s.mips; ++m) {
    const int n = level_face(s, m);
    const float* rgba =
        m == 0 ? whole.level(whole_level(s.size)) : static_cast<const float*>(ws[plan.levels[m - 1]].data());
    io::Image level = rgb_image(rgba, n);
    const int row0 = level_first_row(s, m);
    for (int y = 0; y < 6 * n; ++y)
      std::copy(level.pixels.begin() + std::ptrdiff_t(y) * n * 3, level.pixels.begin() + std::ptrdiff_t(y + 1) * n * 3,
                result.image.pixels.begin() + std::ptrdiff_t(row0 + y) * s.size * 3);
    if (in.sink) {
      const double alpha = level_roughness(s, m) * level_roughness(s, m);
      Header h = cube_header(plan.from, input, read,
                             concat("LD(n) = int L(l) D(h) (n.l)+ dl / int D(h) (n.l)+ dl with v = n (GGX, alpha = "
                                    "r^2): the split sum's prefiltered radiance"));
      h.push_back({"kiln:mip", concat(m, " of ", s.mips)});
      h.push_back({"kiln:roughness", format_double(level_roughness(s, m))});
      if (m > 0)
        h.push_back({"kiln:quadrature", concat("a sum over the environment's moment tree (faces 1 to ", tree_face,
                                               " texels; texels refined to ", tree_tolerance(alpha).near,
                                               " of the lobe's width), exact to second order in each texel")});
      if (s.one_file)
        exr_levels.push_back(run_conversion(ctx, plan.openexr.at(m), level).image);
      else
        write_level(ctx, plan, level, m, std::size_t(m) * parts_per_level(s), h, *in.sink);
    }
  }
  if (in.sink && s.one_file) {
    // OpenEXR's levels go on to 1x1 of the N x 6N image: the last faces' column, each level the
    // mean of the rows it covers (6 -> 3 in pairs, 3 -> 1 all three).
    while (exr_levels.back().height > 1) {
      const io::Image& last = exr_levels.back();
      io::Image next;
      next.width = 1;
      next.height = last.height / 2;
      next.channels = last.channels;
      for (int y = 0; y < next.height; ++y) {
        const int from = y * last.height / next.height, to = (y + 1) * last.height / next.height;
        for (int c = 0; c < 3; ++c) {
          double sum = 0;
          for (int k = from; k < to; ++k) sum += last.pixels[std::size_t(k) * 3 + c];
          next.pixels.push_back(float(sum / (to - from)));
        }
      }
      exr_levels.push_back(std::move(next));
    }
    Header h = cube_header(plan.from, input, read,
                           "LD(n) = int L(l) D(h) (n.l)+ dl / int D(h) (n.l)+ dl with v = n (GGX, alpha = r^2)");
    h[0].second =
        "cube, OpenEXR CubeMap: faces +X -X +Y -Y +Z -Z stacked top to bottom, each oriented and "
        "edge-aligned as ImfEnvmap.cpp defines; mip level m holds the prefiltered radiance at roughness "
        "m / (mips - 1), levels past mips - 1 (1x3, 1x1) average the faces";
    h.push_back({"kiln:roughness", concat("level m: m / ", s.mips - 1, " (", s.mips, " levels)")});
    in.sink->write_levels(0, exr_levels, h, "cube");
  }
  result.header = cube_header(plan.from, input, read,
                              concat("the prefiltered chain, ", s.mips, " levels stacked: level m's six faces (",
                                     "max(1, N >> m) wide) below level m - 1's, roughness m / (mips - 1)"));
  return result;
}

}  // namespace

namespace {

const EnumTable<bool>& irradiance_methods() {  // by SH?
  static const EnumTable<bool> table = {{"exact", false}, {"sh", true}};
  return table;
}

const job::SettingsKeys<IblSettings>& ibl_keys() {
  static const job::SettingsKeys<IblSettings> keys = [] {
    using S = IblSettings;
    job::SettingsKeys<EnvironmentSettings> environment = environment_keys();
    job::KeyDef& input = environment.def("input");
    input.required = false;
    input.help += "; every map but brdf reads one";
    job::SettingsKeys<S> k;
    k.include(environment);
    k.bind(
        &S::map, ibl_maps(),
        {.name = "map",
         .type = ValueType::Enum,
         .help = "what to bake: specular (a GGX-prefiltered cube mip chain), irradiance (a cube of E/pi), sh (order-2 "
                 "spherical-harmonic coefficients, JSON), brdf (the split-sum table: R scale, G bias; no input)",
         .default_text = "specular"});
    k.bind(
        &S::size_key,
        {.name = "size",
         .type = ValueType::Int,
         .help = "the cube's face size at level 0 (specular, irradiance) or the BRDF table's N; default: specular 256, "
                 "irradiance 32, brdf 128",
         .min = 1,
         .max = 2048,
         .units = "texels"});
    k.bind(
        &S::mips_key,
        {.name = "mips",
         .type = ValueType::Int,
         .help = "specular levels: level m has faces of max(1, size >> m) texels and roughness m / (mips - 1); at most "
                 "log2(size) + 1, its default (down to 1x1 faces)",
         .min = 1,
         .max = 16});
    k.bind(&S::layout_key, cube_layouts(),
           {.name = "layout",
            .type = ValueType::Enum,
            .help =
                "the cubes' layout, as envmap's: faces (six files: {face} in the output path), hcross, vcross, strip, "
                "openexr; default: faces if the output holds {face}, openexr under convention = openexr, else hcross"});
    k.add({.name = "samples",
           .type = ValueType::Int,
           .help = "no longer used: the specular levels are summed over the environment's moment tree, with no "
                   "samples; a job that sets it still bakes, with a warning",
           .retired = "has no effect: the specular levels are summed over the environment's moment tree, not sampled "
                      "(README, IBL keys)"});
    k.bind(&S::sh_irradiance, irradiance_methods(),
           {.name = "method",
            .type = ValueType::Enum,
            .help = "irradiance: exact (the cosine convolution over the environment) or sh (its order-2 approximation)",
            .default_text = "exact",
            .choices = {"exact", "sh"}});
    k.bind(
        &S::convolve,
        {.name = "convolve",
         .type = ValueType::Bool,
         .help = "sh: write the irradiance coefficients A_l c_lm (A = pi, 2pi/3, pi/4) instead of the radiance's c_lm",
         .default_text = "false"});
    return k;
  }();
  return keys;
}

}  // namespace

Baker ibl_baker() {
  job::KindSchema schema;
  schema.kind = "ibl";
  schema.summary =
      "image-based lighting by the split sum: GGX-prefiltered specular mips, irradiance, spherical harmonics, the "
      "BRDF table";
  schema.output_extensions = {".exr", ".json"};
  schema.keys = ibl_keys().defs();
  schema.validate = [](const job::Entry& e) {
    const IblSettings s = ibl_settings(e);
    const IblMap map = s.map;
    const std::string_view word = ibl_maps().word(map);
    auto only = [&](std::string_view key, IblMap m, const char* which) {
      if (e.given(key) && map != m)
        throw e.key_error(key, concat("applies to map = \"", which, "\" only (this entry's map is \"", word, "\")"));
    };
    if (map == IblMap::Brdf && e.has("input"))
      throw e.key_error("input", "is not read by map = \"brdf\": the BRDF table depends on no environment");
    if (map != IblMap::Brdf && !e.has("input"))
      throw e.key_error("map",
                        "needs an environment: give input (an image file or an entry); only map = \"brdf\" "
                        "reads none");
    if (map == IblMap::Brdf)
      for (const char* key : {"convention", "rotate"})
        if (e.given(key)) throw e.key_error(key, "does not apply to map = \"brdf\", which reads no environment");
    only("mips", IblMap::Specular, "specular");
    only("convolve", IblMap::Sh, "sh");
    only("method", IblMap::Irradiance, "irradiance");
    if (map == IblMap::Sh)
      for (const char* key : {"format", "compression"}) {
        const std::string& origin = e.setting(key).origin;
        if (origin != "default" && origin != "[job]")  // a job-wide default applies to the job's EXRs
          throw e.key_error(key, "does not apply to map = \"sh\", which writes JSON");
      }
    if (map == IblMap::Sh || map == IblMap::Brdf) {
      if (s.layout_key) throw e.key_error("layout", concat("lays out cubes, but map = \"", word, "\""));
      if (s.size_key && map == IblMap::Sh)
        throw e.key_error("size", "does not apply to map = \"sh\" (9 coefficients per channel)");
    }
    const int size = s.size;
    if (s.mips_key) {
      const int most = floor_log2(size) + 1;
      if (*s.mips_key > most)
        throw e.key_error("mips",
                          concat("is more than faces of ", size, " texels have levels: at most log2(size) + 1 = ", most,
                                 " (down to 1x1; got ", *s.mips_key, ")"));
    }
    if (!e.has("output")) return;
    const std::string& output = e.text("output");
    const bool json = io::json_path(output);
    if (map == IblMap::Sh && !json)
      throw e.key_error("output", "must end in .json: map = \"sh\" writes its coefficients as JSON");
    if (map != IblMap::Sh && json)
      throw e.key_error(
          "output", concat("ends in .json, which only map = \"sh\" writes; map = \"", word, "\" writes EXR images"));
    const bool cube = map == IblMap::Specular || map == IblMap::Irradiance;
    const bool faces = cube && output_cube_layout(e, s.layout_key, s.openexr) == CubeLayout::Faces;
    if (job::holds(output, job::kFacePlaceholder) && !faces)
      throw e.key_error("output",
                        cube ? concat("holds {face}, which only layout = \"faces\" fills (layout = \"",
                                      cube_layouts().word(output_cube_layout(e, s.layout_key, s.openexr)), "\")")
                             : concat("holds {face}, but map = \"", word, "\" writes one file"));
    if (faces && !job::holds(output, job::kFacePlaceholder))
      throw e.key_error("output", "needs {face} in its path for layout = \"faces\": one file per face");
    const int mips = map == IblMap::Specular ? s.mips : 1;
    const bool openexr = cube && output_cube_layout(e, s.layout_key, s.openexr) == CubeLayout::OpenExr;
    if (mips > 1 && !job::holds(output, job::kMipPlaceholder)) {
      if (!openexr)
        throw e.key_error("output", concat("needs {mip} in its path: the specular chain has ", mips,
                                           " levels, one file each (or set mips = 1, or layout = \"openexr\" for "
                                           "one tiled, mip-mapped file)"));
      if ((size & (size - 1)) != 0 || mips != floor_log2(size) + 1)
        throw e.key_error("output",
                          concat("holds no {mip}, so it is one tiled, mip-mapped OpenEXR cube whose levels are the "
                                 "chain's: that needs a power-of-two size and mips = log2(size) + 1 (size ",
                                 size, ", mips ", mips, ")"));
    }
    if (mips == 1 && job::holds(output, job::kMipPlaceholder) && map != IblMap::Specular)
      throw e.key_error("output", concat("holds {mip}, but map = \"", word, "\" has no levels"));
  };
  Baker b;
  b.schema = schema;
  b.schema.outputs = [](const job::Entry& e) {
    const IblSettings s = ibl_settings(e);
    if (s.map == IblMap::Sh || s.map == IblMap::Brdf || s.one_file) return job::OutputSet{{}};
    const int levels = s.map == IblMap::Specular ? s.mips : 1;
    job::OutputSet parts;
    for (int m = 0; m < levels; ++m)
      for (std::size_t f = 0; f < parts_per_level(s); ++f) {
        job::OutputPart part;
        if (s.map == IblMap::Specular) part.values.push_back({job::kMipPlaceholder, std::to_string(m)});
        if (s.layout == CubeLayout::Faces) part.values.push_back({job::kFacePlaceholder, job::kFaceNames[f]});
        parts.push_back(part);
      }
    return parts;
  };
  b.result_cube_layout = [](const job::Entry& e) {  // one level's faces, stacked (a chain's levels are not one cube)
    const IblSettings s = ibl_settings(e);
    const bool cube = s.map == IblMap::Irradiance || (s.map == IblMap::Specular && s.mips == 1);
    return cube ? std::string(cube_layouts().word(CubeLayout::Faces)) : std::string();
  };
  b.prepare = prepare_ibl;
  b.signed_data = [](const job::Entry&) { return false; };
  return b;
}

}  // namespace kiln::bakers
