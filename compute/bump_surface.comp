#version 450
// Maps of a displaced surface from its displacement D and derivative map (D_u, D_v), one band:
// tangent- or object-space normals, exact (keeping the D n_u, D n_v terms) or Blinn's, or the
// displaced position p' = p + D n (docs/CONVENTIONS.md, Bump maps): for these lines-of-curvature
// parametrisations the tangent-space normal is proportional to
// (-(D_u / |p_u|) / (1 + D k_u), -(D_v / |p_v|) / (1 + D k_v), 1); Blinn drops the 1 + D k.
#extension GL_GOOGLE_include_directive : require
#include "surface.glsl"

layout(local_size_x = BUMP_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = SURFACE_SPEC_SURFACE) const int SURFACE = SURFACE_PLANE;
layout(constant_id = SURFACE_SPEC_MAP) const int MAP = BUMP_MAP_TANGENT_NORMAL;
layout(constant_id = SURFACE_SPEC_EXACT) const bool EXACT = true;
layout(constant_id = SURFACE_SPEC_UNORM) const bool UNORM = false;
layout(constant_id = SURFACE_SPEC_FOLD) const bool FOLD = false;
layout(constant_id = SURFACE_SPEC_ANGLE) const bool ANGLE = false;

layout(std430, binding = 0) readonly buffer Derivatives { vec2 derivatives[]; };
layout(std430, binding = 1) readonly buffer Displacements { float displacements[]; };
layout(std430, binding = 2) writeonly buffer Out { float outputs[]; };

layout(push_constant) uniform Push { BumpSurfacePush pc; };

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
  if (MAP == BUMP_MAP_POSITION) {
    value = s.p + D * s.n;
  } else if (MAP == BUMP_MAP_OBJECT_NORMAL) {
    vec3 tu = s.pu / lu, tv = s.pv / lv;
    value = normalize(tangent_normal.x * tu + tangent_normal.y * tv + tangent_normal.z * s.n);
  } else {
    value = vec3(tangent_normal.x, tangent_normal.y * pc.green, tangent_normal.z);
  }
  if (UNORM && MAP != BUMP_MAP_POSITION) value = value * 0.5 + 0.5;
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
