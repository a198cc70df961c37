#include "kiln/bakers/bump.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kiln/bakers/noise.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/oiio_images.h"

namespace kiln::bakers {

using job::KeyDef;
using job::ValueType;

namespace {

constexpr int kHalo = 4;                           // rows and columns around each band (compute/bump.comp HALO)
constexpr std::uint64_t kBandLimit = 64ull << 20;  // gpu::rows_per_band's band size

Wrap wrap_of(const std::string& w) { return w == "clamp" ? Wrap::Clamp : w == "mirror" ? Wrap::Mirror : Wrap::Repeat; }

const char* axes_text = "u = (i + 0.5) / width rightwards, v = (j + 0.5) / height downwards (row 0 at the top)";

using gpu::rows_per_band;

// Surface dimensions as compute/surface.glsl takes them.
std::pair<float, float> surface_dimensions(const BumpSettings& s) {
  switch (s.surface) {
    case Surface::Sphere: return {float(s.radius), 0.0f};
    case Surface::Cylinder: return {float(s.radius), float(s.length)};
    case Surface::Torus: return {float(s.radius), float(s.minor_radius)};
    default: return {float(s.tile_u), float(s.tile_v)};
  }
}

std::uint32_t map_channel_count(const BumpSettings& s) {
  return s.map == BumpMap::Derivatives ? 2 : 3 + (s.fold ? 1 : 0) + (s.angle ? 1 : 0);
}

std::unique_ptr<gpu::ComputePipeline> surface_pipeline(gpu::Context& ctx, const BumpSettings& s) {
  if (s.map == BumpMap::Derivatives) return nullptr;
  using gpu::Binding;
  return std::make_unique<gpu::ComputePipeline>(
      ctx, gpu::PipelineDesc{"bump_surface",
                             {Binding::Storage, Binding::Storage, Binding::Storage},
                             28,
                             {static_cast<std::uint32_t>(s.surface), static_cast<std::uint32_t>(s.map),
                              s.exact ? 1u : 0u, s.unorm ? 1u : 0u, s.fold ? 1u : 0u, s.angle ? 1u : 0u}});
}

// The surface map of one band whose derivatives and displacements are on the device.
void record_surface(gpu::CommandRecorder& rec, const gpu::ComputePipeline& pipeline, const gpu::Buffer& derivatives,
                    const gpu::Buffer& displacements, gpu::Buffer& out, int width, int height, int row0, int rows,
                    const BumpSettings& s) {
  auto [a, b] = surface_dimensions(s);
  struct {
    std::int32_t width, height, row0, rows;
    float a, b, green;
  } push = {width, height, row0, rows, a, b, s.green_up ? -1.0f : 1.0f};
  const gpu::Buffer* bind[] = {&derivatives, &displacements, &out};
  rec.dispatch(pipeline, bind, &push, sizeof push, (width + 63) / 64, static_cast<std::uint32_t>(rows));
}

std::vector<std::string> map_channels(const BumpSettings& s) {
  if (s.map == BumpMap::Derivatives) return {"dDdu", "dDdv"};
  std::vector<std::string> c =
      s.map == BumpMap::Position ? std::vector<std::string>{"X", "Y", "Z"} : std::vector<std::string>{"R", "G", "B"};
  if (s.fold) c.push_back("fold");
  if (s.angle) c.push_back("angle");
  return c;
}

const char* surface_name(Surface s) {
  switch (s) {
    case Surface::Sphere: return "sphere";
    case Surface::Cylinder: return "cylinder";
    case Surface::Torus: return "torus";
    default: return "plane";
  }
}

std::vector<std::pair<std::string, std::string>> map_header(const BumpSettings& s) {
  std::string channels;
  switch (s.map) {
    case BumpMap::Derivatives:
      channels =
          "dDdu, dDdv: derivatives of the displacement D = height_scale * (h - mid_level), world units per "
          "unit of normalised texture coordinate";
      break;
    case BumpMap::TangentNormal:
      channels = cat("R, G, B: tangent-space normal (", s.exact ? "exact" : "Blinn", ", ",
                     s.unorm ? "unorm n * 0.5 + 0.5" : "signed", "), +X towards +u, +Y towards ",
                     s.green_up ? "the top row (OpenGL)" : "the bottom row (DirectX)");
      break;
    case BumpMap::ObjectNormal:
      channels = cat("R, G, B: object-space normal (", s.exact ? "exact" : "Blinn", ", ",
                     s.unorm ? "unorm n * 0.5 + 0.5" : "signed", ")");
      break;
    case BumpMap::Position: channels = "X, Y, Z: displaced position p + D n, world units (float32)"; break;
  }
  if (s.fold) channels += "; fold: 1 where 1 + D k <= 0 (the displaced surface folds over itself), else 0";
  if (s.angle) channels += "; angle: degrees between Blinn's and the exact normal";
  auto [a, b] = surface_dimensions(s);
  std::string surface = cat(surface_name(s.surface), " (", format_double(a), ", ", format_double(b),
                            "): see docs/CONVENTIONS.md for its parametrisation");
  return {{"kiln:axes", axes_text}, {"kiln:channels", channels}, {"kiln:surface", surface}};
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

BumpFilter bump_filter(const std::string& f) {
  return f == "central"    ? BumpFilter::Central
         : f == "sobel"    ? BumpFilter::Sobel
         : f == "scharr"   ? BumpFilter::Scharr
         : f == "spectral" ? BumpFilter::Spectral
                           : BumpFilter::Central4;
}

BumpSettings bump_settings(const job::Entry& e) {
  BumpSettings s;
  s.height_scale = e.number("height_scale");
  s.mid_level = e.number("mid_level");
  s.filter = bump_filter(e.text("filter"));
  s.wrap_u = wrap_of(e.setting("wrap").value.words.at(0));
  s.wrap_v = wrap_of(e.setting("wrap").value.words.at(1));
  const std::string& m = e.text("map");
  s.map = m == "normal"          ? BumpMap::TangentNormal
          : m == "object_normal" ? BumpMap::ObjectNormal
          : m == "position"      ? BumpMap::Position
                                 : BumpMap::Derivatives;
  const std::string& surf = e.text("surface");
  s.surface = surf == "sphere"     ? Surface::Sphere
              : surf == "cylinder" ? Surface::Cylinder
              : surf == "torus"    ? Surface::Torus
                                   : Surface::Plane;
  s.tile_u = e.numbers("tile_size")[0];
  s.tile_v = e.numbers("tile_size")[1];
  s.radius = e.number("radius");
  s.minor_radius = e.number("minor_radius");
  s.length = e.number("length");
  s.exact = e.text("normals") == "exact";
  s.fold = e.flag("fold");
  s.angle = e.flag("angle");
  if (s.surface == Surface::Sphere) s.wrap_u = Wrap::Repeat;  // longitude wraps; v crosses the poles
  // A cylinder's ends are open: unless told otherwise, its v is clamped rather than tiled.
  if (s.surface == Surface::Cylinder && e.setting("wrap").origin == "default") s.wrap_v = Wrap::Clamp;
  s.green_up = e.text("green") == "gl";
  s.unorm = e.text("encoding") == "unorm";
  return s;
}

namespace {

constexpr int kMaxSpectral = 4096;  // compute/spectral_row.comp keeps a row in 32 KiB of shared memory

// d/dcoordinate of every row of `rows` (n samples each, periodic) by FFT, times `scale`.
std::vector<float> spectral_rows(gpu::Context& ctx, const std::vector<float>& rows, int n, int count, double scale,
                                 double& gpu_ms) {
  int log2n = 0;
  while ((1 << log2n) < n) ++log2n;
  gpu::Buffer twiddles(ctx, std::uint64_t(std::max(1, n / 2)) * 8, "FFT twiddles", false);
  auto* w = static_cast<float*>(twiddles.data());
  const double two_pi = 6.283185307179586476925;
  for (int k = 0; k < n / 2; ++k) {
    w[2 * k] = float(std::cos(two_pi * k / n));
    w[2 * k + 1] = float(-std::sin(two_pi * k / n));
  }
  using gpu::Binding;
  gpu::ComputePipeline pipeline(ctx, {"spectral_row", {Binding::Storage, Binding::Storage, Binding::Storage}, 12, {}});
  const int per_band = rows_per_band(ctx, std::uint64_t(n) * 4);
  std::vector<gpu::Buffer> ins, outs;
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>((count + per_band - 1) / per_band));
  for (int r0 = 0; r0 < count; r0 += per_band) {
    const int rows_here = std::min(per_band, count - r0);
    ins.emplace_back(ctx, std::uint64_t(n) * 4 * rows_here, "spectral rows", false);
    std::memcpy(ins.back().data(), rows.data() + std::size_t(r0) * n, std::size_t(n) * 4 * rows_here);
    outs.emplace_back(ctx, std::uint64_t(n) * 4 * rows_here, "spectral derivatives");
    struct {
      std::uint32_t n, log2n;
      float scale;
    } push = {std::uint32_t(n), std::uint32_t(log2n), float(scale)};
    const gpu::Buffer* bind[] = {&ins.back(), &twiddles, &outs.back()};
    rec.dispatch(pipeline, bind, &push, sizeof push, static_cast<std::uint32_t>(rows_here), 1);
  }
  gpu_ms += rec.submit_and_wait();
  std::vector<float> out(rows.size());
  std::size_t offset = 0;
  for (const auto& b : outs) {
    std::memcpy(out.data() + offset, b.data(), b.size());
    offset += b.size() / 4;
  }
  return out;
}

// Spectral derivatives of a periodic height map, then the requested map from them.
TaskResult bump_spectral(gpu::Context& ctx, const std::vector<float>& h, int W, int H, const BumpSettings& s) {
  auto power_of_two = [](int n) { return n > 0 && (n & (n - 1)) == 0; };
  if (s.wrap_u != Wrap::Repeat || s.wrap_v != Wrap::Repeat || s.surface == Surface::Sphere)
    throw Error(ExitCode::Unsupported,
                "filter = \"spectral\" differentiates periodic maps only: it needs wrap = "
                "\"repeat\" on both axes (and no sphere, whose v runs over the poles)");
  if (!power_of_two(W) || !power_of_two(H) || W > kMaxSpectral || H > kMaxSpectral)
    throw Error(ExitCode::Unsupported, cat("filter = \"spectral\" takes power-of-two sizes up to ", kMaxSpectral,
                                           " (got ", W, "x", H, "); use central4 for other sizes"));
  double gpu_ms = 0;
  std::vector<float> du = spectral_rows(ctx, h, W, H, s.height_scale, gpu_ms);
  std::vector<float> t(h.size());  // columns as rows
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) t[std::size_t(i) * H + j] = h[std::size_t(j) * W + i];
  std::vector<float> dv_t = spectral_rows(ctx, t, H, W, s.height_scale, gpu_ms);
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
  TaskResult r = bump_from_fields(ctx, fields, s);
  r.gpu_ms += gpu_ms;
  return r;
}

}  // namespace

TaskResult bump_from_heights(gpu::Context& ctx, const io::Image& heights, int channel, const BumpSettings& s) {
  const int W = heights.width, H = heights.height;
  if (s.filter == BumpFilter::Spectral) {
    std::vector<float> h(std::size_t(W) * H);
    for (std::size_t k = 0; k < h.size(); ++k) h[k] = heights.pixels[k * heights.channel_count() + channel];
    return bump_spectral(ctx, h, W, H, s);
  }
  const int min_texels = s.filter == BumpFilter::Central4 ? 5 : 3;
  if ((s.wrap_u == Wrap::Clamp && W < min_texels) || (s.wrap_v == Wrap::Clamp && H < min_texels))
    throw Error(ExitCode::InvalidInput, cat("a ", W, "x", H,
                                            " height map is too small for one-sided stencils under "
                                            "wrap = clamp (at least ",
                                            min_texels, " texels per clamped axis)"));
  const bool over_poles = s.surface == Surface::Sphere;
  if (over_poles && W % 2 != 0)
    throw Error(ExitCode::InvalidInput, cat("a sphere's height map needs an even width, so that the neighbour across a "
                                            "pole (half a turn away) is a texel (got ",
                                            W, ")"));
  // Contiguous heights of the chosen channel (the image's own, when it has one channel), and the
  // padded column of each input column.
  const std::size_t nc = heights.channel_count();
  std::vector<float> extracted;
  if (nc > 1) {
    extracted.resize(std::size_t(W) * H);
    parallel_for(extracted.size(), [&](std::size_t b, std::size_t e) {
      for (std::size_t k = b; k < e; ++k) extracted[k] = heights.pixels[k * nc + channel];
    });
  }
  const float* h = nc > 1 ? extracted.data() : heights.pixels.data();
  const int stride4 = (W + 2 * kHalo + 3) / 4;
  std::vector<int> column(std::size_t(stride4) * 4);
  for (int p = 0; p < int(column.size()); ++p) column[p] = wrap_index(p - kHalo, W, s.wrap_u);

  const bool surface_map = s.map != BumpMap::Derivatives;
  const std::uint64_t in_row = std::uint64_t(stride4) * 16, out_row = std::uint64_t(W) * 8;
  const std::uint64_t map_row = std::uint64_t(W) * 4 * map_channel_count(s);
  // The map is written by the device into the result image's bands; its derivatives too, when
  // they are the map. A band's heights (with halo) are never larger than its output.
  TaskResult result;
  result.image.width = W;
  result.image.height = H;
  result.image.channels = map_channels(s);
  result.image.pixels.resize(std::size_t(W) * H * result.image.channels.size());
  gpu::ResultBands out(ctx, result.image.pixels.data(), surface_map ? map_row : out_row, H, "bump band");
  const int per_band = out.rows_per_band(), bands = out.count();

  using gpu::Binding;
  gpu::ComputePipeline derive(ctx, {"bump",
                                    {Binding::Vec4Texels, Binding::Storage, Binding::Storage},
                                    36,
                                    {static_cast<std::uint32_t>(s.filter), s.wrap_u == Wrap::Clamp ? 1u : 0u,
                                     s.wrap_v == Wrap::Clamp && !over_poles ? 1u : 0u, surface_map ? 1u : 0u}});
  auto surface = surface_pipeline(ctx, s);

  std::vector<gpu::Buffer> inputs, derivs, displacements;
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(2 * bands));
  for (int b = 0; b < bands; ++b) {
    const int row0 = b * per_band, rows = std::min(per_band, H - row0);
    inputs.emplace_back(ctx, in_row * (rows + 2 * kHalo), "height band", false);
    auto* dst = static_cast<float*>(inputs.back().data());
    parallel_for(std::size_t(rows + 2 * kHalo), [&](std::size_t first, std::size_t last) {
      for (int lr = int(first); lr < int(last); ++lr) {
        // A row beyond a sphere's pole is the row as far on the other side, half a turn round.
        int r = row0 - kHalo + lr, shift = 0;
        if (over_poles && (r < 0 || r >= H)) {
          r = r < 0 ? -1 - r : 2 * H - 1 - r;
          shift = W / 2;
        } else {
          r = wrap_index(r, H, s.wrap_v);
        }
        const float* src = h + std::size_t(r) * W;
        float* out = dst + std::size_t(lr) * stride4 * 4;
        if (shift == 0) {
          std::memcpy(out + kHalo, src, std::size_t(W) * sizeof(float));
          for (int p = 0; p < kHalo; ++p) out[p] = src[column[p]];
          for (int p = kHalo + W; p < stride4 * 4; ++p) out[p] = src[column[p]];
        } else {
          for (int p = 0; p < stride4 * 4; ++p) out[p] = src[(column[p] + shift) % W];
        }
      }
    });
    if (surface_map) derivs.emplace_back(ctx, out_row * rows, "derivative band");
    gpu::Buffer& d = surface_map ? derivs.back() : out.band(b);
    displacements.emplace_back(ctx, surface_map ? std::uint64_t(W) * 4 * rows : 4, "displacement band");
    struct {
      std::int32_t width, height, row0, rows, stride4;
      float scale_u, scale_v, height_scale, mid_level;
    } push = {W,
              H,
              row0,
              rows,
              stride4,
              float(s.height_scale * W),
              float(s.height_scale * H),
              float(s.height_scale),
              float(s.mid_level)};
    const gpu::Buffer* bind[] = {&inputs.back(), &d, &displacements.back()};
    rec.dispatch(derive, bind, &push, sizeof push, ((W + 3) / 4 + 63) / 64, static_cast<std::uint32_t>(rows));
    if (surface) {
      rec.barrier();
      record_surface(rec, *surface, d, displacements.back(), out.band(b), W, H, row0, rows, s);
    }
  }
  result.gpu_ms = rec.submit_and_wait();
  out.finish();
  result.header = map_header(s);
  return result;
}

