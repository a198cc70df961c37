// The bump baker's run: its kernels (compute/bump.comp, bump_surface.comp, spectral_row.comp) and
// the passes of a plan dispatched band by band, the height bands padded on the host by the wrap
// mode; the result's header, and the normal map's integer export.
#include <algorithm>
#include <cstring>
#include <optional>

#include "kiln/bakers/bump/plan.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"

namespace kiln::bakers {

using shader::BUMP_HALO;

namespace {

const char* axes_text = "u = (i + 0.5) / width rightwards, v = (j + 0.5) / height downwards (row 0 at the top)";

using gpu::Binding;

const gpu::KernelDesc<shader::BumpPush> kDeriveKernel = {
    "bump", {Binding::Vec4Texels, Binding::Storage, Binding::Storage}, shader::BUMP_GROUP_SIZE};
const gpu::KernelDesc<shader::BumpSurfacePush> kSurfaceKernel = {
    "bump_surface", {Binding::Storage, Binding::Storage, Binding::Storage}, shader::BUMP_GROUP_SIZE};
const gpu::KernelDesc<shader::SpectralPush> kSpectralKernel = {
    "spectral_row", {Binding::Storage, Binding::Storage, Binding::Storage}, shader::SPECTRAL_GROUP_SIZE};

// Surface dimensions as compute/surface.glsl takes them.
std::pair<float, float> surface_dimensions(const BumpSettings& s) {
  switch (s.surface) {
    case shader::SURFACE_SPHERE: return {float(s.radius), 0.0f};
    case shader::SURFACE_CYLINDER: return {float(s.radius), float(s.length)};
    case shader::SURFACE_TORUS: return {float(s.radius), float(s.minor_radius)};
    default: return {float(s.tile_size[0]), float(s.tile_size[1])};
  }
}

Header map_header(const BumpSettings& s) {
  std::string channels;
  switch (s.map) {
    case shader::BUMP_MAP_DERIVATIVES:
      channels =
          "dDdu, dDdv: derivatives of the displacement D = height_scale * (h - mid_level), world units per "
          "unit of normalised texture coordinate";
      break;
    case shader::BUMP_MAP_TANGENT_NORMAL:
      channels = concat("R, G, B: tangent-space normal (", s.exact ? "exact" : "Blinn", ", ",
                        s.unorm ? "unorm n * 0.5 + 0.5" : "signed", "), +X towards +u, +Y towards ",
                        s.green_up ? "the top row (OpenGL)" : "the bottom row (DirectX)");
      break;
    case shader::BUMP_MAP_OBJECT_NORMAL:
      channels = concat("R, G, B: object-space normal (", s.exact ? "exact" : "Blinn", ", ",
                        s.unorm ? "unorm n * 0.5 + 0.5" : "signed", ")");
      break;
    default: channels = "X, Y, Z: displaced position p + D n, world units (float32)"; break;
  }
  if (s.fold) channels += "; fold: 1 where 1 + D k <= 0 (the displaced surface folds over itself), else 0";
  if (s.angle) channels += "; angle: degrees between Blinn's and the exact normal";
  auto [a, b] = surface_dimensions(s);
  std::string surface = concat(surfaces().word(s.surface), " (", format_double(a), ", ", format_double(b),
                               "): see docs/CONVENTIONS.md for its parametrisation");
  return {{"kiln:axes", axes_text}, {"kiln:channels", channels}, {"kiln:surface", surface}};
}

gpu::Specialization surface_specialization(const BumpSettings& s) {
  return gpu::Specialization()
      .set(shader::SURFACE_SPEC_SURFACE, s.surface)
      .set(shader::SURFACE_SPEC_MAP, s.map)
      .set(shader::SURFACE_SPEC_EXACT, s.exact)
      .set(shader::SURFACE_SPEC_UNORM, s.unorm)
      .set(shader::SURFACE_SPEC_FOLD, s.fold)
      .set(shader::SURFACE_SPEC_ANGLE, s.angle);
}

// The surface map of one band whose derivatives and displacements are on the device.
void record_surface(gpu::CommandRecorder& rec, const gpu::Kernel<shader::BumpSurfacePush>& kernel,
                    const gpu::Buffer& derivatives, const gpu::Buffer& displacements, const gpu::Buffer& out, int width,
                    int height, int row0, int rows, const BumpSettings& s) {
  const auto [a, b] = surface_dimensions(s);
  const shader::BumpSurfacePush push = {width, height, row0, rows, a, b, s.green_up ? -1.0f : 1.0f};
  const gpu::Buffer* bind[] = {&derivatives, &displacements, &out};
  rec.dispatch(kernel, bind, push, static_cast<std::uint32_t>(width), static_cast<std::uint32_t>(rows));
}

// ---- Running the passes.

// d/dcoordinate of every row of `rows` (pass.n samples each, periodic) by FFT, times `scale`.
std::vector<float> run_spectral(gpu::Context& ctx, const SpectralPass& pass, const std::vector<float>& rows,
                                double scale, double& gpu_ms) {
  const int n = pass.n;
  int log2n = 0;
  while ((1 << log2n) < n) ++log2n;
  gpu::Workspace ws(ctx, pass.buffers);
  auto* w = static_cast<float*>(ws[pass.twiddles].data());
  fft_twiddles(n, w);
  const gpu::Kernel<shader::SpectralPush> kernel(ctx, kSpectralKernel);
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(pass.bands.count()));
  for (int b = 0; b < pass.bands.count(); ++b) {
    const std::uint64_t first = std::uint64_t(pass.bands.first_row(b)) * n;
    ws.upload(pass.rows_in[b], rows.data() + first, ws[pass.rows_in[b]].size());
    const shader::SpectralPush push = {std::uint32_t(n), std::uint32_t(log2n), float(scale)};
    const gpu::Buffer* bind[] = {&ws[pass.rows_in[b]], &ws[pass.twiddles], &ws[pass.rows_out[b]]};
    // One workgroup per row.
    rec.dispatch(kernel, bind, push, std::uint32_t(pass.bands.rows_in(b)) * shader::SPECTRAL_GROUP_SIZE);
  }
  gpu_ms += rec.submit_and_wait();
  std::vector<float> out(rows.size());
  for (int b = 0; b < pass.bands.count(); ++b)
    std::memcpy(out.data() + std::size_t(pass.bands.first_row(b)) * n, ws[pass.rows_out[b]].data(),
                ws[pass.rows_out[b]].size());
  return out;
}

// The requested map from fields D, dD/du, dD/dv.
TaskResult run_fields(gpu::Context& ctx, const FieldsPass& pass, const io::Image& fields, const BumpSettings& s) {
  const int W = fields.width, H = fields.height;
  const std::size_t texels = std::size_t(W) * H;
  TaskResult result;
  result.header = map_header(s);
  result.image.width = W;
  result.image.height = H;
  result.image.channels = map_channels(s);
  if (!surface_map(s)) {
    result.image.pixels.resize(texels * 2);
    for (std::size_t k = 0; k < texels; ++k) {
      result.image.pixels[2 * k] = fields.pixels[3 * k + 1];
      result.image.pixels[2 * k + 1] = fields.pixels[3 * k + 2];
    }
    return result;
  }
  result.image.pixels.resize(texels * result.image.channels.size());
  gpu::Workspace ws(ctx, pass.buffers, result.image.pixels.data());
  const gpu::BandLayout& bands = ws.bands();
  const gpu::Kernel<shader::BumpSurfacePush> kernel(ctx, kSurfaceKernel, surface_specialization(s));
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  for (int b = 0; b < bands.count(); ++b) {
    const int row0 = bands.first_row(b), rows = bands.rows_in(b);
    auto* d = static_cast<float*>(ws[pass.derivatives[b]].data());
    auto* D = static_cast<float*>(ws[pass.displacements[b]].data());
    for (std::size_t k = 0; k < std::size_t(W) * rows; ++k) {
      const float* f = fields.pixels.data() + (std::size_t(row0) * W + k) * 3;
      D[k] = f[0];
      d[2 * k] = f[1];
      d[2 * k + 1] = f[2];
    }
    record_surface(rec, kernel, ws[pass.derivatives[b]], ws[pass.displacements[b]], ws.result_band(b), W, H, row0, rows,
                   s);
  }
  result.gpu_ms = rec.submit_and_wait();
  ws.finish();
  return result;
}

// Spectral derivatives of a periodic height map, then the requested map from them.
TaskResult run_spectral_heights(gpu::Context& ctx, const BumpPlan& plan, const std::vector<float>& h) {
  const BumpSettings& s = plan.settings;
  const int W = plan.width, H = plan.height;
  double gpu_ms = 0;
  std::vector<float> du = run_spectral(ctx, plan.rows, h, s.height_scale, gpu_ms);
  std::vector<float> t(h.size());  // columns as rows
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) t[std::size_t(i) * H + j] = h[std::size_t(j) * W + i];
  std::vector<float> dv_t = run_spectral(ctx, plan.columns, t, s.height_scale, gpu_ms);
  io::Image fields;
  fields.width = W;
  fields.height = H;
  fields.channels = {"D", "dDdu", "dDdv"};
  fields.pixels.resize(h.size() * 3);
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const std::size_t k = std::size_t(j) * W + i;
      fields.pixels[3 * k] = float(s.height_scale * (h[k] - s.mid_level));
      fields.pixels[3 * k + 1] = du[k];
      fields.pixels[3 * k + 2] = dv_t[std::size_t(i) * H + j];
    }
  TaskResult r = run_fields(ctx, plan.fields, fields, s);
  r.gpu_ms += gpu_ms;
  return r;
}

