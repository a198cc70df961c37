#pragma once
// What the ibl baker's CPU math (math.cpp) gives its plan and run, all in double on the host: the
// source chain of GL faces, the quadratures over them (SH, irradiance moments, the moment tree)
// and the bright texels split off for irradiance.
#include <array>
#include <cstddef>
#include <vector>

#include "kiln/bakers/ibl/ibl.h"

namespace kiln::bakers {

inline constexpr double kPi = 3.14159265358979323846;
// The moment tree (ibl_specular.comp) refines a texel while it is wider than `near` times the
// lobe's width (2 alpha) and, near n, `far` times its distance from n: from 0.5 to 0.25 the error
// fell 10x, the time rose 4x (docs/BENCHMARKS.md). Lobes below r = 1/4 (at most a quarter of a chain's levels,
// not bound by the accuracy goal, but most of its texels) take a coarser tree.
struct TreeTolerance {
  double near, far;
};
inline TreeTolerance tree_tolerance(double alpha) {
  return alpha >= 0.0625 ? TreeTolerance{0.4, 0.4} : TreeTolerance{1, 1};
}

// The unit direction of texel (i, j)'s centre on face f of an n x n GL cube.
std::array<double, 3> texel_direction(int f, int i, int j, int n);

// The texels of a stack of six n x n faces.
inline std::size_t stack_texels(int n) { return std::size_t(6) * n * n; }

// ---- The source chain: GL faces stacked (N x 6N), RGBA, each level the 2x2 box of the one above.

struct Chain {
  std::vector<float> texels;                // 4 floats per texel, level after level
  std::vector<std::pair<int, int>> levels;  // (first texel, face size)
  const float* level(int l) const { return texels.data() + std::size_t(levels[l].first) * 4; }
};

// The channels an environment's R, G, B are: its first three, or its first as grey.
std::array<int, 3> rgb_channels(const io::Image& image);

// Each texel as RGB (rgb_channels), A = 0.
std::vector<float> rgba_of(const io::Image& image);

// The chain of a stack of n x n RGBA faces, down to faces of `coarsest` texels.
Chain build_chain(std::vector<float> rgba, int face, int coarsest);

// A stack of six faces (N x 6N, RGBA) as an RGB image.
io::Image rgb_image(const float* rgba, int n);

// c_i = sum over texels of L Y_i(d) dOmega: the order-2 coefficients of a stack of faces.
ShCoefficients project_sh(const float* rgba, int n);

// The first moments m_c = int L_c(l) l dl / pi of each texel of an n_coarse face stack, from the
// texels of a finer stack (n_fine a multiple of n_coarse): 3 vec4 per coarse texel.
std::vector<float> irradiance_moments(const float* rgba, int n_fine, int n_coarse);

// The moment tree (ibl_shared.h, IblTreePush) of a stack of n x n RGBA faces with `levels` levels:
// each texel of the finest (faces of F = 2^(levels - 1) <= n) gathers the texels of `rgba` whose
// centres it holds, each a point with its exact solid angle; each coarser texel its four children.
// Sums are raw (int l, int l l^T, ...) until the end, where they are taken about the centroid.
std::vector<float> moment_tree(const float* rgba, int n, int levels);

// The refinement thresholds of the tree for a lobe of roughness alpha.
void tree_thresholds(double alpha, int levels, shader::IblSpecularPush& push);

// The bright part of the environment, split off in place: each texel's excess over a threshold
// (its colour scaled so that its largest channel falls to the threshold) is removed from `rgba`
// and gathered, texel power and power-weighted direction, on faces of at most kBrightFace; the
// list holds (direction, 0), (power r, g, b, 0) per gathered texel with any. The threshold starts
// at kBrightFactor times the mean and doubles until the list fits IBL_MAX_BRIGHT.
std::vector<float> split_bright(std::vector<float>& rgba, int n);

// E(n) / pi from the order-2 coefficients at each texel centre of an n x 6n stack (RGB).
io::Image sh_irradiance(const std::array<std::array<double, 3>, 9>& c, int n);

}  // namespace kiln::bakers
