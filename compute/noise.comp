#version 450
// Bakes one band of rows of a 2D slice of improved Perlin noise: fBm, turbulence or ridged, with
// optional analytic derivatives per unit of normalised texture coordinate (docs/CONVENTIONS.md, Noise).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "noise_shared.h"
#include "perlin.glsl"

layout(local_size_x = NOISE_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = NOISE_SPEC_FRACTAL) const int FRACTAL = FRACTAL_FBM;
layout(constant_id = NOISE_SPEC_DERIVATIVES) const bool DERIVATIVES = false;
layout(constant_id = NOISE_SPEC_TILEABLE) const bool TILEABLE = false;
// Every octave's slice lies on a lattice plane (z fraction 0, as for the default integer origin z):
// the corners at Z + 1 then have weight fade(0) = 0 exactly, so skipping them changes no bit.
layout(constant_id = NOISE_SPEC_FLAT_SLICE) const bool FLAT_SLICE = false;
// Write the curl (dn/dv, -dn/du) of the noise (DERIVATIVES is on) instead of n and its gradient.
layout(constant_id = NOISE_SPEC_CURL) const bool CURL = false;

// The corner hashes of every octave, precomputed on the host from the permutation. Word
// x + 256 y of octave k packs four bytes, for the cell's corners (x, y), (x+1, y), (x, y+1) and
// (x+1, y+1) in that order, "+1" being the next cell of the period. Each byte holds the gradient
// index (hash & 15) of the corner at the octave's slice cell Z in its low nibble and at Z + 1 in
// its high nibble. One load per sample instead of fourteen dependent permutation lookups; the
// hashes are Perlin's, bit for bit.
layout(std140, binding = 0) uniform Octaves { NoiseOctaves octaves; };
layout(binding = 1) uniform utextureBuffer lattice;  // NOISE_TABLE_WORDS words per octave
layout(std430, binding = 2) writeonly buffer Band { float texels[]; };

layout(push_constant) uniform Push { NoisePush pc; };

// The corner word of table cell (x, y) of the octave whose table starts at `base`, where the
// table's neighbours are wrong for this sample (rare: see lattice_axis) rebuilt from four loads.
uint corner_word(uint base, ivec2 X, ivec2 Y) {
  uint word = texelFetch(lattice, int(base) + X.x + 256 * Y.x).x;
  if ((X.y | Y.y) == 0) return word;
  int x1 = X.y != 0 ? 0 : (X.x + 1) & 255, y1 = Y.y != 0 ? 0 : (Y.x + 1) & 255;
  return (word & 0xffu) | (texelFetch(lattice, int(base) + x1 + 256 * Y.x).x & 0xffu) << 8 |
         (texelFetch(lattice, int(base) + X.x + 256 * y1).x & 0xffu) << 16 | (texelFetch(lattice, int(base) + x1 + 256 * y1).x & 0xffu) << 24;
}

// Each invocation bakes TEXELS texels in each of ROWS rows: columns a workgroup apart, so that a
// SIMD batch of invocations writes contiguous memory, and rows one after the other. On CPU drivers
// this pays the per-invocation overhead once per TEXELS x ROWS texels, the work that depends only
// on the column (the x part of every octave: an exact two-sum, the cell, the fade) once per ROWS
// texels, and the work that depends only on the row (y and z) once per TEXELS texels.
const int TEXELS = NOISE_TEXELS;
const int ROWS = NOISE_ROWS;
const int GROUP = NOISE_GROUP_SIZE;

