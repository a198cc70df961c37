// The reaction-diffusion baker's run: the initial state and coefficient fields uploaded, then
// kStepsPerSubmission dispatches per submission of compute/rd.comp (explicit Euler) or
// rd_react.comp and rd_diffuse.comp (split), a blow-up check after each, frames written as they
// come; their headers and exports.
#include <algorithm>
#include <climits>
#include <cmath>
#include <optional>

#include "kiln/bakers/rd/math.h"
#include "kiln/bakers/rd/plan.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"

namespace kiln::bakers {

namespace {

constexpr int kStepsPerSubmission = 256;  // dispatches recorded into one command buffer

// (U, V) pairs -> the device's layout: a U plane then a V plane, rows padded to whole quads.
void to_planes(const RdSettings& s, const std::vector<float>& pairs, float* planes) {
  const std::size_t row = std::size_t(stride4(s)) * 4, plane = row * s.height;
  std::fill(planes, planes + 2 * plane, 0.0f);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      planes[y * row + x] = pairs[2 * (std::size_t(y) * s.width + x)];
      planes[plane + y * row + x] = pairs[2 * (std::size_t(y) * s.width + x) + 1];
    }
}

io::Image frame_image(const RdSettings& s, const float* planes) {
  io::Image img;
  img.width = s.width;
  img.height = s.height;
  const std::size_t row = std::size_t(stride4(s)) * 4, plane = row * s.height;
  const bool linear = s.model == RdModel::Linear;
  img.channels = linear ? std::vector<std::string>{"C"} : std::vector<std::string>{"U", "V"};
  const std::size_t nc = img.channels.size();
  img.pixels.resize(std::size_t(s.width) * s.height * nc);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      img.pixels[(std::size_t(y) * s.width + x) * nc] = planes[y * row + x];
      if (!linear) img.pixels[(std::size_t(y) * s.width + x) * nc + 1] = planes[plane + y * row + x];
    }
  return img;
}

std::vector<std::pair<std::string, std::string>> frame_header(const RdSettings& s, std::int64_t step) {
  const std::string params =
      s.model == RdModel::Linear ? concat("linear: dC/dt = a^2 lap C - b C + R, a^2 = ", format_double(s.diffusion),
                                          ", b = ", format_double(s.decay), ", R = ", format_double(s.source))
      : s.model == RdModel::Turing
          ? concat(
                "turing (Turk 1991): U' = Du lap U + s (alpha - U V), V' = Dv lap V + s (U V - V - beta), V >= 0, Du "
                "= ",
                format_double(s.du), ", Dv = ", format_double(s.dv), ", s = ", format_double(s.scale),
                ", alpha = ", format_double(s.alpha), ", beta = ", format_double(s.beta), " +- ",
                format_double(s.beta_noise), " (seed ", s.seed, ")")
          : concat("gray-scott: U' = Du lap U - U V^2 + F (1 - U), V' = Dv lap V + U V^2 - (F + k) V, Du = ",
                   format_double(s.du), ", Dv = ", format_double(s.dv), ", F = ", format_double(s.feed),
                   ", k = ", format_double(s.kill));
  return {{"kiln:model", params},
          {"kiln:grid", concat(s.width, "x", s.height, ", h = ", format_double(s.spacing), ", ",
                               rd_boundaries().word(s.periodic), ", ", rd_stencils().word(s.nine_point), " Laplacian")},
          {"kiln:solver",
           s.split ? concat("Strang splitting, dt = ", format_double(s.dt), ": reaction dt/2 (",
                            s.model == RdModel::Linear ? "exact" : "RK4", "), exact diffusion dt ",
                            "(discrete-Gaussian convolution), reaction dt/2")
                   : concat("explicit Euler, dt = ", format_double(s.dt), " in ", s.substeps, " substep(s); limit ",
                            format_double(rd_stability_limit(s)), " = ", rd_limit_formula(s))},
          {"kiln:step", concat(step)},
          {"kiln:time", format_double(double(step) * s.dt)},
          {"kiln:channels", s.model == RdModel::Linear ? "C: the morphogen's concentration, raw"
                                                       : "U, V: the two morphogens' concentrations, raw"}};
}

