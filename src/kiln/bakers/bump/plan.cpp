// The bump baker's prepare(): the passes of a bake from a fused noise entry, a height map by
// differences or spectrally, each with its device buffers band by band, checked before anything runs.
#include <algorithm>

#include "kiln/bakers/bump/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

using shader::BUMP_HALO;

std::vector<std::string> map_channels(const BumpSettings& s) {
  if (!surface_map(s)) return {"dDdu", "dDdv"};
  std::vector<std::string> c = s.map == shader::BUMP_MAP_POSITION ? std::vector<std::string>{"X", "Y", "Z"}
                                                                  : std::vector<std::string>{"R", "G", "B"};
  if (s.fold) c.push_back("fold");
  if (s.angle) c.push_back("angle");
  return c;
}

namespace {

std::uint64_t map_row_bytes(int width, const BumpSettings& s) {
  return std::uint64_t(width) * sizeof(float) * map_channels(s).size();
}

HeightsPass plan_heights(const gpu::DeviceProfile& device, int W, int H, const BumpSettings& s) {
  HeightsPass p;
  p.stride4 = (W + 2 * BUMP_HALO + 3) / 4;
  const std::uint64_t in_row = std::uint64_t(p.stride4) * 16, derivative_row = std::uint64_t(W) * 8;
  // The map is written by the device into the result image's bands; its derivatives too, when
  // they are the map.
  const gpu::BandLayout bands =
      gpu::plan_bands(device.limits, device.band_bytes, surface_map(s) ? map_row_bytes(W, s) : derivative_row, H);
  p.buffers.set_result(bands, "bump band");
  for (int b = 0; b < bands.count(); ++b) {
    const std::uint64_t rows = std::uint64_t(bands.rows_in(b));
    p.heights.push_back(p.buffers.add("height band", in_row * (rows + 2 * BUMP_HALO), gpu::Memory::Upload));
    if (surface_map(s)) p.derivatives.push_back(p.buffers.add("derivative band", derivative_row * rows));
    p.displacements.push_back(p.buffers.add("displacement band", surface_map(s) ? std::uint64_t(W) * 4 * rows : 4));
  }
  return p;
}

SpectralPass plan_spectral(const gpu::DeviceProfile& device, int n, int count) {
  SpectralPass p;
  p.n = n;
  p.bands = gpu::plan_bands(device.limits, device.band_bytes, std::uint64_t(n) * 4, count);
  p.twiddles = p.buffers.add("FFT twiddles", std::uint64_t(std::max(1, n / 2)) * 8, gpu::Memory::Upload);
  for (int b = 0; b < p.bands.count(); ++b) {
    const std::uint64_t bytes = std::uint64_t(n) * 4 * p.bands.rows_in(b);
    p.rows_in.push_back(p.buffers.add("spectral rows", bytes, gpu::Memory::Upload));
    p.rows_out.push_back(p.buffers.add("spectral derivatives", bytes));
  }
  return p;
}

// The checks a height map of W x H must pass before it is differenced (exit 3 or 5).
void check_heights(int W, int H, const BumpSettings& s) {
  if (s.filter == shader::FILTER_SPECTRAL) {
    auto power_of_two = [](int n) { return n > 0 && (n & (n - 1)) == 0; };
    if (s.wrap[0] != Wrap::Repeat || s.wrap[1] != Wrap::Repeat || s.surface == shader::SURFACE_SPHERE)
      throw Error(ExitCode::Unsupported,
                  "filter = \"spectral\" differentiates periodic maps only: it needs wrap = "
                  "\"repeat\" on both axes (and no sphere, whose v runs over the poles)");
    if (!power_of_two(W) || !power_of_two(H) || W > shader::SPECTRAL_MAX || H > shader::SPECTRAL_MAX)
      throw Error(ExitCode::Unsupported,
                  concat("filter = \"spectral\" takes power-of-two sizes up to ", shader::SPECTRAL_MAX, " (got ", W,
                         "x", H, "); use central4 for other sizes"));
    return;
  }
  const int min_texels = s.filter == shader::FILTER_CENTRAL4 ? 5 : 3;
  if ((s.wrap[0] == Wrap::Clamp && W < min_texels) || (s.wrap[1] == Wrap::Clamp && H < min_texels))
    throw Error(ExitCode::InvalidInput, concat("a ", W, "x", H,
                                               " height map is too small for one-sided stencils under "
                                               "wrap = clamp (at least ",
                                               min_texels, " texels per clamped axis)"));
  if (s.surface == shader::SURFACE_SPHERE && W % 2 != 0)
    throw Error(ExitCode::InvalidInput,
                concat("a sphere's height map needs an even width, so that the neighbour across "
                       "a pole (half a turn away) is a texel (got ",
                       W, ")"));
}

}  // namespace

FieldsPass plan_fields(const gpu::DeviceProfile& device, int W, int H, const BumpSettings& s) {
  FieldsPass p;
  if (!surface_map(s)) return p;  // the derivatives are the map: no device work
  const gpu::BandLayout bands = gpu::plan_bands(device.limits, device.band_bytes, map_row_bytes(W, s), H);
  p.buffers.set_result(bands, "surface map band");
  for (int b = 0; b < bands.count(); ++b) {
    const std::uint64_t texels = std::uint64_t(W) * bands.rows_in(b);
    p.derivatives.push_back(p.buffers.add("derivative band", texels * 8, gpu::Memory::Upload));
    p.displacements.push_back(p.buffers.add("displacement band", texels * 4, gpu::Memory::Upload));
  }
  return p;
}

BumpPlan plan_from_heights(const gpu::DeviceProfile& device, int W, int H, const BumpSettings& s) {
  check_heights(W, H, s);
  BumpPlan p;
  p.settings = s;
  p.width = W;
  p.height = H;
  if (s.filter == shader::FILTER_SPECTRAL) {
    p.from = BumpPlan::From::Spectral;
    p.rows = plan_spectral(device, W, H);
    p.columns = plan_spectral(device, H, W);
    p.fields = plan_fields(device, W, H, s);
  } else {
    p.heights = plan_heights(device, W, H, s);
  }
  return p;
}

BakePlan prepare_bump(const job::Entry& e, const PlanInputs& in) {
  const BumpSettings s = bump_settings(e);
  BumpPlan plan;
  if (auto f = in.fused.find(e.text("input")); f != in.fused.end()) {
    // The noise's own pass evaluates its exact gradient: no height is baked, nothing differenced.
    NoiseSettings ns = noise_settings(*f->second);
    ns.derivatives = true;
    plan.from = BumpPlan::From::Noise;
    plan.settings = s;
    plan.width = ns.width;
    plan.height = ns.height;
    plan.noise = plan_noise(in.device, ns);
    plan.fields = plan_fields(in.device, ns.width, ns.height, s);
  } else {
    const InputInfo input = in.input(e, "input");
    if (input.shape.width > 0 && s.channel >= int(input.shape.channels.size()))
      throw e
          .key_error("channel", concat("is ", s.channel, ", but ", input.what, " is read as ",
                                       input.shape.channels.size(), " channel(s), ", io::listed(input.shape.channels),
                                       ", counted from 0 (input_channels chooses others)"))
          .with_code(ExitCode::InvalidInput);
    plan = plan_from_heights(in.device, input.shape.width, input.shape.height, s);
  }
  BakePlan out;
  out.result = {plan.width, plan.height, map_channels(s)};
  out.phases = plan.phases();
  bind_run(out, e, std::move(plan), run_bump);
  return out;
}

}  // namespace kiln::bakers
