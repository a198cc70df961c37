// The preview kernels' contract with the host (compute/preview_geometry.comp, preview_shade.comp,
// preview.glsl; src/kiln/bakers/preview/).
#ifndef KILN_PREVIEW_SHARED_H
#define KILN_PREVIEW_SHARED_H
#include "shared.h"

KILN_SHADER_BEGIN

const int PREVIEW_GROUP_SIZE = 8;   // invocations per workgroup along x and along y, one sample each
const int PREVIEW_BAND_ROWS = 256;  // sample rows per dispatch: short dispatches for GPUs with watchdogs

// Key `object`.
const int OBJECT_SPHERE = 0;
const int OBJECT_TORUS = 1;
const int OBJECT_PLANE = 2;
const int OBJECT_TEAPOT = 3;

// Key `material`.
const int MATERIAL_MIRROR = 0;
const int MATERIAL_DIFFUSE = 1;
const int MATERIAL_GLASS = 2;
const int MATERIAL_PBR = 3;  // metallic-roughness, lit by a baked IBL set by the split sum

// How the surface is bumped (key `bump_method`; both renders it twice).
const int PREVIEW_BUMP_NONE = 0;
const int PREVIEW_BUMP_BLINN = 1;  // Blinn's surface gradient, from the derivative map alone
const int PREVIEW_BUMP_EXACT = 2;  // the displaced surface's normal

// Glass (keys `thickness`, `fresnel`).
const int THICKNESS_RAY = 0;   // the view ray's way through the object, from the first pass
const int THICKNESS_THIN = 1;  // a thin shell
const int FRESNEL_EXACT = 0;
const int FRESNEL_SCHLICK = 1;

// The Utah teapot: Newell's bicubic patches, each cut into TEAPOT_CELLS x TEAPOT_CELLS cells.
const int TEAPOT_PATCHES = 32;
const int TEAPOT_CELLS = 8;

// Specialisation constants of preview_geometry.comp.
const int GEOMETRY_SPEC_OBJECT = 0;
const int GEOMETRY_SPEC_NEED_BACK = 1;  // glass needs the way out; other materials don't

// ... of preview_shade.comp.
const int SHADE_SPEC_OBJECT = 0;
const int SHADE_SPEC_MATERIAL = 1;
const int SHADE_SPEC_ENV_MAP = 2;  // the environment's MAP_* (compute/envmap_shared.h)
const int SHADE_SPEC_BUMP = 3;
const int SHADE_SPEC_THICKNESS = 4;
const int SHADE_SPEC_FRESNEL = 5;
const int SHADE_SPEC_REFINE = 6;     // glass: steps towards the far surface's plane
const int SHADE_SPEC_REFERENCE = 7;  // pbr: the brute-force render (the environment integrated per sample)

// The uniform block both passes bind at 0 (std140).
struct PreviewParams {
  vec4 eye;         // xyz; w: 0 perspective, 1 orthographic
  vec4 forward;     // unit view direction
  vec4 right;       // half the image plane's width: per unit distance (perspective) or in world units
  vec4 up;          // half its height, likewise
  vec4 shape;       // sphere: radius; torus: major, tube radius; plane: tile width, depth
  vec4 optics;      // ior, bump scale, glass march step (world units), unused
  vec4 tint;        // mirror tint, diffuse albedo, glass transmittance (rgb)
  vec4 background;  // rgb; w = 1: shown where rays miss, instead of the environment
  vec4 uv_repeat;   // the bump map's repeats over (u, v)
  vec4 turn[3];     // rows of the matrix from world directions to the environment's
  vec4 sh[9];       // diffuse: irradiance / pi as order-2 spherical harmonics (rgb), weights applied
  ivec4 grid;       // sample grid width, height; bump map width, height
  ivec4 env_size;   // environment width, height, cube face size
  ivec4 env_faces[6];
  vec4 pbr;   // metallic, roughness, reference samples (the brute force's per sample), unused
  ivec4 ibl;  // the specular chain's face size and levels, the irradiance cube's face, the BRDF table's N
};

struct PreviewPush {
  int row0;  // the first sample row of this dispatch's band
};

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::PreviewParams) == 16 * 31);
static_assert(sizeof(kiln::shader::PreviewPush) == 4);
#endif

#endif
