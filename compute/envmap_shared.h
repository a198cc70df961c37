// The environment-map kernel's contract with the host (compute/envmap.comp, envmap.glsl;
// src/kiln/bakers/environment/resample.cpp). The preview's shading samples environments with the
// same maps.
#ifndef KILN_ENVMAP_SHARED_H
#define KILN_ENVMAP_SHARED_H
#include "shared.h"

KILN_SHADER_BEGIN

const int ENVMAP_GROUP_SIZE = 64;     // invocations per workgroup (x), one output texel each
const int ENVMAP_INPUT_BINDINGS = 4;  // texel buffers src0..src3 that hold the input
const int ENVMAP_MAX_TAPS = 16;       // taps per axis over an output texel, at most

// The parametrisations (docs/CONVENTIONS.md, Environment maps).
const int MAP_LATLONG = 0;          // the gl convention, tied to the GL cube frame (cmft, filament, py360convert)
const int MAP_LATLONG_OPENEXR = 1;  // OpenEXR's LatLongMap (ImfEnvmap.cpp)
const int MAP_CUBE = 2;             // GL faces placed in a layout by a face table
const int MAP_CUBE_OPENEXR = 3;     // OpenEXR's CubeMap: one N x 6N image
const int MAP_SPHERE = 4;           // OpenGL GL_SPHERE_MAP, viewed from +z

// The GL cube face table (docs/CONVENTIONS.md, Environment maps), written once for the host and
// the kernels: the cases of a switch on the face f (+X -X +Y -Y +Z -Z) that return the direction,
// not normalised, through face coordinates (SC, TC) in [-1, 1]^2 (s rightwards, t down the rows),
// built by VEC3(x, y, z). envmap.glsl's cube_direction and environment/layouts.cpp's cube_face_direction
// expand it.
#define KILN_CUBE_FACE_DIRECTIONS(VEC3, SC, TC) \
  case 0: return VEC3(1.0, -(TC), -(SC));       \
  case 1: return VEC3(-1.0, -(TC), (SC));       \
  case 2: return VEC3((SC), 1.0, (TC));         \
  case 3: return VEC3((SC), -1.0, -(TC));       \
  case 4: return VEC3((SC), -(TC), 1.0);        \
  default: return VEC3(-(SC), -(TC), -1.0)

// Specialisation constants of envmap.comp.
const int ENVMAP_SPEC_SRC_MAP = 0;
const int ENVMAP_SPEC_DST_MAP = 1;
const int ENVMAP_SPEC_CHANNELS = 2;      // of input and output alike, 1..4
const int ENVMAP_SPEC_SRC_BINDINGS = 3;  // 1..ENVMAP_INPUT_BINDINGS
const int ENVMAP_SPEC_TAPS = 4;          // K: taps per axis over each output texel

// The uniform block (std140).
struct EnvmapParams {
  ivec4 src_faces[6];  // cube layouts: (x, y, rotated, present) of each face's square, texels
  ivec4 dst_faces[6];
  ivec4 src_size;  // width, height, face size, log2 of the elements per input binding
  ivec4 dst_size;  // width, height, face size, unused
  vec4 turn[3];    // rows of the matrix from output directions to input directions
};

struct EnvmapPush {
  int row0;  // the band of output rows this dispatch writes
  int rows;
};

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::EnvmapParams) == 16 * 17);
static_assert(sizeof(kiln::shader::EnvmapPush) == 8);
#endif

#endif
