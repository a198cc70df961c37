// The envmap kind's prepare(): the input's layout, the output's from keys to, layout and size,
// and the conversion's plan (six parts where the output is six face files).
#include <algorithm>
#include <cmath>

#include "kiln/bakers/envmap/plan.h"

namespace kiln::bakers {

namespace {

// ---- The output: what `to`, `layout` and `size` ask for.

EnvLayout output_layout(const job::Entry& e, const EnvLayout& from) {
  const EnvmapSettings s = envmap_settings(e);
  const std::string& to = s.to;
  const bool sized = s.size.has_value();
  const int sw = sized ? (*s.size)[0] : 0, sh = sized ? (*s.size)[1] : 0;
  const bool from_cube = from.mapping == EnvMapping::Cube || from.mapping == EnvMapping::CubeOpenExr;
  const bool from_sphere = from.mapping == EnvMapping::Sphere;
  if (to == "cube") {
    const int n = sized ? sw : from_cube ? from.face : std::max(1, from.width / (from_sphere ? 2 : 4));
    return cube_layout(output_cube_layout(e, s.layout, s.openexr), n);
  }
  if (to == "sphere")
    return sphere_layout(sized ? sw : from_cube ? 2 * from.face : std::max(1, from.width / (from_sphere ? 1 : 2)));
  int w = 0, h = 0;
  if (sized)
    w = sw, h = sw == sh ? std::max(1, sw / 2) : sh;
  else if (from_cube)
    w = 4 * from.face, h = 2 * from.face;
  else if (from_sphere)
    w = 2 * from.width, h = from.width;
  else
    w = from.width, h = from.height;
  return latlong_layout(std::max(w, 2), std::max(h, 2), s.openexr);
}

EnvmapOptions envmap_options(const job::Entry& e) {
  const EnvmapSettings s = envmap_settings(e);
  EnvmapOptions options;
  if (s.samples > 0) options.taps_per_axis = static_cast<int>(std::lround(std::sqrt(double(s.samples))));
  options.rotate_degrees = s.rotate_degrees;
  options.mirror = s.mirror;
  return options;
}

}  // namespace

BakePlan prepare_envmap(const job::Entry& e, const PlanInputs& in) {
  const InputInfo input = in.input(e, "input");
  const EnvLayout from = environment_layout(e, input, in.log);
  const EnvLayout to = output_layout(e, from);
  EnvmapPlan plan{plan_conversion(in.device, from, to, int(input.shape.channels.size()), envmap_options(e))};
  BakePlan out;
  out.result = {to.width, to.height, input.shape.channels};
  out.phases = {plan.conversion.buffers};
  if (to.mapping == EnvMapping::Cube && to.cube == CubeLayout::Faces)
    for (int f = 0; f < 6; ++f) out.parts.push_back({f * to.face, to.face});
  bind_run(out, e, std::move(plan), run_envmap);
  return out;
}

}  // namespace kiln::bakers
