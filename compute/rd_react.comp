#version 450
// The reaction half of a split step (Strang: react dt/2, diffuse dt, react dt/2): each cell's
// reaction ODE over `tau`, exactly for the linear model (C e^{-b tau} + R (1 - e^{-b tau}) / b),
// by `substeps` classical RK4 steps for Gray-Scott and Turing. Flushes subnormals and records blow-ups as
// rd.comp does.
#extension GL_GOOGLE_include_directive : require
#include "rd.glsl"

layout(local_size_x = RD_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = REACT_SPEC_MODEL) const int MODEL = MODEL_LINEAR;
layout(constant_id = REACT_SPEC_FIELDS) const int FIELDS = 0;  // per-cell planes of `fields` in use

layout(binding = 0) uniform samplerBuffer src;  // vec4 quads: U plane, then V plane
layout(std430, binding = 1) writeonly buffer Dst { vec4 dst[]; };
layout(std430, binding = 2) buffer Status { int first_bad_step; } status;
layout(binding = 3) uniform samplerBuffer fields;  // per-cell coefficients, planes in vec4 quads

layout(push_constant) uniform Push { RdReactPush pc; };

void main() {
  int q = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  if (q >= pc.stride4) return;
  int at = y * pc.stride4 + q, plane = pc.height * pc.stride4;
  bvec4 live = lessThan(ivec4(4 * q) + ivec4(0, 1, 2, 3), ivec4(pc.width));
  Coefficients k = coefficients(MODEL, fields, at, pc.rates, FIELDS, plane);
  vec4 u = texelFetch(src, at), v = MODEL == MODEL_LINEAR ? vec4(0.0) : texelFetch(src, plane + at);
  if (MODEL == MODEL_LINEAR) {
    float decay = exp(-pc.rates.decay * pc.tau);
    float gain = pc.rates.decay > 0.0 ? (1.0 - decay) / pc.rates.decay : pc.tau;  // integral of e^{-b s} over tau
    u = u * decay + k.source * gain;
  } else {
    float h = pc.tau / float(pc.substeps);
    for (int s = 0; s < pc.substeps; ++s) {
      vec4 ku1, kv1, ku2, kv2, ku3, kv3, ku4, kv4;
      reaction(MODEL, k, u, v, ku1, kv1);
      reaction(MODEL, k, u + 0.5 * h * ku1, v + 0.5 * h * kv1, ku2, kv2);
      reaction(MODEL, k, u + 0.5 * h * ku2, v + 0.5 * h * kv2, ku3, kv3);
      reaction(MODEL, k, u + h * ku3, v + h * kv3, ku4, kv4);
      u += h / 6.0 * (ku1 + 2.0 * ku2 + 2.0 * ku3 + ku4);
      v += h / 6.0 * (kv1 + 2.0 * kv2 + 2.0 * kv3 + kv4);
      if (MODEL == MODEL_TURING) v = max(v, vec4(0.0));
    }
  }
  u = mix(vec4(0.0), flushed(u), live);
  v = mix(vec4(0.0), flushed(v), live);
  bool ok = in_bounds(u, live, pc.lo, pc.hi) && (MODEL == MODEL_LINEAR || in_bounds(v, live, pc.lo, pc.hi));
  dst[at] = u;
  if (MODEL != MODEL_LINEAR) dst[plane + at] = v;
  if (!ok) atomicMin(status.first_bad_step, pc.step);
}