TaskResult run_heights(gpu::Context& ctx, const BumpPlan& plan, const io::Image& heights, int channel) {
  const BumpSettings& s = plan.settings;
  const int W = heights.width, H = heights.height;
  // Contiguous heights of the chosen channel (the image's own, when it has one channel).
  const std::size_t nc = heights.channel_count();
  std::vector<float> extracted;
  if (nc > 1 || plan.from == BumpPlan::From::Spectral) {
    extracted.resize(std::size_t(W) * H);
    parallel_for(extracted.size(), [&](std::size_t b, std::size_t e) {
      for (std::size_t k = b; k < e; ++k) extracted[k] = heights.pixels[k * nc + channel];
    });
  }
  if (plan.from == BumpPlan::From::Spectral) return run_spectral_heights(ctx, plan, extracted);
  const float* h = nc > 1 ? extracted.data() : heights.pixels.data();
  const HeightsPass& pass = plan.heights;
  const int stride4 = pass.stride4;
  // The padded column of each input column.
  std::vector<int> column(std::size_t(stride4) * 4);
  for (int p = 0; p < int(column.size()); ++p) column[p] = wrap_index(p - BUMP_HALO, W, s.wrap[0]);
  const bool over_poles = s.surface == shader::SURFACE_SPHERE;

  TaskResult result;
  result.image.width = W;
  result.image.height = H;
  result.image.channels = map_channels(s);
  result.image.pixels.resize(std::size_t(W) * H * result.image.channels.size());
  gpu::Workspace ws(ctx, pass.buffers, result.image.pixels.data());
  const gpu::BandLayout& bands = ws.bands();
  const gpu::Kernel<shader::BumpPush> derive(
      ctx, kDeriveKernel,
      gpu::Specialization()
          .set(shader::BUMP_SPEC_FILTER, s.filter)
          .set(shader::BUMP_SPEC_CLAMP_U, s.wrap[0] == Wrap::Clamp)
          .set(shader::BUMP_SPEC_CLAMP_V, s.wrap[1] == Wrap::Clamp && !over_poles)
          .set(shader::BUMP_SPEC_WRITE_DISPLACEMENT, surface_map(s)));
  std::optional<gpu::Kernel<shader::BumpSurfacePush>> surface;
  if (surface_map(s)) surface.emplace(ctx, kSurfaceKernel, surface_specialization(s));

  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(2 * bands.count()));
  for (int b = 0; b < bands.count(); ++b) {
    const int row0 = bands.first_row(b), rows = bands.rows_in(b);
    auto* dst = static_cast<float*>(ws[pass.heights[b]].data());
    parallel_for(std::size_t(rows + 2 * BUMP_HALO), [&](std::size_t first, std::size_t last) {
      for (int lr = int(first); lr < int(last); ++lr) {
        // A row beyond a sphere's pole is the row as far on the other side, half a turn round.
        int r = row0 - BUMP_HALO + lr, shift = 0;
        if (over_poles && (r < 0 || r >= H)) {
          r = r < 0 ? -1 - r : 2 * H - 1 - r;
          shift = W / 2;
        } else {
          r = wrap_index(r, H, s.wrap[1]);
        }
        const float* src = h + std::size_t(r) * W;
        float* out = dst + std::size_t(lr) * stride4 * 4;
        if (shift == 0) {
          std::memcpy(out + BUMP_HALO, src, std::size_t(W) * sizeof(float));
          for (int p = 0; p < BUMP_HALO; ++p) out[p] = src[column[p]];
          for (int p = BUMP_HALO + W; p < stride4 * 4; ++p) out[p] = src[column[p]];
        } else {
          for (int p = 0; p < stride4 * 4; ++p) out[p] = src[(column[p] + shift) % W];
        }
      }
    });
    const gpu::Buffer& d = surface ? ws[pass.derivatives[b]] : ws.result_band(b);
    const shader::BumpPush push = {W,
                                   H,
                                   row0,
                                   rows,
                                   stride4,
                                   float(s.height_scale * W),
                                   float(s.height_scale * H),
                                   float(s.height_scale),
                                   float(s.mid_level)};
    const gpu::Buffer* bind[] = {&ws[pass.heights[b]], &d, &ws[pass.displacements[b]]};
    rec.dispatch(derive, bind, push, static_cast<std::uint32_t>((W + shader::BUMP_TEXELS - 1) / shader::BUMP_TEXELS),
                 static_cast<std::uint32_t>(rows));
    if (surface) {
      rec.barrier();
      record_surface(rec, *surface, d, ws[pass.displacements[b]], ws.result_band(b), W, H, row0, rows, s);
    }
  }
  result.gpu_ms = rec.submit_and_wait();
  ws.finish();
  result.header = map_header(s);
  return result;
}

