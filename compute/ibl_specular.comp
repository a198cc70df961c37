#version 450
// One level of the prefiltered specular chain, v = n: LD(n) = sum_b P_b D(h_b) (n.l_b)+ / W over
// the bright list, plus sum L(l) NoL / sum NoL over a GGX sample set about n for the rest of the
// environment, each sample read trilinearly from the source chain at the level whose texels cover
// its solid angle. The set and each sample's level come from the host (ibl.cpp), the same for
// every texel, so that the result is deterministic and continuous over cube edges.
#extension GL_GOOGLE_include_directive : require
#include "ibl_shared.h"
#include "envmap.glsl"
#include "ibl.glsl"

layout(local_size_x = IBL_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(std140, binding = 0) uniform ChainBlock { IblChain chain; };
layout(std430, binding = 1) readonly buffer Samples { vec4 samples[]; };  // (h in n's frame, level)
layout(binding = 2) uniform samplerBuffer source;                          // the chain, faces bordered
layout(std430, binding = 3) readonly buffer Bright { vec4 bright[]; };   // (direction, 0), (power, 0)
layout(std430, binding = 4) writeonly buffer Result { vec4 result[]; };

layout(push_constant) uniform Push { IblSpecularPush pc; };

vec4 env_texel(ivec2 pixel) { return vec4(0.0); }  // envmap.glsl's samplers are not used here

// Bilinear at (s, t) of `face` on chain level `level`. Each face is stored with a border of one
// texel from its neighbours ((N + 2)^2 texels), so the four taps never leave it.
vec4 level_sample(int level, int face, vec2 st) {
  int n = chain.levels[level].y, w = n + 2;
  vec2 f = st * float(n) + 0.5;  // in the bordered square: texel centres at i + 1.5 - 1
  vec2 f0 = floor(f), t = f - f0;
  ivec2 i = clamp(ivec2(f0), ivec2(0), ivec2(n));
  int base = chain.levels[level].x + (face * w + i.y) * w + i.x;
  vec4 a = texelFetch(source, base), b = texelFetch(source, base + 1);
  vec4 c = texelFetch(source, base + w), d = texelFetch(source, base + w + 1);
  return mix(mix(a, b, t.x), mix(c, d, t.x), t.y);
}

void main() {
  int n = pc.face;
  ivec2 p = ivec2(gl_GlobalInvocationID.x, pc.row0 + int(gl_GlobalInvocationID.y));
  if (p.x >= n || int(gl_GlobalInvocationID.y) >= pc.rows) return;
  int face = p.y / n;
  vec2 c = (2.0 * vec2(p.x, p.y - face * n) + 1.0) / float(n) - 1.0;
  vec3 normal = normalize(cube_direction(face, c));
  mat3 to_world = frame_about(normal);
  int top = chain.count.x - 1;
  vec3 sum = vec3(0.0);
  float weight = 0.0;
  for (int s = 0; s < pc.samples; ++s) {
    vec4 hs = samples[s];
    vec3 h = to_world * hs.xyz;
    float nol = 2.0 * hs.z * hs.z - 1.0;
    vec3 l = 2.0 * hs.z * h - normal;
    vec2 st;
    int lface = cube_face(l, st);
    int level = min(int(hs.w), top);
    float t = hs.w - float(level);
    vec3 value = level_sample(level, lface, st).rgb;
    if (t > 0.0 && level < top) value = mix(value, level_sample(level + 1, lface, st).rgb, t);
    sum += nol * value;
    weight += nol;
  }
  vec3 peak = vec3(0.0);
  for (int b = 0; b < pc.bright; ++b) {
    vec3 l = bright[2 * b].xyz;
    float nol = dot(normal, l);
    if (nol <= 0.0) continue;
    float noh2 = 0.5 * (1.0 + nol);  // (n.h)^2 with h = normalize(n + l)
    float q = noh2 * (pc.a2 - 1.0) + 1.0;
    peak += bright[2 * b + 1].rgb * (pc.a2 / (IBL_PI * q * q) * nol);
  }
  vec3 smooth_part = weight > 0.0 ? sum / weight : vec3(0.0);
  result[(p.y - pc.row0) * n + p.x] = vec4(smooth_part + peak * pc.inv_norm, 1.0);
}
