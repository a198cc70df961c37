// Improved Perlin noise (Perlin 2002) and its analytic gradient, the lattice coordinates and the
// octaves' fractal sums, shared by the noise kernels (noise.comp: Perlin noise over rows of
// texels; noise_field.comp: value, cellular and warped noise at any lattice point;
// docs/CONVENTIONS.md, Noise). Callers supply lattice cells already reduced to 0..255 by the
// tiling period, so the hash is Perlin's P[P[P[X] + Y] + Z] on the doubled table.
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

// The position of texel centre t = 2i+1 along one axis as an integer cell plus a fraction in [0,1).
// precise: the two-sum below must not be reassociated.
void texel_coordinate(float t, float hi, float lo, float frac0, float cell0, out float cell, out float f) {
  precise float p_hi = t * hi;               // exact by construction of hi
  precise float c_hi = floor(p_hi);
  precise float f_hi = p_hi - c_hi;          // exact
  precise float a = t * lo + frac0;          // small
  precise float s = f_hi + a;
  precise float bb = s - f_hi;
  precise float err = (f_hi - (s - bb)) + (a - bb);  // s + err == f_hi + a exactly
  precise float c = floor(s);
  precise float r = (s - c) + err;
  // err can carry r just outside [0,1): renormalise.
  if (r < 0.0) { r += 1.0; c -= 1.0; }
  if (r >= 1.0) { r -= 1.0; c += 1.0; }
  cell = c_hi + c + cell0;
  f = r;
}

// One cell of Perlin's noise: the trilinear blend of the corners' gradient dots, from the
// gradient indices of the corners at z (low: (0,0), (1,0), (0,1), (1,1)) and at z + 1 (high), the
// fractions f, their fades s and the fades' derivatives ds. Returns n and, with `gradient`, its
// x and y derivatives in lattice units; `flat_slice` (z fraction 0) skips the z + 1 corners, whose weight
// is exactly 0.
vec3 perlin_blend(ivec4 low, ivec4 high, vec3 f, vec3 s, vec2 ds, bool gradient, bool flat_slice) {
  float fx = f.x, fy = f.y, fz = f.z, u = s.x, v = s.y, w = s.z;
  float z1 = fz - 1.0, x1 = fx - 1.0, y1 = fy - 1.0;
  int h000 = low.x, h100 = low.y, h010 = low.z, h110 = low.w;
  int h001 = high.x, h101 = high.y, h011 = high.z, h111 = high.w;
  float d000 = perlin_grad(h000, fx, fy, fz), d100 = perlin_grad(h100, x1, fy, fz);
  float d010 = perlin_grad(h010, fx, y1, fz), d110 = perlin_grad(h110, x1, y1, fz);
  float n = lerp_p(v, lerp_p(u, d000, d100), lerp_p(u, d010, d110));
  float d001 = 0.0, d101 = 0.0, d011 = 0.0, d111 = 0.0;
  if (!flat_slice) {
    d001 = perlin_grad(h001, fx, fy, z1), d101 = perlin_grad(h101, x1, fy, z1);
    d011 = perlin_grad(h011, fx, y1, z1), d111 = perlin_grad(h111, x1, y1, z1);
    n = lerp_p(w, n, lerp_p(v, lerp_p(u, d001, d101), lerp_p(u, d011, d111)));
  }
  vec2 dn = vec2(0.0);
  if (gradient) {
    // d/dx of the trilinear blend: the blended gradients plus S'(fx) times the blended x-steps.
    vec3 g = mix(mix(perlin_gradient(h000), perlin_gradient(h100), u),
                 mix(perlin_gradient(h010), perlin_gradient(h110), u), v);
    float sx = mix(d100 - d000, d110 - d010, v);
    float sy = mix(d010 - d000, d110 - d100, u);
    if (!flat_slice) {
      g = mix(g, mix(mix(perlin_gradient(h001), perlin_gradient(h101), u),
                     mix(perlin_gradient(h011), perlin_gradient(h111), u), v), w);
      sx = mix(sx, mix(d101 - d001, d111 - d011, v), w);
      sy = mix(sy, mix(d011 - d001, d111 - d101, u), w);
    }
    dn = vec2(g.x + ds.x * sx, g.y + ds.y * sy);
  }
  return vec3(n, dn);
}

// Adds one octave (amplitude amp, value and gradient nd) to a fractal sum (FRACTAL_*).
void fractal_add(int fractal, float amp, vec3 nd, inout float value, inout vec2 deriv) {
  float n = nd.x;
  vec2 dn = nd.yz;
  if (fractal == FRACTAL_FBM) {
    value += amp * n;
    deriv += amp * dn;
  } else if (fractal == FRACTAL_TURBULENCE) {
    value += amp * abs(n);
    deriv += amp * sign(n) * dn;
  } else {
    float ridge = 1.0 - abs(n);
    value += amp * ridge * ridge;
    deriv += amp * (-2.0 * ridge * sign(n)) * dn;
  }
}

#endif
