#version 450
// One band of rows of an environment map resampled from another: each output texel is the
// solid-angle-weighted mean of K x K bilinear taps of the input over the texel's footprint
// (K = 1: one tap at its centre). The maps are in envmap.glsl (docs/CONVENTIONS.md, Environment maps).
//
// The input is read from up to four texel buffers of 2^band_shift elements each (vec4 texels for
// four channels, else single floats), so an input larger than one binding's limit still fits.
// On lavapipe one vec4 fetch and one vec4 store per texel cost half of four scalar ones, and a
// constant tap count lets the compiler drop the footprint loop for one tap.
#extension GL_GOOGLE_include_directive : require
#include "envmap_shared.h"
#include "envmap.glsl"

layout(local_size_x = ENVMAP_GROUP_SIZE, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = ENVMAP_SPEC_SRC_MAP) const int SRC_MAP = MAP_LATLONG;
layout(constant_id = ENVMAP_SPEC_DST_MAP) const int DST_MAP = MAP_CUBE;
layout(constant_id = ENVMAP_SPEC_CHANNELS) const int CHANNELS = 4;
layout(constant_id = ENVMAP_SPEC_SRC_BINDINGS) const int SRC_BINDINGS = 1;
layout(constant_id = ENVMAP_SPEC_TAPS) const int TAPS = 1;

layout(std140, binding = 0) uniform ParamsBlock { EnvmapParams params; };

layout(binding = 1) uniform samplerBuffer src0;
layout(binding = 2) uniform samplerBuffer src1;
layout(binding = 3) uniform samplerBuffer src2;
layout(binding = 4) uniform samplerBuffer src3;
layout(std430, binding = 5) writeonly buffer Result { float result[]; };
layout(std430, binding = 5) writeonly buffer Result4 { vec4 result4[]; };

layout(push_constant) uniform Push { EnvmapPush pc; };

vec4 src_element(int index) {
  if (SRC_BINDINGS == 1) return texelFetch(src0, index);
  int shift = params.src_size.w;
  int band = index >> shift, local = index & ((1 << shift) - 1);
  if (band == 0) return texelFetch(src0, local);
  if (band == 1) return texelFetch(src1, local);
  if (band == 2) return texelFetch(src2, local);
  return texelFetch(src3, local);
}

vec4 env_texel(ivec2 pixel) {
  int texel = pixel.y * params.src_size.x + pixel.x;
  if (CHANNELS == 4) return src_element(texel);
  vec4 v = vec4(0.0);
  for (int c = 0; c < CHANNELS; ++c) v[c] = src_element(texel * CHANNELS + c).r;
  return v;
}

vec4 sample_input(vec3 d) {
  return sample_map(SRC_MAP, d, params.src_size.xy, params.src_size.z, params.src_faces);
}

// Output texel p in the map's own coordinates: in a GL cube layout, its texel of face `face`
// (a turned face's turned back), so that a face's texels are the same bytes in every layout;
// else p itself.
ivec2 own_texel(ivec2 p, int face) {
  if (DST_MAP != MAP_CUBE) return p;
  ivec4 place = params.dst_faces[face];
  ivec2 t = p - place.xy;
  return place.z != 0 ? ivec2(params.dst_size.z - 1) - t : t;
}

// The direction through point q (own_texel's coordinates, continuous) of the output's face
// `face`, and the solid angle per unit of output area there (up to a constant); false where the
// map has none.
bool output_direction(vec2 q, int face, out vec3 d, out float solid_angle) {
  vec2 size = vec2(params.dst_size.xy);
  float n = float(params.dst_size.z);
  solid_angle = 1.0;
  switch (DST_MAP) {
    case MAP_LATLONG: d = latlong_direction(q, size, solid_angle); return true;
    case MAP_LATLONG_OPENEXR: d = latlong_openexr_direction(q - 0.5, size, solid_angle); return true;
    case MAP_CUBE: {
      vec2 c = 2.0 * q / n - 1.0;
      solid_angle = cube_solid_angle(c);
      d = cube_direction(face, c);
      return true;
    }
    case MAP_CUBE_OPENEXR: {
      vec2 local = q - 0.5 - vec2(0.0, float(face) * n);
      d = cube_openexr_direction(face, openexr_in_face(face, local, n - 1.0), n - 1.0, solid_angle);
      return true;
    }
    default: return sphere_direction(vec2(q.x / size.x, 1.0 - q.y / size.y), d);
  }
}

// The face of output texel p, or -1 where the layout leaves it empty.
int output_face(ivec2 p) {
  int n = params.dst_size.z;
  if (DST_MAP == MAP_CUBE_OPENEXR) return min(p.y / n, 5);
  if (DST_MAP != MAP_CUBE) return 0;
  for (int f = 0; f < 6; ++f) {
    ivec4 place = params.dst_faces[f];
    if (place.w != 0 && all(greaterThanEqual(p, place.xy)) && all(lessThan(p, place.xy + n))) return f;
  }
  return -1;
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.x, pc.row0 + int(gl_GlobalInvocationID.y));
  if (p.x >= params.dst_size.x || int(gl_GlobalInvocationID.y) >= pc.rows) return;
  mat3 turn = transpose(mat3(params.turn[0].xyz, params.turn[1].xyz, params.turn[2].xyz));
  int face = output_face(p);
  vec4 sum = vec4(0.0);
  float weight = 0.0;
  if (face >= 0) {
    const float step = 1.0 / float(TAPS);
    ivec2 t = own_texel(p, face);
    for (int a = 0; a < TAPS; ++a)
      for (int b = 0; b < TAPS; ++b) {
        vec2 q = vec2(t) + (vec2(b, a) + 0.5) * step;
        vec3 d;
        float w;
        if (!output_direction(q, face, d, w)) continue;
        if (TAPS == 1) w = 1.0;
        sum += w * sample_input(turn * d);
        weight += w;
      }
  }
  vec4 value = weight > 0.0 ? sum / weight : vec4(0.0);
  if (CHANNELS == 4) {
    result4[(p.y - pc.row0) * params.dst_size.x + p.x] = value;
    return;
  }
  int base = ((p.y - pc.row0) * params.dst_size.x + p.x) * CHANNELS;
  for (int c = 0; c < CHANNELS; ++c) result[base + c] = value[c];
}
