#pragma once
// The noise baker: improved Perlin noise (Perlin 2002) on a 2D slice of 3D noise, value noise on
// the same lattice and cellular noise (Worley 1996) on its cells, tileable, with fBm / turbulence /
// ridged octaves, domain warping, curl and analytic derivatives (docs/CONVENTIONS.md, Noise).
// Kernels: compute/noise.comp (Perlin noise, unwarped) and compute/noise_field.comp (the rest);
// their contract with the host: compute/noise_shared.h.
#include <array>
#include <cstdint>
#include <vector>

#include "compute/noise_shared.h"
#include "kiln/bakers/baker.h"
#include "kiln/core/enum_table.h"

namespace kiln::bakers {

// Key `fractal`: the words and the kernel's FRACTAL_* values.
const EnumTable<int>& fractals();

enum class Normalize { None, Amplitude, Unit };
const EnumTable<Normalize>& normalizations();

// Keys `basis`, `cellular` and `distance`: the words and the kernels' BASIS_*, CELLULAR_*,
// DISTANCE_* values.
const EnumTable<int>& noise_bases();
const EnumTable<int>& cellular_outputs();
const EnumTable<int>& cellular_distances();

// Perlin's published permutation (Perlin 2002, ImprovedNoise.java).
const std::array<int, 256>& reference_permutation();

struct NoiseSettings {
  int width = 512, height = 512;             // texels
  double frequency_x = 4, frequency_y = 4;   // lattice cells across the texture at octave 0
  std::array<double, 3> origin = {0, 0, 0};  // lattice coordinates of the texture's corner (u=v=0)
  int octaves = 1;
  double lacunarity = 2.0;  // frequency ratio between octaves
  double gain = 0.5;        // amplitude ratio between octaves
  int fractal = shader::FRACTAL_FBM;
  bool tileable = false;
  std::array<int, 256> permutation = reference_permutation();
  bool derivatives = false;
  Normalize normalize = Normalize::None;
  int basis = shader::BASIS_PERLIN;
  int cellular = shader::CELLULAR_F1;  // basis cellular: what it returns
  int distance = shader::DISTANCE_EUCLIDEAN;
  double jitter = 1.0;  // basis cellular: 0 (points at cell centres) .. 1
  // Domain warp: the texture is n(p + warp_amplitude w(p)), w two fBm Perlin noises of their own
  // frequency and octaves (lacunarity, gain, origin and permutation the noise's); 0 is off.
  double warp_amplitude = 0;  // octave 0's lattice cells
  double warp_frequency_x = 4, warp_frequency_y = 4;
  int warp_octaves = 1;
  bool curl = false;  // write (dn/dv, -dn/du) as X, Y instead of n

  // Whether noise.comp bakes it (unwarped Perlin noise), else noise_field.comp.
  bool perlin_rows() const { return basis == shader::BASIS_PERLIN && warp_amplitude == 0; }
  // Whether the texture has a gradient a bump map can take (not cell values, not a curl).
  bool smooth_height() const {
    return !curl && !(basis == shader::BASIS_CELLULAR && cellular == shader::CELLULAR_CELL);
  }
};

// The settings of the warp's x (component 0) or y (1) noise: its frequency and octaves, its origin
// the noise's scaled by warp_frequency / frequency (w is a function of the noise's lattice point),
// the slice moved to its own hash plane (z + 101, z + 211 cells).
NoiseSettings warp_component(const NoiseSettings& s, int component);

// A seeded permutation: Fisher-Yates over 0..255 driven by SplitMix64(seed); see docs/CONVENTIONS.md.
std::array<int, 256> seeded_permutation(std::uint64_t seed);

// Lattice offset added to octave k (zero for octave 0), so octaves' lattices do not line up.
std::array<double, 3> octave_offset(int k);

// Splits every octave's texel coordinates into exact integer cells plus float fractions.
// Throws (exit 5) when an octave has more cells across than float32 can index.
std::vector<shader::NoiseOctave> prepare_octaves(const NoiseSettings& s);

// Perlin's corner hashes P[P[P[X] + Y] + Z] & 15 of every lattice cell (X, Y) in 0..255 at each
// octave's slice cells Z (low nibble) and Z + 1 (high nibble), a byte per corner; word X + 256 Y
// packs the bytes of the cell's four corners (X,Y), (X+1,Y), (X,Y+1), (X+1,Y+1), "+1" wrapping
// by the octave's period: the table compute/noise.comp reads.
std::vector<std::uint32_t> lattice_hashes(const std::array<int, 256>& perm,
                                          const std::vector<shader::NoiseOctave>& octaves);

// noise_field.comp's corner table (compute/noise_shared.h): per octave, for each table cell the
// bytes h(Z), h(Z + 1), P[h ^ 0x55], P[h ^ 0xAA] of Perlin's hash h = P[P[P[x] + y] + Z].
std::vector<std::uint32_t> cell_hashes(const std::array<int, 256>& perm,
                                       const std::vector<shader::NoiseOctave>& octaves);

// True when every octave's slice lies on a lattice plane (z fraction 0): the kernel then skips
// the corners at Z + 1, whose weight is exactly 0.
bool flat_slice(const std::vector<shader::NoiseOctave>& octaves);

// Output scale and bias for the normalisation option.
std::pair<float, float> normalization(const NoiseSettings& s);

// The kind's keys, each bound to its member of the settings.
const job::SettingsKeys<NoiseSettings>& noise_keys();
// An entry's settings (warp_frequency: the noise's own where not given).
NoiseSettings noise_settings(const job::Entry& e);
Baker noise_baker();

// A noise bake's plan: the octave table, the corner hashes and the result's bands.
struct NoisePlan {
  NoiseSettings settings;
  ImageShape shape;  // Y, and dYdu, dYdv with derivatives
  gpu::BufferList buffers;
  gpu::BufferList::Id octaves = 0, lattice = 0, warp = 0;  // warp: noise_field.comp only
};
NoisePlan plan_noise(const gpu::DeviceProfile& device, const NoiseSettings& s);
TaskResult run_noise(gpu::Context& ctx, const NoisePlan& plan);

// Plans and bakes on the device.
TaskResult bake_noise(gpu::Context& ctx, const NoiseSettings& s);

}  // namespace kiln::bakers
