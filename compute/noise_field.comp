#version 450
// Bakes one band of rows of value, cellular or domain-warped noise, one texel per invocation, at
// any lattice point (so that a warp can move it): the same octaves, fractal sums, tiling and
// analytic derivatives as noise.comp's Perlin noise (docs/CONVENTIONS.md, Noise).
#extension GL_GOOGLE_include_directive : require
#include "noise_shared.h"
#include "perlin.glsl"

layout(local_size_x = NOISE_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = NOISE_SPEC_FRACTAL) const int FRACTAL = FRACTAL_FBM;
layout(constant_id = NOISE_SPEC_DERIVATIVES) const bool DERIVATIVES = false;
layout(constant_id = NOISE_SPEC_TILEABLE) const bool TILEABLE = false;
layout(constant_id = NOISE_SPEC_CURL) const bool CURL = false;
layout(constant_id = NOISE_SPEC_BASIS) const int BASIS = BASIS_VALUE;
layout(constant_id = NOISE_SPEC_CELLULAR) const int CELLULAR = CELLULAR_F1;
layout(constant_id = NOISE_SPEC_DISTANCE) const int DISTANCE = DISTANCE_EUCLIDEAN;
layout(constant_id = NOISE_SPEC_WARP) const bool WARP = false;
const bool GRADIENT = DERIVATIVES || CURL;

layout(std140, binding = 0) uniform Octaves { NoiseOctaves octaves; };
layout(std140, binding = 1) uniform WarpOctaves { NoiseOctaves warp; };  // x: 0.., y: NOISE_MAX_WARP_OCTAVES..
// NOISE_TABLE_WORDS words per octave (noise_shared.h): the noise's octaves, then the warp's x and y.
layout(binding = 2) uniform utextureBuffer corners;
layout(std430, binding = 3) writeonly buffer Band { float texels[]; };

layout(push_constant) uniform Push { NoiseFieldPush pc; };

// The corner-table index of lattice cell c on one axis: c wrapped by the period when tiled (any
// c: a warp can carry a point any number of periods away), then 0..255 as the hash takes it.
int table_axis(float c, float period) {
  if (TILEABLE) {
    c -= period * floor(c / period);
    c = c >= period ? c - period : (c < 0.0 ? c + period : c);
  }
  return int(c) & 255;
}

uint corner(int table, vec2 cell, vec4 period) {
  return texelFetch(corners, table + table_axis(cell.x, period.x) + 256 * table_axis(cell.y, period.y)).x;
}

// Perlin's noise at lattice point cell + f (f.z the slice's fraction): n and its gradient in
// lattice units, from the table's gradient indices.
vec3 perlin_at(int table, vec2 cell, vec3 f, vec4 period) {
  uint c00 = corner(table, cell, period), c10 = corner(table, cell + vec2(1.0, 0.0), period);
  uint c01 = corner(table, cell + vec2(0.0, 1.0), period), c11 = corner(table, cell + vec2(1.0), period);
  ivec4 low = ivec4(c00 & 15u, c10 & 15u, c01 & 15u, c11 & 15u);
  ivec4 high = ivec4((c00 >> 8) & 15u, (c10 >> 8) & 15u, (c01 >> 8) & 15u, (c11 >> 8) & 15u);
  vec3 s = vec3(fade(f.x), fade(f.y), fade(f.z));
  vec2 ds = GRADIENT ? vec2(fade_derivative(f.x), fade_derivative(f.y)) : vec2(0.0);
  return perlin_blend(low, high, f, s, ds, GRADIENT, false);
}

// A hash byte h (the low byte of each word) as a value in [-1, 1]: (2h - 255) / 255, one rounding.
vec4 corner_value(uvec4 word) { return vec4(ivec4(word & 255u) * 2 - 255) / 255.0; }

