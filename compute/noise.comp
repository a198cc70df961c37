#version 450
// Bakes one band of rows of a 2D slice of improved Perlin noise: fBm, turbulence or ridged, with
// optional analytic derivatives per unit of normalised texture coordinate. SPEC section 1.
#extension GL_GOOGLE_include_directive : require
#include "perlin.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = 0) const int FRACTAL = 0;         // 0 fbm, 1 turbulence, 2 ridged
layout(constant_id = 1) const bool DERIVATIVES = false;

// One octave, prepared on the host in double precision: each texel coordinate is an exact
// integer lattice origin plus a small float fraction, so accuracy does not depend on the origin.
struct Octave {
  vec4 origin;   // x, y fraction of the lattice origin in [0,1); z fraction; amplitude
  vec4 step;     // half the lattice step per texel, split hi + lo so (2i+1)*hi is exact: x hi, x lo, y hi, y lo
  vec4 cell;     // lattice origin cells (already reduced by the period): x, y, z; unused
  vec4 period;   // tiling period in cells: x, y, z; unused
  vec4 scale;    // cells per unit texture coordinate: du, dv (for derivatives); unused
};

layout(std430, binding = 0) readonly buffer Params {
  int perm[512];
  Octave octaves[];
};
layout(std430, binding = 1) writeonly buffer Band { float texels[]; };

layout(push_constant) uniform Push {
  int width;
  int row0;       // first row of this band
  int rows;       // rows in this band
  int octave_count;
  float value_scale;  // normalisation: out = value * scale + bias
  float value_bias;
} pc;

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

void main() {
  int i = int(gl_GlobalInvocationID.x);
  int jb = int(gl_GlobalInvocationID.y);
  if (i >= pc.width || jb >= pc.rows) return;
  int j = pc.row0 + jb;
  float ti = float(2 * i + 1);
  float tj = float(2 * j + 1);

  float value = 0.0;
  vec2 deriv = vec2(0.0);
  for (int k = 0; k < pc.octave_count; ++k) {
    Octave o = octaves[k];
    float cx, fx, cy, fy;
    texel_coordinate(ti, o.step.x, o.step.y, o.origin.x, o.cell.x, cx, fx);
    texel_coordinate(tj, o.step.z, o.step.w, o.origin.y, o.cell.y, cy, fy);
    ivec2 X = lattice_axis(cx, o.period.x);
    ivec2 Y = lattice_axis(cy, o.period.y);
    ivec2 Z = lattice_axis(o.cell.z, o.period.z);
    float fz = o.origin.z;

    int A = perm[X.x] + Y.x, B = perm[X.y] + Y.x;
    int A1 = perm[X.x] + Y.y, B1 = perm[X.y] + Y.y;
    int AA = perm[A] + Z.x, BA = perm[B] + Z.x, AB = perm[A1] + Z.x, BB = perm[B1] + Z.x;
    int AA1 = perm[A] + Z.y, BA1 = perm[B] + Z.y, AB1 = perm[A1] + Z.y, BB1 = perm[B1] + Z.y;
    vec3 g000 = perlin_gradient(perm[AA]), g100 = perlin_gradient(perm[BA]);
    vec3 g010 = perlin_gradient(perm[AB]), g110 = perlin_gradient(perm[BB]);
    vec3 g001 = perlin_gradient(perm[AA1]), g101 = perlin_gradient(perm[BA1]);
    vec3 g011 = perlin_gradient(perm[AB1]), g111 = perlin_gradient(perm[BB1]);
    float x1 = fx - 1.0, y1 = fy - 1.0, z1 = fz - 1.0;
    float d000 = dot(g000, vec3(fx, fy, fz)), d100 = dot(g100, vec3(x1, fy, fz));
    float d010 = dot(g010, vec3(fx, y1, fz)), d110 = dot(g110, vec3(x1, y1, fz));
    float d001 = dot(g001, vec3(fx, fy, z1)), d101 = dot(g101, vec3(x1, fy, z1));
    float d011 = dot(g011, vec3(fx, y1, z1)), d111 = dot(g111, vec3(x1, y1, z1));
    float u = fade(fx), v = fade(fy), w = fade(fz);
    float n = lerp_p(w, lerp_p(v, lerp_p(u, d000, d100), lerp_p(u, d010, d110)),
                        lerp_p(v, lerp_p(u, d001, d101), lerp_p(u, d011, d111)));
    float amp = o.origin.w;
    vec2 dn = vec2(0.0);
    if (DERIVATIVES) {
      // d/dx of the trilinear blend: the blended gradients plus S'(fx) times the blended x-steps.
      vec3 g = mix(mix(mix(g000, g100, u), mix(g010, g110, u), v), mix(mix(g001, g101, u), mix(g011, g111, u), v), w);
      float du = fade_derivative(fx), dv = fade_derivative(fy);
      float sx = mix(mix(d100 - d000, d110 - d010, v), mix(d101 - d001, d111 - d011, v), w);
      float sy = mix(mix(d010 - d000, d110 - d100, u), mix(d011 - d001, d111 - d101, u), w);
      dn = vec2(g.x + du * sx, g.y + dv * sy) * o.scale.xy;
    }
    if (FRACTAL == 0) {
      value += amp * n;
      deriv += amp * dn;
    } else if (FRACTAL == 1) {
      value += amp * abs(n);
      deriv += amp * sign(n) * dn;
    } else {
      float r = 1.0 - abs(n);
      value += amp * r * r;
      deriv += amp * (-2.0 * r * sign(n)) * dn;
    }
  }
  uint base = (uint(jb) * uint(pc.width) + uint(i)) * (DERIVATIVES ? 3u : 1u);
  texels[base] = value * pc.value_scale + pc.value_bias;
  if (DERIVATIVES) {
    texels[base + 1u] = deriv.x * pc.value_scale;
    texels[base + 2u] = deriv.y * pc.value_scale;
  }
}