// The normal's three channels in [0, 1] for an integer export.
io::Image export_of(const io::Image& normals, const BumpSettings& s) {
  io::Image out;
  out.width = normals.width;
  out.height = normals.height;
  out.channels = {"R", "G", "B"};
  out.pixels.resize(std::size_t(out.width) * out.height * 3);
  const std::size_t nc = normals.channel_count();
  for (std::size_t k = 0; k < std::size_t(out.width) * out.height; ++k)
    for (int c = 0; c < 3; ++c) {
      float v = normals.pixels[k * nc + c];
      out.pixels[k * 3 + c] = s.unorm ? v : v * 0.5f + 0.5f;
    }
  return out;
}

}  // namespace

TaskResult run_bump(gpu::Context& ctx, const job::Entry& e, const BumpPlan& plan, const BakeInputs& in,
                    const Log& log) {
  const BumpSettings& s = plan.settings;
  const std::string& source = e.text("input");
  TaskResult r;
  if (plan.from == BumpPlan::From::Noise) {
    TaskResult noise = run_noise(ctx, plan.noise);
    io::Image& fields = noise.image;  // Y, dYdu, dYdv -> D, dD/du, dD/dv in place
    for (std::size_t k = 0; k < std::size_t(fields.width) * fields.height; ++k) {
      float* t = fields.pixels.data() + 3 * k;
      t[0] = float(s.height_scale * (t[0] - s.mid_level));
      t[1] = float(s.height_scale * t[1]);
      t[2] = float(s.height_scale * t[2]);
    }
    r = run_fields(ctx, plan.fields, fields, s);
    r.gpu_ms += noise.gpu_ms;
    r.header.emplace_back("kiln:source", concat("analytic gradient of noise entry '", source, "'"));
  } else {
    const int channel = s.channel;
    io::Image file;
    const auto [heights, what, from_file] = input_image(e, "input", in, file);
    const std::string& stored = heights->stored_as;  // a file's, or a held array's
    if (from_file && (stored == "uint8" || stored == "half"))
      log.warn(concat(what, " stores heights as ", stored,
                      stored == "half" ? " (11 significant bits: about 10% slope error at 4K)" : " (256 levels)",
                      ", too coarse to differentiate well; use a 16-bit or float height map"));
    if (channel >= int(heights->channel_count()))
      throw Error(ExitCode::InvalidInput, concat(what, " has ", heights->channel_count(), " channel(s); ",
                                                 e.spelled("channel"), " names none of them"));
    require_finite(*heights, channel, what, "a height map must be finite");
    r = run_heights(ctx, plan, *heights, channel);
    // as the job names it: headers do not depend on where the job is checked out
    r.header.emplace_back("kiln:source", concat(bump_filters().word(s.filter), " differences of ", source));
  }
  if (e.has("export")) r.export_image = export_of(r.image, s);
  return r;
}

TaskResult bump_from_heights(gpu::Context& ctx, const io::Image& heights, int channel, const BumpSettings& s) {
  return run_heights(ctx, plan_from_heights(ctx.profile(), heights.width, heights.height, s), heights, channel);
}

TaskResult bump_from_fields(gpu::Context& ctx, const io::Image& fields, const BumpSettings& s) {
  return run_fields(ctx, plan_fields(ctx.profile(), fields.width, fields.height, s), fields, s);
}

}  // namespace kiln::bakers