// One octave's noise n at one texel, and with DERIVATIVES its gradient per unit texture
// coordinate, from the texel's x part (cell X, fraction fx, fade u and its derivative du) and
// y part (Y, fy, v, dv), and the fade w of the slice's z.
vec3 octave_sample(NoiseOctave o, uint base, ivec2 X, float fx, float u, float du, ivec2 Y, float fy, float v,
                   float dv, float w) {
  uint word = corner_word(base, X, Y);
  uint c00 = word & 0xffu, c10 = (word >> 8) & 0xffu, c01 = (word >> 16) & 0xffu, c11 = word >> 24;
  ivec4 low = ivec4(c00 & 15u, c10 & 15u, c01 & 15u, c11 & 15u);
  ivec4 high = ivec4(c00 >> 4, c10 >> 4, c01 >> 4, c11 >> 4);
  vec3 n = perlin_blend(low, high, vec3(fx, fy, o.origin.z), vec3(u, v, w), vec2(du, dv), DERIVATIVES, FLAT_SLICE);
  return vec3(n.x, n.yz * o.scale.xy);
}

void main() {
  int jb0 = int(gl_GlobalInvocationID.y) * ROWS;
  if (jb0 >= pc.rows) return;
  int first = int(gl_WorkGroupID.x) * GROUP * TEXELS + int(gl_LocalInvocationID.x);

  float value[ROWS * TEXELS];
  vec2 deriv[ROWS * TEXELS];
  [[unroll]] for (int t = 0; t < ROWS * TEXELS; ++t) {
    value[t] = 0.0;
    deriv[t] = vec2(0.0);
  }
  for (int k = 0; k < pc.octave_count; ++k) {
    NoiseOctave o = octaves.octave[k];
    uint base = uint(k) * uint(NOISE_TABLE_WORDS);
    float amp = o.origin.w;
    float w = fade(o.origin.z);  // the slice's share, the same for every texel
    // The columns' share, the same in every row.
    ivec2 X[TEXELS];
    float fx[TEXELS], u[TEXELS], du[TEXELS];
    [[unroll]] for (int r = 0; r < TEXELS; ++r) {
      float cx;
      texel_coordinate(float(2 * (first + GROUP * r) + 1), o.step.x, o.step.y, o.origin.x, o.cell.x, cx, fx[r]);
      X[r] = lattice_axis(cx, o.period.x, TILEABLE);
      u[r] = fade(fx[r]);
      du[r] = DERIVATIVES ? fade_derivative(fx[r]) : 0.0;
    }
    [[unroll]] for (int q = 0; q < ROWS; ++q) {
      // The row's share, the same for all of this invocation's texels in it. A row past the band
      // is computed (it is a valid position) and not stored.
      float cy, fy;
      texel_coordinate(float(2 * (pc.row0 + jb0 + q) + 1), o.step.z, o.step.w, o.origin.y, o.cell.y, cy, fy);
      ivec2 Y = lattice_axis(cy, o.period.y, TILEABLE);
      float v = fade(fy);
      float dv = DERIVATIVES ? fade_derivative(fy) : 0.0;
      [[unroll]] for (int r = 0; r < TEXELS; ++r) {
        vec3 nd = octave_sample(o, base, X[r], fx[r], u[r], du[r], Y, fy, v, dv, w);
        int t = q * TEXELS + r;
        fractal_add(FRACTAL, amp, nd, value[t], deriv[t]);
      }
    }
  }
  [[unroll]] for (int q = 0; q < ROWS; ++q) {
    int jb = jb0 + q;
    if (jb >= pc.rows) break;
    [[unroll]] for (int r = 0; r < TEXELS; ++r) {
      int i = first + GROUP * r;
      if (i >= pc.width) continue;
      int t = q * TEXELS + r;
      if (CURL) {
        uint at = (uint(jb) * uint(pc.width) + uint(i)) * 2u;
        texels[at] = deriv[t].y * pc.value_scale;
        texels[at + 1u] = -deriv[t].x * pc.value_scale;
        continue;
      }
      uint at = (uint(jb) * uint(pc.width) + uint(i)) * (DERIVATIVES ? 3u : 1u);
      texels[at] = value[t] * pc.value_scale + pc.value_bias;
      if (DERIVATIVES) {
        texels[at + 1u] = deriv[t].x * pc.value_scale;
        texels[at + 2u] = deriv[t].y * pc.value_scale;
      }
    }
  }
}
