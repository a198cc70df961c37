#version 450
// Maps of a displaced surface from its displacement D and derivative map (D_u, D_v), one band:
// tangent- or object-space normals, exact (keeping the D n_u, D n_v terms) or Blinn's, or the
// displaced position p' = p + D n. SPEC section 2: for these lines-of-curvature
// parametrisations the tangent-space normal is proportional to
// (-(D_u / |p_u|) / (1 + D k_u), -(D_v / |p_v|) / (1 + D k_v), 1); Blinn drops the 1 + D k.
#extension GL_GOOGLE_include_directive : require
#include "surface.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = 0) const int SURFACE = 0;      // 0 plane, 1 sphere, 2 cylinder, 3 torus
layout(constant_id = 1) const int MAP = 0;          // 0 tangent normal, 1 object normal, 2 position
layout(constant_id = 2) const bool EXACT = true;    // exact normals, or Blinn's approximation
layout(constant_id = 3) const bool UNORM = false;   // normals stored as n * 0.5 + 0.5
layout(constant_id = 4) const bool FOLD = false;    // add a channel: 1 where 1 + D k <= 0
layout(constant_id = 5) const bool ANGLE = false;   // add a channel: Blinn-to-exact angle, degrees

layout(std430, binding = 0) readonly buffer Derivatives { vec2 derivatives[]; };
layout(std430, binding = 1) readonly buffer Displacements { float displacements[]; };
layout(std430, binding = 2) writeonly buffer Out { float outputs[]; };

layout(push_constant) uniform Push {
  int width, height;  // the whole map
  int row0, rows;     // this band
  float a, b;         // surface dimensions (see surface.glsl)
  float green;        // tangent space: +1 keeps +Y along +v (DirectX), -1 flips it (OpenGL)
} pc;

const int CHANNELS = 3 + (FOLD ? 1 : 0) + (ANGLE ? 1 : 0);

void main() {
  int i = int(gl_GlobalInvocationID.x), jb = int(gl_GlobalInvocationID.y);
  if (i >= pc.width || jb >= pc.rows) return;
  uint k = uint(jb) * uint(pc.width) + uint(i);
  float u = (float(i) + 0.5) / float(pc.width), v = (float(pc.row0 + jb) + 0.5) / float(pc.height);
  SurfacePoint s = surface_point(SURFACE, u, v, pc.a, pc.b);
  vec2 d = derivatives[k];
  float D = displacements[k];
  float lu = length(s.pu), lv = length(s.pv);
  vec2 blinn = vec2(-d.x / lu, -d.y / lv);
  vec2 stretch = vec2(1.0 + D * s.ku, 1.0 + D * s.kv);
  vec2 exact = blinn / stretch;
  vec2 t = EXACT ? exact : blinn;
  vec3 tangent_normal = normalize(vec3(t, 1.0));
  vec3 value;
  if (MAP == 2) {
    value = s.p + D * s.n;
  } else if (MAP == 1) {
    vec3 tu = s.pu / lu, tv = s.pv / lv;
    value = normalize(tangent_normal.x * tu + tangent_normal.y * tv + tangent_normal.z * s.n);
  } else {
    value = vec3(tangent_normal.x, tangent_normal.y * pc.green, tangent_normal.z);
  }
  if (UNORM && MAP != 2) value = value * 0.5 + 0.5;
  uint o = k * uint(CHANNELS);
  outputs[o] = value.x;
  outputs[o + 1u] = value.y;
  outputs[o + 2u] = value.z;
  uint c = 3u;
  if (FOLD) outputs[o + c++] = (stretch.x <= 0.0 || stretch.y <= 0.0) ? 1.0 : 0.0;
  if (ANGLE) {
    vec3 nb = normalize(vec3(blinn, 1.0)), ne = normalize(vec3(exact, 1.0));
    // atan2 of |cross| and dot: accurate for small angles, where acos is not.
    outputs[o + c] = degrees(atan(length(cross(nb, ne)), dot(nb, ne)));
  }
}
