#include "kiln/bakers/rd.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <set>

#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/images.h"

namespace kiln::bakers {

const EnumTable<RdModel>& rd_models() {
  static const EnumTable<RdModel> table = {
      {"linear", RdModel::Linear}, {"gray-scott", RdModel::GrayScott}, {"turing", RdModel::Turing}};
  return table;
}

using job::KeyDef;
using job::ValueType;

namespace {

const EnumTable<bool>& rd_boundaries() {  // periodic?
  static const EnumTable<bool> table = {{"periodic", true}, {"neumann", false}};
  return table;
}
const EnumTable<bool>& rd_stencils() {  // 9-point?
  static const EnumTable<bool> table = {{"5-point", false}, {"9-point", true}};
  return table;
}
const EnumTable<bool>& rd_solvers() {  // split (gaussian)?
  static const EnumTable<bool> table = {{"euler", false}, {"gaussian", true}};
  return table;
}
// Key `substeps`: "auto" (0), or a count.
int substeps_of(const job::Value& v) { return v.text.empty() ? int(v.numbers.at(0)) : 0; }

constexpr int kStepsPerSubmission = 256;  // dispatches recorded into one command buffer

// Most negative eigenvalue of h^2 lap: the checkerboard mode, -8 (5-point) or -16/3 (9-point).
double laplacian_extreme(const RdSettings& s) { return s.nine_point ? 16.0 / 3.0 : 8.0; }

// Named Gray-Scott parameter sets: Du, Dv, F, k, and whether they assume the 9-point stencil.
// Sources in docs/CONVENTIONS.md: Rougier, "From Python to Numpy" (2017), section 6.3, with the
// 5-point Laplacian, h = 1, dt = 1; Sims, "Reaction-Diffusion Tutorial" (karlsims.com), whose
// Laplacian (0.2 edges, 0.05 corners, -1) is 0.3 times the 9-point one, so Da = 1, Db = 0.5 are
// Du = 0.3, Dv = 0.15 here.
struct Preset {
  const char* name;
  double du, dv, feed, kill;
  bool nine_point;
};
const Preset kPresets[] = {
    {"bacteria", 0.16, 0.08, 0.035, 0.065, false},
    {"coral", 0.16, 0.08, 0.060, 0.062, false},
    {"fingerprint", 0.19, 0.05, 0.060, 0.062, false},
    {"spirals", 0.10, 0.10, 0.018, 0.050, false},
    {"unstable", 0.16, 0.08, 0.020, 0.055, false},
    {"worms", 0.16, 0.08, 0.050, 0.065, false},
    {"zebrafish", 0.16, 0.08, 0.035, 0.060, false},
    {"sims-coral", 0.3, 0.15, 0.0545, 0.062, true},
    {"sims-mitosis", 0.3, 0.15, 0.0367, 0.0649, true},
    // Pearson (Science 261, 1993): Du = 2e-5, Dv = 1e-5 on his 256 cells over 2.5 units, so
    // 2e-5 / (2.5/256)^2 per h^2 = 0.2097; class theta at F 0.046, k 0.061 (Munafo's xmorphia).
    {"pearson-theta", 0.2097152, 0.1048576, 0.046, 0.061, false},
};

std::vector<std::string> preset_names() {
  std::vector<std::string> names = {"none"};
  for (const auto& p : kPresets) names.emplace_back(p.name);
  return names;
}

RdSettings rd_settings(const job::Entry& e) {
  RdSettings s = rd_keys().read(e);
  if (s.model == RdModel::Turing) {  // Turk's rates unless given
    if (!e.given("du")) s.du = 0.125;
    if (!e.given("dv")) s.dv = 0.03125;
  }
  if (s.preset != "none") {
    // A preset sets what the entry leaves at its default.
    const Preset* p = nullptr;
    for (const auto& q : kPresets)
      if (s.preset == q.name) p = &q;
    s.model = RdModel::GrayScott;
    if (!e.given("du")) s.du = p->du;
    if (!e.given("dv")) s.dv = p->dv;
    if (!e.given("feed")) s.feed = p->feed;
    if (!e.given("kill")) s.kill = p->kill;
    if (!e.given("stencil")) s.nine_point = p->nine_point;
  }
  const double limit = rd_stability_limit(s);
  if (s.split)
    s.substeps = 1;
  else if (s.substeps_key == 0)
    s.substeps = std::max(1, int(std::ceil(s.dt / limit * (1 - 1e-12))));
  else
    s.substeps = s.substeps_key;
  return s;
}

std::uint64_t splitmix(std::uint64_t& state) {  // SplitMix64 (Steele, Lea, Flood 2014)
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
double uniform(std::uint64_t& state) { return double(splitmix(state) >> 11) * 0x1.0p-53; }

// The initial state as (U, V) pairs (the linear model's C in U). See docs/CONVENTIONS.md.
std::vector<float> initial_state(const job::Entry& e, RdSettings& s, const BakeInputs& in) {
  const std::string& init = e.text("init");
  const io::Image* image = nullptr;
  io::Image file;
  std::string what;
  if (!e.setting("init").value.word) {
    auto named = input_image(e, "init", in, file);
    image = named.image;
    what = named.what;
    if (!e.given("size")) s.width = image->width, s.height = image->height;
  }
  const int W = s.width, H = s.height;
  std::vector<float> state(std::size_t(W) * H * 2);
  std::uint64_t seed = std::uint64_t(s.seed);
  auto set = [&](int x, int y, double u, double v) {
    state[2 * (std::size_t(y) * W + x)] = float(u);
    state[2 * (std::size_t(y) * W + x) + 1] = float(v);
  };
  if (image) {
    const std::size_t need = s.model == RdModel::Linear ? 1 : 2;
    if (image->width != W || image->height != H)
      throw Error(ExitCode::InvalidInput, concat(what, " is ", image->width, "x", image->height, ", but the grid is ",
                                                 W, "x", H, " (set size to match, or leave it out)"));
    if (image->channel_count() < need)
      throw Error(ExitCode::InvalidInput,
                  concat(what, " has ", image->channel_count(), " channel(s); ",
                         s.model == RdModel::Linear ? "the linear model needs C" : "its model needs U and V",
                         " (one channel per morphogen)"));
    require_finite(*image, -1, what, "an initial state must be finite");
    const std::size_t nc = image->channel_count();
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const float* t = &image->pixels[(std::size_t(y) * W + x) * nc];
        set(x, y, t[0], need == 2 ? t[1] : 0.0);
      }
    return state;
  }
  if (s.model == RdModel::Turing) {
    // Turk's start: the uniform steady state; the random beta field breaks the symmetry.
    const double v = s.alpha - s.beta > 0 ? s.alpha - s.beta : 1.0, u = s.alpha / v;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) set(x, y, u, v);
    return state;
  }
  if (s.model == RdModel::Linear) {
    // Linear: C = 1 in the same shapes, 0 elsewhere (noise: uniform in [0, 1)).
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) set(x, y, init == "noise" ? uniform(seed) : 0.0, 0.0);
  } else {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        if (init == "noise")
          set(x, y, 1.0 - 0.5 * uniform(seed), 0.25 * uniform(seed));
        else
          set(x, y, 1.0, 0.0);
  }
  if (init == "noise") return state;
  const double seeded_u = s.model == RdModel::Linear ? 1.0 : 0.5, seeded_v = s.model == RdModel::Linear ? 0.0 : 0.25;
  auto square = [&](int cx, int cy, int half) {
    for (int y = cy - half; y < cy + half; ++y)
      for (int x = cx - half; x < cx + half; ++x) {
        const int wx = ((x % W) + W) % W, wy = ((y % H) + H) % H;
        // Pearson's start: the square perturbed by +-1 % noise
        set(wx, wy, seeded_u * (1 + 0.02 * (uniform(seed) - 0.5)), seeded_v * (1 + 0.02 * (uniform(seed) - 0.5)));
      }
  };
  if (init == "square") {
    square(W / 2, H / 2, std::max(1, std::min(W, H) * 10 / 256));  // 20 x 20 at 256^2, as Pearson
  } else {                                                         // spots: one per 64^2 cells, radius 3 % of the grid
    const int count = std::max(1, W * H / 4096);
    for (int k = 0; k < count; ++k)
      square(int(uniform(seed) * W), int(uniform(seed) * H), std::max(1, std::min(W, H) * 3 / 100));
  }
  return state;
}

