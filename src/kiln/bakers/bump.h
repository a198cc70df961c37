#pragma once
// The bump baker: derivative maps and tangent-space normal maps from a height map (SPEC section
// 2), or from a noise entry's analytic gradient. Kernels: compute/bump.comp (derivatives) and
// compute/bump_encode.comp (normals).
#include "kiln/bakers/baker.h"

namespace kiln::bakers {

enum class BumpFilter { Central = 0, Central4 = 1, Sobel = 2, Scharr = 3 };
enum class Wrap { Repeat, Clamp, Mirror };
enum class BumpMap { Derivatives, Normal };

struct BumpSettings {
  double height_scale = 1.0;   // world units of displacement per unit of input value
  double mid_level = 0.0;      // input value of zero displacement
  BumpFilter filter = BumpFilter::Central4;
  Wrap wrap_u = Wrap::Repeat, wrap_v = Wrap::Repeat;
  BumpMap map = BumpMap::Derivatives;
  double tile_u = 1.0, tile_v = 1.0;  // world size of the tile, for normals
  bool green_up = true;               // OpenGL: +Y towards the top row; DirectX: towards the bottom
  bool unorm = false;                 // normals stored as n * 0.5 + 0.5
};

BumpSettings bump_settings(const job::Entry& e);
Baker bump_baker();

// Row or column `r` of a map of `n` under a wrap mode (clamp returns the edge).
int wrap_index(int r, int n, Wrap w);

// Derivative map (dDdu, dDdv) of channel `channel` of a height image, by finite differences.
TaskResult bump_from_heights(gpu::Context& ctx, const io::Image& heights, int channel, const BumpSettings& s);
// The requested map from a derivative map (dDdu, dDdv per unit texture coordinate).
TaskResult bump_from_derivatives(gpu::Context& ctx, io::Image derivatives, const BumpSettings& s);

}  // namespace kiln::bakers
