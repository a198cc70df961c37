// The noise baker's CPU math, in double and long double: the permutations, each octave's lattice
// origin and step split into exact cells and float fractions, the corner-hash tables the kernels
// read, and the output's normalisation.
#include <algorithm>
#include <cmath>

#include "kiln/bakers/noise/math.h"
#include "kiln/bakers/noise/noise.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

long double octave_scale(double lacunarity, int k) {
  long double s = 1.0L;
  for (int i = 0; i < k; ++i) s *= lacunarity;
  return s;
}

namespace {

// floor-mod for long doubles: result in [0, p).
long double wrap(long double x, long double p) {
  long double r = std::fmod(x, p);
  return r < 0 ? r + p : r;
}

// Texel coordinate origin along one axis at one octave, split into a cell in [0, period) and a
// fraction in [0, 1). `origin` is the user's lattice origin (double); the integer part of
// origin * scale is reduced by the period before any rounding, so far origins lose nothing.
void split_origin(double origin, long double scale, double offset, long double period, float& cell, float& frac) {
  long double oi = std::floor(static_cast<long double>(origin));
  long double of = static_cast<long double>(origin) - oi;
  long double b = wrap(scale * oi, period) + scale * of + offset;
  long double c = std::floor(b);
  long double f = b - c;
  c = wrap(c, period);
  frac = static_cast<float>(f);
  if (frac >= 1.0f) {  // f rounded up to 1 in float: carry into the cell
    frac = 0.0f;
    c = wrap(c + 1, period);
  }
  cell = static_cast<float>(c);
}

// Half the lattice step per texel, split so that (2i+1) * hi is exact in float for every texel.
void split_step(long double half_step, int texels, float& hi, float& lo) {
  int t_bits = 1;
  while ((1LL << t_bits) < 2LL * texels) ++t_bits;  // 2i+1 < 2^t_bits
  int hi_bits = std::max(1, 24 - t_bits);
  if (half_step == 0) {
    hi = lo = 0;
    return;
  }
  int e = std::ilogb(static_cast<double>(half_step));
  long double q = std::ldexp(1.0L, e - hi_bits + 1);
  long double h_hi = std::nearbyint(half_step / q) * q;
  hi = static_cast<float>(h_hi);
  lo = static_cast<float>(half_step - h_hi);
}

}  // namespace

const std::array<int, 256>& reference_permutation() {
  static const std::array<int, 256> p = {
      151, 160, 137, 91,  90,  15,  131, 13,  201, 95,  96,  53,  194, 233, 7,   225, 140, 36,  103, 30,  69,  142,
      8,   99,  37,  240, 21,  10,  23,  190, 6,   148, 247, 120, 234, 75,  0,   26,  197, 62,  94,  252, 219, 203,
      117, 35,  11,  32,  57,  177, 33,  88,  237, 149, 56,  87,  174, 20,  125, 136, 171, 168, 68,  175, 74,  165,
      71,  134, 139, 48,  27,  166, 77,  146, 158, 231, 83,  111, 229, 122, 60,  211, 133, 230, 220, 105, 92,  41,
      55,  46,  245, 40,  244, 102, 143, 54,  65,  25,  63,  161, 1,   216, 80,  73,  209, 76,  132, 187, 208, 89,
      18,  169, 200, 196, 135, 130, 116, 188, 159, 86,  164, 100, 109, 198, 173, 186, 3,   64,  52,  217, 226, 250,
      124, 123, 5,   202, 38,  147, 118, 126, 255, 82,  85,  212, 207, 206, 59,  227, 47,  16,  58,  17,  182, 189,
      28,  42,  223, 183, 170, 213, 119, 248, 152, 2,   44,  154, 163, 70,  221, 153, 101, 155, 167, 43,  172, 9,
      129, 22,  39,  253, 19,  98,  108, 110, 79,  113, 224, 232, 178, 185, 112, 104, 218, 246, 97,  228, 251, 34,
      242, 193, 238, 210, 144, 12,  191, 179, 162, 241, 81,  51,  145, 235, 249, 14,  239, 107, 49,  192, 214, 31,
      181, 199, 106, 157, 184, 84,  204, 176, 115, 121, 50,  45,  127, 4,   150, 254, 138, 236, 205, 93,  222, 114,
      67,  29,  24,  72,  243, 141, 128, 195, 78,  66,  215, 61,  156, 180};
  return p;
}

std::array<int, 256> seeded_permutation(std::uint64_t seed) {
  std::array<int, 256> p;
  for (int i = 0; i < 256; ++i) p[i] = i;
  std::uint64_t state = seed;
  auto next = [&state] {  // SplitMix64 (Steele, Lea, Flood 2014)
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  };
  for (int i = 255; i > 0; --i) std::swap(p[i], p[next() % static_cast<std::uint64_t>(i + 1)]);
  return p;
}

std::array<double, 3> octave_offset(int k) {
  // x, y: multiples of irrational numbers (golden and silver ratio), so no two octaves' lattices
  // line up and octave 0 is Perlin's noise itself. z: a whole number of cells (a different hash
  // plane per octave), so a slice at an integer z stays on lattice planes at every octave and
  // the kernel's flat-slice path applies.
  return {k * 1.6180339887498949, k * 2.4142135623730951, k * 37.0};
}

NoiseSettings warp_component(const NoiseSettings& s, int component) {
  NoiseSettings w = s;
  w.basis = shader::BASIS_PERLIN;
  w.frequency_x = s.warp_frequency_x;
  w.frequency_y = s.warp_frequency_y;
  w.octaves = s.warp_octaves;
  w.fractal = shader::FRACTAL_FBM;
  // w is a function of the noise's lattice point p: its own lattice point is p scaled by the ratio
  // of the frequencies, so that moving the origin moves the whole warped pattern.
  w.origin[0] = s.origin[0] * (s.warp_frequency_x / s.frequency_x);
  w.origin[1] = s.origin[1] * (s.warp_frequency_y / s.frequency_y);
  w.origin[2] = s.origin[2] + (component == 0 ? 101 : 211);
  w.warp_amplitude = 0;
  return w;
}

