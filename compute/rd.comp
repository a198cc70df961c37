#version 450
// One explicit Euler step of a reaction-diffusion system (docs/CONVENTIONS.md, Reaction-diffusion):
//   linear:      C' = C + dt (a^2 lap C - b C + R)
//   gray-scott:  U' = U + dt (Du lap U - U V^2 + F (1 - U)),  V' = V + dt (Dv lap V + U V^2 - (F + k) V)
// on a periodic or zero-flux grid, with the 5-point or the isotropic 9-point Laplacian.
//
// The state is two planes (U, then V; the linear model's C is U), rows padded to whole vec4s.
// Each invocation steps one vec4 of 4 cells, reading whole vec4s through a texel buffer: on
// lavapipe that is several times faster than per-cell storage-buffer loads. Values are flushed to
// zero below the smallest normal float (decaying fields otherwise sink into subnormals, several
// times slower on CPUs), and the first step at which a cell leaves [lo, hi] (or is NaN or
// infinite) is recorded.
#extension GL_GOOGLE_include_directive : require
#include "rd.glsl"

layout(local_size_x = RD_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = RD_SPEC_MODEL) const int MODEL = MODEL_LINEAR;
layout(constant_id = RD_SPEC_NINE_POINT) const bool NINE_POINT = false;
layout(constant_id = RD_SPEC_PERIODIC) const bool PERIODIC = true;
layout(constant_id = RD_SPEC_ANISOTROPIC) const bool ANISOTROPIC = false;
layout(constant_id = RD_SPEC_FIELDS) const int FIELDS = 0;

layout(binding = 0) uniform samplerBuffer src;  // vec4 quads: U plane, then V plane
layout(std430, binding = 1) writeonly buffer Dst { vec4 dst[]; };
layout(std430, binding = 2) buffer Status { int first_bad_step; } status;
layout(binding = 3) uniform samplerBuffer fields;  // per-cell coefficients, planes in vec4 quads

layout(push_constant) uniform Push { RdPush pc; };

int plane_offset(int plane) { return plane * pc.height * pc.stride4; }
vec4 quad_of(samplerBuffer tex, int plane, int row, int q) {
  return texelFetch(tex, plane_offset(plane) + row * pc.stride4 + q);
}
vec4 quad(int plane, int row, int q) { return quad_of(src, plane, row, q); }

// The vec4 of left and of right neighbours of quad q in a row, across the row's ends.
void horizontal_of(samplerBuffer tex, int plane, int row, int q, vec4 c, out vec4 left, out vec4 right) {
  int last = pc.stride4 - 1;
  vec4 prev = q > 0 ? quad_of(tex, plane, row, q - 1) : vec4(0.0);
  vec4 next = q < last ? quad_of(tex, plane, row, q + 1) : vec4(0.0);
  left = vec4(prev.w, c.xyz);
  right = vec4(c.yzw, next.x);
  if (q == 0) left.x = PERIODIC ? quad_of(tex, plane, row, (pc.width - 1) >> 2)[(pc.width - 1) & 3] : c.x;
  int end = pc.width - 1 - 4 * q;  // the lane of the row's last cell, if it is in this quad
  if (end >= 0 && end < 4) right[end] = PERIODIC ? quad_of(tex, plane, row, 0).x : c[end];
}
void horizontal(int plane, int row, int q, vec4 c, out vec4 left, out vec4 right) {
  horizontal_of(src, plane, row, q, c, left, right);
}

// h^2 div(m grad C) for a diffusion factor map m, conservatively: each face carries the mean of
// the factors of the cells it joins (5-point).
vec4 varying_laplacian_h2(int plane, int y, int ym, int yp, int q, vec4 c) {
  vec4 left, right, ml, mr;
  horizontal(plane, y, q, c, left, right);
  vec4 m = quad_of(fields, FIELD_DIFFUSION, y, q);
  horizontal_of(fields, FIELD_DIFFUSION, y, q, m, ml, mr);
  vec4 mu = quad_of(fields, FIELD_DIFFUSION, ym, q), md = quad_of(fields, FIELD_DIFFUSION, yp, q);
  vec4 up = quad(plane, ym, q), down = quad(plane, yp, q);
  return 0.5 * ((ml + m) * (left - c) + (mr + m) * (right - c) + (mu + m) * (up - c) + (md + m) * (down - c));
}

