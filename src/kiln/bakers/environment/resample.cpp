// Resampling an environment map into another layout on the device (compute/envmap.comp): the plan
// of its buffers (the input imported in place where the device can, else copied into up to
// ENVMAP_INPUT_BINDINGS texel buffers) and its run, band by band.
#include <algorithm>
#include <memory>

#include "kiln/bakers/environment/environment.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"

namespace kiln::bakers {

ConversionPlan plan_conversion(const gpu::DeviceProfile& device, const EnvLayout& from, const EnvLayout& to,
                               int channels, const EnvmapOptions& options) {
  if (channels < 1 || channels > 4)
    throw Error(ExitCode::InvalidInput, concat("an environment map has 1 to 4 channels; this one has ", channels));
  ConversionPlan p;
  p.from = from;
  p.to = to;
  p.channels = channels;
  p.options = options;
  p.taps_per_axis = options.taps_per_axis > 0 ? options.taps_per_axis : auto_taps_per_axis(from, to);
  // The input in up to four texel buffers of 2^shift elements: vec4 texels for four channels
  // (one fetch each), else single floats. Imported in place, one buffer may span the input up to
  // the texel-buffer limit (lavapipe: 2^27 texels); buffers of kiln's own stay within one
  // storage-buffer range. One binding is much faster: lavapipe runs every branch of the choice.
  const auto& limits = device.limits;
  const std::uint64_t element_bytes = 4 * p.element_words();
  const std::uint64_t elements = p.elements();
  const std::uint64_t input_bytes = elements * element_bytes;
  p.import = gpu::HostImport::possible(device, input_bytes);
  const std::uint64_t most = p.import ? limits.max_texel_buffer_elements
                                      : std::min<std::uint64_t>(limits.max_texel_buffer_elements,
                                                                limits.max_storage_buffer_range / element_bytes);
  while ((std::uint64_t(2) << p.shift) <= most) ++p.shift;
  const std::uint64_t per_binding = std::uint64_t(1) << p.shift;
  p.bindings = static_cast<int>((elements + per_binding - 1) / per_binding);
  if (p.bindings > shader::ENVMAP_INPUT_BINDINGS || elements >= (std::uint64_t(1) << 31))
    throw Error(
        ExitCode::Unsupported,
        concat("a ", from.width, "x", from.height, "x", channels, " input (", human_bytes(double(input_bytes)),
               ") exceeds what this device reads in one pass: ", shader::ENVMAP_INPUT_BINDINGS, " texel buffers of ",
               human_bytes(double(per_binding * element_bytes)), "; split or downsample it first"));
  p.params = p.buffers.add("envmap parameters", sizeof(shader::EnvmapParams), gpu::Memory::Upload);
  if (p.import) {
    const std::uint64_t a = device.host_import_alignment;
    p.buffers.reserve((input_bytes + a - 1) / a * a);
  } else {
    for (int b = 0; b < p.bindings; ++b) {
      const std::uint64_t first = b * per_binding, count = std::min(per_binding, elements - first);
      p.sources.push_back(p.buffers.add("environment input", count * element_bytes, gpu::Memory::Upload));
    }
  }
  p.buffers.set_result(
      gpu::plan_bands(device.limits, device.band_bytes, std::uint64_t(to.width) * channels * 4, to.height),
      "environment band");
  return p;
}

EnvmapResult run_conversion(gpu::Context& ctx, const ConversionPlan& p, const io::Image& input) {
  const int nc = p.channels;
  const EnvLayout &from = p.from, &to = p.to;
  if (input.width != from.width || input.height != from.height || int(input.channel_count()) != nc)
    throw Error(ExitCode::InvalidInput,
                concat("internal: a ", input.width, "x", input.height, " image read as ", from.describe()));
  EnvmapResult result;
  result.taps_per_axis = p.taps_per_axis;
  io::Image& out = result.image;
  out.width = to.width;
  out.height = to.height;
  out.channels = input.channels;
  out.pixels.resize(std::size_t(to.width) * to.height * nc);
  gpu::Workspace ws(ctx, p.buffers, out.pixels.data());

  const std::uint64_t element_words = p.element_words(), element_bytes = 4 * element_words;
  const std::uint64_t elements = p.elements(), per_binding = std::uint64_t(1) << p.shift;
  void* src = const_cast<float*>(input.pixels.data());
  std::unique_ptr<gpu::HostImport> import;
  std::vector<gpu::Buffer> imported;
  if (p.import) {
    if (!gpu::HostImport::possible(ctx, src, elements * element_bytes))
      throw Error(ExitCode::DeviceFailure, "internal: an environment planned to be imported is not aligned for it");
    import = std::make_unique<gpu::HostImport>(ctx, src, elements * element_bytes);
  }
  std::vector<const gpu::Buffer*> sources;
  for (int b = 0; b < p.bindings; ++b) {
    const std::uint64_t first = b * per_binding, count = std::min(per_binding, elements - first);
    if (import) {
      imported.emplace_back(ctx, *import, first * element_bytes, count * element_bytes);
    } else {
      ws.upload(p.sources[b], input.pixels.data() + first * element_words, count * element_bytes);
    }
  }
  for (int b = 0; b < p.bindings; ++b) sources.push_back(import ? &imported[b] : &ws[p.sources[b]]);

  shader::EnvmapParams params{};
  for (int f = 0; f < 6; ++f) {
    const FacePlace& s = from.faces[f];
    const FacePlace& d = to.faces[f];
    params.src_faces[f] = {s.x, s.y, s.rotated, s.present};
    params.dst_faces[f] = {d.x, d.y, d.rotated, d.present};
  }
  params.src_size = {from.width, from.height, from.face, p.shift};
  params.dst_size = {to.width, to.height, to.face, 0};
  const Turn turn = envmap_turn(p.options);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) params.turn[r][c] = float(turn[r][c]);
  ws.upload(p.params, &params, sizeof params);

