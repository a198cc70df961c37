#include "kiln/bakers/noise.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"

namespace kiln::bakers {

using job::KeyDef;
using job::ValueType;

namespace {

// float32 indexes lattice cells exactly up to 2^24; keep a factor of two in hand for the carry.
constexpr double kMaxCellsAcross = 8388608.0;  // 2^23

long double octave_scale(double lacunarity, int k) {
  long double s = 1.0L;
  for (int i = 0; i < k; ++i) s *= lacunarity;
  return s;
}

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

const EnumTable<int>& fractals() {
  static const EnumTable<int> table = {
      {"fbm", shader::FRACTAL_FBM}, {"turbulence", shader::FRACTAL_TURBULENCE}, {"ridged", shader::FRACTAL_RIDGED}};
  return table;
}

const EnumTable<int>& noise_bases() {
  static const EnumTable<int> table = {
      {"perlin", shader::BASIS_PERLIN}, {"value", shader::BASIS_VALUE}, {"cellular", shader::BASIS_CELLULAR}};
  return table;
}

const EnumTable<int>& cellular_outputs() {
  static const EnumTable<int> table = {{"f1", shader::CELLULAR_F1},
                                       {"f2", shader::CELLULAR_F2},
                                       {"f2-f1", shader::CELLULAR_F2_MINUS_F1},
                                       {"cell", shader::CELLULAR_CELL}};
  return table;
}

const EnumTable<int>& cellular_distances() {
  static const EnumTable<int> table = {{"euclidean", shader::DISTANCE_EUCLIDEAN},
                                       {"manhattan", shader::DISTANCE_MANHATTAN},
                                       {"chebyshev", shader::DISTANCE_CHEBYSHEV}};
  return table;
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

const EnumTable<Normalize>& normalizations() {
  static const EnumTable<Normalize> table = {
      {"none", Normalize::None}, {"amplitude", Normalize::Amplitude}, {"unit", Normalize::Unit}};
  return table;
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

namespace {

// Key `permutation`: Perlin's reference table, or the one a seed gives.
std::array<int, 256> permutation_of(const job::Value& v) {
  return v.text.empty() ? seeded_permutation(static_cast<std::uint64_t>(v.numbers.at(0))) : reference_permutation();
}

}  // namespace

NoiseSettings noise_settings(const job::Entry& e) {
  NoiseSettings s = noise_keys().read(e);
  if (!e.has("warp_frequency")) s.warp_frequency_x = s.frequency_x, s.warp_frequency_y = s.frequency_y;
  return s;
}

namespace {

// Whether `key` came from a --set (or Python's set=) over a job file's entry: an override, which may leave keys of
// the file that no longer apply (--set cells.basis=value on a cellular entry) without an error.
bool overridden(const job::Entry& e, std::string_view key) { return e.given(key) && e.setting(key).overridden; }

// The warp moves octave k's point by lacunarity^k A w, |w| up to the sum of the warp's octave
// amplitudes; float32 then keeps about 1.3e-7 of that as the point's error (measured: 1.3e-5 of a
// unit noise at 100 cells), so more than this many cells is refused.
constexpr double kMaxWarpCells = 8192;

void validate_noise(const job::Entry& e) {
  NoiseSettings s = noise_settings(e);
  const std::string_view basis = noise_bases().word(s.basis);
  for (const char* key : {"cellular", "distance", "jitter"})
    if (e.given(key) && s.basis != shader::BASIS_CELLULAR && !overridden(e, "basis"))
      throw e.key_error(key, concat("applies to basis = \"cellular\" (this entry's basis is \"", basis, "\")"));
  if (!e.given("warp_amplitude"))  // 0 is no warp; given explicitly, the other warp keys may stay
    for (const char* key : {"warp_frequency", "warp_octaves"})
      if (e.given(key))
        throw e.key_error(key, "applies to a warped noise: set warp_amplitude (lattice cells; 0 = no warp)");
  const bool cell = s.basis == shader::BASIS_CELLULAR && s.cellular == shader::CELLULAR_CELL;
  if (s.curl) {
    if (s.basis == shader::BASIS_CELLULAR)
      throw e.key_error("curl",
                        "needs a smooth potential: cellular noise's gradient jumps at every cell border, so "
                        "its curl is not divergence-free there; use basis = \"perlin\" or \"value\"");
    if (s.fractal != shader::FRACTAL_FBM)
      throw e.key_error("curl", concat("needs a smooth potential: ", fractals().word(s.fractal),
                                       " octaves have a crease wherever an octave crosses 0, where the curl is "
                                       "not divergence-free; use fractal = \"fbm\""));
    if (s.derivatives)
      throw e.key_error("derivatives",
                        "does not combine with curl: the curl is made of the derivatives already "
                        "(its own would be second derivatives)");
    if (s.normalize == Normalize::Unit)
      throw e.key_error("normalize",
                        "offsets values into [0, 1] (unit); a curl is a vector field: use \"amplitude\" or "
                        "\"none\"");
  }
  if (cell && s.derivatives)
    throw e.key_error("derivatives",
                      "has nothing to give for cellular = \"cell\": cell values are constant "
                      "within each cell and jump between them");
  if (s.basis == shader::BASIS_CELLULAR && !cell && s.normalize == Normalize::Unit)
    throw e.key_error("normalize",
                      "maps [-1, 1] to [0, 1] (unit); cellular distances are not signed: use \"amplitude\" "
                      "(divide by the octaves' total amplitude)");
  if (s.warp_amplitude != 0) {
    double reach = 0, amplitude = 1;  // the largest displacement, in the last octave's cells
    for (int k = 0; k < s.warp_octaves; ++k, amplitude *= s.gain) reach += amplitude;
    reach *= s.warp_amplitude * double(octave_scale(s.lacunarity, s.octaves - 1));
    if (reach > kMaxWarpCells)
      throw e
          .key_error("warp_amplitude",
                     concat("moves the last octave's points by up to ", format_double(reach),
                            " of its cells (warp_amplitude x the warp's total amplitude x lacunarity^", s.octaves - 1,
                            "); float32 keeps them to 1e-3 of a cell up to ", format_double(kMaxWarpCells),
                            ": lower warp_amplitude or octaves"))
          .with_code(ExitCode::Unsupported);
    for (int k = 0; k < s.warp_octaves; ++k) {
      const long double scale = octave_scale(s.lacunarity, k);
      for (double c : {double(s.warp_frequency_x * scale), double(s.warp_frequency_y * scale)}) {
        if (c > kMaxCellsAcross)
          throw e
              .key_error("warp_octaves", concat("reach ", format_double(c),
                                                " lattice cells across the texture at the warp's octave ", k,
                                                "; float32 indexes at most 2^23 cells (8388608): lower warp_frequency, "
                                                "lacunarity or warp_octaves"))
              .with_code(ExitCode::Unsupported);
        if (s.tileable && (std::fabs(c - std::round(c)) > 1e-9 * c || std::round(c) < 1))
          throw e.key_error("tileable", concat("needs the warp's periods to be whole too, but its octave ", k, " has ",
                                               format_double(c), " cells across (warp_frequency x lacunarity^", k,
                                               "); use an integer warp_frequency and lacunarity"));
      }
    }
  }
  for (int k = 0; k < s.octaves; ++k) {
    const long double scale = octave_scale(s.lacunarity, k);
    const double cells[2] = {double(s.frequency_x * scale), double(s.frequency_y * scale)};
    for (double c : cells) {
      if (c > kMaxCellsAcross)
        throw e
            .key_error("octaves",
                       concat("reaches ", format_double(c), " lattice cells across the texture at octave ", k,
                              "; float32 indexes at most 2^23 cells (8388608): lower frequency, "
                              "lacunarity or octaves"))
            .with_code(ExitCode::Unsupported);
      if (s.tileable && std::fabs(c - std::round(c)) > 1e-9 * c)
        throw e.key_error("tileable", concat("needs an integer period at every octave, but octave ", k, " has ",
                                             format_double(c), " cells across (frequency x lacunarity^", k,
                                             "); use an integer frequency and lacunarity"));
      if (s.tileable && std::round(c) < 1)
        throw e.key_error("tileable", concat("needs at least one lattice cell across at octave ", k));
    }
  }
}

}  // namespace

NoisePlan plan_noise(const gpu::DeviceProfile& device, const NoiseSettings& s) {
  NoisePlan plan;
  plan.settings = s;
  plan.shape = {s.width, s.height,
                s.curl          ? std::vector<std::string>{"X", "Y"}
                : s.derivatives ? std::vector<std::string>{"Y", "dYdu", "dYdv"}
                                : std::vector<std::string>{"Y"}};
  const std::uint64_t row_bytes = std::uint64_t(s.width) * plan.shape.channels.size() * sizeof(float);
  const int warp_octaves = s.warp_amplitude != 0 ? 2 * s.warp_octaves : 0;
  plan.octaves = plan.buffers.add("noise octaves", sizeof(shader::NoiseOctaves), gpu::Memory::Upload);
  if (!s.perlin_rows()) plan.warp = plan.buffers.add("warp octaves", sizeof(shader::NoiseOctaves), gpu::Memory::Upload);
  plan.lattice = plan.buffers.add(
      "noise lattice hashes",
      std::uint64_t(s.octaves + warp_octaves) * shader::NOISE_TABLE_WORDS * sizeof(std::uint32_t), gpu::Memory::Upload);
  plan.buffers.set_result(gpu::plan_bands(device.limits, device.band_bytes, row_bytes, s.height),
                          concat("noise ", s.width, "x", s.height, "x", plan.shape.channels.size(), " float"));
  return plan;
}

namespace {

// Runs noise.comp over the bands (unwarped Perlin noise over rows of texels); device ms.
double bake_perlin_rows(gpu::Context& ctx, const NoisePlan& plan, gpu::Workspace& ws,
                        const std::vector<shader::NoiseOctave>& octaves) {
  const NoiseSettings& s = plan.settings;
  using gpu::Binding;
  static const gpu::KernelDesc<shader::NoisePush> kernel = {
      "noise", {Binding::Uniform, Binding::UintTexels, Binding::Storage}, shader::NOISE_GROUP_SIZE};
  const gpu::Kernel<shader::NoisePush> pipeline(ctx, kernel,
                                                gpu::Specialization()
                                                    .set(shader::NOISE_SPEC_FRACTAL, s.fractal)
                                                    .set(shader::NOISE_SPEC_DERIVATIVES, s.derivatives || s.curl)
                                                    .set(shader::NOISE_SPEC_TILEABLE, s.tileable)
                                                    .set(shader::NOISE_SPEC_FLAT_SLICE, flat_slice(octaves))
                                                    .set(shader::NOISE_SPEC_CURL, s.curl));
  const gpu::BandLayout& bands = ws.bands();
  const auto [scale, bias] = normalization(s);
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  double ms = 0;
  for (int b = 0; b < bands.count(); ++b) {
    const shader::NoisePush push = {s.width, bands.first_row(b), bands.rows_in(b), s.octaves, scale, bias};
    const gpu::Buffer* bind[] = {&ws[plan.octaves], &ws[plan.lattice], &ws.result_band(b)};
    // Each invocation bakes NOISE_TEXELS texels in each of NOISE_ROWS rows.
    rec.dispatch(pipeline, bind, push, (s.width + shader::NOISE_TEXELS - 1) / shader::NOISE_TEXELS,
                 static_cast<std::uint32_t>((bands.rows_in(b) + shader::NOISE_ROWS - 1) / shader::NOISE_ROWS));
    if (ctx.interruptible() && b + 1 < bands.count()) ms += rec.submit_and_wait();  // a chance to stop
  }
  return ms + rec.submit_and_wait();
}

// Runs noise_field.comp over the bands (value, cellular or warped noise, a texel per invocation);
// device ms.
double bake_field(gpu::Context& ctx, const NoisePlan& plan, gpu::Workspace& ws) {
  const NoiseSettings& s = plan.settings;
  using gpu::Binding;
  static const gpu::KernelDesc<shader::NoiseFieldPush> kernel = {
      "noise_field",
      {Binding::Uniform, Binding::Uniform, Binding::UintTexels, Binding::Storage},
      shader::NOISE_GROUP_SIZE};
  const gpu::Kernel<shader::NoiseFieldPush> pipeline(ctx, kernel,
                                                     gpu::Specialization()
                                                         .set(shader::NOISE_SPEC_FRACTAL, s.fractal)
                                                         .set(shader::NOISE_SPEC_DERIVATIVES, s.derivatives)
                                                         .set(shader::NOISE_SPEC_TILEABLE, s.tileable)
                                                         .set(shader::NOISE_SPEC_CURL, s.curl)
                                                         .set(shader::NOISE_SPEC_BASIS, s.basis)
                                                         .set(shader::NOISE_SPEC_CELLULAR, s.cellular)
                                                         .set(shader::NOISE_SPEC_DISTANCE, s.distance)
                                                         .set(shader::NOISE_SPEC_WARP, s.warp_amplitude != 0));
  const gpu::BandLayout& bands = ws.bands();
  const auto [scale, bias] = normalization(s);
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  double ms = 0;
  for (int b = 0; b < bands.count(); ++b) {
    const shader::NoiseFieldPush push = {{s.width, bands.first_row(b), bands.rows_in(b), s.octaves, scale, bias},
                                         s.warp_amplitude != 0 ? s.warp_octaves : 0,
                                         float(s.warp_amplitude),
                                         float(s.jitter),
                                         0,
                                         0,
                                         0};
    const gpu::Buffer* bind[] = {&ws[plan.octaves], &ws[plan.warp], &ws[plan.lattice], &ws.result_band(b)};
    rec.dispatch(pipeline, bind, push, static_cast<std::uint32_t>(s.width),
                 static_cast<std::uint32_t>(bands.rows_in(b)));
    if (ctx.interruptible() && b + 1 < bands.count()) ms += rec.submit_and_wait();  // a chance to stop
  }
  return ms + rec.submit_and_wait();
}

}  // namespace

TaskResult run_noise(gpu::Context& ctx, const NoisePlan& plan) {
  const NoiseSettings& s = plan.settings;
  const auto octaves = prepare_octaves(s);
  TaskResult result;
  result.image.width = s.width;
  result.image.height = s.height;
  result.image.channels = plan.shape.channels;
  result.image.pixels.resize(std::size_t(plan.shape.float_bytes() / sizeof(float)));
  gpu::Workspace ws(ctx, plan.buffers, result.image.pixels.data());
  shader::NoiseOctaves table{};
  std::copy(octaves.begin(), octaves.end(), table.octave);
  ws.upload(plan.octaves, &table, sizeof table);
  if (s.perlin_rows()) {
    const auto lattice = lattice_hashes(s.permutation, octaves);
    ws.upload(plan.lattice, lattice.data(), lattice.size() * sizeof(std::uint32_t));
    result.gpu_ms = bake_perlin_rows(ctx, plan, ws, octaves);
  } else {
    // The noise's octaves, then the warp's x and y octaves, each with its corner table.
    std::vector<shader::NoiseOctave> all = octaves;
    shader::NoiseOctaves warp{};
    if (s.warp_amplitude != 0)
      for (int c = 0; c < 2; ++c) {
        const auto w = prepare_octaves(warp_component(s, c));
        std::copy(w.begin(), w.end(), warp.octave + c * shader::NOISE_MAX_WARP_OCTAVES);
        all.insert(all.end(), w.begin(), w.end());
      }
    ws.upload(plan.warp, &warp, sizeof warp);
    const auto corners = cell_hashes(s.permutation, all);
    ws.upload(plan.lattice, corners.data(), corners.size() * sizeof(std::uint32_t));
    result.gpu_ms = bake_field(ctx, plan, ws);
  }
  ws.finish();
  result.header = {
      {"kiln:axes", "u = (i + 0.5) / width rightwards, v = (j + 0.5) / height downwards (row 0 at the top)"},
      {"kiln:channels", s.curl ? "X, Y: the curl (dn/dv, -dn/du) of the noise n, per unit of normalised texture "
                                 "coordinate: a divergence-free field"
                        : s.derivatives ? "Y: noise value (dimensionless); dYdu, dYdv: its derivatives per unit of "
                                          "normalised texture coordinate"
                                        : "Y: noise value (dimensionless)"},
  };
  return result;
}

TaskResult bake_noise(gpu::Context& ctx, const NoiseSettings& s) {
  return run_noise(ctx, plan_noise(ctx.profile(), s));
}

const job::SettingsKeys<NoiseSettings>& noise_keys() {
  static const job::SettingsKeys<NoiseSettings> keys = [] {
    using S = NoiseSettings;
    job::SettingsKeys<S> k;
    k.bind(&S::width, &S::height,
           {.name = "size",
            .type = ValueType::Size,
            .help = "texture size in texels, N or W,H",
            .default_text = "512",
            .min = 1,
            .max = 65536,
            .units = "texels"});
    k.bind(&S::frequency_x, &S::frequency_y,
           {.name = "frequency",
            .type = ValueType::Vector,
            .help = "lattice cells across the texture at octave 0, F or Fx,Fy",
            .default_text = "4",
            .min = 1e-6,
            .max = kMaxCellsAcross,
            .max_len = 2,
            .pad = job::kRepeatLast,
            .units = "cells"});
    k.bind(&S::origin, {.name = "origin",
                        .type = ValueType::Vector,
                        .help = "lattice coordinates of the texture's top-left corner, x,y[,z] (double precision)",
                        .default_text = "0,0,0",
                        .min = -1e15,
                        .max = 1e15,
                        .max_len = 3,
                        .pad = 0.0,
                        .units = "cells"});
    k.bind(&S::octaves, {.name = "octaves",
                         .type = ValueType::Int,
                         .help = "number of octaves summed",
                         .default_text = "1",
                         .min = 1,
                         .max = shader::NOISE_MAX_OCTAVES});
    k.bind(&S::lacunarity, {.name = "lacunarity",
                            .type = ValueType::Number,
                            .help = "frequency ratio between successive octaves",
                            .default_text = "2",
                            .min = 1,
                            .max = 16});
    k.bind(&S::gain, {.name = "gain",
                      .type = ValueType::Number,
                      .help = "amplitude ratio between successive octaves",
                      .default_text = "0.5",
                      .min = 0,
                      .max = 4});
    k.bind(&S::fractal, fractals(),
           {.name = "fractal",
            .type = ValueType::Enum,
            .help = "how octaves combine: sum (fbm), sum of |n| (turbulence), sum of (1-|n|)^2 (ridged)",
            .default_text = "fbm"});
    k.bind(&S::tileable, {.name = "tileable",
                          .type = ValueType::Bool,
                          .help = "wrap the lattice so the texture tiles (needs integer periods)",
                          .default_text = "false"});
    k.bind(&S::permutation,
           {.name = "permutation",
            .type = ValueType::WordOrInt,
            .help = "hash permutation: Perlin's reference table or a seed",
            .default_text = "reference",
            .min = 0,
            .max = 9007199254740991.0,
            .choices = {"reference"}},
           permutation_of);
    k.bind(&S::derivatives, {.name = "derivatives",
                             .type = ValueType::Bool,
                             .help = "add channels dYdu, dYdv: analytic derivatives per unit texture coordinate",
                             .default_text = "false"});
    k.bind(&S::normalize, normalizations(),
           {.name = "normalize",
            .type = ValueType::Enum,
            .help = "output scaling: none (raw), amplitude (divide by the sum of octave amplitudes), unit (to [0,1]; "
                    "signed noise only: not cellular distances, not a curl)",
            .default_text = "none"});
    k.bind(
        &S::basis, noise_bases(),
        {.name = "basis",
         .type = ValueType::Enum,
         .help = "the lattice function: perlin (gradients), value (corner values, the same fade), cellular (distances "
                 "to one feature point per cell)",
         .default_text = "perlin"});
    k.bind(&S::cellular, cellular_outputs(),
           {.name = "cellular",
            .type = ValueType::Enum,
            .help = "basis cellular: f1 (distance to the nearest feature point), f2 (to the second nearest), f2-f1, or "
                    "cell (the nearest point's cell value in [-1, 1])",
            .default_text = "f1"});
    k.bind(&S::distance, cellular_distances(),
           {.name = "distance",
            .type = ValueType::Enum,
            .help = "basis cellular: the distance to feature points",
            .default_text = "euclidean"});
    k.bind(&S::jitter,
           {.name = "jitter",
            .type = ValueType::Number,
            .help = "basis cellular: how far feature points stray from their cells' centres, 0 (a grid) to 1 (anywhere "
                    "in the cell)",
            .default_text = "1",
            .min = 0,
            .max = 1});
    k.bind(
        &S::warp_amplitude,
        {.name = "warp_amplitude",
         .type = ValueType::Number,
         .help = "domain warp: the texture is n(p + A w(p)), w two fBm Perlin noises; A in lattice cells of octave 0 "
                 "(0: no warp)",
         .default_text = "0",
         .min = 0,
         .max = 1e6,
         .units = "cells"});
    k.bind(&S::warp_frequency_x, &S::warp_frequency_y,
           {.name = "warp_frequency",
            .type = ValueType::Vector,
            .help = "domain warp: lattice cells of w across the texture at its octave 0, F or Fx,Fy (needs "
                    "warp_amplitude); default: frequency",
            .min = 1e-6,
            .max = kMaxCellsAcross,
            .max_len = 2,
            .pad = job::kRepeatLast,
            .units = "cells"});
    k.bind(&S::warp_octaves,
           {.name = "warp_octaves",
            .type = ValueType::Int,
            .help = "domain warp: octaves of w, with the noise's lacunarity and gain (needs warp_amplitude)",
            .default_text = "1",
            .min = 1,
            .max = shader::NOISE_MAX_WARP_OCTAVES});
    k.bind(&S::curl,
           {.name = "curl",
            .type = ValueType::Bool,
            .help = "write channels X, Y = (dn/dv, -dn/du), the 2D curl of the noise n per unit texture coordinate: a "
                    "divergence-free field (a smooth n: basis perlin or value, fractal fbm)",
            .default_text = "false"});
    return k;
  }();
  return keys;
}

Baker noise_baker() {
  job::KindSchema schema;
  schema.kind = "noise";
  schema.summary =
      "improved Perlin noise (Perlin 2002), value and cellular noise: fBm, turbulence or ridged, tileable, warped, "
      "curl, with analytic derivatives";
  schema.keys = noise_keys().defs();
  schema.validate = validate_noise;
  Baker b;
  b.schema = schema;
  b.prepare = [](const job::Entry& e, const PlanInputs& in) {
    NoisePlan noise = plan_noise(in.device, noise_settings(e));
    BakePlan plan;
    plan.result = noise.shape;
    plan.phases = {noise.buffers};
    bind_run(
        plan, e, std::move(noise),
        +[](gpu::Context& ctx, const job::Entry&, const NoisePlan& p, const BakeInputs&, const Log&) {
          return run_noise(ctx, p);
        });
    return plan;
  };
  b.signed_data = [](const job::Entry& e) { return noise_settings(e).normalize != Normalize::Unit; };
  return b;
}

}  // namespace kiln::bakers
