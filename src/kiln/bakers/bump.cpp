#include "kiln/bakers/bump.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kiln/bakers/noise/noise.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"

namespace kiln::bakers {

using job::KeyDef;
using job::ValueType;
using shader::BUMP_HALO;

const EnumTable<int>& bump_filters() {
  static const EnumTable<int> table = {{"central", shader::FILTER_CENTRAL},
                                       {"central4", shader::FILTER_CENTRAL4},
                                       {"sobel", shader::FILTER_SOBEL},
                                       {"scharr", shader::FILTER_SCHARR},
                                       {"spectral", shader::FILTER_SPECTRAL}};
  return table;
}

const EnumTable<Wrap>& wraps() {
  static const EnumTable<Wrap> table = {{"repeat", Wrap::Repeat}, {"clamp", Wrap::Clamp}, {"mirror", Wrap::Mirror}};
  return table;
}

const EnumTable<int>& bump_maps() {
  static const EnumTable<int> table = {{"derivatives", shader::BUMP_MAP_DERIVATIVES},
                                       {"normal", shader::BUMP_MAP_TANGENT_NORMAL},
                                       {"object_normal", shader::BUMP_MAP_OBJECT_NORMAL},
                                       {"position", shader::BUMP_MAP_POSITION}};
  return table;
}

const EnumTable<int>& surfaces() {
  static const EnumTable<int> table = {{"plane", shader::SURFACE_PLANE},
                                       {"sphere", shader::SURFACE_SPHERE},
                                       {"cylinder", shader::SURFACE_CYLINDER},
                                       {"torus", shader::SURFACE_TORUS}};
  return table;
}

namespace {

const char* axes_text = "u = (i + 0.5) / width rightwards, v = (j + 0.5) / height downwards (row 0 at the top)";

using gpu::Binding;
using Id = gpu::BufferList::Id;

const gpu::KernelDesc<shader::BumpPush> kDeriveKernel = {
    "bump", {Binding::Vec4Texels, Binding::Storage, Binding::Storage}, shader::BUMP_GROUP_SIZE};
const gpu::KernelDesc<shader::BumpSurfacePush> kSurfaceKernel = {
    "bump_surface", {Binding::Storage, Binding::Storage, Binding::Storage}, shader::BUMP_GROUP_SIZE};
const gpu::KernelDesc<shader::SpectralPush> kSpectralKernel = {
    "spectral_row", {Binding::Storage, Binding::Storage, Binding::Storage}, shader::SPECTRAL_GROUP_SIZE};

bool surface_map(const BumpSettings& s) { return s.map != shader::BUMP_MAP_DERIVATIVES; }

// Surface dimensions as compute/surface.glsl takes them.
std::pair<float, float> surface_dimensions(const BumpSettings& s) {
  switch (s.surface) {
    case shader::SURFACE_SPHERE: return {float(s.radius), 0.0f};
    case shader::SURFACE_CYLINDER: return {float(s.radius), float(s.length)};
    case shader::SURFACE_TORUS: return {float(s.radius), float(s.minor_radius)};
    default: return {float(s.tile_size[0]), float(s.tile_size[1])};
  }
}

std::vector<std::string> map_channels(const BumpSettings& s) {
  if (!surface_map(s)) return {"dDdu", "dDdv"};
  std::vector<std::string> c = s.map == shader::BUMP_MAP_POSITION ? std::vector<std::string>{"X", "Y", "Z"}
                                                                  : std::vector<std::string>{"R", "G", "B"};
  if (s.fold) c.push_back("fold");
  if (s.angle) c.push_back("angle");
  return c;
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

std::uint64_t map_row_bytes(int width, const BumpSettings& s) {
  return std::uint64_t(width) * sizeof(float) * map_channels(s).size();
}

// ---- The passes, each planned before it runs: its buffers, band by band.

// bump.comp over a height map (and bump_surface.comp after it, for surface maps), band by band.
struct HeightsPass {
  gpu::BufferList buffers;
  std::vector<Id> heights, derivatives, displacements;  // per band
  int stride4 = 0;                                      // vec4s per padded input row
};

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

// spectral_row.comp over `count` rows of `n` samples.
struct SpectralPass {
  gpu::BufferList buffers;
  gpu::BandLayout bands;
  Id twiddles = 0;
  std::vector<Id> rows_in, rows_out;  // per band
  int n = 0;
};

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

// bump_surface.comp over fields D, dD/du, dD/dv computed on the host (from noise, or spectral).
struct FieldsPass {
  gpu::BufferList buffers;
  std::vector<Id> derivatives, displacements;  // per band
};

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

// A bump bake's plan: from a fused noise entry, a height map by differences, or spectrally.
struct BumpPlan {
  enum class From { Noise, Heights, Spectral };
  From from = From::Heights;
  BumpSettings settings;
  int width = 0, height = 0;
  NoisePlan noise;             // From::Noise
  HeightsPass heights;         // From::Heights
  SpectralPass rows, columns;  // From::Spectral: along rows, then along columns
  FieldsPass fields;           // Noise and Spectral: the surface map from the fields
  std::vector<gpu::BufferList> phases() const {
    switch (from) {
      case From::Noise: return {noise.buffers, fields.buffers};
      case From::Spectral: return {rows.buffers, columns.buffers, fields.buffers};
      default: return {heights.buffers};
    }
  }
};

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

// ---- Running the passes.

// d/dcoordinate of every row of `rows` (pass.n samples each, periodic) by FFT, times `scale`.
std::vector<float> run_spectral(gpu::Context& ctx, const SpectralPass& pass, const std::vector<float>& rows,
                                double scale, double& gpu_ms) {
  const int n = pass.n;
  int log2n = 0;
  while ((1 << log2n) < n) ++log2n;
  gpu::Workspace ws(ctx, pass.buffers);
  auto* w = static_cast<float*>(ws[pass.twiddles].data());
  const double two_pi = 6.283185307179586476925;
  for (int k = 0; k < n / 2; ++k) {
    w[2 * k] = float(std::cos(two_pi * k / n));
    w[2 * k + 1] = float(-std::sin(two_pi * k / n));
  }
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

TaskResult run_bump(gpu::Context& ctx, const job::Entry& e, const BumpPlan& plan, const BakeInputs& in, const Log& log);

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

}  // namespace

int wrap_index(int r, int n, Wrap w) {
  switch (w) {
    case Wrap::Clamp: return std::clamp(r, 0, n - 1);
    case Wrap::Mirror: {  // mirrored repeat, as GL_MIRRORED_REPEAT: ... 1 0 | 0 1 ... n-1 | n-1 ...
      int m = ((r % (2 * n)) + 2 * n) % (2 * n);
      return m < n ? m : 2 * n - 1 - m;
    }
    default: return ((r % n) + n) % n;
  }
}

BumpSettings bump_settings(const job::Entry& e) {
  BumpSettings s = bump_keys().read(e);
  if (s.surface == shader::SURFACE_SPHERE) s.wrap[0] = Wrap::Repeat;  // longitude wraps; v crosses the poles
  // A cylinder's ends are open: unless told otherwise, its v is clamped rather than tiled.
  if (s.surface == shader::SURFACE_CYLINDER && !e.given("wrap")) s.wrap[1] = Wrap::Clamp;
  return s;
}

TaskResult bump_from_heights(gpu::Context& ctx, const io::Image& heights, int channel, const BumpSettings& s) {
  return run_heights(ctx, plan_from_heights(ctx.profile(), heights.width, heights.height, s), heights, channel);
}

TaskResult bump_from_fields(gpu::Context& ctx, const io::Image& fields, const BumpSettings& s) {
  return run_fields(ctx, plan_fields(ctx.profile(), fields.width, fields.height, s), fields, s);
}

job::SettingsKeys<HeightSettings> height_keys() {
  job::SettingsKeys<HeightSettings> keys;
  keys.bind(&HeightSettings::channel,
            {.name = "channel",
             .type = ValueType::Int,
             .help = "the height map's channel holding heights, counted from 0 among the channels its input reads "
                     "(the input's _channels and _layer keys choose them)",
             .default_text = "0",
             .min = 0,
             .max = 63})
      .bind(&HeightSettings::height_scale,
            {.name = "height_scale",
             .type = ValueType::Number,
             .help = "displacement per unit of height value: D = height_scale * (h - mid_level)",
             .default_text = "1",
             .min = -1e9,
             .max = 1e9,
             .units = "world units"})
      .bind(&HeightSettings::mid_level, {.name = "mid_level",
                                         .type = ValueType::Number,
                                         .help = "the height value of zero displacement (does not change derivatives)",
                                         .default_text = "0",
                                         .min = -1e9,
                                         .max = 1e9});
  return keys;
}

namespace {

const EnumTable<bool>& normal_kinds() {  // exact?
  static const EnumTable<bool> table = {{"exact", true}, {"blinn", false}};
  return table;
}
const EnumTable<bool>& green_directions() {  // green up?
  static const EnumTable<bool> table = {{"gl", true}, {"dx", false}};
  return table;
}
const EnumTable<bool>& normal_encodings() {  // unorm?
  static const EnumTable<bool> table = {{"signed", false}, {"unorm", true}};
  return table;
}

}  // namespace

const job::SettingsKeys<BumpSettings>& bump_keys() {
  static const job::SettingsKeys<BumpSettings> keys = [] {
    using S = BumpSettings;
    job::SettingsKeys<S> k;
    k.add(image_input_keys(
        {.name = "input",
         .type = ValueType::Input,
         .help = "a height map: an image file, or the name of an entry (a noise entry is differentiated exactly)",
         .required = true}));
    k.include(height_keys());
    k.bind(&S::filter, bump_filters(),
           {.name = "filter",
            .type = ValueType::Enum,
            .help = "derivative filter: central (2nd order), central4 (4th order), sobel, scharr (2nd order + cross "
                    "blur), spectral (FFT, exact below Nyquist; periodic maps, power-of-two sizes up to 4096)",
            .default_text = "central4"});
    k.bind(&S::wrap, wraps(),
           {.name = "wrap",
            .type = ValueType::Words,
            .help = "edges, for u then v: repeat (tiles), clamp (one-sided stencils), mirror; a cylinder's v defaults "
                    "to clamp, a sphere's u repeats and its v crosses the poles",
            .default_text = "repeat",
            .max_len = 2});
    k.bind(&S::map, bump_maps(),
           {.name = "map",
            .type = ValueType::Enum,
            .help = "what to write: derivatives (dDdu, dDdv), normal (tangent space, R G B), object_normal, position "
                    "(X Y Z of p + D n)",
            .default_text = "derivatives"});
    k.bind(&S::surface, surfaces(),
           {.name = "surface",
            .type = ValueType::Enum,
            .help = "the surface the map displaces (docs/CONVENTIONS.md gives each parametrisation)",
            .default_text = "plane"});
    k.bind(&S::exact, normal_kinds(),
           {.name = "normals",
            .type = ValueType::Enum,
            .help = "exact (keeps the D n_u, D n_v terms) or Blinn's approximation (exact on a plane)",
            .default_text = "exact"});
    k.bind(&S::tile_size, {.name = "tile_size",
                           .type = ValueType::Vector,
                           .help = "plane: world size of the tile, L or Lu,Lv",
                           .default_text = "1",
                           .min = 1e-12,
                           .max = 1e12,
                           .max_len = 2,
                           .pad = job::kRepeatLast,
                           .units = "world units"});
    k.include(surface_keys("sphere and cylinder radius; torus major radius"));  // shared with preview
    k.bind(&S::length, {.name = "length",
                        .type = ValueType::Number,
                        .help = "cylinder length (v runs from +length/2 at the top row down)",
                        .default_text = "1",
                        .min = 1e-9,
                        .max = 1e12,
                        .units = "world units"});
    k.bind(&S::fold, {.name = "fold",
                      .type = ValueType::Bool,
                      .help = "add channel fold: 1 where 1 + D k <= 0, the displaced surface folding over itself",
                      .default_text = "false"});
    k.bind(&S::angle, {.name = "angle",
                       .type = ValueType::Bool,
                       .help = "add channel angle: degrees between Blinn's and the exact normal",
                       .default_text = "false"});
    k.bind(&S::green_up, green_directions(),
           {.name = "green",
            .type = ValueType::Enum,
            .help = "normal map green: gl (+Y towards the top row) or dx (+Y towards the bottom row)",
            .default_text = "gl"});
    k.bind(&S::unorm, normal_encodings(),
           {.name = "encoding",
            .type = ValueType::Enum,
            .help = "normal map values: signed (n) or unorm (n * 0.5 + 0.5)",
            .default_text = "signed"});
    k.add(job::export_keys("the normal map as 8- or 16-bit integers (signed normals as n * 0.5 + 0.5)", 16));
    return k;
  }();
  return keys;
}

Baker bump_baker() {
  job::KindSchema schema;
  schema.kind = "bump";
  schema.summary =
      "derivative maps (dD/du, dD/dv), normal maps and displaced surfaces from a height map or a noise entry";
  schema.keys = bump_keys().defs();
  schema.validate = [](const job::Entry& e) {
    require_export_bits(e);
    const BumpSettings s = bump_keys().read(e);  // as given: a sphere's wrap is not yet implied
    if (s.filter == shader::FILTER_SPECTRAL &&   // seen from the keys alone, so `kiln check` says it too
        (s.wrap[0] != Wrap::Repeat || s.wrap[1] != Wrap::Repeat || s.surface == shader::SURFACE_SPHERE))
      throw e.key_error("filter",
                        "spectral differentiates periodic maps only: it needs wrap = \"repeat\" on both axes, and "
                        "no sphere (whose v runs over the poles)");
    if (e.has("export") && s.map != shader::BUMP_MAP_TANGENT_NORMAL && s.map != shader::BUMP_MAP_OBJECT_NORMAL)
      throw e.key_error("export", concat("exports normal maps only; map = \"", bump_maps().word(s.map),
                                         "\" holds values outside [0, 1] (keep them in the EXR)"));
  };
  Baker b;
  b.schema = schema;
  b.prepare = prepare_bump;
  // A noise entry's own pass gives its exact gradient of Y (not of cell values, nor of a curl, nor
  // of another channel: those are read as heights like any image).
  b.fuses = [](const job::Entry& bump, const job::Entry& input) {
    const io::ImageSelection chosen = input_selection(bump, "input");
    const bool height = chosen.layer.empty() && (chosen.channels.empty() || chosen.channels[0] == "Y");
    return input.kind == "noise" && noise_settings(input).smooth_height() && height && bump_settings(bump).channel == 0;
  };
  b.signed_data = [](const job::Entry& e) {
    const BumpSettings s = bump_settings(e);
    return s.map == shader::BUMP_MAP_DERIVATIVES || s.map == shader::BUMP_MAP_POSITION || !s.unorm;
  };
  return b;
}

}  // namespace kiln::bakers
