#version 450
// Derivative map of one band of a height map: dD/du and dD/dv per unit of normalised texture
// coordinate, by central, fourth-order central, Sobel or Scharr differences (docs/CONVENTIONS.md,
// Bump maps).
//
// The host lays each band out with BUMP_HALO rows above and below and as many columns left and right,
// filled by the wrap mode (repeat, mirror, or the edge value for clamp), so the kernel reads
// no index outside the band. Under clamp, texels near the edge take one-sided stencils instead.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bump_shared.h"
#include "stencils.glsl"

layout(local_size_x = BUMP_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = BUMP_SPEC_FILTER) const int FILTER = FILTER_CENTRAL4;
layout(constant_id = BUMP_SPEC_CLAMP_U) const bool CLAMP_U = false;
layout(constant_id = BUMP_SPEC_CLAMP_V) const bool CLAMP_V = false;
layout(constant_id = BUMP_SPEC_WRITE_DISPLACEMENT) const bool WRITE_DISPLACEMENT = false;

// Heights as vec4s: each invocation bakes the BUMP_TEXELS texels of one vec4, reading whole vec4s only.
layout(binding = 0) uniform samplerBuffer heights;
layout(std430, binding = 1) writeonly buffer Derivatives { vec2 derivatives[]; };
layout(std430, binding = 2) writeonly buffer Displacements { float displacements[]; };

layout(push_constant) uniform Push { BumpPush pc; };

const int HALO = BUMP_HALO;

vec4 fetch(int local_row, int quad) { return texelFetch(heights, local_row * pc.stride4 + quad); }

// The 12 samples around the invocation's quad in one input row: columns 4q-4 .. 4q+7.
void row_window(int local_row, int q, out float w[12]) {
  vec4 a = fetch(local_row, q), b = fetch(local_row, q + 1), c = fetch(local_row, q + 2);
  w = float[12](a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w, c.x, c.y, c.z, c.w);
}

void main() {
  int q = int(gl_GlobalInvocationID.x);
  int jb = int(gl_GlobalInvocationID.y);
  if (4 * q >= pc.width || jb >= pc.rows) return;
  int j = pc.row0 + jb;
  int l = jb + HALO;
  const bool fourth = FILTER == FILTER_CENTRAL4;
  const bool smoothed = FILTER == FILTER_SOBEL || FILTER == FILTER_SCHARR;
  // Sobel blurs across the axis with (1, 2, 1) / 4, Scharr with (3, 10, 3) / 16.
  const vec3 blur = FILTER == FILTER_SCHARR ? vec3(3.0, 10.0, 3.0) / 16.0 : vec3(1.0, 2.0, 1.0) / 4.0;

  float w0[12], wm[12], wp[12], w2[12];  // rows j, j-1, j+1, and j+2 or j-2 at a clamped edge
  row_window(l, q, w0);
  const bool v_edge = CLAMP_V && (j == 0 || j == pc.height - 1);  // uniform across the workgroup
  if (smoothed) {
    row_window(l - 1, q, wm);
    row_window(l + 1, q, wp);
    if (v_edge) row_window(j == 0 ? l + 2 : l - 2, q, w2);
  }
  // The quad's columns in rows j-4 .. j+4, for the v derivative.
  float col[4][12];
  [[unroll]] for (int d = -HALO; d < HALO; ++d) {
    vec4 v = fetch(l + d, q + 1);
    col[0][d + HALO] = v.x; col[1][d + HALO] = v.y; col[2][d + HALO] = v.z; col[3][d + HALO] = v.w;
  }
  vec4 last = fetch(l + HALO, q + 1);
  col[0][2 * HALO] = last.x; col[1][2 * HALO] = last.y; col[2][2 * HALO] = last.z; col[3][2 * HALO] = last.w;

  [[unroll]] for (int t = 0; t < 4; ++t) {
    int i = 4 * q + t;
    if (i >= pc.width) break;
    int x = t + HALO;
    float du, dv;
    if (smoothed) {
      du = blur.x * derivative(wm, x, i, pc.width, false, CLAMP_U) + blur.y * derivative(w0, x, i, pc.width, false, CLAMP_U) +
           blur.z * derivative(wp, x, i, pc.width, false, CLAMP_U);
      // v differences of the three neighbouring columns, blurred along u.
      float dm = 0.5 * (wp[x - 1] - wm[x - 1]), d0 = 0.5 * (wp[x] - wm[x]), dp = 0.5 * (wp[x + 1] - wm[x + 1]);
      dv = blur.x * dm + blur.y * d0 + blur.z * dp;
      // At a clamped top or bottom edge: one-sided in v on each of the three columns, blurred.
      if (v_edge) {
        float e[3];
        for (int c = 0; c < 3; ++c) {
          int xc = x - 1 + c;
          e[c] = j == 0 ? 0.5 * (-3.0 * w0[xc] + 4.0 * wp[xc] - w2[xc]) : 0.5 * (3.0 * w0[xc] - 4.0 * wm[xc] + w2[xc]);
        }
        dv = blur.x * e[0] + blur.y * e[1] + blur.z * e[2];
      }
    } else {
      du = derivative(w0, x, i, pc.width, fourth, CLAMP_U);
      dv = derivative(col[t], HALO, j, pc.height, fourth, CLAMP_V);
    }
    uint k = uint(jb) * uint(pc.width) + uint(i);
    derivatives[k] = vec2(du * pc.scale_u, dv * pc.scale_v);
    if (WRITE_DISPLACEMENT) displacements[k] = pc.height_scale * (w0[x] - pc.mid_level);
  }
}
