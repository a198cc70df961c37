#version 450
// Turns a band of a derivative map into a tangent-space normal map for a tile of world size
// L_u x L_v: n = normalize(-D_u / L_u, -D_v / L_v, 1) with +Y towards +v (down the rows), which is
// DirectX's green; OpenGL's green (+Y towards the top row) flips the second component. SPEC 2.
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = 0) const bool UNORM = false;  // store n * 0.5 + 0.5 instead of signed n

layout(std430, binding = 0) readonly buffer Derivatives { vec2 derivatives[]; };
layout(std430, binding = 1) writeonly buffer Normals { float normals[]; };  // R, G, B per texel

layout(push_constant) uniform Push {
  uint texels;       // in this band
  float inv_tile_u;  // 1 / L_u
  float inv_tile_v;  // 1 / L_v
  float green;       // +1 for DirectX (+Y down), -1 for OpenGL (+Y up)
} pc;

void main() {
  uint first = gl_GlobalInvocationID.x * 4u;
  for (uint k = first; k < min(first + 4u, pc.texels); ++k) {
    vec2 d = derivatives[k];
    vec3 n = normalize(vec3(-d.x * pc.inv_tile_u, -d.y * pc.inv_tile_v * pc.green, 1.0));
    if (UNORM) n = n * 0.5 + 0.5;
    normals[3u * k] = n.x;
    normals[3u * k + 1u] = n.y;
    normals[3u * k + 2u] = n.z;
  }
}