// Value noise: the corners' values blended by the same fades.
vec3 value_at(int table, vec2 cell, vec3 f, vec4 period) {
  uint c00 = corner(table, cell, period), c10 = corner(table, cell + vec2(1.0, 0.0), period);
  uint c01 = corner(table, cell + vec2(0.0, 1.0), period), c11 = corner(table, cell + vec2(1.0), period);
  vec4 low = corner_value(uvec4(c00, c10, c01, c11));
  vec4 high = corner_value(uvec4(c00, c10, c01, c11) >> 8);
  float u = fade(f.x), v = fade(f.y), w = fade(f.z);
  vec4 c = mix(low, high, w);  // the corners (0,0), (1,0), (0,1), (1,1) at the slice
  float n = mix(mix(c.x, c.y, u), mix(c.z, c.w, u), v);
  vec2 dn = vec2(0.0);
  if (GRADIENT)
    dn = vec2(fade_derivative(f.x) * mix(c.y - c.x, c.w - c.z, v), fade_derivative(f.y) * mix(c.z - c.x, c.w - c.y, u));
  return vec3(n, dn);
}

float distance_of(vec2 r) {
  r = abs(r);
  if (DISTANCE == DISTANCE_MANHATTAN) return r.x + r.y;
  if (DISTANCE == DISTANCE_CHEBYSHEV) return max(r.x, r.y);
  return length(r);
}

// The gradient of distance_of(p - q) in p: across a tie (chebyshev's diagonals) the x axis wins.
vec2 distance_gradient(vec2 r, float d) {
  if (d == 0.0) return vec2(0.0);
  if (DISTANCE == DISTANCE_MANHATTAN) return sign(r);
  if (DISTANCE == DISTANCE_CHEBYSHEV) return abs(r.x) >= abs(r.y) ? vec2(sign(r.x), 0.0) : vec2(0.0, sign(r.y));
  return r / d;
}

// Cellular noise at lattice point cell + f of the slice: F1, F2, F2 - F1 or the nearest point's
// cell value, with the gradient of the distances. Each cell's feature point is at
// 0.5 + jitter (o - 0.5) in it, o from the table's bytes 2 and 3. The 3x3 block around p, then
// the 16 cells two away where their nearest possible point could still be among the two
// nearest; none further away can be (docs/CONVENTIONS.md: F2 < 2 <= their distance, any jitter).
vec3 cellular_at(int table, vec2 cell, vec2 f, vec4 period) {
  float d1 = 1e30, d2 = 1e30;
  vec2 r1 = vec2(0.0), r2 = vec2(0.0);
  uint nearest = 0u;
  for (int ring = 1; ring <= 2; ++ring)
    for (int dy = -ring; dy <= ring; ++dy)
      for (int dx = -ring; dx <= ring; ++dx) {
        vec2 d = vec2(dx, dy);
        if (ring == 2) {
          if (max(abs(dx), abs(dy)) < 2) continue;
          vec2 gap = max(vec2(0.0), max(d - f, f - d - 1.0));
          float bound = CELLULAR == CELLULAR_F1 || CELLULAR == CELLULAR_CELL ? d1 : d2;
          if (distance_of(gap) >= bound) continue;
        }
        uint word = corner(table, cell + d, period);
        vec2 o = (vec2((word >> 16) & 255u, word >> 24) + 0.5) / 256.0 - 0.5;
        vec2 r = f - (d + 0.5 + pc.jitter * o);
        float dist = distance_of(r);
        if (dist < d1) {
          d2 = d1, r2 = r1, d1 = dist, r1 = r, nearest = word;
        } else if (dist < d2) {
          d2 = dist, r2 = r;
        }
      }
  if (CELLULAR == CELLULAR_CELL) return vec3(corner_value(uvec4(nearest)).x, 0.0, 0.0);
  vec2 g1 = GRADIENT ? distance_gradient(r1, d1) : vec2(0.0), g2 = GRADIENT ? distance_gradient(r2, d2) : vec2(0.0);
  if (CELLULAR == CELLULAR_F1) return vec3(d1, g1);
  if (CELLULAR == CELLULAR_F2) return vec3(d2, g2);
  return vec3(d2 - d1, g2 - g1);
}

