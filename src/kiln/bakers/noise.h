#pragma once
// The noise baker: improved Perlin noise (SPEC section 1) on a 2D slice of 3D noise, tileable,
// with fBm / turbulence / ridged octaves and analytic derivatives. Kernel: compute/noise.comp.
#include <array>
#include <cstdint>
#include <vector>

#include "kiln/bakers/baker.h"

namespace kiln::bakers {

enum class Fractal { Fbm = 0, Turbulence = 1, Ridged = 2 };
enum class Normalize { None, Amplitude, Unit };

struct NoiseSettings {
  int width = 512, height = 512;            // texels
  double frequency_x = 4, frequency_y = 4;  // lattice cells across the texture at octave 0
  double origin[3] = {0, 0, 0};             // lattice coordinates of the texture's corner (u=v=0)
  int octaves = 1;
  double lacunarity = 2.0;  // frequency ratio between octaves
  double gain = 0.5;        // amplitude ratio between octaves
  Fractal fractal = Fractal::Fbm;
  bool tileable = false;
  std::array<int, 256> permutation{};
  bool derivatives = false;
  Normalize normalize = Normalize::None;
};

// Perlin's published permutation (Perlin 2002, ImprovedNoise.java).
const std::array<int, 256>& reference_permutation();
// A seeded permutation: Fisher-Yates over 0..255 driven by SplitMix64(seed); see docs/CONVENTIONS.md.
std::array<int, 256> seeded_permutation(std::uint64_t seed);

// Lattice offset added to octave k (zero for octave 0), so octaves' lattices do not line up.
std::array<double, 3> octave_offset(int k);

// One octave as the kernel reads it (std430 layout of `Octave` in compute/noise.comp).
struct OctaveParams {
  float origin[4];  // x, y, z fraction of the lattice origin; amplitude
  float step[4];    // half step per texel, x hi, x lo, y hi, y lo
  float cell[4];    // lattice origin cells x, y, z (reduced by the period)
  float period[4];  // x, y, z periods in cells
  float scale[4];   // cells per unit texture coordinate u, v
};
static_assert(sizeof(OctaveParams) == 80);

// Splits every octave's texel coordinates into exact integer cells plus float fractions.
// Throws (exit 5) when an octave has more cells across than float32 can index.
std::vector<OctaveParams> prepare_octaves(const NoiseSettings& s);

inline constexpr int kMaxOctaves = 32;

// Perlin's corner hashes P[P[P[X] + Y] + Z] & 15 of every lattice cell (X, Y) in 0..255 at each
// octave's slice cells Z (low nibble) and Z + 1 (high nibble), a byte per corner; word X + 256 Y
// packs the bytes of the cell's four corners (X,Y), (X+1,Y), (X,Y+1), (X+1,Y+1), "+1" wrapping
// by the octave's period: the table compute/noise.comp reads.
std::vector<std::uint32_t> lattice_hashes(const std::array<int, 256>& perm, const std::vector<OctaveParams>& octaves);

// True when every octave's slice lies on a lattice plane (z fraction 0): the kernel then skips
// the corners at Z + 1, whose weight is exactly 0.
bool flat_slice(const std::vector<OctaveParams>& octaves);

// Output scale and bias for the normalisation option.
std::pair<float, float> normalization(const NoiseSettings& s);

NoiseSettings noise_settings(const job::Entry& e);
Baker noise_baker();

// Device memory a bake needs (tables and the result), for the budget check before any bake.
std::uint64_t noise_device_bytes(const NoiseSettings& s);

// Bakes on the device; the image has channels Y (and dYdu, dYdv with derivatives).
TaskResult bake_noise(gpu::Context& ctx, const NoiseSettings& s);

}  // namespace kiln::bakers
