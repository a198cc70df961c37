#version 450
// Preview, first pass: each sample's ray against the object, into an offscreen buffer: the nearest
// crossing's outward normal and distance, the farthest one's (where the view ray leaves), and the
// surface parameters there. The second pass (preview_shade.comp) shades from this alone.
#extension GL_GOOGLE_include_directive : require
#include "preview.glsl"

layout(local_size_x = PREVIEW_GROUP_SIZE, local_size_y = PREVIEW_GROUP_SIZE, local_size_z = 1) in;

layout(push_constant) uniform Push { PreviewPush pc; };

layout(constant_id = GEOMETRY_SPEC_OBJECT) const int OBJECT = OBJECT_SPHERE;
layout(constant_id = GEOMETRY_SPEC_NEED_BACK) const bool NEED_BACK = true;

layout(std430, binding = 2) writeonly buffer Front { vec4 front_out[]; };      // normal, distance (MISS)
layout(std430, binding = 3) writeonly buffer Back { vec4 back_out[]; };        // normal, distance
layout(std430, binding = 4) writeonly buffer Surface { vec4 surface_out[]; };  // u, v, patch

void main() {
  ivec2 q = ivec2(gl_GlobalInvocationID.x, int(gl_GlobalInvocationID.y) + pc.row0);
  if (q.x >= scene.grid.x || q.y >= scene.grid.y) return;
  vec3 o, d;
  camera_ray(sample_ndc(q), o, d);
  Hit front, back;
  intersect_object(OBJECT, o, d, scene.shape, 0.0, NEED_BACK, front, back);
  int k = q.y * scene.grid.x + q.x;
  front_out[k] = vec4(front.n, front.t);
  back_out[k] = vec4(back.n, back.t);
  surface_out[k] = vec4(front.uv, float(front.patch_index), 0.0);
}
