#pragma once
// The bump baker: derivative maps, normal maps, exact normals and displaced positions of
// parametric surfaces, from a height map or a noise entry's analytic gradient (docs/CONVENTIONS.md,
// Bump maps). Kernels: compute/bump.comp (difference stencils), compute/spectral_row.comp (FFT
// derivative), compute/bump_surface.comp (normals and positions, with compute/surface.glsl); their
// contract with the host: compute/bump_shared.h.
#include <array>

#include "compute/bump_shared.h"
#include "kiln/bakers/baker.h"
#include "kiln/core/enum_table.h"

namespace kiln::bakers {

enum class Wrap { Repeat, Clamp, Mirror };

// The words of keys filter, wrap, map and surface, with their values (compute/bump_shared.h's).
const EnumTable<int>& bump_filters();
const EnumTable<Wrap>& wraps();
const EnumTable<int>& bump_maps();
const EnumTable<int>& surfaces();

// The keys of a height map, shared with the kinds that read one (a preview's exact normals).
struct HeightSettings {
  int channel = 0;            // the input's channel holding heights
  double height_scale = 1.0;  // world units of displacement per unit of input value
  double mid_level = 0.0;     // input value of zero displacement
};
job::SettingsKeys<HeightSettings> height_keys();

struct BumpSettings : HeightSettings, SurfaceSize {
  int filter = shader::FILTER_CENTRAL4;
  std::array<Wrap, 2> wrap = {Wrap::Repeat, Wrap::Repeat};  // u, v
  int map = shader::BUMP_MAP_DERIVATIVES;
  int surface = shader::SURFACE_PLANE;
  std::array<double, 2> tile_size = {1.0, 1.0};  // plane: world size of the tile, u and v
  double length = 1.0;                           // cylinder
  bool exact = true;                             // exact normals (keep D n_u, D n_v) or Blinn's
  bool fold = false;                             // add channel `fold`: 1 where 1 + D k <= 0
  bool angle = false;                            // add channel `angle`: degrees between Blinn and exact
  bool green_up = true;                          // OpenGL: +Y towards the top row; DirectX: towards the bottom
  bool unorm = false;                            // normals stored as n * 0.5 + 0.5
};

// The kind's keys, each bound to its member of the settings.
const job::SettingsKeys<BumpSettings>& bump_keys();
// An entry's settings: its keys, with the wrap a sphere or a cylinder implies.
BumpSettings bump_settings(const job::Entry& e);
Baker bump_baker();

// Row or column `r` of a map of `n` under a wrap mode (clamp returns the edge).
int wrap_index(int r, int n, Wrap w);

// The requested map of channel `channel` of a height image, by finite (or spectral) differences.
TaskResult bump_from_heights(gpu::Context& ctx, const io::Image& heights, int channel, const BumpSettings& s);
// The requested map from fields D, dD/du, dD/dv (channels in that order, world units).
TaskResult bump_from_fields(gpu::Context& ctx, const io::Image& fields, const BumpSettings& s);

}  // namespace kiln::bakers