// h^2 lap of the 4 cells: 5-point [0 1 0; 1 -4 1; 0 1 0], or 9-point [1 4 1; 4 -20 4; 1 4 1] / 6.
// Anisotropic: h^2 div(A grad C) by the standard stencil, axx C_xx + 2 axy C_xy + ayy C_yy with
// C_xy = (C(x+1,y+1) - C(x+1,y-1) - C(x-1,y+1) + C(x-1,y-1)) / 4h^2.
vec4 laplacian_h2(int plane, int y, int ym, int yp, int q, vec4 c) {
  if ((FIELDS & (1 << FIELD_DIFFUSION)) != 0) return varying_laplacian_h2(plane, y, ym, yp, q, c);
  vec4 left, right;
  horizontal(plane, y, q, c, left, right);
  vec4 up = quad(plane, ym, q), down = quad(plane, yp, q);
  vec4 edges = left + right + up + down;
  if (!NINE_POINT && !ANISOTROPIC) return edges - 4.0 * c;
  vec4 ul, ur, dl, dr;
  horizontal(plane, ym, q, up, ul, ur);
  horizontal(plane, yp, q, down, dl, dr);
  if (ANISOTROPIC) {
    vec4 axx = vec4(pc.axx), axy = vec4(pc.axy), ayy = vec4(pc.ayy);
    if ((FIELDS & (1 << FIELD_TENSOR)) != 0) {  // the cell's own tensor (non-conservative A : grad grad C)
      axx = quad_of(fields, FIELD_TENSOR, y, q);
      axy = quad_of(fields, FIELD_TENSOR + 1, y, q);
      ayy = quad_of(fields, FIELD_TENSOR + 2, y, q);
    }
    return axx * (left + right - 2.0 * c) + ayy * (up + down - 2.0 * c) + 0.5 * axy * (dr - ur - dl + ul);
  }
  return (4.0 * edges + (ul + ur + dl + dr) - 20.0 * c) * (1.0 / 6.0);
}

void main() {
  int q = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  if (q >= pc.stride4) return;
  int ym = y > 0 ? y - 1 : (PERIODIC ? pc.height - 1 : 0);
  int yp = y < pc.height - 1 ? y + 1 : (PERIODIC ? 0 : pc.height - 1);
  bvec4 live = lessThan(ivec4(4 * q) + ivec4(0, 1, 2, 3), ivec4(pc.width));  // padding lanes hold 0
  int at = y * pc.stride4 + q;
  vec4 u = quad(0, y, q);
  vec4 lap_u = laplacian_h2(0, y, ym, yp, q, u) * pc.inv_h2;
  vec4 v = MODEL == MODEL_LINEAR ? vec4(0.0) : quad(1, y, q);
  vec4 ru, rv;
  reaction(MODEL, coefficients(MODEL, fields, at, pc.rates, FIELDS, plane_offset(1)), u, v, ru, rv);
  vec4 nu = mix(vec4(0.0), flushed(u + pc.dt * (pc.rates.diffusion_u * lap_u + ru)), live);
  bool ok = in_bounds(nu, live, pc.lo, pc.hi);
  dst[at] = nu;
  if (MODEL != MODEL_LINEAR) {
    vec4 lap_v = laplacian_h2(1, y, ym, yp, q, v) * pc.inv_h2;
    vec4 nv = mix(vec4(0.0), flushed(v + pc.dt * (pc.rates.diffusion_v * lap_v + rv)), live);
    if (MODEL == MODEL_TURING) nv = max(nv, vec4(0.0));
    ok = ok && in_bounds(nv, live, pc.lo, pc.hi);
    dst[plane_offset(1) + at] = nv;
  }
  if (!ok) atomicMin(status.first_bad_step, pc.step);
}
