#version 450
// The spectral derivative of each row of a periodic map: FFT, multiply by i 2 pi k, inverse FFT,
// exact for every frequency below Nyquist (whose term is dropped, as its derivative is not
// defined by the samples). One workgroup per row; the row lives in shared memory, so rows are at
// most SPECTRAL_MAX samples (32 KiB of complex floats). Twiddles come from the host in double precision.
#extension GL_GOOGLE_include_directive : require
#include "bump_shared.h"

layout(local_size_x = SPECTRAL_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(std430, binding = 0) readonly buffer Rows { float rows_in[]; };
layout(std430, binding = 1) readonly buffer Twiddles { vec2 twiddles[]; };  // exp(-2 pi i k / n), k < n / 2
layout(std430, binding = 2) writeonly buffer Derivatives { float rows_out[]; };

layout(push_constant) uniform Push { SpectralPush pc; };

shared vec2 data[SPECTRAL_MAX];


uint bit_reverse(uint i) { return bitfieldReverse(i) >> (32u - pc.log2n); }

vec2 cmul(vec2 a, vec2 b) { return vec2(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }

// In-place radix-2 FFT of data (already in bit-reversed order); inverse conjugates the twiddles.
void fft(bool inverse) {
  for (uint half_len = 1u; half_len < pc.n; half_len <<= 1) {
    uint stride = pc.n / (2u * half_len);  // twiddle index step at this stage
    for (uint b = gl_LocalInvocationID.x; b < pc.n / 2u; b += gl_WorkGroupSize.x) {
      uint group = b / half_len, j = b % half_len;
      uint top = group * 2u * half_len + j, bottom = top + half_len;
      vec2 w = twiddles[j * stride];
      if (inverse) w.y = -w.y;
      vec2 t = cmul(w, data[bottom]);
      vec2 a = data[top];
      data[top] = a + t;
      data[bottom] = a - t;
    }
    barrier();
  }
}

void main() {
  uint row = gl_WorkGroupID.x;
  uint base = row * pc.n;
  for (uint i = gl_LocalInvocationID.x; i < pc.n; i += gl_WorkGroupSize.x) data[bit_reverse(i)] = vec2(rows_in[base + i], 0.0);
  barrier();
  fft(false);
  // Multiply by i 2 pi k' (k' the signed frequency, cycles per unit coordinate); put the result
  // back in bit-reversed order for the inverse transform.
  vec2 spectrum[SPECTRAL_MAX / SPECTRAL_GROUP_SIZE];
  uint count = 0u;
  for (uint k = gl_LocalInvocationID.x; k < pc.n; k += gl_WorkGroupSize.x) {
    float kf = k < pc.n / 2u ? float(k) : (k == pc.n / 2u ? 0.0 : float(k) - float(pc.n));
    vec2 x = data[k];
    spectrum[count++] = 6.283185307179586 * kf * vec2(-x.y, x.x);
  }
  barrier();
  count = 0u;
  for (uint k = gl_LocalInvocationID.x; k < pc.n; k += gl_WorkGroupSize.x) data[bit_reverse(k)] = spectrum[count++];
  barrier();
  fft(true);
  for (uint i = gl_LocalInvocationID.x; i < pc.n; i += gl_WorkGroupSize.x)
    rows_out[base + i] = data[i].x * pc.scale / float(pc.n);
}
