#pragma once
// The bump baker (SPEC section 2): derivative maps, normal maps, exact normals and displaced
// positions of parametric surfaces, from a height map or a noise entry's analytic gradient.
// Kernels: compute/bump.comp (difference stencils), compute/spectral_row.comp (FFT derivative),
// compute/bump_surface.comp (normals and positions, with compute/surface.glsl).
#include "kiln/bakers/baker.h"

namespace kiln::bakers {

enum class BumpFilter { Central = 0, Central4 = 1, Sobel = 2, Scharr = 3, Spectral = 4 };
enum class Wrap { Repeat, Clamp, Mirror };
enum class BumpMap { Derivatives = -1, TangentNormal = 0, ObjectNormal = 1, Position = 2 };
enum class Surface { Plane = 0, Sphere = 1, Cylinder = 2, Torus = 3 };

struct BumpSettings {
  double height_scale = 1.0;  // world units of displacement per unit of input value
  double mid_level = 0.0;     // input value of zero displacement
  BumpFilter filter = BumpFilter::Central4;
  Wrap wrap_u = Wrap::Repeat, wrap_v = Wrap::Repeat;
  BumpMap map = BumpMap::Derivatives;
  Surface surface = Surface::Plane;
  double tile_u = 1.0, tile_v = 1.0;  // plane: world size of the tile
  double radius = 1.0;                // sphere, cylinder; torus: major radius
  double minor_radius = 0.25;         // torus tube
  double length = 1.0;                // cylinder
  bool exact = true;                  // exact normals (keep D n_u, D n_v) or Blinn's
  bool fold = false;                  // add channel `fold`: 1 where 1 + D k <= 0
  bool angle = false;                 // add channel `angle`: degrees between Blinn and exact
  bool green_up = true;               // OpenGL: +Y towards the top row; DirectX: towards the bottom
  bool unorm = false;                 // normals stored as n * 0.5 + 0.5
};

BumpFilter bump_filter(const std::string& name);  // "central4" -> BumpFilter::Central4, ...
BumpSettings bump_settings(const job::Entry& e);
Baker bump_baker();

// Row or column `r` of a map of `n` under a wrap mode (clamp returns the edge).
int wrap_index(int r, int n, Wrap w);

// Derivative map (dDdu, dDdv) of channel `channel` of a height image, by finite differences.
TaskResult bump_from_heights(gpu::Context& ctx, const io::Image& heights, int channel, const BumpSettings& s);
// The requested map from fields D, dD/du, dD/dv (channels in that order, world units).
TaskResult bump_from_fields(gpu::Context& ctx, const io::Image& fields, const BumpSettings& s);

}  // namespace kiln::bakers