// Angle (degrees) and ratio per cell from the first two channels of anisotropy_map.
std::pair<std::vector<float>, std::vector<float>> tensor_map(const job::Entry& e, const RdSettings& s,
                                                             const BakeInputs& in) {
  io::Image file;
  const auto [image, what, from_file] = input_image(e, "anisotropy_map", in, file);
  if (image->width != s.width || image->height != s.height || image->channel_count() < 2)
    throw Error(
        ExitCode::InvalidInput,
        concat(what, " (", e.spelled("anisotropy_map"), ") is ", image->width, "x", image->height, " with ",
               image->channel_count(), " channel(s); it needs ", s.width, "x", s.height, " with angle and ratio"));
  require_finite(*image, -1, what, "an anisotropy map must be finite");
  std::vector<float> angles(std::size_t(s.width) * s.height), ratios(angles.size());
  const std::size_t nc = image->channel_count();
  for (std::size_t k = 0; k < angles.size(); ++k) {
    angles[k] = image->pixels[k * nc];
    ratios[k] = image->pixels[k * nc + 1];
    if (!(ratios[k] > 0))
      throw Error(ExitCode::InvalidInput, concat(what, ": texel (", k % s.width, ", ", k / s.width, ") has ratio ",
                                                 ratios[k], "; a ratio is positive"));
  }
  return {std::move(angles), std::move(ratios)};
}

// A per-cell coefficient from an image or entry (its first channel) of the grid's size.
struct CoefficientMap {
  std::vector<float> values;  // row-major, width x height
  double max = 0;
};
CoefficientMap coefficient_map(const job::Entry& e, const char* key, const RdSettings& s, const BakeInputs& in) {
  io::Image file;
  const auto [image, what, from_file] = input_image(e, key, in, file);
  if (image->width != s.width || image->height != s.height)
    throw Error(ExitCode::InvalidInput, concat(what, " (", e.spelled(key), ") is ", image->width, "x", image->height,
                                               ", but the grid is ", s.width, "x", s.height));
  require_finite(*image, 0, what, "a coefficient map must be finite");
  CoefficientMap map;
  map.values.resize(std::size_t(s.width) * s.height);
  const std::size_t nc = image->channel_count();
  for (std::size_t k = 0; k < map.values.size(); ++k) {
    const float v = image->pixels[k * nc];
    if (v < 0)
      throw Error(ExitCode::InvalidInput, concat(what, " (", e.spelled(key), "): texel (", k % s.width, ", ",
                                                 k / s.width, ") is ", v, "; a coefficient map is non-negative"));
    map.values[k] = v;
    map.max = std::max(map.max, double(v));
  }
  return map;
}

using gpu::Binding;

const gpu::KernelDesc<shader::RdPush> kEulerKernel = {
    "rd", {Binding::Vec4Texels, Binding::Storage, Binding::Storage, Binding::Vec4Texels}, shader::RD_GROUP_SIZE};
const gpu::KernelDesc<shader::RdReactPush> kReactKernel = {
    "rd_react", {Binding::Vec4Texels, Binding::Storage, Binding::Storage, Binding::Vec4Texels}, shader::RD_GROUP_SIZE};
const gpu::KernelDesc<shader::RdDiffusePush> kDiffuseKernel = {
    "rd_diffuse", {Binding::Vec4Texels, Binding::Storage, Binding::Storage}, shader::RD_GROUP_SIZE};

}  // namespace

