// The noise baker's run: compute/noise.comp over rows of texels for unwarped Perlin noise, else
// compute/noise_field.comp a texel per invocation, band by band, with the octave and corner
// tables math.cpp prepares; the result's header.
#include <algorithm>

#include "kiln/bakers/noise/noise.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"

namespace kiln::bakers {

namespace {

// Runs noise.comp over the bands (unwarped Perlin noise over rows of texels); device ms.
double bake_perlin_rows(gpu::Context& ctx, const NoisePlan& plan, gpu::Workspace& ws,
                        const std::vector<shader::NoiseOctave>& octaves) {
  const NoiseSettings& s = plan.settings;
  using gpu::Binding;
  static const gpu::KernelDesc<shader::NoisePush> kernel = {
      "noise", {Binding::Uniform, Binding::UintTexels, Binding::Storage}, shader::NOISE_GROUP_SIZE};
  const gpu::Kernel<shader::NoisePush> pipeline(ctx, kernel,
                                                gpu::Specialization()
                                                    .set(shader::NOISE_SPEC_FRACTAL, s.fractal)
                                                    .set(shader::NOISE_SPEC_DERIVATIVES, s.derivatives || s.curl)
                                                    .set(shader::NOISE_SPEC_TILEABLE, s.tileable)
                                                    .set(shader::NOISE_SPEC_FLAT_SLICE, flat_slice(octaves))
                                                    .set(shader::NOISE_SPEC_CURL, s.curl));
  const gpu::BandLayout& bands = ws.bands();
  const auto [scale, bias] = normalization(s);
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  double ms = 0;
  for (int b = 0; b < bands.count(); ++b) {
    const shader::NoisePush push = {s.width, bands.first_row(b), bands.rows_in(b), s.octaves, scale, bias};
    const gpu::Buffer* bind[] = {&ws[plan.octaves], &ws[plan.lattice], &ws.result_band(b)};
    // Each invocation bakes NOISE_TEXELS texels in each of NOISE_ROWS rows.
    rec.dispatch(pipeline, bind, push, (s.width + shader::NOISE_TEXELS - 1) / shader::NOISE_TEXELS,
                 static_cast<std::uint32_t>((bands.rows_in(b) + shader::NOISE_ROWS - 1) / shader::NOISE_ROWS));
    if (ctx.interruptible() && b + 1 < bands.count()) ms += rec.submit_and_wait();  // a chance to stop
  }
  return ms + rec.submit_and_wait();
}

// Runs noise_field.comp over the bands (value, cellular or warped noise, a texel per invocation);
// device ms.
double bake_field(gpu::Context& ctx, const NoisePlan& plan, gpu::Workspace& ws) {
  const NoiseSettings& s = plan.settings;
  using gpu::Binding;
  static const gpu::KernelDesc<shader::NoiseFieldPush> kernel = {
      "noise_field",
      {Binding::Uniform, Binding::Uniform, Binding::UintTexels, Binding::Storage},
      shader::NOISE_GROUP_SIZE};
  const gpu::Kernel<shader::NoiseFieldPush> pipeline(ctx, kernel,
                                                     gpu::Specialization()
                                                         .set(shader::NOISE_SPEC_FRACTAL, s.fractal)
                                                         .set(shader::NOISE_SPEC_DERIVATIVES, s.derivatives)
                                                         .set(shader::NOISE_SPEC_TILEABLE, s.tileable)
                                                         .set(shader::NOISE_SPEC_CURL, s.curl)
                                                         .set(shader::NOISE_SPEC_BASIS, s.basis)
                                                         .set(shader::NOISE_SPEC_CELLULAR, s.cellular)
                                                         .set(shader::NOISE_SPEC_DISTANCE, s.distance)
                                                         .set(shader::NOISE_SPEC_WARP, s.warp_amplitude != 0));
  const gpu::BandLayout& bands = ws.bands();
  const auto [scale, bias] = normalization(s);
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  double ms = 0;
  for (int b = 0; b < bands.count(); ++b) {
    const shader::NoiseFieldPush push = {{s.width, bands.first_row(b), bands.rows_in(b), s.octaves, scale, bias},
                                         s.warp_amplitude != 0 ? s.warp_octaves : 0,
                                         float(s.warp_amplitude),
                                         float(s.jitter),
                                         0,
                                         0,
                                         0};
    const gpu::Buffer* bind[] = {&ws[plan.octaves], &ws[plan.warp], &ws[plan.lattice], &ws.result_band(b)};
    rec.dispatch(pipeline, bind, push, static_cast<std::uint32_t>(s.width),
                 static_cast<std::uint32_t>(bands.rows_in(b)));
    if (ctx.interruptible() && b + 1 < bands.count()) ms += rec.submit_and_wait();  // a chance to stop
  }
  return ms + rec.submit_and_wait();
}

}  // namespace

TaskResult run_noise(gpu::Context& ctx, const NoisePlan& plan) {
  const NoiseSettings& s = plan.settings;
  const auto octaves = prepare_octaves(s);
  TaskResult result;
  result.image.width = s.width;
  result.image.height = s.height;
  result.image.channels = plan.shape.channels;
  result.image.pixels.resize(std::size_t(plan.shape.float_bytes() / sizeof(float)));
  gpu::Workspace ws(ctx, plan.buffers, result.image.pixels.data());
  shader::NoiseOctaves table{};
  std::copy(octaves.begin(), octaves.end(), table.octave);
  ws.upload(plan.octaves, &table, sizeof table);
  if (s.perlin_rows()) {
    const auto lattice = lattice_hashes(s.permutation, octaves);
    ws.upload(plan.lattice, lattice.data(), lattice.size() * sizeof(std::uint32_t));
    result.gpu_ms = bake_perlin_rows(ctx, plan, ws, octaves);
  } else {
    // The noise's octaves, then the warp's x and y octaves, each with its corner table.
    std::vector<shader::NoiseOctave> all = octaves;
    shader::NoiseOctaves warp{};
    if (s.warp_amplitude != 0)
      for (int c = 0; c < 2; ++c) {
        const auto w = prepare_octaves(warp_component(s, c));
        std::copy(w.begin(), w.end(), warp.octave + c * shader::NOISE_MAX_WARP_OCTAVES);
        all.insert(all.end(), w.begin(), w.end());
      }
    ws.upload(plan.warp, &warp, sizeof warp);
    const auto corners = cell_hashes(s.permutation, all);
    ws.upload(plan.lattice, corners.data(), corners.size() * sizeof(std::uint32_t));
    result.gpu_ms = bake_field(ctx, plan, ws);
  }
  ws.finish();
  result.header = {
      {"kiln:axes", "u = (i + 0.5) / width rightwards, v = (j + 0.5) / height downwards (row 0 at the top)"},
      {"kiln:channels", s.curl ? "X, Y: the curl (dn/dv, -dn/du) of the noise n, per unit of normalised texture "
                                 "coordinate: a divergence-free field"
                        : s.derivatives ? "Y: noise value (dimensionless); dYdu, dYdv: its derivatives per unit of "
                                          "normalised texture coordinate"
                                        : "Y: noise value (dimensionless)"},
  };
  return result;
}

TaskResult bake_noise(gpu::Context& ctx, const NoiseSettings& s) {
  return run_noise(ctx, plan_noise(ctx.profile(), s));
}

}  // namespace kiln::bakers
