// The reaction-diffusion kernels' contract with the host (compute/rd.comp, rd_react.comp,
// rd_diffuse.comp, rd.glsl; src/kiln/bakers/rd/).
#ifndef KILN_RD_SHARED_H
#define KILN_RD_SHARED_H
#include "shared.h"

KILN_SHADER_BEGIN

const int RD_GROUP_SIZE = 64;  // invocations per workgroup (x), each stepping one vec4 of 4 cells

// Key `model`.
const int MODEL_LINEAR = 0;      // one morphogen C (the state's U plane)
const int MODEL_GRAY_SCOTT = 1;  // U, V
const int MODEL_TURING = 2;      // U, V (Turk 1991)

// Per-cell planes of the `fields` buffer (each laid out as a state plane), and their FIELD_* bits
// in the FIELDS specialisation constant.
const int FIELD_BETA = 0;           // turing's beta
const int FIELD_DIFFUSION = 1;      // a factor on every diffusion rate
const int FIELD_RATE = 2;           // gray-scott's F, or the linear model's R
const int FIELD_KILL = 3;           // gray-scott's k
const int FIELD_TENSOR = 4;         // planes 4, 5, 6: axx, axy, ayy of the diffusion tensor per unit of D
const int FIELD_PLANES = 4;         // planes of a fields buffer without a tensor map
const int FIELD_PLANES_TENSOR = 7;  // with one

// Specialisation constants of rd.comp (explicit Euler).
const int RD_SPEC_MODEL = 0;
const int RD_SPEC_NINE_POINT = 1;
const int RD_SPEC_PERIODIC = 2;     // else zero flux (Neumann)
const int RD_SPEC_ANISOTROPIC = 3;  // diffusion tensor D (axx, axy; axy, ayy)
const int RD_SPEC_FIELDS = 4;       // per-cell planes of `fields` in use: FIELD_* bits

// ... of rd_react.comp (the split solver's reaction).
const int REACT_SPEC_MODEL = 0;
const int REACT_SPEC_FIELDS = 1;

// ... of rd_diffuse.comp (its exact diffusion).
const int DIFFUSE_SPEC_AXIS = 0;  // 0 rows, 1 columns
const int DIFFUSE_SPEC_PERIODIC = 1;

// The model's rates; each model reads its own (a map's plane replaces its rate per cell).
struct RdRates {
  float diffusion_u;  // U's diffusion rate: linear a^2 (C is U), gray-scott and turing Du
  float diffusion_v;  // V's: Dv
  float decay;        // linear: b
  float source;       // linear: R
  float feed;         // gray-scott: F
  float kill;         // gray-scott: k
  float scale;        // turing: s
  float alpha;        // turing: alpha (beta is a per-cell field)
};

struct RdPush {
  int width;    // cells per row
  int height;   // rows
  int stride4;  // vec4s per padded row
  int step;     // the step this dispatch makes, for blow-up reports
  float dt;     // time per (sub)step
  float inv_h2;
  RdRates rates;
  float lo;  // the model's bounds: a cell outside them has blown up
  float hi;
  float axx;  // the tensor per unit of D (ANISOTROPIC)
  float axy;
  float ayy;
};

struct RdReactPush {
  int width;
  int height;
  int stride4;
  int step;
  float tau;     // time this pass covers
  int substeps;  // RK4 steps for Gray-Scott and Turing
  RdRates rates;
  float lo;
  float hi;
};

struct RdDiffusePush {
  int width;          // cells per row
  int height;         // rows
  int stride4;        // vec4s per padded row
  int plane;          // which plane this dispatch convolves
  int radius;         // r: taps -r..r
  int kernel_offset;  // where this plane's T_0 .. T_r start in `kernel`
};

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::RdRates) == 32);
static_assert(sizeof(kiln::shader::RdPush) == 76);
static_assert(sizeof(kiln::shader::RdReactPush) == 64);
static_assert(sizeof(kiln::shader::RdDiffusePush) == 24);
#endif

#endif