std::vector<shader::NoiseOctave> prepare_octaves(const NoiseSettings& s) {
  std::vector<shader::NoiseOctave> out(s.octaves);
  double amplitude = 1.0;
  for (int k = 0; k < s.octaves; ++k) {
    const long double scale = octave_scale(s.lacunarity, k);
    const long double cells_x = s.frequency_x * scale, cells_y = s.frequency_y * scale;
    if (cells_x > kMaxCellsAcross || cells_y > kMaxCellsAcross)
      throw Error(ExitCode::Unsupported,
                  concat("noise octave ", k, " spans ", format_double(double(std::max(cells_x, cells_y))),
                         " lattice cells across the texture; float32 indexes at most 2^23 (lower frequency, "
                         "lacunarity or octaves)"));
    const long double px = s.tileable ? std::round(cells_x) : 256.0L;
    const long double py = s.tileable ? std::round(cells_y) : 256.0L;
    const auto off = octave_offset(k);
    shader::NoiseOctave& o = out[k];
    split_origin(s.origin[0], scale, off[0], px, o.cell[0], o.origin[0]);
    split_origin(s.origin[1], scale, off[1], py, o.cell[1], o.origin[1]);
    split_origin(s.origin[2], scale, off[2], 256.0L, o.cell[2], o.origin[2]);
    o.origin[3] = static_cast<float>(amplitude);
    split_step(cells_x / s.width / 2, s.width, o.step[0], o.step[1]);
    split_step(cells_y / s.height / 2, s.height, o.step[2], o.step[3]);
    o.cell[3] = 0;
    o.period[0] = static_cast<float>(px);
    o.period[1] = static_cast<float>(py);
    o.period[2] = 256.0f;
    o.period[3] = 0;
    o.scale[0] = static_cast<float>(cells_x);
    o.scale[1] = static_cast<float>(cells_y);
    o.scale[2] = static_cast<float>(scale);
    o.scale[3] = 0;
    amplitude *= s.gain;
  }
  return out;
}

std::vector<std::uint32_t> lattice_hashes(const std::array<int, 256>& perm,
                                          const std::vector<shader::NoiseOctave>& octaves) {
  std::vector<std::uint32_t> words(octaves.size() * shader::NOISE_TABLE_WORDS);
  auto P = [&](int i) { return perm[i & 255]; };
  std::uint32_t bytes[256][256];
  for (std::size_t k = 0; k < octaves.size(); ++k) {
    const int z0 = static_cast<int>(octaves[k].cell[2]), z1 = (z0 + 1) & 255;
    for (int y = 0; y < 256; ++y)
      for (int x = 0; x < 256; ++x) {
        const int a = P(P(x) + y);
        bytes[y][x] = std::uint32_t(P(a + z0) & 15) | std::uint32_t(P(a + z1) & 15) << 4;
      }
    // The next cell of the period, in table indices (the kernel patches the one case this gets
    // wrong: the last cell of a period above 256 that is not a multiple of 256).
    const int px = static_cast<int>(octaves[k].period[0]), py = static_cast<int>(octaves[k].period[1]);
    auto next = [](int c, int p) { return p < 256 ? (c + 1) % p : (c + 1) & 255; };
    for (int y = 0; y < 256; ++y)
      for (int x = 0; x < 256; ++x) {
        const int x1 = next(x, px), y1 = next(y, py);
        words[k * shader::NOISE_TABLE_WORDS + y * 256 + x] =
            bytes[y][x] | bytes[y][x1] << 8 | bytes[y1][x] << 16 | bytes[y1][x1] << 24;
      }
  }
  return words;
}

std::vector<std::uint32_t> cell_hashes(const std::array<int, 256>& perm,
                                       const std::vector<shader::NoiseOctave>& octaves) {
  std::vector<std::uint32_t> words(octaves.size() * shader::NOISE_TABLE_WORDS);
  auto P = [&](int i) { return perm[i & 255]; };
  for (std::size_t k = 0; k < octaves.size(); ++k) {
    const int z0 = static_cast<int>(octaves[k].cell[2]);
    for (int y = 0; y < 256; ++y)
      for (int x = 0; x < 256; ++x) {
        const int a = P(P(x) + y), h = P(a + z0);
        words[k * shader::NOISE_TABLE_WORDS + y * 256 + x] = std::uint32_t(h) | std::uint32_t(P(a + z0 + 1)) << 8 |
                                                             std::uint32_t(P(h ^ 0x55)) << 16 |
                                                             std::uint32_t(P(h ^ 0xAA)) << 24;
      }
  }
  return words;
}

bool flat_slice(const std::vector<shader::NoiseOctave>& octaves) {
  return std::all_of(octaves.begin(), octaves.end(), [](const shader::NoiseOctave& o) { return o.origin[2] == 0.0f; });
}

std::pair<float, float> normalization(const NoiseSettings& s) {
  double total = 0, a = 1;
  for (int k = 0; k < s.octaves; ++k) total += a, a *= s.gain;
  if (s.normalize == Normalize::None || total == 0) return {1.0f, 0.0f};
  if (s.normalize == Normalize::Amplitude) return {static_cast<float>(1.0 / total), 0.0f};
  if (s.fractal == shader::FRACTAL_FBM) return {static_cast<float>(0.5 / total), 0.5f};  // [-1,1] -> [0,1]
  return {static_cast<float>(1.0 / total), 0.0f};
}

}  // namespace kiln::bakers