struct Bounds {
  float lo, hi;
};

// NaN, infinity or these: the run has blown up. Gray-Scott's exact solution stays in [0, 1].
Bounds model_bounds(const RdSettings& s, const std::vector<float>& state) {
  if (s.model == RdModel::GrayScott) return {-0.5f, 1.5f};
  if (s.model == RdModel::Turing) return {-100.0f, 1000.0f};  // steady state (4, 4) for Turk's values
  float biggest = 0;
  for (std::size_t k = 0; k < state.size(); k += 2) biggest = std::max(biggest, std::fabs(state[k]));
  // A stable linear run stays within max |C0| + |R| t (+ R / b): far beyond that, it has blown up.
  const double bound = 1e3 * (1 + biggest + std::fabs(s.source) * s.dt * double(s.steps));
  return {float(-bound), float(bound)};
}

// Quads (vec4s) per padded row of the device's planes.
int stride4(const RdSettings& s) { return (s.width + 3) / 4; }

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

// The last channel (V, or C) scaled from [0, its maximum] to [0, 1], for a preview image.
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

// The step, zero-padded to 4 digits (a documented contract: scripts glob `name_????.exr`).
std::string frame_name(std::int64_t step) {
  std::string s = concat(step);
  return s.size() < 4 ? std::string(4 - s.size(), '0') + s : s;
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

// The steps that get a frame besides the last: multiples of `every`, and the `frames` list.
std::set<std::int64_t> frames_before_last(const RdSettings& s, std::int64_t steps) {
  std::set<std::int64_t> frame_steps;
  if (s.every > 0)
    for (std::int64_t k = 0; k < steps; k += s.every) frame_steps.insert(k);
  for (double f : s.frames)
    if (std::int64_t(f) < steps) frame_steps.insert(std::int64_t(f));
  return frame_steps;
}

// Per-cell coefficient planes (compute/rd_shared.h FIELD_*) from the keys: turing's beta field,
// and the maps given.
struct FieldMap {
  const char* key;
  int plane;
};
const FieldMap kFieldMaps[] = {{"diffusion_map", shader::FIELD_DIFFUSION},
                               {"feed_map", shader::FIELD_RATE},
                               {"source_map", shader::FIELD_RATE},
                               {"kill_map", shader::FIELD_KILL}};

using gpu::Binding;
using Id = gpu::BufferList::Id;

const gpu::KernelDesc<shader::RdPush> kEulerKernel = {
    "rd", {Binding::Vec4Texels, Binding::Storage, Binding::Storage, Binding::Vec4Texels}, shader::RD_GROUP_SIZE};
const gpu::KernelDesc<shader::RdReactPush> kReactKernel = {
    "rd_react", {Binding::Vec4Texels, Binding::Storage, Binding::Storage, Binding::Vec4Texels}, shader::RD_GROUP_SIZE};
const gpu::KernelDesc<shader::RdDiffusePush> kDiffuseKernel = {
    "rd_diffuse", {Binding::Vec4Texels, Binding::Storage, Binding::Storage}, shader::RD_GROUP_SIZE};

// A reaction-diffusion bake's plan.
struct RdPlan {
  RdSettings settings;            // with the grid size an init image sets
  std::uint32_t fields_used = 0;  // FIELD_* bits
  int field_planes = 0;
  bool frames = false;                    // the output path holds {frame}
  std::vector<std::int64_t> frame_steps;  // the frames before the last, in order (parts 0..n-1)
  // The split solver's exact diffusion: one discrete-Gaussian kernel per axis and morphogen.
  std::vector<float> kernel_weights;
  int kernel_offset[2][2] = {}, kernel_radius[2][2] = {};
  gpu::BufferList buffers;
  Id state_a = 0, state_b = 0, status = 0, fields = 0, kernels = 0;
};

std::uint64_t plane_floats(const RdSettings& s) { return std::uint64_t(stride4(s)) * 4 * s.height; }

TaskResult run_rd(gpu::Context& ctx, const job::Entry& e, const RdPlan& plan, const BakeInputs& in, const Log& log);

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

}  // namespace