TaskResult bump_from_fields(gpu::Context& ctx, const io::Image& fields, const BumpSettings& s) {
  const int W = fields.width, H = fields.height;
  const std::size_t texels = std::size_t(W) * H;
  TaskResult result;
  result.header = map_header(s);
  result.image.width = W;
  result.image.height = H;
  result.image.channels = map_channels(s);
  if (s.map == BumpMap::Derivatives) {
    result.image.pixels.resize(texels * 2);
    for (std::size_t k = 0; k < texels; ++k) {
      result.image.pixels[2 * k] = fields.pixels[3 * k + 1];
      result.image.pixels[2 * k + 1] = fields.pixels[3 * k + 2];
    }
    return result;
  }
  const std::uint64_t map_row = std::uint64_t(W) * 4 * map_channel_count(s);
  result.image.pixels.resize(texels * result.image.channels.size());
  gpu::ResultBands out(ctx, result.image.pixels.data(), map_row, H, "surface map band");
  const int per_band = out.rows_per_band(), bands = out.count();
  auto surface = surface_pipeline(ctx, s);
  std::vector<gpu::Buffer> derivs, displacements;
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands));
  for (int b = 0; b < bands; ++b) {
    const int row0 = b * per_band, rows = std::min(per_band, H - row0);
    derivs.emplace_back(ctx, std::uint64_t(W) * 8 * rows, "derivative band", false);
    displacements.emplace_back(ctx, std::uint64_t(W) * 4 * rows, "displacement band", false);
    auto* d = static_cast<float*>(derivs.back().data());
    auto* D = static_cast<float*>(displacements.back().data());
    for (std::size_t k = 0; k < std::size_t(W) * rows; ++k) {
      const float* f = fields.pixels.data() + (std::size_t(row0) * W + k) * 3;
      D[k] = f[0];
      d[2 * k] = f[1];
      d[2 * k + 1] = f[2];
    }
    record_surface(rec, *surface, derivs.back(), displacements.back(), out.band(b), W, H, row0, rows, s);
  }
  result.gpu_ms = rec.submit_and_wait();
  out.finish();
  return result;
}