  using gpu::Binding;
  const Binding texels = nc == 4 ? Binding::Vec4Texels : Binding::FloatTexels;
  const gpu::KernelDesc<shader::EnvmapPush> desc = {
      "envmap", {Binding::Uniform, texels, texels, texels, texels, Binding::Storage}, shader::ENVMAP_GROUP_SIZE};
  const gpu::Kernel<shader::EnvmapPush> kernel(ctx, desc,
                                               gpu::Specialization()
                                                   .set(shader::ENVMAP_SPEC_SRC_MAP, int(from.mapping))
                                                   .set(shader::ENVMAP_SPEC_DST_MAP, int(to.mapping))
                                                   .set(shader::ENVMAP_SPEC_CHANNELS, nc)
                                                   .set(shader::ENVMAP_SPEC_SRC_BINDINGS, p.bindings)
                                                   .set(shader::ENVMAP_SPEC_TAPS, p.taps_per_axis));
  const gpu::BandLayout& bands = ws.bands();
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  for (int b = 0; b < bands.count(); ++b) {
    const shader::EnvmapPush push = {bands.first_row(b), bands.rows_in(b)};
    // Bindings the input does not fill repeat its last buffer.
    const gpu::Buffer* bind[] = {&ws[p.params],
                                 sources[0],
                                 sources[std::min(1, p.bindings - 1)],
                                 sources[std::min(2, p.bindings - 1)],
                                 sources[std::min(3, p.bindings - 1)],
                                 &ws.result_band(b)};
    rec.dispatch(kernel, bind, push, static_cast<std::uint32_t>(to.width), static_cast<std::uint32_t>(push.rows));
  }
  result.gpu_ms = rec.submit_and_wait();
  ws.finish();
  return result;
}

EnvmapResult convert_envmap(gpu::Context& ctx, const io::Image& input, const EnvLayout& from, const EnvLayout& to,
                            const EnvmapOptions& options) {
  return run_conversion(ctx, plan_conversion(ctx.profile(), from, to, int(input.channel_count()), options), input);
}

}  // namespace kiln::bakers