std::vector<double> discrete_gaussian(double c, int n, bool periodic) {
  const double x = 2 * c;
  std::vector<double> t;
  if (x <= 0) return {1.0};
  // Miller's backward recurrence I_{k-1} = (2k / x) I_k + I_{k+1}, normalised by
  // sum_k I_k(x) = e^x, so that the T_n sum to 1.
  const int top = int(std::ceil(12 * std::sqrt(x) + 40));
  t.assign(std::size_t(top) + 2, 0.0);
  t[top] = 1e-30;
  for (int k = top; k >= 1; --k) {
    t[k - 1] = (2.0 * k / x) * t[k] + t[k + 1];
    if (t[k - 1] > 1e250)
      for (int j = k - 1; j <= top; ++j) t[j] *= 1e-250;
  }
  double norm = t[0];
  for (int k = 1; k <= top; ++k) norm += 2 * t[k];
  for (double& v : t) v /= norm;
  // Fold onto the axis: offsets congruent modulo the period act on the same cell.
  const int period = periodic ? n : 2 * n, r = periodic ? n / 2 : n;
  std::vector<double> folded(std::size_t(r) + 1, 0.0);
  for (int k = -top; k <= top; ++k) {
    int m = ((k % period) + period) % period;  // 0 .. period-1
    if (m > period / 2) m -= period;           // -period/2 .. period/2
    const int a = std::abs(m);
    if (a <= r) folded[a] += t[std::abs(k)] * (a == 0 ? 1.0 : 0.5);
  }
  // (An offset of half the period reaches one cell from both sides: the 0.5 above counts it once.)
  int radius = 0;
  double tail = 0;
  for (radius = r; radius > 0; --radius) {
    tail += 2 * folded[radius];
    if (tail >= 1e-9) break;  // float sums carry ~6e-8 relative: this tail is far below it
  }
  folded.resize(std::size_t(radius) + 1);
  return folded;
}