namespace {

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

TaskResult bake_bump(gpu::Context& ctx, const job::Entry& e, const BakeInputs& in, const Log& log) {
  const BumpSettings s = bump_settings(e);
  const std::string& source = e.text("input");
  const int channel = static_cast<int>(e.integer("channel"));
  if (auto f = in.fused.find(source); f != in.fused.end()) {
    // The noise's own pass evaluates its exact gradient: no height is baked, nothing differenced.
    NoiseSettings ns = noise_settings(*f->second);
    ns.derivatives = true;
    TaskResult noise = bake_noise(ctx, ns);
    io::Image& fields = noise.image;  // Y, dYdu, dYdv -> D, dD/du, dD/dv in place
    for (std::size_t k = 0; k < std::size_t(fields.width) * fields.height; ++k) {
      float* t = fields.pixels.data() + 3 * k;
      t[0] = float(s.height_scale * (t[0] - s.mid_level));
      t[1] = float(s.height_scale * t[1]);
      t[2] = float(s.height_scale * t[2]);
    }
    TaskResult r = bump_from_fields(ctx, fields, s);
    r.gpu_ms += noise.gpu_ms;
    r.header.emplace_back("kiln:source", cat("analytic gradient of noise entry '", source, "'"));
    if (e.has("export")) r.export_image = export_of(r.image, s);
    return r;
  }
  io::Image file;
  const auto [heights, what, from_file] = input_image(e, "input", in, file);
  if (from_file) {
    if (file.stored_as == "uint8" || file.stored_as == "half")
      log.warn(cat(what, " stores heights as ", file.stored_as,
                   file.stored_as == "half" ? " (11 significant bits: about 10% slope error at 4K)" : " (256 levels)",
                   ", too coarse to differentiate well; use a 16-bit or float height map"));
  }
  if (channel >= int(heights->channel_count()))
    throw Error(ExitCode::InvalidInput, cat(what, " has ", heights->channel_count(), " channel(s); ",
                                            e.spelled("channel"), " names none of them"));
  require_finite(*heights, channel, what, "a height map must be finite");
  TaskResult r = bump_from_heights(ctx, *heights, channel, s);
  // as the job names it: headers do not depend on where the job is checked out
  r.header.emplace_back("kiln:source", cat(e.text("filter"), " differences of ", e.text("input")));
  if (e.has("export")) r.export_image = export_of(r.image, s);
  return r;
}

// Device memory of a bump bake: every band's heights (with halo), derivatives and normals.
std::uint64_t bump_device_bytes(const job::Entry& e, const job::Job& job) {
  const BumpSettings s = bump_settings(e);
  const std::string& source = e.text("input");
  const std::uint64_t map_bytes = s.map == BumpMap::Derivatives ? 0 : 4 * map_channel_count(s) + 4;
  if (const job::Entry* in = job.find(source)) {
    // An input entry without a size (another bump map, say) is sized when it is baked; the
    // buffers' own budget checks then still refuse before allocating.
    if (!in->has("size")) return 0;
    const std::uint64_t w = std::uint64_t(in->numbers("size")[0]), h = std::uint64_t(in->numbers("size")[1]);
    if (in->kind == "noise") {
      NoiseSettings ns = noise_settings(*in);
      ns.derivatives = true;
      return noise_device_bytes(ns) + (map_bytes ? w * h * (8 + map_bytes) : 0);
    }
    return h * ((w + 2 * kHalo + 3) / 4 * 16 + w * (8 + map_bytes)) + 4 * (w + 12) * 2 * kHalo * 16;
  }
  auto [w, h] = io::image_size(job.input_path(e, "input"));
  const std::uint64_t in_row = std::uint64_t(w + 2 * kHalo + 3) / 4 * 16;
  const std::uint64_t bands = std::uint64_t(h) * std::uint64_t(w) * 12 / kBandLimit + 1;
  return std::uint64_t(h) * (in_row + std::uint64_t(w) * (8 + map_bytes)) + bands * 2 * kHalo * in_row;
}

}  // namespace

