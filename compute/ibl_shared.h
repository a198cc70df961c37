// The image-based-lighting kernels' contract with the host (compute/ibl_*.comp, ibl.glsl;
// src/kiln/bakers/ibl.cpp). docs/CONVENTIONS.md (Image-based lighting) states each integral.
#ifndef KILN_IBL_SHARED_H
#define KILN_IBL_SHARED_H
#include "shared.h"

KILN_SHADER_BEGIN

const int IBL_GROUP_SIZE = 64;  // invocations per workgroup (x), one output texel each
const int IBL_MAX_LEVELS = 16;  // levels of the source chain the specular kernel reads (faces up to 2^15)

// The specular kernel's uniform block (std140): where each level of the source chain lies in its
// texel buffer. The chain is the environment as GL cube faces +X..-Z, each face stored with a
// border of one texel from its neighbours ((N + 2)^2 texels), each level the 2x2 box average of
// the one above.
struct IblChain {
  ivec4 levels[IBL_MAX_LEVELS];  // (first texel, face size N without the border, 0, 0) of each level
  ivec4 count;                   // (levels, 0, 0, 0)
};

// One level of the prefiltered specular chain: each texel's LD(n, alpha) (docs/CONVENTIONS.md),
// v = n, in two parts. The environment's bright texels (a sun) are summed exactly, each with its
// GGX weight; the rest, smooth by construction, by a GGX sample set the host builds once per
// level in the frame of n, each sample read from the chain level its solid angle selects
// (Krivanek and Colbert 2007).
struct IblSpecularPush {
  int face;  // this level's face size, texels
  int row0;  // the band of rows (of the N x 6N stack) this dispatch writes
  int rows;
  int samples;     // entries of the sample buffer, each (h in n's frame, source level)
  int bright;      // entries of the bright list, each (direction, 0), (power r, g, b, 0)
  float a2;        // alpha^2
  float inv_norm;  // 1 / int D(h) (n.l)+ dl at v = n
  int pad;
};
const int IBL_MAX_SAMPLES = 8192;
const int IBL_MAX_BRIGHT = 4096;  // bright texels summed exactly, at most

// Irradiance E(n) / pi by the exact cosine convolution over the texels of a coarse source: each
// source texel carries its first moments m_c = int L_c(l) l dl / pi (one vec4 per channel); the
// environment's bright texels (a sun) come apart, each as a point with its power (ibl_specular's
// bright list), so that no bright texel straddles a horizon coarsely.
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

KILN_SHADER_END

#ifdef __cplusplus
static_assert(sizeof(kiln::shader::IblChain) == 16 * (kiln::shader::IBL_MAX_LEVELS + 1));
static_assert(sizeof(kiln::shader::IblSpecularPush) == 32);
static_assert(sizeof(kiln::shader::IblIrradiancePush) == 32);
static_assert(sizeof(kiln::shader::IblBrdfPush) == 16);
static_assert(sizeof(kiln::shader::IblBrdfNodes) == 16 * kiln::shader::IBL_MAX_XI_NODES / 2);
#endif

#endif
