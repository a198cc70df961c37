#version 450
// The split-sum BRDF table: at texel (i, j), NoV = (i + 0.5) / N and r = (j + 0.5) / N,
// scale = int D V (1 - Fc) NoL dl and bias = int D V Fc NoL dl with Fc = (1 - VoH)^5. With h drawn
// by GGX's CDF xi, int f dl = (1 / 2 pi) int int f / pdf(l) dxi dphi, f / pdf = 4 V NoL VoH / NoH.
// Three changes of variable make the integrand smooth for a product Gauss-Legendre rule (the same
// nodes for every texel, no random numbers): xi = 1 - (1 - u)^2 absorbs the 1 / NoH singularity
// as h nears the horizon (f / pdf grows as (1 - xi)^-1/2 there); u stops where l leaves the
// horizon at phi = 0 (theta_h = pi/4 + theta_v / 2); and for each u, phi runs over the arc
// |phi| <= phi_max where l is above the horizon and VoH > 0, in closed form.
#extension GL_GOOGLE_include_directive : require
#include "ibl_shared.h"
#include "ibl.glsl"

layout(local_size_x = IBL_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(std140, binding = 0) uniform NodesBlock { IblBrdfNodes xi; };
layout(std430, binding = 1) writeonly buffer Result { vec2 result[]; };

layout(push_constant) uniform Push { IblBrdfPush pc; };

vec2 legendre_node(int k) {  // (node, weight) on [0, 1]
  vec4 pair = xi.nodes[k >> 1];
  return (k & 1) == 0 ? pair.xy : pair.zw;
}

void main() {
  int n = pc.size;
  ivec2 p = ivec2(gl_GlobalInvocationID.x, pc.row0 + int(gl_GlobalInvocationID.y));
  if (p.x >= n || int(gl_GlobalInvocationID.y) >= pc.rows) return;
  float nov = (float(p.x) + 0.5) / float(n);
  float r = (float(p.y) + 0.5) / float(n);
  float a2 = r * r * r * r;
  vec3 v = vec3(sqrt(1.0 - nov * nov), 0.0, nov);
  float scale = 0.0, bias = 0.0;
  float t_max = tan(0.25 * IBL_PI + 0.5 * acos(nov));
  float u_max = 1.0 - sqrt(a2 / (a2 + t_max * t_max));
  for (int j = 0; j < pc.nodes; ++j) {
    vec2 node = legendre_node(j) * u_max;
    float rest = 1.0 - node.x;  // 1 - u: 1 - xi = rest^2
    float t2 = a2 * node.x * (2.0 - node.x) / (rest * rest);
    float ch = inversesqrt(1.0 + t2), sh = sqrt(t2) * ch;
    // NoL = 2 VoH ch - NoV > 0 and VoH > 0 as bounds on cos(phi), VoH = v.x sh cos(phi) + NoV ch.
    float c_nol = nov * (1.0 - 2.0 * ch * ch) / (2.0 * v.x * sh * ch);
    float c_voh = -nov * ch / (v.x * sh);
    float lowest = max(c_nol, c_voh);
    if (!(lowest < 1.0)) continue;
    float phi_max = acos(max(lowest, -1.0));
    float row_scale = 0.0, row_bias = 0.0;
    for (int k = 0; k < pc.nodes; ++k) {
      vec2 phi = legendre_node(k) * phi_max;
      vec3 h = vec3(sh * cos(phi.x), sh * sin(phi.x), ch);
      float voh = dot(v, h);
      float nol = max(2.0 * voh * ch - nov, 0.0);
      float g = 4.0 * smith_visibility(nov, nol, a2) * nol * voh / ch;
      float fc = pow(max(1.0 - voh, 0.0), 5.0);
      row_scale += phi.y * (1.0 - fc) * g;
      row_bias += phi.y * fc * g;
    }
    float jacobian = 2.0 * rest;  // dxi / du
    scale += node.y * jacobian * row_scale;
    bias += node.y * jacobian * row_bias;
  }
  result[(p.y - pc.row0) * n + p.x] = vec2(scale, bias) / IBL_PI;
}
