#version 450
// The diffusion half of a split step, exactly: exp(tau D lap) for the 5-point Laplacian is the
// product of the 1-D operators exp(tau D d_xx) and exp(tau D d_yy) (they commute), each a
// convolution with the discrete Gaussian T_n = e^{-2c} I_n(2c), c = tau D / h^2 (I_n: modified
// Bessel functions). This pass convolves every row (AXIS 0) or column (AXIS 1) of one plane with
// the kernel the host computed, wrapping (periodic) or reflecting about the edge (zero flux, by
// the method of images); radius r <= the axis length, so one wrap or reflection suffices.
//
// Each invocation makes one vec4 of 4 cells of a row from whole-vec4 texel loads: a column tap is
// one load, a row tap at offset k two loads and a lane shift (k is the same in every invocation,
// so the shift's switch is uniform). Quads whose taps pass a row's end take them cell by cell.
#extension GL_GOOGLE_include_directive : require
#include "rd_shared.h"

layout(local_size_x = RD_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = DIFFUSE_SPEC_AXIS) const int AXIS = 0;
layout(constant_id = DIFFUSE_SPEC_PERIODIC) const bool PERIODIC = true;

layout(binding = 0) uniform samplerBuffer src;  // vec4 quads: U plane, then V plane (rows padded)
layout(std430, binding = 1) readonly buffer Kernel { float kernel[]; };  // per plane and axis: T_0 .. T_r
layout(std430, binding = 2) writeonly buffer Dst { vec4 dst[]; };

layout(push_constant) uniform Push { RdDiffusePush pc; };

int folded(int p, int n) {
  if (PERIODIC) return p < 0 ? p + n : (p >= n ? p - n : p);
  return p < 0 ? -1 - p : (p >= n ? 2 * n - 1 - p : p);
}

int base() { return pc.plane * pc.height * pc.stride4; }
vec4 quad(int row, int q) { return texelFetch(src, base() + row * pc.stride4 + q); }
float cell(int row, int x) { return quad(row, x >> 2)[x & 3]; }

// Cells o .. o+3 of a row, o a multiple of 4 plus `lane`, all inside the row.
vec4 shifted(int row, int o) {
  int q = o >> 2;
  vec4 a = quad(row, q), b = quad(row, q + 1 < pc.stride4 ? q + 1 : q);
  switch (o & 3) {
    case 0: return a;
    case 1: return vec4(a.yzw, b.x);
    case 2: return vec4(a.zw, b.xy);
    default: return vec4(a.w, b.xyz);
  }
}

void main() {
  int q = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  if (q >= pc.stride4) return;
  int x = 4 * q;
  vec4 sum = kernel[pc.kernel_offset] * quad(y, q);
  if (AXIS == 1) {
    for (int k = 1; k <= pc.radius; ++k)
      sum += kernel[pc.kernel_offset + k] * (quad(folded(y - k, pc.height), q) + quad(folded(y + k, pc.height), q));
  } else if (x - pc.radius >= 0 && x + 3 + pc.radius < pc.width) {
    for (int k = 1; k <= pc.radius; ++k)
      sum += kernel[pc.kernel_offset + k] * (shifted(y, x - k) + shifted(y, x + k));
  } else {
    for (int k = 1; k <= pc.radius; ++k) {
      vec4 left, right;
      for (int j = 0; j < 4; ++j) {
        left[j] = cell(y, folded(min(x + j, pc.width - 1) - k, pc.width));
        right[j] = cell(y, folded(min(x + j, pc.width - 1) + k, pc.width));
      }
      sum += kernel[pc.kernel_offset + k] * (left + right);
    }
  }
  bvec4 live = lessThan(ivec4(x) + ivec4(0, 1, 2, 3), ivec4(pc.width));
  dst[base() + y * pc.stride4 + q] = mix(vec4(0.0), sum, live);
}
