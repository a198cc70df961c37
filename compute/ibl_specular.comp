#version 450
// One level of the prefiltered specular chain, v = n: a depth-first sum over the environment's
// moment tree (ibl_shared.h, IblSpecularPush), refined where a texel is coarse for the lobe. No
// sampling: the result is deterministic and continuous over cube edges.
#extension GL_GOOGLE_include_directive : require
#include "ibl_shared.h"
#include "ibl.glsl"
#include "envmap.glsl"

layout(local_size_x = IBL_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(binding = 0) uniform samplerBuffer tree;  // IBL_TREE_TEXEL texels per tree texel
layout(std430, binding = 1) writeonly buffer Result { vec4 result[]; };

layout(push_constant) uniform Push { IblSpecularPush pc; };

vec4 env_texel(ivec2 pixel) { return vec4(0.0); }  // envmap.glsl's samplers are not used here

void main() {
  int n = pc.face;
  ivec2 p = ivec2(gl_GlobalInvocationID.x, pc.row0 + int(gl_GlobalInvocationID.y));
  if (p.x >= n || int(gl_GlobalInvocationID.y) >= pc.rows) return;
  int face = p.y / n;
  vec2 c = (2.0 * vec2(p.x, p.y - face * n) + 1.0) / float(n) - 1.0;
  vec3 normal = normalize(cube_direction(face, c));

  // n^T Q n = squares . (Qxx, Qyy, Qzz) + products . (Qxy, Qxz, Qyz)
  vec3 squares = normal * normal;
  vec3 products = 2.0 * vec3(normal.x * normal.y, normal.x * normal.z, normal.y * normal.z);
  // Depth first without a stack: the node is (level k, face f, i, j); from a leaf (or a texel
  // under the horizon) go to the next sibling in the order (0, 0), (1, 0), (0, 1), (1, 1), up
  // through parents whose last child is done, and from a root to the next face.
  int k = 0, f = 0, i = 0, j = 0;
  vec3 sum = vec3(0.0);
  float weight = 0.0;
  while (true) {
    int nk = 1 << k;
    int at = IBL_TREE_TEXEL * (2 * ((1 << (2 * k)) - 1) + (f * nk + j) * nk + i);
    vec4 mean_l = texelFetch(tree, at);
    float t = dot(normal, mean_l.xyz);
    float cos_angle = t * inversesqrt(dot(mean_l.xyz, mean_l.xyz));
    if (k + 1 < pc.levels &&
        (cos_angle > pc.refine_cos[k >> 2][k & 3] || abs(cos_angle) < pc.horizon_sin[k >> 2][k & 3])) {
      ++k, i *= 2, j *= 2;
      continue;
    }
    if (t > 0.0) {
      vec4 a = texelFetch(tree, at + 1), b = texelFetch(tree, at + 2), d = texelFetch(tree, at + 3);
      vec4 q0 = texelFetch(tree, at + 4), q1 = texelFetch(tree, at + 5), q2 = texelFetch(tree, at + 6);
      vec4 q3 = texelFetch(tree, at + 7), q4 = texelFetch(tree, at + 8), q5 = texelFetch(tree, at + 9);
      vec3 lobe = ggx_lobe(t, pc.a2);
      vec3 first = vec3(dot(normal, vec3(a.w, b.xy)), dot(normal, vec3(b.zw, d.x)), dot(normal, d.yzw));
      vec3 second = vec3(dot(squares, q0.xyz) + dot(products, q3.xyz),
                         dot(squares, vec3(q0.w, q1.xy)) + dot(products, vec3(q3.w, q4.xy)),
                         dot(squares, vec3(q1.zw, q2.x)) + dot(products, vec3(q4.zw, q5.x)));
      float second_area = dot(squares, q2.yzw) + dot(products, q5.yzw);
      sum += lobe.x * a.rgb + lobe.y * first + 0.5 * lobe.z * second;
      weight += lobe.x * mean_l.w + 0.5 * lobe.z * second_area;
    }
    while (k > 0 && (i & j & 1) == 1) --k, i >>= 1, j >>= 1;
    if (k == 0) {
      if (++f == 6) break;
    } else if ((i & 1) == 0) {
      ++i;
    } else {
      --i, ++j;
    }
  }
  result[(p.y - pc.row0) * n + p.x] = vec4(weight > 0.0 ? max(sum / weight, vec3(0.0)) : vec3(0.0), 1.0);
}