Baker bump_baker() {
  const double inf = std::numeric_limits<double>::infinity();
  job::KindSchema schema;
  schema.kind = "bump";
  schema.summary =
      "derivative maps (dD/du, dD/dv), normal maps and displaced surfaces from a height map or a noise entry";
  schema.keys = {
      {"input", ValueType::Input,
       "height map: an image file, or the name of an entry (a noise entry is differentiated exactly)", ""},
      {"channel", ValueType::Int, "the input channel holding heights (0 = first)", "0", 0, 63},
      {"height_scale",
       ValueType::Number,
       "displacement per unit of input value: D = height_scale * (h - mid_level)",
       "1",
       -1e9,
       1e9,
       {},
       1,
       0,
       "world units"},
      {"mid_level", ValueType::Number, "input value of zero displacement (does not change derivatives)", "0", -1e9,
       1e9},
      {"filter",
       ValueType::Enum,
       "derivative filter: central (2nd order), central4 (4th order), sobel, scharr (2nd order + cross blur), "
       "spectral (FFT, exact below Nyquist; periodic maps, power-of-two sizes up to 4096)",
       "central4",
       -inf,
       inf,
       {"central", "central4", "sobel", "scharr", "spectral"}},
      {"wrap",
       ValueType::Words,
       "edges, for u then v: repeat (tiles), clamp (one-sided stencils), mirror; a cylinder's v defaults to clamp, "
       "a sphere's u repeats and its v crosses the poles",
       "repeat",
       -inf,
       inf,
       {"repeat", "clamp", "mirror"},
       2},
      {"map",
       ValueType::Enum,
       "what to write: derivatives (dDdu, dDdv), normal (tangent space, R G B), object_normal, position (X Y Z of p + "
       "D n)",
       "derivatives",
       -inf,
       inf,
       {"derivatives", "normal", "object_normal", "position"}},
      {"surface",
       ValueType::Enum,
       "the surface the map displaces (docs/CONVENTIONS.md gives each parametrisation)",
       "plane",
       -inf,
       inf,
       {"plane", "sphere", "cylinder", "torus"}},
      {"normals",
       ValueType::Enum,
       "exact (keeps the D n_u, D n_v terms) or Blinn's approximation (exact on a plane)",
       "exact",
       -inf,
       inf,
       {"exact", "blinn"}},
      {"tile_size",
       ValueType::Vector,
       "plane: world size of the tile, L or Lu,Lv",
       "1",
       1e-12,
       1e12,
       {},
       2,
       std::numeric_limits<double>::quiet_NaN(),
       "world units"},
      {"radius",
       ValueType::Number,
       "sphere and cylinder radius; torus major radius",
       "1",
       1e-9,
       1e12,
       {},
       1,
       0,
       "world units"},
      {"minor_radius", ValueType::Number, "torus tube radius", "0.25", 1e-9, 1e12, {}, 1, 0, "world units"},
      {"length",
       ValueType::Number,
       "cylinder length (v runs from +length/2 at the top row down)",
       "1",
       1e-9,
       1e12,
       {},
       1,
       0,
       "world units"},
      {"fold", ValueType::Bool, "add channel fold: 1 where 1 + D k <= 0, the displaced surface folding over itself",
       "false"},
      {"angle", ValueType::Bool, "add channel angle: degrees between Blinn's and the exact normal", "false"},
      {"export", ValueType::String,
       "also write the normal map as an integer image (.png, .tif), relative to output_dir; signed normals are "
       "stored as n * 0.5 + 0.5",
       ""},
      {"export_bits", ValueType::Int, "bits per channel of the export: 8 or 16 (values are rounded, not truncated)",
       "16", 8, 16},
      {"green",
       ValueType::Enum,
       "normal map green: gl (+Y towards the top row) or dx (+Y towards the bottom row)",
       "gl",
       -inf,
       inf,
       {"gl", "dx"}},
      {"encoding",
       ValueType::Enum,
       "normal map values: signed (n) or unorm (n * 0.5 + 0.5)",
       "signed",
       -inf,
       inf,
       {"signed", "unorm"}},
  };
  schema.validate = [](const job::Entry& e) {
    require_export_bits(e);
    if (e.has("export") && e.text("map") != "normal" && e.text("map") != "object_normal")
      throw e.key_error("export", cat("exports normal maps only; map = \"", e.text("map"),
                                      "\" holds values outside [0, 1] (keep them in the EXR)"));
    if (e.has("input")) return;
    if (e.pos.file.empty()) throw Error(ExitCode::BadUsage, "kiln bump needs an INPUT: a height image");
    throw job_error(e.pos, cat("bake.", e.name, " needs input = \"...\": a height image path or the name of an entry"));
  };
  Baker b;
  b.schema = schema;
  b.bake = bake_bump;
  b.device_bytes = bump_device_bytes;
  b.fuses = [](const job::Entry& input) { return input.kind == "noise"; };
  return b;
}

}  // namespace kiln::bakers
