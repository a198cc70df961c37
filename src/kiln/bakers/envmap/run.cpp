// The envmap kind's run: the input read and checked, converted by the environment service, with
// the output's header (its axes, layout, channels and source) and its sRGB export.
#include "kiln/bakers/envmap/plan.h"
#include "kiln/core/text.h"
#include "kiln/io/display.h"

namespace kiln::bakers {

namespace {

std::string joined(const std::vector<std::string>& words) {
  std::string s;
  for (const auto& w : words) s += (s.empty() ? "" : ", ") + w;
  return s;
}

const char* axes_of(EnvMapping m) {
  switch (m) {
    case EnvMapping::LatLong:
      return "lat-long, convention gl (GL frame, +y up): column centre u = (i + 0.5) / W = atan2(x, z) / 2pi + 1/2, "
             "row centre (j + 0.5) / H = acos(y) / pi (row 0 at the zenith)";
    case EnvMapping::LatLongOpenExr:
      return "lat-long, OpenEXR LatLongMap: pixel i at longitude -2pi (i / (W-1) - 1/2), row j at latitude "
             "-pi (j / (H-1) - 1/2), direction (sin lon cos lat, sin lat, cos lon cos lat)";
    case EnvMapping::CubeOpenExr:
      return "cube, OpenEXR CubeMap: faces +X -X +Y -Y +Z -Z stacked top to bottom, each oriented and edge-aligned "
             "as ImfEnvmap.cpp defines";
    case EnvMapping::Sphere:
      return "sphere map (GL_SPHERE_MAP) seen from +z: s = (i + 0.5) / N rightwards, t = 1 - (j + 0.5) / N upwards "
             "(row 0 at the top); outside the unit disc 0";
    default:
      return "cube, GL faces (docs/CONVENTIONS.md's face table): s rightwards, t down the rows, texel centres at "
             "(2i + 1) / N - 1";
  }
}

}  // namespace

TaskResult run_envmap(gpu::Context& ctx, const job::Entry& e, const EnvmapPlan& whole, const BakeInputs& in,
                      const Log&) {
  const ConversionPlan& plan = whole.conversion;
  const EnvSource src = read_environment(e, "input", in);
  require_finite(src.image(), -1, src.what,
                 "an environment map must be finite (kiln never clamps, and cannot filter "
                 "NaN or infinity)");
  EnvmapResult r = run_conversion(ctx, plan, src.image());
  const EnvLayout &from = plan.from, &to = plan.to;
  TaskResult result;
  result.gpu_ms = r.gpu_ms;
  result.header = {{"kiln:axes", axes_of(to.mapping)},
                   {"kiln:envmap", to.describe()},
                   {"kiln:channels", concat(joined(src.image().channels),
                                            ": the input's channels resampled, values as given (never clamped)")},
                   {"kiln:source",
                    concat(from.describe(), " from ", e.text("input"), "; ", r.taps_per_axis, "x", r.taps_per_axis,
                           " taps per texel, solid-angle weighted; rotate ", format_double(plan.options.rotate_degrees),
                           " degrees", plan.options.mirror ? ", mirrored" : "")}};
  if (to.mapping == EnvMapping::CubeOpenExr) result.envmap = "cube";
  if (to.mapping == EnvMapping::LatLongOpenExr) result.envmap = "latlong";
  if (e.has("export")) result.export_image = io::display_image(r.image, {});  // clamped, sRGB
  result.image = std::move(r.image);
  return result;
}

}  // namespace kiln::bakers
