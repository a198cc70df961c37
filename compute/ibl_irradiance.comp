#version 450
// Irradiance E(n) / pi by the exact cosine convolution: a sum over the texels of a coarse source
// cube, each of which carries its first moments m_c = int L_c(l) l dl / pi (one vec4 per channel):
// a texel wholly above n's horizon contributes exactly n . m_c, whatever its size; one that
// straddles the horizon contributes max(0, n . m_c). The bright list's points add (n.l)+ P / pi.
#extension GL_GOOGLE_include_directive : require
#include "ibl_shared.h"
#include "envmap.glsl"

layout(local_size_x = IBL_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(std430, binding = 0) readonly buffer Moments { vec4 moments[]; };  // 3 per source texel: r, g, b
layout(std430, binding = 1) readonly buffer Bright { vec4 bright[]; };  // (direction, 0), (power, 0)
layout(std430, binding = 2) writeonly buffer Result { vec4 result[]; };

layout(push_constant) uniform Push { IblIrradiancePush pc; };

vec4 env_texel(ivec2 pixel) { return vec4(0.0); }  // envmap.glsl's samplers are not used here

void main() {
  int n = pc.face;
  ivec2 p = ivec2(gl_GlobalInvocationID.x, pc.row0 + int(gl_GlobalInvocationID.y));
  if (p.x >= n || int(gl_GlobalInvocationID.y) >= pc.rows) return;
  int face = p.y / n;
  vec2 c = (2.0 * vec2(p.x, p.y - face * n) + 1.0) / float(n) - 1.0;
  vec3 normal = normalize(cube_direction(face, c));
  vec3 e = vec3(0.0);
  for (int k = 0; k < pc.sources; ++k) {
    e.r += max(0.0, dot(normal, moments[3 * k].xyz));
    e.g += max(0.0, dot(normal, moments[3 * k + 1].xyz));
    e.b += max(0.0, dot(normal, moments[3 * k + 2].xyz));
  }
  vec3 peak = vec3(0.0);
  for (int b = 0; b < pc.bright; ++b) peak += max(0.0, dot(normal, bright[2 * b].xyz)) * bright[2 * b + 1].rgb;
  result[(p.y - pc.row0) * n + p.x] = vec4(e + peak * (1.0 / 3.14159265358979), 1.0);
}
