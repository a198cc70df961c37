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

// x - p * floor(x / p) on integer-valued floats below 2^24: exact, and SIMD-friendly (integer % has
// no vector form on CPU drivers). The fix-ups cover a quotient rounded across an integer.
float floor_mod(float x, float p) {
  float r = x - p * floor(x / p);
  r = r < 0.0 ? r + p : r;
  return r >= p ? r - p : r;
}

// One lattice axis for a sample: the cell (reduced by the period, then to the 256-entry table) of
// the lower and upper corner.
ivec2 lattice_axis(float cell, float period) {
  float c0 = floor_mod(cell, period);
  float c1 = c0 + 1.0 >= period ? 0.0 : c0 + 1.0;
  if (period > 256.0) {
    c0 = floor_mod(c0, 256.0);
    c1 = floor_mod(c1, 256.0);
  }
  return ivec2(c0, c1);
}

#endif
