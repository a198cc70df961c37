// The noise baker's prepare(): the octave table, the corner hashes and the result's bands, each a
// device buffer, with the run bound to the plan.
#include "kiln/bakers/noise/plan.h"
#include "kiln/bakers/noise/noise.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

NoisePlan plan_noise(const gpu::DeviceProfile& device, const NoiseSettings& s) {
  NoisePlan plan;
  plan.settings = s;
  plan.shape = {s.width, s.height,
                s.curl          ? std::vector<std::string>{"X", "Y"}
                : s.derivatives ? std::vector<std::string>{"Y", "dYdu", "dYdv"}
                                : std::vector<std::string>{"Y"}};
  const std::uint64_t row_bytes = std::uint64_t(s.width) * plan.shape.channels.size() * sizeof(float);
  const int warp_octaves = s.warp_amplitude != 0 ? 2 * s.warp_octaves : 0;
  plan.octaves = plan.buffers.add("noise octaves", sizeof(shader::NoiseOctaves), gpu::Memory::Upload);
  if (!s.perlin_rows()) plan.warp = plan.buffers.add("warp octaves", sizeof(shader::NoiseOctaves), gpu::Memory::Upload);
  plan.lattice = plan.buffers.add(
      "noise lattice hashes",
      std::uint64_t(s.octaves + warp_octaves) * shader::NOISE_TABLE_WORDS * sizeof(std::uint32_t), gpu::Memory::Upload);
  plan.buffers.set_result(gpu::plan_bands(device.limits, device.band_bytes, row_bytes, s.height),
                          concat("noise ", s.width, "x", s.height, "x", plan.shape.channels.size(), " float"));
  return plan;
}

BakePlan prepare_noise(const job::Entry& e, const PlanInputs& in) {
  NoisePlan noise = plan_noise(in.device, noise_settings(e));
  BakePlan plan;
  plan.result = noise.shape;
  plan.phases = {noise.buffers};
  bind_run(
      plan, e, std::move(noise),
      +[](gpu::Context& ctx, const job::Entry&, const NoisePlan& p, const BakeInputs&, const Log&) {
        return run_noise(ctx, p);
      });
  return plan;
}

}  // namespace kiln::bakers
