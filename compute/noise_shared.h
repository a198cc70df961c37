// The noise kernel's contract with the host (compute/noise.comp, src/kiln/bakers/noise.cpp).
#ifndef KILN_NOISE_SHARED_H
#define KILN_NOISE_SHARED_H
#include "shared.h"

KILN_SHADER_BEGIN

const int NOISE_GROUP_SIZE = 64;      // invocations per workgroup (x)
const int NOISE_TEXELS = 8;           // texels per invocation in each row, NOISE_GROUP_SIZE apart
const int NOISE_ROWS = 4;             // rows per invocation
const int NOISE_MAX_OCTAVES = 32;     // the octave table's length
const int NOISE_TABLE_WORDS = 65536;  // corner-hash words per octave: 256 x 256 cells

// How octaves combine (key `fractal`).
const int FRACTAL_FBM = 0;         // sum of amplitude * n
const int FRACTAL_TURBULENCE = 1;  // sum of amplitude * |n|
const int FRACTAL_RIDGED = 2;      // sum of amplitude * (1 - |n|)^2

// Specialisation constants.
const int NOISE_SPEC_FRACTAL = 0;
const int NOISE_SPEC_DERIVATIVES = 1;
const int NOISE_SPEC_TILEABLE = 2;
const int NOISE_SPEC_FLAT_SLICE = 3;

// One octave, prepared on the host in double precision: each texel coordinate is an exact
// integer lattice origin plus a small float fraction, so accuracy does not depend on the origin.
struct NoiseOctave {
  vec4 origin;  // x, y, z fraction of the lattice origin in [0, 1); amplitude
  vec4 step;    // half the lattice step per texel, split hi + lo so (2i+1) hi is exact: x hi, x lo, y hi, y lo
  vec4 cell;    // lattice origin cells (already reduced by the period): x, y, z; unused
  vec4 period;  // tiling period in cells: x, y, z; unused
  vec4 scale;   // cells per unit texture coordinate: du, dv (for derivatives); unused
};

// The uniform block (std140): every octave's parameters.
struct NoiseOctaves {
  NoiseOctave octave[NOISE_MAX_OCTAVES];
};

struct NoisePush {
  int width;  // texels per row
  int row0;   // first row of this band
  int rows;   // rows in this band
  int octave_count;
  float value_scale;  // normalisation: out = value * scale + bias
  float value_bias;
};

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::NoiseOctave) == 80 && sizeof(kiln::shader::NoiseOctaves) == 80 * 32);
static_assert(sizeof(kiln::shader::NoisePush) == 24);
#endif

#endif