double rd_stability_limit(const RdSettings& s) {
  const double h2 = s.spacing * s.spacing;
  // The standard anisotropic stencil: 4 tr(A) per unit of D, tr = 1 + ratio.
  const double L = (s.tensor_ratio_max > 0 ? 4 * (1 + s.tensor_ratio_max)  // an anisotropy map's widest tensor
                    : s.anisotropic()      ? 4 * (1 + s.tensor_ratio)
                                           : laplacian_extreme(s)) *
                   s.diffusion_factor_max;
  if (s.model == RdModel::Linear) return 2 * h2 / (L * s.diffusion + s.decay * h2);
  // Turing: V decays at s V* at the steady state V* = alpha - beta.
  if (s.model == RdModel::Turing)
    return 2 / (L * std::max(s.du, s.dv) / h2 + s.scale * std::max(s.alpha - s.beta, 1.0));
  // Gray-Scott: the diffusion limit, tightened by the larger linear decay rate, V's F + k.
  // The U V^2 terms are left out (V^2 << 1 where patterns form); where they matter, blow-up
  // detection stops the run.
  return 2 / (L * std::max(s.du, s.dv) / h2 + std::max(s.feed, s.feed_max) + std::max(s.kill, s.kill_max));
}

std::string rd_limit_formula(const RdSettings& s) {
  const char* L = s.anisotropic() ? "4 tr(A) / a^2" : s.nine_point ? "16/3" : "8";
  if (s.anisotropic()) {
    if (s.model == RdModel::Linear) return "2 h^2 / (4 tr(A) + b h^2)";
    if (s.model == RdModel::Turing) return "2 / (4 (1 + ratio) max(Du, Dv) / h^2 + s (alpha - beta))";
    return "2 / (4 (1 + ratio) max(Du, Dv) / h^2 + F + k)";
  }
  if (s.model == RdModel::Linear) return concat("2 h^2 / (", L, " a^2 + b h^2)");
  if (s.model == RdModel::Turing) return concat("2 / (", L, " max(Du, Dv) / h^2 + s (alpha - beta))");
  return concat("2 / (", L, " max(Du, Dv) / h^2 + F + k)");
}