// Texel (tx, ty) = (2i + 1, 2j + 1) of one octave as an integer cell and a fraction per axis.
void octave_point(NoiseOctave o, float tx, float ty, out vec2 cell, out vec2 f) {
  texel_coordinate(tx, o.step.x, o.step.y, o.origin.x, o.cell.x, cell.x, f.x);
  texel_coordinate(ty, o.step.z, o.step.w, o.origin.y, o.cell.y, cell.y, f.y);
}

void main() {
  int i = int(gl_GlobalInvocationID.x), jb = int(gl_GlobalInvocationID.y);
  if (i >= pc.band.width || jb >= pc.band.rows) return;
  float tx = float(2 * i + 1), ty = float(2 * (pc.band.row0 + jb) + 1);

  // The warp's displacement A w in octave 0's lattice cells, and its derivatives per unit texture
  // coordinate (columns d/du, d/dv; rows the x and y displacement).
  vec2 shift = vec2(0.0);
  mat2 dshift = mat2(0.0);
  if (WARP) {
    for (int c = 0; c < 2; ++c) {
      vec3 w = vec3(0.0);
      for (int k = 0; k < pc.warp_octave_count; ++k) {
        NoiseOctave o = warp.octave[c * NOISE_MAX_WARP_OCTAVES + k];
        vec2 cell, f;
        octave_point(o, tx, ty, cell, f);
        int table = (pc.band.octave_count + c * pc.warp_octave_count + k) * NOISE_TABLE_WORDS;
        vec3 nd = perlin_at(table, cell, vec3(f, o.origin.z), o.period);
        w += o.origin.w * vec3(nd.x, nd.yz * o.scale.xy);
      }
      shift[c] = pc.warp_amplitude * w.x;
      dshift[0][c] = pc.warp_amplitude * w.y;
      dshift[1][c] = pc.warp_amplitude * w.z;
    }
  }

  float value = 0.0;
  vec2 deriv = vec2(0.0);
  for (int k = 0; k < pc.band.octave_count; ++k) {
    NoiseOctave o = octaves.octave[k];
    vec2 cell, f;
    octave_point(o, tx, ty, cell, f);
    if (WARP) {  // octave k's lattice is lacunarity^k times octave 0's
      f += o.scale.z * shift;
      vec2 carry = floor(f);
      cell += carry;
      f -= carry;
    }
    int table = k * NOISE_TABLE_WORDS;
    vec3 nd = BASIS == BASIS_CELLULAR ? cellular_at(table, cell, f, o.period)
            : BASIS == BASIS_VALUE    ? value_at(table, cell, vec3(f, o.origin.z), o.period)
                                      : perlin_at(table, cell, vec3(f, o.origin.z), o.period);
    // Lattice units to texture coordinates: d(lattice point)/du = (scale.x, 0) + lacunarity^k dshift/du.
    vec2 g = nd.yz;
    vec2 per_uv = g * o.scale.xy;
    if (WARP) per_uv += o.scale.z * (g * dshift);
    fractal_add(FRACTAL, o.origin.w, vec3(nd.x, per_uv), value, deriv);
  }

  uint texel = uint(jb) * uint(pc.band.width) + uint(i);
  if (CURL) {
    texels[2u * texel] = deriv.y * pc.band.value_scale;
    texels[2u * texel + 1u] = -deriv.x * pc.band.value_scale;
  } else if (DERIVATIVES) {
    texels[3u * texel] = value * pc.band.value_scale + pc.band.value_bias;
    texels[3u * texel + 1u] = deriv.x * pc.band.value_scale;
    texels[3u * texel + 2u] = deriv.y * pc.band.value_scale;
  } else {
    texels[texel] = value * pc.band.value_scale + pc.band.value_bias;
  }
}
