#pragma once
// The Utah teapot's bicubic Bezier patches, for previews (compute/preview.glsl ray-casts them).
#include <array>

#include "compute/preview_shared.h"

namespace kiln::bakers {

inline constexpr int kTeapotPatches = shader::TEAPOT_PATCHES;

// A patch's 16 control points P[4 * row + column]: p(u, v) = sum B_column(u) B_row(v) P, with
// Bernstein polynomials B; world units as published (the teapot is 3.15 tall), +y up, the spout
// towards +x. Every patch's p_u x p_v points outwards.
using TeapotPatch = std::array<std::array<double, 3>, 16>;

std::array<TeapotPatch, kTeapotPatches> teapot_patches();

}  // namespace kiln::bakers
