// Reaction terms of the reaction-diffusion models (docs/CONVENTIONS.md, Reaction-diffusion), on 4
// cells at once, shared by the explicit step (rd.comp) and the split reaction step (rd_react.comp).
//   linear:      dC/dt = ... - b C + R
//   gray-scott:  dU/dt = ... - U V^2 + F (1 - U),  dV/dt = ... + U V^2 - (F + k) V
//   turing:      dU/dt = ... + s (alpha - U V),   dV/dt = ... + s (U V - V - beta),
//                beta a per-cell field: Turk's spots (SIGGRAPH 1991); V is kept >= 0 as he does
#ifndef KILN_RD_GLSL
#define KILN_RD_GLSL
#include "rd_shared.h"

const float SMALLEST_NORMAL = 1.17549435e-38;

// The reaction's coefficients at 4 cells: the model's rates, with any that have a plane read from it.
struct Coefficients {
  vec4 decay, source;      // linear
  vec4 feed, kill;         // gray-scott
  vec4 scale, alpha, beta; // turing
};
Coefficients coefficients(int model, samplerBuffer fields, int at, RdRates rates, int used, int plane) {
  Coefficients c;
  c.decay = vec4(rates.decay);
  vec4 rate = (used & (1 << FIELD_RATE)) != 0 ? texelFetch(fields, FIELD_RATE * plane + at) : vec4(0.0);
  c.source = (used & (1 << FIELD_RATE)) != 0 ? rate : vec4(rates.source);
  c.feed = (used & (1 << FIELD_RATE)) != 0 ? rate : vec4(rates.feed);
  c.kill = (used & (1 << FIELD_KILL)) != 0 ? texelFetch(fields, FIELD_KILL * plane + at) : vec4(rates.kill);
  c.scale = vec4(rates.scale);
  c.alpha = vec4(rates.alpha);
  c.beta = (used & (1 << FIELD_BETA)) != 0 ? texelFetch(fields, FIELD_BETA * plane + at) : vec4(0.0);
  return c;
}

void reaction(int model, Coefficients k, vec4 u, vec4 v, out vec4 du, out vec4 dv) {
  if (model == MODEL_LINEAR) {
    du = -k.decay * u + k.source;
    dv = vec4(0.0);
  } else if (model == MODEL_TURING) {
    vec4 uv = u * v;
    du = k.scale * (k.alpha - uv);
    dv = k.scale * (uv - v - k.beta);
  } else {
    vec4 uvv = u * v * v;
    du = -uvv + k.feed * (1.0 - u);
    dv = uvv - (k.feed + k.kill) * v;
  }
}

// Decaying fields sink into subnormals, several times slower on CPUs: they are stored as 0.
vec4 flushed(vec4 v) { return mix(v, vec4(0.0), lessThan(abs(v), vec4(SMALLEST_NORMAL))); }

// True where every live lane lies in [lo, hi]; NaN fails both comparisons.
bool in_bounds(vec4 v, bvec4 live, float lo, float hi) {
  bvec4 ok = bvec4(uvec4(greaterThanEqual(v, vec4(lo))) & uvec4(lessThanEqual(v, vec4(hi))));
  return all(bvec4(uvec4(ok) | uvec4(not(live))));
}

#endif
