// The reaction-diffusion baker's prepare(): the grid from the keys or the init image, the input
// maps' shapes checked, the coefficient fields used, the split solver's kernels, the frames, and
// the device buffers of the state.
#include "kiln/bakers/rd/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

std::set<std::int64_t> frames_before_last(const RdSettings& s, std::int64_t steps) {
  std::set<std::int64_t> frame_steps;
  if (s.every > 0)
    for (std::int64_t k = 0; k < steps; k += s.every) frame_steps.insert(k);
  for (double f : s.frames)
    if (std::int64_t(f) < steps) frame_steps.insert(std::int64_t(f));
  return frame_steps;
}

BakePlan prepare_rd(const job::Entry& e, const PlanInputs& in) {
  RdPlan p;
  RdSettings& s = p.settings;
  s = rd_settings(e);
  if (!e.setting("init").value.word) {
    const InputInfo init = in.input(e, "init");
    if (!e.given("size")) {
      s.width = init.shape.width;
      s.height = init.shape.height;
    }
    require_input_size(e, "init", init, s.width, s.height,
                       concat("the grid is ", s.width, "x", s.height, " (set size to match, or leave it out)"));
    require_input_channels(e, "init", init, s.model == RdModel::Linear ? 1 : 2,
                           concat(s.model == RdModel::Linear ? "the linear model needs C" : "its model needs U and V",
                                  " (one channel per morphogen)"));
  }
  // The coefficient maps' shapes, which the run would refuse.
  for (const auto& m : kFieldMaps)
    if (e.has(m.key))
      require_input_size(e, m.key, in.input(e, m.key), s.width, s.height,
                         concat("the grid is ", s.width, "x", s.height));
  if (e.has("anisotropy_map")) {
    const InputInfo map = in.input(e, "anisotropy_map");
    require_input_size(e, "anisotropy_map", map, s.width, s.height, concat("the grid is ", s.width, "x", s.height));
    require_input_channels(e, "anisotropy_map", map, 2, "an anisotropy map holds an angle and a ratio per cell");
  }
  p.fields_used = s.model == RdModel::Turing ? 1u << shader::FIELD_BETA : 0u;
  for (const auto& m : kFieldMaps)
    if (e.has(m.key)) p.fields_used |= 1u << m.plane;
  if (e.has("anisotropy_map")) p.fields_used |= 1u << shader::FIELD_TENSOR;
  p.field_planes = e.has("anisotropy_map") ? shader::FIELD_PLANES_TENSOR : shader::FIELD_PLANES;
  p.frames = e.has("output") && job::holds(e.text("output"), job::kFramePlaceholder);
  for (std::int64_t step : frames_before_last(s, s.steps)) p.frame_steps.push_back(step);
  if (s.split) {
    const int planes = s.model == RdModel::Linear ? 1 : 2;
    const double d[2] = {s.model == RdModel::Linear ? s.diffusion : s.du, s.dv};
    for (int axis = 0; axis < 2; ++axis)
      for (int plane = 0; plane < planes; ++plane) {
        auto k =
            discrete_gaussian(d[plane] * s.dt / (s.spacing * s.spacing), axis == 0 ? s.width : s.height, s.periodic);
        p.kernel_offset[axis][plane] = int(p.kernel_weights.size());
        p.kernel_radius[axis][plane] = int(k.size()) - 1;
        p.kernel_weights.insert(p.kernel_weights.end(), k.begin(), k.end());
      }
  }
  const std::uint64_t state_bytes = plane_floats(s) * 4 * 2;
  p.state_a = p.buffers.add("reaction-diffusion state", state_bytes);
  p.state_b = p.buffers.add("reaction-diffusion state", state_bytes);
  p.status = p.buffers.add("blow-up flag", 4);
  p.fields = p.buffers.add("coefficient fields", p.fields_used ? plane_floats(s) * 4 * p.field_planes : 16,
                           gpu::Memory::Upload);
  if (s.split) p.kernels = p.buffers.add("diffusion kernels", p.kernel_weights.size() * 4, gpu::Memory::Upload);
  BakePlan plan;
  plan.result = {s.width, s.height,
                 s.model == RdModel::Linear ? std::vector<std::string>{"C"} : std::vector<std::string>{"U", "V"}};
  plan.phases = {p.buffers};
  if (p.frames) {  // every frame but the last as the run makes it; the last is the result
    plan.parts.assign(p.frame_steps.size(), PartSource{0, -1, true});
    plan.parts.push_back({});
  }
  bind_run(plan, e, std::move(p), run_rd);
  return plan;
}

}  // namespace kiln::bakers