const job::SettingsKeys<RdSettings>& rd_keys() {
  static const job::SettingsKeys<RdSettings> keys = [] {
    using S = RdSettings;
    job::SettingsKeys<S> k;
    k.bind(&S::model, rd_models(),
           {.name = "model",
            .type = ValueType::Enum,
            .help = "linear: dC/dt = a^2 lap C - b C + R; gray-scott: U' = Du lap U - U V^2 + F (1 - U), "
                    "V' = Dv lap V + U V^2 - (F + k) V; turing: Turk's spots, U' = Du lap U + s (alpha - U V), "
                    "V' = Dv lap V + s (U V - V - beta) with a seeded random beta field",
            .default_text = "gray-scott"});
    k.bind(
        &S::preset,
        {.name = "preset",
         .type = ValueType::Enum,
         .help =
             "named Gray-Scott parameters (docs/CONVENTIONS.md gives each source): Rougier's bacteria, coral, "
             "fingerprint, "
             "spirals, unstable, worms, zebrafish; Sims' sims-coral, sims-mitosis; Pearson's pearson-theta; keys given "
             "explicitly win",
         .default_text = "none",
         .choices = preset_names()});
    k.bind(&S::width, &S::height,
           {.name = "size",
            .type = ValueType::Size,
            .help = "grid size in cells, N or W,H (an init image sets it)",
            .default_text = "256",
            .min = 3,
            .max = 4096,
            .units = "cells"});
    k.bind(&S::spacing, {.name = "spacing",
                         .type = ValueType::Number,
                         .help = "h, the distance between cells",
                         .default_text = "1",
                         .min = 1e-9,
                         .max = 1e9,
                         .units = "grid units"});
    k.bind(&S::periodic, rd_boundaries(),
           {.name = "boundary",
            .type = ValueType::Enum,
            .help = "periodic (the pattern tiles) or neumann (zero flux)",
            .default_text = "periodic",
            .choices = {"periodic", "neumann"}});
    k.bind(&S::nine_point, rd_stencils(),
           {.name = "stencil",
            .type = ValueType::Enum,
            .help = "Laplacian: 5-point ([0 1 0; 1 -4 1; 0 1 0] / h^2) or 9-point isotropic ([1 4 1; 4 -20 4; 1 4 1] / "
                    "6h^2, 1.5x the stable "
                    "step)",
            .default_text = "5-point",
            .choices = {"5-point", "9-point"}});
    k.bind(&S::steps, {.name = "steps",
                       .type = ValueType::Int,
                       .help = "steps of dt to take",
                       .default_text = "1000",
                       .min = 1,
                       .max = 1e9});
    k.bind(&S::dt, {.name = "dt",
                    .type = ValueType::Number,
                    .help = "time per step; refused past the explicit Euler limit unless substeps allow it",
                    .default_text = "1",
                    .min = 1e-12,
                    .max = 1e9,
                    .units = "time units"});
    k.bind(
        &S::substeps_key,
        {.name = "substeps",
         .type = ValueType::WordOrInt,
         .help =
             "explicit Euler steps per step (each dt / substeps); auto: as few as keep each within the stability limit",
         .default_text = "1",
         .min = 1,
         .max = 1e6,
         .choices = {"auto"}},
        substeps_of);
    k.bind(
        &S::split, rd_solvers(),
        {.name = "solver",
         .type = ValueType::Enum,
         .help =
             "euler: explicit Euler (dt within its limit); gaussian: each step diffuses exactly (discrete-Gaussian "
             "convolution, 5-point Laplacian) between two half steps of the reaction (Strang splitting; exact for the "
             "linear model, RK4 for Gray-Scott), so dt may go far past the explicit limit",
         .default_text = "euler",
         .choices = {"euler", "gaussian"}});
    k.bind(&S::tensor_angle, &S::tensor_ratio,
           {.name = "anisotropy",
            .type = ValueType::Vector,
            .help =
                "angle,ratio: diffusion along the direction `angle` degrees from +x (right) towards +y (down the rows) "
                "at the "
                "model's rate, and across it at ratio times that rate (a constant tensor; 1 = isotropic)",
            .default_text = "0,1",
            .min = -3600,
            .max = 3600,
            .max_len = 2,
            .pad = 1});
    k.bind(&S::diffusion, {.name = "diffusion",
                           .type = ValueType::Number,
                           .help = "linear: a^2, the diffusion rate",
                           .default_text = "1",
                           .min = 0,
                           .max = 1e9,
                           .units = "grid units^2 per time"});
    k.bind(&S::decay, {.name = "decay",
                       .type = ValueType::Number,
                       .help = "linear: b, the decay rate",
                       .default_text = "0",
                       .min = 0,
                       .max = 1e9,
                       .units = "per time unit"});
    k.bind(&S::source, {.name = "source",
                        .type = ValueType::Number,
                        .help = "linear: R, a constant source",
                        .default_text = "0",
                        .min = -1e9,
                        .max = 1e9});
    k.bind(&S::du, {.name = "du",
                    .type = ValueType::Number,
                    .help = "gray-scott and turing: Du, U's diffusion rate (turing's default: Turk's 0.125)",
                    .default_text = "0.16",
                    .min = 0,
                    .max = 1e9});
    k.bind(&S::dv, {.name = "dv",
                    .type = ValueType::Number,
                    .help = "gray-scott and turing: Dv, V's diffusion rate (turing's default: Turk's 0.03125)",
                    .default_text = "0.08",
                    .min = 0,
                    .max = 1e9});
    k.bind(&S::feed, {.name = "feed",
                      .type = ValueType::Number,
                      .help = "gray-scott: F, the feed rate",
                      .default_text = "0.035",
                      .min = 0,
                      .max = 1});
    k.bind(&S::kill, {.name = "kill",
                      .type = ValueType::Number,
                      .help = "gray-scott: k, the kill rate",
                      .default_text = "0.065",
                      .min = 0,
                      .max = 1});
    k.bind(&S::scale, {.name = "scale",
                       .type = ValueType::Number,
                       .help = "turing: s, the reaction rate (smaller makes larger spots)",
                       .default_text = "0.0125",
                       .min = 1e-9,
                       .max = 1e3});
    k.bind(&S::alpha, {.name = "alpha",
                       .type = ValueType::Number,
                       .help = "turing: alpha",
                       .default_text = "16",
                       .min = -1e6,
                       .max = 1e6});
    k.bind(&S::beta, {.name = "beta",
                      .type = ValueType::Number,
                      .help = "turing: beta, the mean of the random field",
                      .default_text = "12",
                      .min = -1e6,
                      .max = 1e6});
    k.bind(&S::beta_noise, {.name = "beta_noise",
                            .type = ValueType::Number,
                            .help = "turing: beta varies uniformly by +- this per cell (seeded)",
                            .default_text = "0.1",
                            .min = 0,
                            .max = 1e6});
    k.add(image_input_keys(
        {.name = "anisotropy_map",
         .type = ValueType::Input,
         .help = "the tensor per cell: angle (degrees) and ratio in the first two channels of an image or entry of the "
                 "grid's "
                 "size (A : grad grad C at each cell, 5-point with the corner cross term)"}));
    k.add(image_input_keys({.name = "diffusion_map",
                            .type = ValueType::Input,
                            .help = "a factor on every diffusion rate per cell, from the first channel of an image or "
                                    "entry of the grid's size "
                                    "(diffusion then by div(m grad C), 5-point)"}));
    k.add(image_input_keys({.name = "feed_map",
                            .type = ValueType::Input,
                            .help = "gray-scott: F per cell, from the first channel of an image or entry"}));
    k.add(image_input_keys({.name = "kill_map",
                            .type = ValueType::Input,
                            .help = "gray-scott: k per cell, from the first channel of an image or entry"}));
    k.add(image_input_keys({.name = "source_map",
                            .type = ValueType::Input,
                            .help = "linear: R per cell, from the first channel of an image or entry"}));
    k.add(image_input_keys(
        {.name = "init",
         .type = ValueType::Input,
         .help = "the initial state: square (Pearson's 20x20 of U = 1/2, V = 1/4 at 256^2, +-1 % noise), spots (seeded "
                 "squares), "
                 "noise (seeded uniform), or an image / entry with one channel per morphogen",
         .default_text = "square",
         .choices = {"square", "spots", "noise"}}));
    k.bind(&S::seed, {.name = "seed",
                      .type = ValueType::Int,
                      .help = "seed of the procedural starts (SplitMix64)",
                      .default_text = "1",
                      .min = 0,
                      .max = 1e15});
    k.bind(&S::frames, {.name = "frames",
                        .type = ValueType::Vector,
                        .help = "also write frames at these steps (a list, e.g. [0, 100, 1000]; {frame} in the output)",
                        .min = 0,
                        .max = 1e9,
                        .max_len = 4096,
                        .pad = job::kUnpadded});
    k.bind(
        &S::every,
        {.name = "every",
         .type = ValueType::Int,
         .help = "write a frame each N steps ({frame} in the output path: the step, zero-padded to 4 digits) and the "
                 "last; 0: "
                 "the last only",
         .default_text = "0",
         .min = 0,
         .max = 1e9});
    k.add(
        job::export_keys("the state, V for gray-scott and turing, C for linear, scaled from [0, its "
                         "maximum] to [0, 1]; with {frame} in its path, one per frame",
                         8));
    return k;
  }();
  return keys;
}

