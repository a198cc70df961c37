#pragma once
// The envmap kind: an environment map converted into another (lat-long, a cube in any of five
// layouts, sphere map), rotated or mirrored, on the environment service
// (kiln/bakers/environment/environment.h), whose resampling runs compute/envmap.comp.
#include <array>
#include <optional>
#include <string>

#include "kiln/bakers/environment/environment.h"

namespace kiln::bakers {

struct EnvmapSettings : EnvironmentSettings {
  std::string to = "cube";                 // cube, sphere, latlong
  std::optional<CubeLayout> layout;        // the output cube's; default: output_cube_layout
  std::optional<std::array<int, 2>> size;  // texels; default: the input's resolution
  int samples = 0;                         // taps per texel, a square; 0: auto
  bool mirror = false;                     // left-right, after the rotation
};
const job::SettingsKeys<EnvmapSettings>& envmap_keys();
EnvmapSettings envmap_settings(const job::Entry& e);

Baker envmap_baker();

}  // namespace kiln::bakers
