// The image-based-lighting kernels' contract with the host (compute/ibl_*.comp, ibl.glsl;
// src/kiln/bakers/ibl/). docs/CONVENTIONS.md (Image-based lighting) states each integral.
#ifndef KILN_IBL_SHARED_H
#define KILN_IBL_SHARED_H
#include "shared.h"

KILN_SHADER_BEGIN

const int IBL_GROUP_SIZE = 64;  // invocations per workgroup (x), one output texel each

// One level of the prefiltered specular chain by a sum over the environment's moment tree. Level
// k of the tree has GL faces of 2^k texels and starts at tree texel 2 (4^k - 1); a tree texel is
// IBL_TREE_TEXEL vec4: (c, A), (P, m_r.x), (m_r.yz, m_g.xy), (m_g.z, m_b), then the second
// moments' xx yy zz for r, g, b and the solid angle (3 vec4), then their xy xz yz (3 vec4), where
// A is the texel's solid angle, c = int l dl / A its centroid, P = int L dl its power, and
// m = int L (l - c) dl and Q = int L (l - c)(l - c)^T dl (and the same with L = 1) its moments
// about c. A texel is refined into its four children where it is coarse for the lobe there
// (the cosine of its angle to n above refine_cos of its level) or straddles the horizon (|cosine|
// below horizon_sin); otherwise it adds f P + f' n.m + f'' n^T Q n / 2 at t = n.c, f(t) = D(h) t
// the lobe as a function of t = n.l (exact to second order in t across the texel), to a sum
// normalised by the same sum for L = 1.
const int IBL_TREE_TEXEL = 10;  // vec4 per tree texel
const int IBL_TREE_LEVELS = 8;  // faces of 1 .. 128 texels, at most
struct IblSpecularPush {
  int face;  // this level's face size, texels
  int row0;
  int rows;
  float a2;    // alpha^2
  int levels;  // tree levels (the finest has faces of 2^(levels - 1))
  int pad0, pad1, pad2;
  vec4 refine_cos[IBL_TREE_LEVELS / 4];   // per tree level; above 1 where none is refined
  vec4 horizon_sin[IBL_TREE_LEVELS / 4];  // per tree level; 0 where none is refined
};
const int IBL_MAX_BRIGHT = 4096;  // bright texels summed exactly, at most

// Irradiance E(n) / pi by the exact cosine convolution over the texels of a coarse source: each
// source texel carries its first moments m_c = int L_c(l) l dl / pi (one vec4 per channel); the
// environment's bright texels (a sun) come apart, each as a point with its power, so that no
// bright texel straddles a horizon coarsely.
struct IblIrradiancePush {
  int face;  // output face size, texels
  int row0;
  int rows;
  int sources;  // source texels
  int bright;   // entries of the bright list, each (direction, 0), (power r, g, b, 0)
  int pad0, pad1, pad2;
};

// The split-sum BRDF table: a product Gauss-Legendre rule over the GGX sample space (xi, phi).
struct IblBrdfPush {
  int size;  // N x N texels
  int row0;
  int rows;
  int nodes;  // Gauss-Legendre nodes in xi over [0, 1] and in phi over each xi's visible interval
};
const int IBL_MAX_XI_NODES = 256;
struct IblBrdfNodes {
  vec4 nodes[IBL_MAX_XI_NODES / 2];  // (x_2k, w_2k, x_2k+1, w_2k+1) on [0, 1]
};

// The real spherical-harmonic basis to order 2 (Ramamoorthi and Hanrahan 2001), in the order
// (l, m) = (0, 0), (1, -1), (1, 0), (1, 1), (2, -2), (2, -1), (2, 0), (2, 1), (2, 2): the SH map's
// coefficients and the preview's irradiance from them. Double on the host, float in kernels.
#ifdef __cplusplus
#define KILN_SH_REAL double
#else
#define KILN_SH_REAL float
#endif
const KILN_SH_REAL SH_C0 = 0.28209479177387814;  // sqrt(1 / 4pi)
const KILN_SH_REAL SH_C1 = 0.4886025119029199;   // sqrt(3 / 4pi)
const KILN_SH_REAL SH_C2 = 1.0925484305920792;   // sqrt(15 / 4pi)
const KILN_SH_REAL SH_C3 = 0.31539156525252005;  // sqrt(5 / 16pi)
const KILN_SH_REAL SH_C4 = 0.5462742152960396;   // sqrt(15 / 16pi)
// The nine basis functions at the unit direction (x, y, z), as an initialiser list.
#define KILN_SH_BASIS(x, y, z)                                                                           \
  SH_C0, SH_C1*(y), SH_C1*(z), SH_C1*(x), SH_C2*(x) * (y), SH_C2*(y) * (z), SH_C3*(3.0 * (z) * (z)-1.0), \
      SH_C2*(x) * (z), SH_C4*((x) * (x) - (y) * (y))

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::IblSpecularPush) == 96);
static_assert(sizeof(kiln::shader::IblIrradiancePush) == 32);
static_assert(sizeof(kiln::shader::IblBrdfPush) == 16);
static_assert(sizeof(kiln::shader::IblBrdfNodes) == 16 * kiln::shader::IBL_MAX_XI_NODES / 2);
#endif

#endif
