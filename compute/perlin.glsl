// Improved Perlin noise (Perlin 2002) and its analytic gradient, shared by every kernel that
// evaluates noise (docs/CONVENTIONS.md, Noise). The caller supplies lattice cells already reduced to 0..255 by
// the tiling period, so the hash is Perlin's P[P[P[X] + Y] + Z] on the doubled table.
#ifndef KILN_PERLIN_GLSL
#define KILN_PERLIN_GLSL

// Fade curve S(t) = 6t^5 - 15t^4 + 10t^3 and its derivative S'(t) = 30t^4 - 60t^3 + 30t^2.
// fma keeps the roundings few: the fade's error, times corner differences of up to ~3, is the
// largest term of the kernel's error budget.
// Centred on t = 1/2, where the curve is odd, S(1/2 + s) = 1/2 + s (15/8 - 5 s^2 + 6 s^4): every
// term is small against the 1/2 it is added to, so S carries about 1.2e-7 of error at any t (the
// form in t carries up to 2.5e-7 for fractions that are not short binary numbers).
float fade(float t) {
  float s = t - 0.5, s2 = s * s;
  return fma(s, fma(s2, fma(s2, 6.0, -5.0), 1.875), 0.5);
}
float fade_derivative(float t) { return 30.0 * t * t * fma(t, t - 2.0, 1.0); }

// Perlin's lerp a + t (b - a), with one rounding fewer.
float lerp_p(float t, float a, float b) { return fma(t, b - a, a); }

// The gradient Perlin's grad() selects from hash & 15 (12 cube-edge directions, 4 repeated).
vec3 perlin_gradient(int h) {
  h &= 15;
  float s1 = (h & 1) == 0 ? 1.0 : -1.0;
  float s2 = (h & 2) == 0 ? 1.0 : -1.0;
  vec3 g = vec3(0.0);
  if (h < 8) g.x = s1; else g.y = s1;
  if (h < 4) g.y = s2;
  else if (h == 12 || h == 14) g.x = s2;
  else g.z = s2;
  return g;
}

// Perlin's grad(): the dot of the gradient chosen by hash & 15 with (x, y, z), as he writes it.
// Signs flip through the sign bit; the terms are exact, so this equals the vector form's dot.
float perlin_grad(int h, float x, float y, float z) {
  float u = h < 8 ? x : y;
  float v = h < 4 ? y : (h == 12 || h == 14 ? x : z);
  uint su = uint(h & 1) << 31, sv = uint(h & 2) << 30;
  return uintBitsToFloat(floatBitsToUint(u) ^ su) + uintBitsToFloat(floatBitsToUint(v) ^ sv);
}

// One lattice axis of a sample: its cell reduced by the period, as an index into the 256-wide
// corner table. `cell` lies in [-1, 2 period] by construction (the origin cell is reduced on the
// host, and a tiled texture spans one period), so the wrap needs no division: integer % and /
// have no SIMD form on CPU drivers, compare-and-subtract does. Untiled, the period is 256.
// `.y` is 1 where the table's neighbour rule, (index + 1) & 255, is wrong: the last cell of a
// period above 256 that is not a multiple of 256, whose upper neighbour is cell 0.
ivec2 lattice_axis(float cell, float period, bool tiled) {
  int c = int(cell);
  if (!tiled) return ivec2(c & 255, 0);
  int p = int(period);
  c = c < 0 ? c + p : c;
  c = c >= p ? c - p : c;
  c = c >= p ? c - p : c;
  return ivec2(c & 255, (p > 256 && (p & 255) != 0 && c == p - 1) ? 1 : 0);
}

#endif
