#pragma once
// A double-precision CPU evaluation of the noise baker's definition, for `kiln bench noise` to
// measure the kernel's error against. (The tests carry their own, independent reference.)
#include "kiln/bakers/noise/noise.h"

namespace kiln::bakers {

// Improved noise at (x, y, z) with lattice periods (256 when not tiling), and its x, y gradient.
double reference_noise(const std::array<int, 256>& perm, double x, double y, double z, const long long period[3],
                       double* dx = nullptr, double* dy = nullptr);

// Texel (i, j) of a bake with settings s: value, and derivatives per unit texture coordinate.
double reference_texel(const NoiseSettings& s, int i, int j, double* du = nullptr, double* dv = nullptr);

}  // namespace kiln::bakers
