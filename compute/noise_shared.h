// The noise kernels' contract with the host (compute/noise.comp, noise_field.comp;
// src/kiln/bakers/noise/: math.cpp prepares the octaves and corner tables, run.cpp dispatches).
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

// The lattice function (key `basis`).
const int BASIS_PERLIN = 0;    // gradients (Perlin 2002)
const int BASIS_VALUE = 1;     // corner values, the same lattice and fade
const int BASIS_CELLULAR = 2;  // one feature point per cell (Worley 1996)

// What cellular noise returns (key `cellular`): distances to the nearest feature points, or the
// nearest point's cell value in [-1, 1].
const int CELLULAR_F1 = 0;
const int CELLULAR_F2 = 1;
const int CELLULAR_F2_MINUS_F1 = 2;
const int CELLULAR_CELL = 3;

// The feature-point distance (key `distance`).
const int DISTANCE_EUCLIDEAN = 0;
const int DISTANCE_MANHATTAN = 1;
const int DISTANCE_CHEBYSHEV = 2;

// Specialisation constants (noise.comp uses the first five, noise_field.comp all).
const int NOISE_SPEC_FRACTAL = 0;
const int NOISE_SPEC_DERIVATIVES = 1;
const int NOISE_SPEC_TILEABLE = 2;
const int NOISE_SPEC_FLAT_SLICE = 3;
const int NOISE_SPEC_CURL = 4;  // write (dn/dv, -dn/du) instead of n (and its derivatives)
const int NOISE_SPEC_BASIS = 5;
const int NOISE_SPEC_CELLULAR = 6;
const int NOISE_SPEC_DISTANCE = 7;
const int NOISE_SPEC_WARP = 8;

const int NOISE_MAX_WARP_OCTAVES = 16;  // per component of the warp

// One octave, prepared on the host in double precision: each texel coordinate is an exact
// integer lattice origin plus a small float fraction, so accuracy does not depend on the origin.
struct NoiseOctave {
  vec4 origin;  // x, y, z fraction of the lattice origin in [0, 1); amplitude
  vec4 step;    // half the lattice step per texel, split hi + lo so (2i+1) hi is exact: x hi, x lo, y hi, y lo
  vec4 cell;    // lattice origin cells (already reduced by the period): x, y, z; unused
  vec4 period;  // tiling period in cells: x, y, z; unused
  vec4 scale;   // cells per unit texture coordinate: du, dv (for derivatives); lacunarity^k; unused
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

// noise_field.comp: one texel per invocation at any lattice point, for value and cellular noise
// and for domain-warped noise of any basis. Its corner table (NOISE_TABLE_WORDS words per octave)
// holds for table cell (x, y) at the octave's slice cell Z the bytes h(Z), h(Z + 1), P[h ^ 0x55]
// and P[h ^ 0xAA], h = P[P[P[x] + y] + Z] (Perlin's hash): the gradient index (h & 15) or corner
// value ((2h - 255) / 255) at Z and Z + 1, and the feature point's offsets in the cell.
struct NoiseFieldPush {
  NoisePush band;         // as noise.comp's
  int warp_octave_count;  // per component: octaves 0.. (x) and NOISE_MAX_WARP_OCTAVES.. (y) of the warp block
  float warp_amplitude;   // lattice cells of octave 0 per unit of the warp noise
  float jitter;           // cellular: the feature points' spread in their cells, 0..1
  int pad0, pad1, pad2;
};

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::NoiseOctave) == 80 && sizeof(kiln::shader::NoiseOctaves) == 80 * 32);
static_assert(sizeof(kiln::shader::NoisePush) == 24);
static_assert(sizeof(kiln::shader::NoiseFieldPush) == 48);
#endif

#endif
