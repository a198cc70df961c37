// The ibl baker's run: the input resampled to GL faces, then the map asked for (the BRDF table,
// SH coefficients, the irradiance cube, the specular chain over its moment tree) on the device,
// each cube level written as it is made, in its layout, with its header.
#include <algorithm>
#include <optional>

#include "kiln/bakers/environment/environment.h"
#include "kiln/bakers/ibl/math.h"
#include "kiln/bakers/ibl/plan.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"

namespace kiln::bakers {

namespace {

constexpr int kBrdfNodes = 48;  // per axis

// ---- Writing cube levels in their layout.

// One level (a stack of six RGB faces, GL orientation) in a GL layout.
io::Image in_layout(const io::Image& stack, const EnvLayout& layout) {
  const int n = stack.width;
  io::Image image;
  image.width = layout.width;
  image.height = layout.height;
  image.channels = stack.channels;
  image.pixels.assign(std::size_t(layout.width) * layout.height * 3, 0.0f);
  for (int f = 0; f < 6; ++f) {
    const FacePlace& p = layout.faces[f];
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int x = p.rotated ? n - 1 - i : i, y = p.rotated ? n - 1 - j : j;
        const float* src = stack.pixels.data() + ((std::size_t(f) * n + j) * n + i) * 3;
        float* dst = image.pixels.data() + (std::size_t(p.y + y) * layout.width + p.x + x) * 3;
        std::copy(src, src + 3, dst);
      }
  }
  return image;
}

const char* kCubeAxes =
    "cube, GL faces (docs/CONVENTIONS.md's face table): s rightwards, t down the rows, texel centres at "
    "(2i + 1) / N - 1";

// Writes level `level` (a stack of faces) as its parts: six face files, or one image in the layout.
void write_level(gpu::Context& ctx, const IblPlan& plan, const io::Image& stack, int level, std::size_t first_part,
                 const Header& header, OutputSink& sink) {
  const IblSettings& s = plan.settings;
  const int n = stack.width;
  if (s.layout == CubeLayout::Faces) {
    for (int f = 0; f < 6; ++f) {
      io::Image face;
      face.width = face.height = n;
      face.channels = stack.channels;
      const auto begin = stack.pixels.begin() + std::ptrdiff_t(f) * n * n * 3;
      face.pixels.assign(begin, begin + std::ptrdiff_t(n) * n * 3);
      sink.write(first_part + f, face, header, nullptr);
    }
    return;
  }
  if (s.layout == CubeLayout::OpenExr) {
    EnvmapResult r = run_conversion(ctx, plan.openexr.at(level), stack);
    Header h = header;
    h[0].second =
        "cube, OpenEXR CubeMap: faces +X -X +Y -Y +Z -Z stacked top to bottom, each oriented and "
        "edge-aligned as ImfEnvmap.cpp defines";
    sink.write(first_part, r.image, h, nullptr, "cube");
    return;
  }
  sink.write(first_part, in_layout(stack, cube_layout(s.layout, n)), header, nullptr);
}

// `read` says how the input was read ("read as GL faces of N x N texels").
Header cube_header(const EnvLayout& from, const std::string& input, const std::string& read, const std::string& what) {
  return {{"kiln:axes", kCubeAxes},
          {"kiln:channels", concat("R, G, B: ", what)},
          {"kiln:source", concat(from.describe(), " from ", input, ", ", read)}};
}

// ---- Running each map.

TaskResult run_brdf(gpu::Context& ctx, const IblPlan& plan) {
  const IblSettings& s = plan.settings;
  TaskResult result;
  result.image.width = result.image.height = s.size;
  result.image.channels = {"R", "G"};
  result.image.pixels.resize(std::size_t(s.size) * s.size * 2);
  gpu::Workspace ws(ctx, plan.work, result.image.pixels.data());
  shader::IblBrdfNodes nodes{};
  const auto gl = gauss_legendre_unit(kBrdfNodes);
  for (int k = 0; k < kBrdfNodes; ++k) {
    nodes.nodes[k / 2][(k % 2) * 2] = float(gl[k].first);
    nodes.nodes[k / 2][(k % 2) * 2 + 1] = float(gl[k].second);
  }
  ws.upload(plan.nodes, &nodes, sizeof nodes);
  using gpu::Binding;
  static const gpu::KernelDesc<shader::IblBrdfPush> desc = {
      "ibl_brdf", {Binding::Uniform, Binding::Storage}, shader::IBL_GROUP_SIZE};
  const gpu::Kernel<shader::IblBrdfPush> kernel(ctx, desc);
  const gpu::BandLayout& bands = ws.bands();
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  for (int b = 0; b < bands.count(); ++b) {
    const shader::IblBrdfPush push = {s.size, bands.first_row(b), bands.rows_in(b), kBrdfNodes};
    const gpu::Buffer* bind[] = {&ws[plan.nodes], &ws.result_band(b)};
    rec.dispatch(kernel, bind, push, std::uint32_t(s.size), std::uint32_t(push.rows));
  }
  result.gpu_ms = rec.submit_and_wait();
  ws.finish();
  result.header = {
      {"kiln:axes",
       "column i: NoV = (i + 0.5) / N rightwards; row j: perceptual roughness r = (j + 0.5) / N "
       "downwards (row 0 at the top); alpha = r^2"},
      {"kiln:channels",
       "R: scale = int D V (1 - Fc) NoL dl, G: bias = int D V Fc NoL dl, Fc = (1 - VoH)^5 "
       "(GGX D, Smith height-correlated V; specular = F0 scale + F90 bias)"},
      {"kiln:quadrature", concat(kBrdfNodes, " x ", kBrdfNodes,
                                 " Gauss-Legendre nodes: xi of the GGX CDF over [0, 1], phi over the arc where l is "
                                 "above the horizon")}};
  return result;
}

io::Image sh_image(const std::array<std::array<double, 3>, 9>& c, const IblSettings& s) {
  io::Image image;
  image.width = 9;
  image.height = 1;
  image.channels = {"R", "G", "B"};
  for (int k = 0; k < 9; ++k) {
    const double a = s.convolve ? sh_cosine_lobe(sh_band(k)) : 1.0;
    for (int ch = 0; ch < 3; ++ch) image.pixels.push_back(float(c[k][ch] * a));
  }
  return image;
}

}  // namespace