io::Image export_of(const io::Image& state) {
  io::Image shown;
  shown.width = state.width;
  shown.height = state.height;
  shown.channels = {"Y"};
  shown.pixels.resize(std::size_t(state.width) * state.height);
  const std::size_t nc = state.channel_count(), c = nc - 1;
  float top = 0;
  for (std::size_t k = 0; k < shown.pixels.size(); ++k) top = std::max(top, state.pixels[k * nc + c]);
  for (std::size_t k = 0; k < shown.pixels.size(); ++k)
    shown.pixels[k] = top > 0 ? std::max(0.0f, state.pixels[k * nc + c]) / top : 0.0f;
  return shown;
}

TaskResult run_rd(gpu::Context& ctx, const job::Entry& e, const RdPlan& plan, const BakeInputs& in, const Log& log) {
  RdSettings s = plan.settings;
  std::vector<float> state = initial_state(e, s, in);
  const Bounds bounds = model_bounds(s, state);
  gpu::Workspace ws(ctx, plan.buffers);
  gpu::Buffer &a = ws[plan.state_a], &b = ws[plan.state_b], &status = ws[plan.status], &fields = ws[plan.fields];
  to_planes(s, state, static_cast<float*>(a.data()));
  const std::uint32_t fields_used = plan.fields_used;
  if (fields_used) {
    const int field_planes = plan.field_planes;
    const std::uint64_t plane = plane_floats(s);
    auto* f = static_cast<float*>(fields.data());
    std::fill(f, f + plane * field_planes, 0.0f);
    const std::size_t row = std::size_t(stride4(s)) * 4;
    if (s.model == RdModel::Turing) {  // beta +- beta_noise, uniform, seeded
      std::uint64_t seed = std::uint64_t(s.seed) ^ 0xB57A5EEDull;
      for (int y = 0; y < s.height; ++y)
        for (std::size_t x = 0; x < row; ++x)
          f[shader::FIELD_BETA * plane + y * row + x] = float(s.beta + s.beta_noise * (2 * uniform(seed) - 1));
    }
    for (const auto& m : kFieldMaps) {
      if (!e.has(m.key)) continue;
      const CoefficientMap map = coefficient_map(e, m.key, s, in);
      for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) f[m.plane * plane + y * row + x] = map.values[std::size_t(y) * s.width + x];
      if (m.plane == shader::FIELD_DIFFUSION) s.diffusion_factor_max = map.max;
      if (m.plane == shader::FIELD_RATE && s.model == RdModel::GrayScott) s.feed_max = map.max;
      if (m.plane == shader::FIELD_KILL) s.kill_max = map.max;
    }
    if (e.has("anisotropy_map")) {
      // angle (degrees) and ratio per cell -> u u^T + ratio v v^T; the limit takes the largest trace.
      const auto [angles, ratios] = tensor_map(e, s, in);
      double widest = 0;
      for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) {
          const std::size_t k = std::size_t(y) * s.width + x, at = y * row + x;
          const double t = angles[k] * 3.14159265358979323846 / 180, r = ratios[k], c = std::cos(t), n = std::sin(t);
          f[shader::FIELD_TENSOR * plane + at] = float(c * c + r * n * n);
          f[(shader::FIELD_TENSOR + 1) * plane + at] = float((1 - r) * c * n);
          f[(shader::FIELD_TENSOR + 2) * plane + at] = float(n * n + r * c * c);
          widest = std::max(widest, r);
        }
      s.tensor_ratio_max = widest;
    }
    // The limit holds for the largest coefficients the maps hold.
    const double limit = rd_stability_limit(s);
    if (s.substeps_key == 0 && !s.split) s.substeps = std::max(1, int(std::ceil(s.dt / limit * (1 - 1e-12))));
    if (!s.split && s.dt / s.substeps > limit * (1 + 1e-12))
      throw e.key_error("dt", concat("exceeds the explicit Euler stability limit ", format_double(limit),
                                     " for the largest coefficients of the maps; use dt <= ", format_double(limit),
                                     " or substeps = \"auto\""));
  }
  const bool anisotropic = s.anisotropic() || e.has("anisotropy_map");
  std::optional<gpu::Kernel<shader::RdPush>> euler;
  std::optional<gpu::Kernel<shader::RdReactPush>> react_kernel;
  if (s.split)
    react_kernel.emplace(
        ctx, kReactKernel,
        gpu::Specialization().set(shader::REACT_SPEC_MODEL, int(s.model)).set(shader::REACT_SPEC_FIELDS, fields_used));
  else
    euler.emplace(ctx, kEulerKernel,
                  gpu::Specialization()
                      .set(shader::RD_SPEC_MODEL, int(s.model))
                      .set(shader::RD_SPEC_NINE_POINT, s.nine_point)
                      .set(shader::RD_SPEC_PERIODIC, s.periodic)
                      .set(shader::RD_SPEC_ANISOTROPIC, anisotropic)
                      .set(shader::RD_SPEC_FIELDS, fields_used));
  // The tensor per unit of D: u u^T + ratio v v^T, u = (cos, sin) of the angle, v across it.
  const double angle = s.tensor_angle * 3.14159265358979323846 / 180, ca = std::cos(angle), sa = std::sin(angle);
  const float axx = float(ca * ca + s.tensor_ratio * sa * sa), ayy = float(sa * sa + s.tensor_ratio * ca * ca),
              axy = float((1 - s.tensor_ratio) * ca * sa);
  const int planes = s.model == RdModel::Linear ? 1 : 2;
  std::optional<gpu::Kernel<shader::RdDiffusePush>> diffuse[2];
  if (s.split) {
    ws.upload(plan.kernels, plan.kernel_weights.data(), plan.kernel_weights.size() * 4);
    for (int axis = 0; axis < 2; ++axis)
      diffuse[axis].emplace(
          ctx, kDiffuseKernel,
          gpu::Specialization().set(shader::DIFFUSE_SPEC_AXIS, axis).set(shader::DIFFUSE_SPEC_PERIODIC, s.periodic));
  }
  // Gray-Scott's reaction is stepped by RK4 within its stability region (|lambda| h < 2.7).
  const int reaction_substeps = std::max(1, int(std::ceil(0.5 * s.dt * (1 + s.feed + s.kill) / 2.5)));
  const int per_step = s.split ? 2 + 2 * planes : s.substeps;
  const std::set<std::int64_t> frame_steps(plan.frame_steps.begin(), plan.frame_steps.end());
  const bool frames = in.sink && plan.frames;
  TaskResult result;
  gpu::Buffer* cur = &a;
  gpu::Buffer* next = &b;
  const float inv_h2 = float(1.0 / (s.spacing * s.spacing));
  const float sub_dt = float(s.dt / s.substeps);
  const bool linear = s.model == RdModel::Linear;
  shader::RdRates rates{};
  rates.diffusion_u = float(linear ? s.diffusion : s.du);
  rates.diffusion_v = float(s.dv);
  rates.decay = float(s.decay);
  rates.source = float(s.source);
  rates.feed = float(s.feed);
  rates.kill = float(s.kill);
  rates.scale = float(s.scale);
  rates.alpha = float(s.alpha);
  std::int64_t done = 0;  // steps taken
  auto emit = [&](std::int64_t step) {
    io::Image image = frame_image(s, static_cast<float*>(cur->data()));
    std::optional<io::Image> shown;
    if (e.has("export") && job::holds(e.text("export"), job::kFramePlaceholder)) shown = export_of(image);
    const std::size_t part = std::distance(frame_steps.begin(), frame_steps.find(step));
    in.sink->write(part, image, frame_header(s, step), shown ? &*shown : nullptr);
  };
  const auto quads = static_cast<std::uint32_t>(stride4(s));
  const auto rows = static_cast<std::uint32_t>(s.height);
  // One step: explicit Euler substeps, or react dt/2, diffuse rows, diffuse columns, react dt/2.
  auto record_step = [&](gpu::CommandRecorder& rec, std::int32_t step, bool first) {
    auto react = [&](float tau) {
      if (!first) rec.barrier();
      first = false;
      const shader::RdReactPush push = {s.width,           s.height, stride4(s), step,     tau,
                                        reaction_substeps, rates,    bounds.lo,  bounds.hi};
      const gpu::Buffer* bind[] = {cur, next, &status, fields_used ? &fields : cur};
      rec.dispatch(*react_kernel, bind, push, quads, rows);
      std::swap(cur, next);
    };
    if (!s.split) {
      for (int k = 0; k < s.substeps; ++k) {
        if (!first) rec.barrier();
        first = false;
        const shader::RdPush push = {s.width, s.height,  stride4(s), step, sub_dt, inv_h2,
                                     rates,   bounds.lo, bounds.hi,  axx,  axy,    ayy};
        const gpu::Buffer* bind[] = {cur, next, &status, fields_used ? &fields : cur};
        rec.dispatch(*euler, bind, push, quads, rows);
        std::swap(cur, next);
      }
      return;
    }
    react(float(0.5 * s.dt));
    for (int axis = 0; axis < 2; ++axis) {
      rec.barrier();
      for (int plane = 0; plane < planes; ++plane) {
        const shader::RdDiffusePush push = {
            s.width, s.height, stride4(s), plane, plan.kernel_radius[axis][plane], plan.kernel_offset[axis][plane]};
        const gpu::Buffer* bind[] = {cur, &ws[plan.kernels], next};
        rec.dispatch(*diffuse[axis], bind, push, quads, rows);
      }
      std::swap(cur, next);
    }
    react(float(0.5 * s.dt));
  };
  if (frames && frame_steps.count(0)) emit(0);
  while (done < s.steps) {
    // Up to the next frame, at most kStepsPerSubmission dispatches per submission.
    std::int64_t until = s.steps;
    if (auto f = frame_steps.upper_bound(done); f != frame_steps.end()) until = std::min(until, *f);
    const std::int64_t chunk = std::min<std::int64_t>(until - done, std::max(1, kStepsPerSubmission / per_step));
    *static_cast<std::int32_t*>(status.data()) = INT_MAX;
    gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(chunk * per_step));
    for (std::int64_t k = 0; k < chunk; ++k) record_step(rec, static_cast<std::int32_t>(done + 1 + k), k == 0);
    result.gpu_ms += rec.submit_and_wait();
    const std::int32_t bad = *static_cast<std::int32_t*>(status.data());
    if (bad != INT_MAX)
      throw Error(
          ExitCode::InvalidInput,
          concat("bake.", e.name, ": the run blew up at step ", bad, " (t = ", format_double(double(bad) * s.dt),
                 "): a value became NaN or infinite or left [", format_double(bounds.lo), ", ",
                 format_double(bounds.hi), "]; dt = ", format_double(s.dt), " against the explicit limit ",
                 format_double(rd_stability_limit(s)), " (nonlinear reactions tighten it)",
                 frames && !frame_steps.empty() && *frame_steps.begin() <= done
                     ? concat("; the frames up to step ", done, " were written and are complete")
                     : ""));
    done += chunk;
    if (frames && frame_steps.count(done) && done < s.steps) emit(done);
  }
  result.image = frame_image(s, static_cast<float*>(cur->data()));
  if (e.has("export")) result.export_image = export_of(result.image);
  result.header = frame_header(s, s.steps);
  log.verbose(concat("bake.", e.name, ": ", s.steps, " steps of ", s.substeps, " substep(s), ",
                     format_double(double(s.width) * s.height * double(s.steps * s.substeps) / (result.gpu_ms * 1e3)),
                     " Mcell-steps/s on the device"));
  return result;
}

}  // namespace kiln::bakers
