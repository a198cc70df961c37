// The bump kernels' contract with the host (compute/bump.comp, bump_surface.comp,
// spectral_row.comp; src/kiln/bakers/bump/). The surfaces are also the preview's objects'.
#ifndef KILN_BUMP_SHARED_H
#define KILN_BUMP_SHARED_H
#include "shared.h"

KILN_SHADER_BEGIN

const int BUMP_GROUP_SIZE = 64;  // invocations per workgroup (x): bump.comp and bump_surface.comp
const int BUMP_TEXELS = 4;       // bump.comp: texels per invocation (one vec4 of heights)
// Rows and columns of heights around each band, filled on the host by the wrap mode, so that
// bump.comp reads no index outside the band: the widest stencil (central4) reaches 2, the
// one-sided ones at a clamped edge 3, and a vec4-aligned window needs 4.
const int BUMP_HALO = 4;

// Key `filter`: the difference stencils of bump.comp, and the spectral derivative.
const int FILTER_CENTRAL = 0;   // second order
const int FILTER_CENTRAL4 = 1;  // fourth order
const int FILTER_SOBEL = 2;     // second order, (1, 2, 1) / 4 across
const int FILTER_SCHARR = 3;    // second order, (3, 10, 3) / 16 across
const int FILTER_SPECTRAL = 4;  // spectral_row.comp: FFT, exact below Nyquist

// Key `surface`.
const int SURFACE_PLANE = 0;
const int SURFACE_SPHERE = 1;
const int SURFACE_CYLINDER = 2;
const int SURFACE_TORUS = 3;

// Key `map`: what bump_surface.comp writes (derivatives need no surface pass).
const int BUMP_MAP_DERIVATIVES = -1;
const int BUMP_MAP_TANGENT_NORMAL = 0;
const int BUMP_MAP_OBJECT_NORMAL = 1;
const int BUMP_MAP_POSITION = 2;

// Specialisation constants of bump.comp.
const int BUMP_SPEC_FILTER = 0;
const int BUMP_SPEC_CLAMP_U = 1;             // one-sided stencils at the left and right edges
const int BUMP_SPEC_CLAMP_V = 2;             // ... at the top and bottom edges
const int BUMP_SPEC_WRITE_DISPLACEMENT = 3;  // also D itself, for surface maps

// Specialisation constants of bump_surface.comp.
const int SURFACE_SPEC_SURFACE = 0;
const int SURFACE_SPEC_MAP = 1;
const int SURFACE_SPEC_EXACT = 2;  // exact normals, or Blinn's approximation
const int SURFACE_SPEC_UNORM = 3;  // normals stored as n * 0.5 + 0.5
const int SURFACE_SPEC_FOLD = 4;   // add a channel: 1 where 1 + D k <= 0
const int SURFACE_SPEC_ANGLE = 5;  // add a channel: Blinn-to-exact angle, degrees

struct BumpPush {
  int width;  // the whole map, texels
  int height;
  int row0;  // this band
  int rows;
  int stride4;         // vec4s per input row (with the halo columns)
  float scale_u;       // height_scale * width: per-texel step -> per unit of u
  float scale_v;       // height_scale * height
  float height_scale;  // D = height_scale * (h - mid_level), world units
  float mid_level;
};

struct BumpSurfacePush {
  int width;  // the whole map
  int height;
  int row0;  // this band
  int rows;
  float a;  // surface dimensions (surface.glsl's surface_point)
  float b;
  float green;  // tangent space: +1 keeps +Y along +v (DirectX), -1 flips it (OpenGL)
};

const int SPECTRAL_GROUP_SIZE = 256;  // one workgroup per row
const int SPECTRAL_MAX = 4096;        // samples per row at most: a row lives in 32 KiB of shared memory

struct SpectralPush {
  uint n;  // samples per row, a power of two
  uint log2n;
  float scale;  // applied to the derivative (height_scale)
};

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::BumpPush) == 36);
static_assert(sizeof(kiln::shader::BumpSurfacePush) == 28);
static_assert(sizeof(kiln::shader::SpectralPush) == 12);
#endif

#endif