TaskResult run_ibl(gpu::Context& ctx, const job::Entry& e, const IblPlan& plan, const BakeInputs& in, const Log&) {
  const IblSettings& s = plan.settings;
  if (s.map == IblMap::Brdf) return run_brdf(ctx, plan);
  TaskResult result;
  std::vector<float> fine;           // the input as RGBA GL faces of source_face texels
  std::optional<ShCoefficients> sh;  // or, for a lat-long's SH, its own texels' projection
  {
    const EnvSource src = read_environment(e, "input", in);
    require_finite(src.image(), -1, src.what,
                   "an environment map must be finite (kiln never clamps, and cannot filter NaN or infinity)");
    if (plan.conversion) {
      EnvmapResult r = run_conversion(ctx, *plan.conversion, src.image());
      result.gpu_ms += r.gpu_ms;
      fine = rgba_of(r.image);
    } else {
      sh = project_sh_latlong(src.image(), plan.from, rgb_channels(src.image()), plan.options);
    }
  }
  const auto coefficients = [&] { return sh ? *sh : project_sh(fine.data(), s.source_face); };
  const std::string& input = e.text("input");
  const std::string faces_read = concat("GL faces of ", s.source_face, "x", s.source_face, " texels");
  const std::string own_read =
      concat("its own ", plan.from.width, "x", plan.from.height, " texels, each with its exact solid angle");
  const std::string read = sh ? "its spherical harmonics integrated over " + own_read : "read as " + faces_read;
  if (s.map == IblMap::Sh) {
    result.image = sh_image(coefficients(), s);
    result.header = {
        {"kiln:axes",
         "the order-2 real orthonormal spherical harmonics of the GL world's x, y, z: Y00, Y1-1 (y), "
         "Y10 (z), Y11 (x), Y2-2 (xy), Y2-1 (yz), Y20 (3z^2 - 1), Y21 (xz), Y22 (x^2 - y^2)"},
        {"kiln:channels", s.convolve ? "R, G, B: irradiance coefficients A_l c_lm (A = pi, 2pi/3, pi/4), so that "
                                       "E(n) = sum A_l c_lm Y_lm(n)"
                                     : "R, G, B: radiance coefficients c_lm = int L(l) Y_lm(l) dl"},
        {"kiln:source",
         concat(plan.from.describe(), " from ", input, ", integrated over ", sh ? own_read : faces_read)}};
    return result;
  }
  Header header;
  if (s.map == IblMap::Irradiance) {
    io::Image cube;
    if (s.sh_irradiance) {
      cube = sh_irradiance(coefficients(), s.size);
    } else {
      const int nc = std::min(kIrradianceSourceFace, s.source_face);
      std::vector<float> rest = fine;
      const std::vector<float> bright = split_bright(rest, s.source_face);
      const std::vector<float> moments = irradiance_moments(rest.data(), s.source_face, nc);
      gpu::Workspace ws(ctx, plan.work);
      ws.upload(plan.moments, moments.data(), moments.size() * 4);
      if (!bright.empty()) ws.upload(plan.bright, bright.data(), bright.size() * 4);
      using gpu::Binding;
      static const gpu::KernelDesc<shader::IblIrradiancePush> desc = {
          "ibl_irradiance", {Binding::Storage, Binding::Storage, Binding::Storage}, shader::IBL_GROUP_SIZE};
      const gpu::Kernel<shader::IblIrradiancePush> kernel(ctx, desc);
      gpu::CommandRecorder rec(ctx, 1);
      const shader::IblIrradiancePush push = {s.size, 0, 6 * s.size, int(stack_texels(nc)), int(bright.size() / 8),
                                              0,      0, 0};
      const gpu::Buffer* bind[] = {&ws[plan.moments], &ws[plan.bright], &ws[plan.irradiance]};
      rec.dispatch(kernel, bind, push, std::uint32_t(s.size), std::uint32_t(6 * s.size));
      result.gpu_ms += rec.submit_and_wait();
      cube = rgb_image(static_cast<const float*>(ws[plan.irradiance].data()), s.size);
    }
    header = cube_header(plan.from, input, read,
                         s.sh_irradiance ? "E(n) / pi from the order-2 spherical harmonics of the environment"
                                         : "E(n) / pi = (1 / pi) int L(l) (n.l)+ dl, the exact cosine convolution");
    if (in.sink) write_level(ctx, plan, cube, 0, 0, header, *in.sink);
    result.image = std::move(cube);
    result.header = header;
    return result;
  }
  // Specular: level 0 is the environment itself, each other level a sum over its moment tree.
  const int tree_face = 1 << (plan.tree_levels - 1);
  const Chain whole = build_chain(fine, s.source_face, std::min(s.size, 4 * tree_face));
  auto whole_level = [&](int face) {  // the whole chain's level of faces `face`, or its finest
    int l = 0;
    while (l + 1 < int(whole.levels.size()) && whole.levels[l + 1].second >= face) ++l;
    return l;
  };
  // The tree's finest texels each gather 4 x 4 texels (or all there are): points whose own
  // spread, left out of the second moments, is 1/16 of theirs.
  const int tree_from = whole_level(4 * tree_face);
  const std::vector<float> tree = moment_tree(whole.level(tree_from), whole.levels[tree_from].second, plan.tree_levels);
  gpu::Workspace ws(ctx, plan.work);
  ws.upload(plan.tree, tree.data(), tree.size() * 4);
  result.image.width = s.size;
  result.image.height = level_first_row(s, s.mips);
  result.image.channels = {"R", "G", "B"};
  result.image.pixels.assign(std::size_t(result.image.width) * result.image.height * 3, 0.0f);
  using gpu::Binding;
  static const gpu::KernelDesc<shader::IblSpecularPush> desc = {
      "ibl_specular", {Binding::Vec4Texels, Binding::Storage}, shader::IBL_GROUP_SIZE};
  const gpu::Kernel<shader::IblSpecularPush> kernel(ctx, desc);
  gpu::CommandRecorder rec(ctx, std::uint32_t(std::max(1, s.mips - 1)));
  for (int m = 1; m < s.mips; ++m) {
    const double r = level_roughness(s, m), alpha = r * r;
    const int n = level_face(s, m);
    shader::IblSpecularPush push = {n, 0, 6 * n, float(alpha * alpha), plan.tree_levels, 0, 0, 0, {}, {}};
    tree_thresholds(alpha, plan.tree_levels, push);
    const gpu::Buffer* bind[] = {&ws[plan.tree], &ws[plan.levels[m - 1]]};
    if (m > 1) rec.barrier();
    rec.dispatch(kernel, bind, push, std::uint32_t(n), std::uint32_t(6 * n));
  }
  if (s.mips > 1) result.gpu_ms += rec.submit_and_wait();
  std::vector<io::Image> exr_levels;  // one_file: the levels in OpenEXR's layout
  for (int m = 0; m < s.mips; ++m) {
    const int n = level_face(s, m);
    const float* rgba =
        m == 0 ? whole.level(whole_level(s.size)) : static_cast<const float*>(ws[plan.levels[m - 1]].data());
    io::Image level = rgb_image(rgba, n);
    const int row0 = level_first_row(s, m);
    for (int y = 0; y < 6 * n; ++y)
      std::copy(level.pixels.begin() + std::ptrdiff_t(y) * n * 3, level.pixels.begin() + std::ptrdiff_t(y + 1) * n * 3,
                result.image.pixels.begin() + std::ptrdiff_t(row0 + y) * s.size * 3);
    if (in.sink) {
      const double alpha = level_roughness(s, m) * level_roughness(s, m);
      Header h = cube_header(plan.from, input, read,
                             concat("LD(n) = int L(l) D(h) (n.l)+ dl / int D(h) (n.l)+ dl with v = n (GGX, alpha = "
                                    "r^2): the split sum's prefiltered radiance"));
      h.push_back({"kiln:mip", concat(m, " of ", s.mips)});
      h.push_back({"kiln:roughness", format_double(level_roughness(s, m))});
      if (m > 0)
        h.push_back({"kiln:quadrature", concat("a sum over the environment's moment tree (faces 1 to ", tree_face,
                                               " texels; texels refined to ", tree_tolerance(alpha).near,
                                               " of the lobe's width), exact to second order in each texel")});
      if (s.one_file)
        exr_levels.push_back(run_conversion(ctx, plan.openexr.at(m), level).image);
      else
        write_level(ctx, plan, level, m, std::size_t(m) * parts_per_level(s), h, *in.sink);
    }
  }
  if (in.sink && s.one_file) {
    // OpenEXR's levels go on to 1x1 of the N x 6N image: the last faces' column, each level the
    // mean of the rows it covers (6 -> 3 in pairs, 3 -> 1 all three).
    while (exr_levels.back().height > 1) {
      const io::Image& last = exr_levels.back();
      io::Image next;
      next.width = 1;
      next.height = last.height / 2;
      next.channels = last.channels;
      for (int y = 0; y < next.height; ++y) {
        const int from = y * last.height / next.height, to = (y + 1) * last.height / next.height;
        for (int c = 0; c < 3; ++c) {
          double sum = 0;
          for (int k = from; k < to; ++k) sum += last.pixels[std::size_t(k) * 3 + c];
          next.pixels.push_back(float(sum / (to - from)));
        }
      }
      exr_levels.push_back(std::move(next));
    }
    Header h = cube_header(plan.from, input, read,
                           "LD(n) = int L(l) D(h) (n.l)+ dl / int D(h) (n.l)+ dl with v = n (GGX, alpha = r^2)");
    h[0].second =
        "cube, OpenEXR CubeMap: faces +X -X +Y -Y +Z -Z stacked top to bottom, each oriented and "
        "edge-aligned as ImfEnvmap.cpp defines; mip level m holds the prefiltered radiance at roughness "
        "m / (mips - 1), levels past mips - 1 (1x3, 1x1) average the faces";
    h.push_back({"kiln:roughness", concat("level m: m / ", s.mips - 1, " (", s.mips, " levels)")});
    in.sink->write_levels(0, exr_levels, h, "cube");
  }
  result.header = cube_header(plan.from, input, read,
                              concat("the prefiltered chain, ", s.mips, " levels stacked: level m's six faces (",
                                     "max(1, N >> m) wide) below level m - 1's, roughness m / (mips - 1)"));
  return result;
}

}  // namespace kiln::bakers
