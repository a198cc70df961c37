#pragma once
// Image-based lighting by the split sum (Karis 2013): a GGX-prefiltered specular mip chain, the
// irradiance cube, its spherical harmonics and the BRDF table, from any environment envmap reads
// (kernels compute/ibl_*.comp, contract compute/ibl_shared.h; docs/CONVENTIONS.md states each
// integral). Cube outputs are GL faces in any of envmap's layouts.
#include <array>
#include <vector>

#include "compute/ibl_shared.h"
#include "kiln/bakers/baker.h"
#include "kiln/bakers/environment/environment.h"
#include "kiln/core/enum_table.h"

namespace kiln::bakers {

enum class IblMap { Specular, Irradiance, Sh, Brdf };
const EnumTable<IblMap>& ibl_maps();  // key map: "specular", "irradiance", "sh", "brdf"

// The real orthonormal spherical harmonics of order 2 at the unit vector (x, y, z) of the GL world,
// in the order Y00, Y1-1 (y), Y10 (z), Y11 (x), Y2-2 (xy), Y2-1 (yz), Y20, Y21 (xz), Y22.
std::array<double, 9> sh_basis(double x, double y, double z);
// Lambert's convolution A_l of band l (pi, 2 pi / 3, pi / 4): irradiance E(n) = sum A_l c_lm Y_lm(n).
double sh_cosine_lobe(int band);
// The band l of coefficient i in sh_basis's order (0; 1, 1, 1; 2, ...).
inline int sh_band(int coefficient) { return coefficient == 0 ? 0 : coefficient < 4 ? 1 : 2; }

// Order-2 coefficients, [coefficient][R, G, B].
using ShCoefficients = std::array<std::array<double, 3>, 9>;

// c_i = int L(l) Y_i(l) dl of a lat-long `image` laid out as `layout` (either convention), from
// its own texels, in double: each at its centre's direction with the exact solid angle of its cell
// (docs/CONVENTIONS.md), so that nothing is resampled first. Channel c of the result is the
// image's channel `channels[c]` (-1: zero); the environment is turned by `options` as envmap
// turns its output. The same bytes on every run.
ShCoefficients project_sh_latlong(const io::Image& image, const EnvLayout& layout, const std::array<int, 3>& channels,
                                  const EnvmapOptions& options);

// The solid angle of texel (i, j) of an n x n cube face, steradians (exact).
double cube_texel_solid_angle(int i, int j, int n);

// The Gauss-Legendre nodes and weights on [0, 1].
std::vector<std::pair<double, double>> gauss_legendre_unit(int count);

Baker ibl_baker();

}  // namespace kiln::bakers
