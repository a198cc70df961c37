// The noise kind's keys, each bound to its member of the settings, with their help and the words of
// its enum keys; the settings an entry's keys come to; the checks across keys (float32's limits
// on the lattice and the warp among them), and the kind's registration.
#include <cmath>

#include "kiln/bakers/noise/math.h"
#include "kiln/bakers/noise/noise.h"
#include "kiln/bakers/noise/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

using job::ValueType;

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

const EnumTable<Normalize>& normalizations() {
  static const EnumTable<Normalize> table = {
      {"none", Normalize::None}, {"amplitude", Normalize::Amplitude}, {"unit", Normalize::Unit}};
  return table;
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
  b.prepare = prepare_noise;
  b.signed_data = [](const job::Entry& e) { return noise_settings(e).normalize != Normalize::Unit; };
  return b;
}

}  // namespace kiln::bakers
