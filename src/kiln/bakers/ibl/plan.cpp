// The ibl baker's prepare(): the finest source level for the input, its conversion to GL faces
// (none where a lat-long's SH are its own texels'), the kernels' buffers for the map asked for,
// and the conversions to OpenEXR's cube.
#include <algorithm>
#include <cmath>

#include "kiln/bakers/environment/environment.h"
#include "kiln/bakers/ibl/math.h"
#include "kiln/bakers/ibl/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

int level_face(const IblSettings& s, int m) { return std::max(1, s.size >> m); }

double level_roughness(const IblSettings& s, int m) { return s.mips > 1 ? double(m) / (s.mips - 1) : 0.0; }

int level_first_row(const IblSettings& s, int m) {
  int row = 0;
  for (int k = 0; k < m; ++k) row += 6 * level_face(s, k);
  return row;
}

namespace {

constexpr int kMaxSourceFace = 1024;     // the finest level read from the input for a specular chain
constexpr int kMaxQuadratureFace = 512;  // ... for irradiance and SH: 1.5 M texels integrated in double

// Whether the map is made from the environment's spherical harmonics alone.
bool uses_sh(const IblSettings& s) { return s.map == IblMap::Sh || (s.map == IblMap::Irradiance && s.sh_irradiance); }

// The finest source level: for a specular chain, the output's face times a power of two, about as
// fine as the input (at least the output); otherwise twice the input's resolution, from 32 to 512.
int source_face(const IblSettings& s, const EnvLayout& from) {
  double texels = double(from.width) * from.height;
  if (from.mapping == EnvMapping::Cube || from.mapping == EnvMapping::CubeOpenExr)
    texels = 6.0 * from.face * from.face;
  else if (from.mapping == EnvMapping::Sphere)
    texels *= kPi / 4;
  const double input_face = std::sqrt(texels / 6);
  if (s.map == IblMap::Specular) {
    int n = s.size;
    while (2 * n <= std::min<double>(input_face * 1.25, kMaxSourceFace)) n *= 2;
    return n;
  }
  // Quadratures over the sphere: twice as fine as the input, so that the rule's own error stays
  // below the input's interpolation error.
  int n = 32;
  while (n < std::min<double>(2 * input_face, kMaxQuadratureFace)) n *= 2;
  return n;
}

// The moment tree's levels for a chain: its finest faces (at most the source's, at most
// 2^(IBL_TREE_LEVELS - 1)) as fine as the narrowest lobe's tolerance asks, and at least 64 (what
// the horizon's refinement reaches for broad lobes).
int tree_levels(const IblSettings& s) {
  const double r = level_roughness(s, 1), alpha = std::max(r * r, 1e-6);
  const double finest = std::max(64.0, 1 / (tree_tolerance(alpha).near * alpha));
  int levels = 1;
  while (levels < shader::IBL_TREE_LEVELS && (1 << levels) <= s.source_face && (1 << (levels - 1)) < finest) ++levels;
  return levels;
}

}  // namespace

BakePlan prepare_ibl(const job::Entry& e, const PlanInputs& in) {
  IblPlan plan;
  IblSettings& s = plan.settings;
  s = ibl_settings(e);
  BakePlan out;
  const auto& device = in.device;
  if (s.map == IblMap::Brdf) {
    plan.nodes = plan.work.add("BRDF quadrature nodes", sizeof(shader::IblBrdfNodes), gpu::Memory::Upload);
    plan.work.set_result(gpu::plan_bands(device.limits, device.band_bytes, std::uint64_t(s.size) * 8, s.size),
                         "BRDF table band");
    out.result = {s.size, s.size, {"R", "G"}};
    out.phases = {plan.work};
    bind_run(out, e, std::move(plan), run_ibl);
    return out;
  }
  const InputInfo input = in.input(e, "input");
  plan.from = environment_layout(e, input, in.log);
  s.source_face = source_face(s, plan.from);
  plan.options.rotate_degrees = s.rotate_degrees;
  const bool latlong = plan.from.mapping == EnvMapping::LatLong || plan.from.mapping == EnvMapping::LatLongOpenExr;
  if (!(latlong && uses_sh(s)))  // a lat-long's SH are its own texels' (project_sh_latlong)
    plan.conversion = plan_conversion(device, plan.from, cube_layout(CubeLayout::Faces, s.source_face),
                                      int(input.shape.channels.size()), plan.options);
  const std::vector<std::string> rgb = {"R", "G", "B"};
  if (s.map == IblMap::Sh) {
    out.result = {9, 1, rgb};
  } else if (s.map == IblMap::Irradiance) {
    out.result = {s.size, 6 * s.size, rgb};
    if (!s.sh_irradiance) {
      const int nc = std::min(kIrradianceSourceFace, s.source_face);
      plan.moments = plan.work.add("irradiance source moments", stack_texels(nc) * 48, gpu::Memory::Upload);
      plan.bright = plan.work.add("bright texels", std::uint64_t(shader::IBL_MAX_BRIGHT) * 32, gpu::Memory::Upload);
      plan.irradiance = plan.work.add("irradiance cube", stack_texels(s.size) * 16);
    }
  } else {
    plan.tree_levels = tree_levels(s);
    plan.tree = plan.work.add("moment tree",
                              2 * ((std::uint64_t(1) << (2 * plan.tree_levels)) - 1) * 16 * shader::IBL_TREE_TEXEL,
                              gpu::Memory::Upload);
    for (int m = 1; m < s.mips; ++m)
      plan.levels.push_back(plan.work.add(concat("specular level ", m), stack_texels(level_face(s, m)) * 16));
    out.result = {s.size, level_first_row(s, s.mips), rgb};
  }
  if (s.layout == CubeLayout::OpenExr && s.map != IblMap::Sh)
    for (int m = 0; m < (s.map == IblMap::Specular ? s.mips : 1); ++m) {
      const int n = level_face(s, m);
      EnvmapOptions copy;
      copy.taps_per_axis = 1;
      plan.openexr.push_back(
          plan_conversion(device, cube_layout(CubeLayout::Faces, n), cube_layout(CubeLayout::OpenExr, n), 3, copy));
    }
  if (plan.conversion) out.phases.push_back(plan.conversion->buffers);
  out.phases.push_back(plan.work);
  for (const auto& c : plan.openexr) out.phases.push_back(c.buffers);
  // Cube outputs are written as they are made (level after level, in their layout).
  for (std::size_t p = 0; p < output_parts(e).size(); ++p) out.parts.push_back({0, -1, s.map != IblMap::Sh});
  bind_run(out, e, std::move(plan), run_ibl);
  return out;
}

}  // namespace kiln::bakers