Baker rd_baker() {
  job::KindSchema schema;
  schema.kind = "rd";
  schema.summary =
      "reaction-diffusion pattern sequences: a linear decaying diffusion, Gray-Scott and Turk's spots; explicit Euler "
      "or "
      "exact diffusion with a split reaction";
  schema.keys = rd_keys().defs();
  schema.validate = [](const job::Entry& e) {
    const RdSettings s = rd_settings(e);
    const double limit = rd_stability_limit(s);
    if (e.has("anisotropy_map") && (s.nine_point || s.split || e.has("diffusion_map") || s.anisotropic()))
      throw e.key_error("anisotropy_map",
                        "needs stencil = \"5-point\", solver = \"euler\", and neither anisotropy nor "
                        "diffusion_map beside it");
    if (e.has("diffusion_map") && (s.nine_point || s.anisotropic() || s.split))
      throw e.key_error("diffusion_map",
                        "varies diffusion by div(m grad C) with the 5-point stencil only (not with "
                        "stencil = \"9-point\", anisotropy or solver = \"gaussian\")");
    // A model's own keys, given for another model, would be ignored in silence: refused instead.
    struct ModelKeys {
      RdModel model, also;
      std::vector<const char*> keys;
    };
    static const ModelKeys model_keys[] = {
        {RdModel::Linear, RdModel::Linear, {"diffusion", "decay", "source", "source_map"}},
        {RdModel::GrayScott, RdModel::GrayScott, {"preset", "feed", "kill", "feed_map", "kill_map"}},
        {RdModel::GrayScott, RdModel::Turing, {"du", "dv"}},
        {RdModel::Turing, RdModel::Turing, {"scale", "alpha", "beta", "beta_noise"}},
    };
    for (const auto& [model, also, keys] : model_keys)
      for (const char* key : keys)
        if (e.given(key) && s.model != model && s.model != also)
          throw e.key_error(key, concat("applies to model = \"", rd_models().word(model), "\"",
                                        also != model ? concat(" or \"", rd_models().word(also), "\"") : "",
                                        " only (model is \"", rd_models().word(s.model), "\")"));
    if (!(s.tensor_ratio > 0 && s.tensor_ratio <= 1e6))
      throw e.key_error("anisotropy", concat("ratio must lie in (0, 1e6] (got ", format_double(s.tensor_ratio), ")"));
    if (s.anisotropic() && (s.nine_point || s.split))
      throw e.key_error("anisotropy", concat("needs the standard anisotropic stencil: ",
                                             s.split ? "solver = \"gaussian\" is exact for isotropic diffusion only"
                                                     : "stencil = \"9-point\" is isotropic",
                                             "; use stencil = \"5-point\" and solver = \"euler\""));
    if (s.split && s.nine_point)
      throw e.key_error(
          "stencil",
          "= \"9-point\" cannot be stepped by solver = \"gaussian\", which is exact for the "
          "5-point Laplacian (a product of 1-D operators); use the 5-point stencil or solver = \"euler\"");
    // With maps the limit depends on their values: the bake checks it when it has read them.
    const bool mapped = e.has("anisotropy_map") || e.has("diffusion_map") || e.has("feed_map") || e.has("kill_map");
    if (!s.split && !mapped && s.dt / s.substeps > limit * (1 + 1e-12))
      throw e.key_error(
          "dt", concat("exceeds the explicit Euler stability limit ", format_double(limit), " = ", rd_limit_formula(s),
                       " for this model and stencil", s.substeps > 1 ? concat(" (in ", s.substeps, " substeps)") : "",
                       "; use dt <= ", format_double(limit), ", substeps = \"auto\" or solver = \"gaussian\""));
    const bool frames = e.has("output") && job::holds(e.text("output"), job::kFramePlaceholder);
    require_export_bits(e);
    if (e.has("export") && job::holds(e.text("export"), job::kFramePlaceholder) && !frames)
      throw e.key_error("export", "holds {frame}, but the output path has none: frames are exported beside frames");
    if (s.every > 0 && e.has("output") && !frames)
      throw e.key_error("every", "writes frames, but the output path has no {frame} to number them");
    if (!s.frames.empty()) {
      if (e.has("output") && !frames)
        throw e.key_error("frames", "lists frames, but the output path has no {frame} to number them");
      for (double f : s.frames) {
        if (f != std::floor(f))
          throw e.key_error("frames", concat("lists step ", format_double(f), ", which is no whole step"));
        if (f > double(s.steps))
          throw e.key_error("frames",
                            concat("lists step ", format_double(f), ", past the last step (steps = ", s.steps, ")"));
      }
    }
  };
  Baker b;
  b.schema = schema;
  b.schema.outputs = [](const job::Entry& e) {
    if (!e.has("output") || !job::holds(e.text("output"), job::kFramePlaceholder)) return job::OutputSet{{}};
    job::OutputSet frames;
    const RdSettings s = rd_settings(e);
    const std::int64_t last = s.steps;
    for (std::int64_t step : frames_before_last(s, last))
      frames.push_back({{{job::kFramePlaceholder, frame_name(step)}}});
    frames.push_back({{{job::kFramePlaceholder, frame_name(last)}}});
    return frames;
  };
  b.prepare = prepare_rd;
  b.thumbnail_view = [](const job::Entry&, const io::Image& frame) { return export_of(frame); };
  return b;
}

}  // namespace kiln::bakers
