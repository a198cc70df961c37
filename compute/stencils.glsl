// Finite-difference stencils for derivative maps, on a 12-sample window w[0..11] whose sample x
// (4..7) is the texel: each returns the derivative per texel step, normalised to unit gain (exact
// on a linear ramp). docs/CONVENTIONS.md: central differences err by (kh)^2/6, fourth-order ones by
// (kh)^4/30; at a non-periodic edge, one-sided stencils of the same order replace them.
#ifndef KILN_STENCILS_GLSL
#define KILN_STENCILS_GLSL

// Each is written as weighted differences from one sample, so that a flat window gives exactly 0.
float central2(float w[12], int x) { return 0.5 * (w[x + 1] - w[x - 1]); }
float central4(float w[12], int x) { return (8.0 * (w[x + 1] - w[x - 1]) - (w[x + 2] - w[x - 2])) / 12.0; }

// One-sided, second order: at the first sample (forward) and the last (backward).
float forward2(float w[12], int x) { return 0.5 * (4.0 * (w[x + 1] - w[x]) - (w[x + 2] - w[x])); }
float backward2(float w[12], int x) { return 0.5 * (4.0 * (w[x] - w[x - 1]) - (w[x] - w[x - 2])); }

// One-sided, fourth order: at the first sample, and at the second (one sample behind it).
// (-25, 48, -36, 16, -3) / 12 and (-3, -10, 18, -6, 1) / 12, and their mirror images.
float forward4_0(float w[12], int x) {
  float c = w[x];
  return (48.0 * (w[x + 1] - c) - 36.0 * (w[x + 2] - c) + 16.0 * (w[x + 3] - c) - 3.0 * (w[x + 4] - c)) / 12.0;
}
float forward4_1(float w[12], int x) {
  float c = w[x];
  return (-3.0 * (w[x - 1] - c) + 18.0 * (w[x + 1] - c) - 6.0 * (w[x + 2] - c) + (w[x + 3] - c)) / 12.0;
}
float backward4_0(float w[12], int x) {
  float c = w[x];
  return (-48.0 * (w[x - 1] - c) + 36.0 * (w[x - 2] - c) - 16.0 * (w[x - 3] - c) + 3.0 * (w[x - 4] - c)) / 12.0;
}
float backward4_1(float w[12], int x) {
  float c = w[x];
  return (3.0 * (w[x + 1] - c) - 18.0 * (w[x - 1] - c) + 6.0 * (w[x - 2] - c) - (w[x - 3] - c)) / 12.0;
}

// The derivative at sample x of a window, for texel `i` of `n` along the axis: second order
// (`fourth` false) or fourth order, one-sided within `edge` samples of a clamped edge.
float derivative(float w[12], int x, int i, int n, bool fourth, bool clamped) {
  if (clamped) {
    if (fourth) {
      if (i == 0) return forward4_0(w, x);
      if (i == 1) return forward4_1(w, x);
      if (i == n - 1) return backward4_0(w, x);
      if (i == n - 2) return backward4_1(w, x);
    } else {
      if (i == 0) return forward2(w, x);
      if (i == n - 1) return backward2(w, x);
    }
  }
  return fourth ? central4(w, x) : central2(w, x);
}

#endif
