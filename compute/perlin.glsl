// Improved Perlin noise (Perlin 2002) and its analytic gradient, shared by every kernel that
// evaluates noise. SPEC section 1. The caller supplies lattice cells already reduced to 0..255 by
// the tiling period, so the hash is Perlin's P[P[P[X] + Y] + Z] on the doubled table.
#ifndef KILN_PERLIN_GLSL
#define KILN_PERLIN_GLSL

// Fade curve S(t) = 6t^5 - 15t^4 + 10t^3 and its derivative S'(t) = 30t^4 - 60t^3 + 30t^2.
// fma keeps the roundings few: the fade's error, times corner differences of up to ~3, is the
// largest term of the kernel's error budget.
float fade(float t) { return (t * t) * (t * fma(t, fma(t, 6.0, -15.0), 10.0)); }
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

// One lattice axis of a sample: the table cells (0..255) of its lower and upper corner. `cell`
// lies in [-1, 2 period] by construction (the origin cell is reduced on the host, and a texture
// spans one period when tiled), so the period's wrap needs no division: integer % and / have no
// SIMD form on CPU drivers, compare-and-subtract does. Untiled, the period is the table's 256.
ivec2 lattice_axis(float cell, float period, bool tiled) {
  int c = int(cell);
  if (!tiled) return ivec2(c & 255, (c + 1) & 255);
  int p = int(period);
  c = c < 0 ? c + p : c;
  c = c >= p ? c - p : c;
  c = c >= p ? c - p : c;
  int c1 = c + 1 == p ? 0 : c + 1;
  return ivec2(c & 255, c1 & 255);
}

#endif
