#version 450
// One level of the prefiltered specular chain: LD(n) = sum L(l) NoL / sum NoL over a GGX sample
// set about n (v = n), each sample read from the source chain at the level whose texels cover its
// solid angle, trilinearly. The set and each sample's level come from the host (ibl.cpp), the same
// for every texel, so that the result is deterministic and continuous over cube edges.
#extension GL_GOOGLE_include_directive : require
#include "ibl_shared.h"
#include "envmap.glsl"
#include "ibl.glsl"

layout(local_size_x = IBL_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(std140, binding = 0) uniform ChainBlock { IblChain chain; };
layout(std430, binding = 1) readonly buffer Samples { vec4 samples[]; };  // (h in n's frame, level)
layout(binding = 2) uniform samplerBuffer source;                          // the chain's texels
layout(std430, binding = 3) writeonly buffer Result { vec4 result[]; };

layout(push_constant) uniform Push { IblSpecularPush pc; };

int g_first, g_face;  // the chain level env_texel reads

vec4 env_texel(ivec2 pixel) { return texelFetch(source, g_first + pixel.y * g_face + pixel.x); }

// Bilinear at (s, t) of `face` on chain level `level`, continuous over the cube's edges.
vec4 level_sample(int level, int face, vec2 st) {
  g_first = chain.levels[level].x;
  g_face = chain.levels[level].y;
  int n = g_face;
  vec2 f = st * float(n) - 0.5;
  vec2 f0 = floor(f), t = f - f0;
  ivec2 i = ivec2(f0);
  vec4 v[4];
  for (int k = 0; k < 4; ++k) {
    int fk = face;
    ivec2 ik = i + ivec2(k & 1, k >> 1);
    cube_wrap(fk, ik, n);
    v[k] = env_texel(ivec2(ik.x, fk * n + ik.y));
  }
  return mix(mix(v[0], v[1], t.x), mix(v[2], v[3], t.x), t.y);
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
  result[(p.y - pc.row0) * n + p.x] = vec4(weight > 0.0 ? sum / weight : vec3(0.0), 1.0);
}
