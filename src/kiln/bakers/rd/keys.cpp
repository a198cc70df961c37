// The reaction-diffusion kind's keys, each bound to its member of the settings, with their help,
// the words of its enum keys and the named Gray-Scott presets; the settings an entry's keys come
// to; the checks across keys (the stability limit among them), and the kind's registration (its
// frames, their thumbnails).
#include <algorithm>
#include <cmath>

#include "kiln/bakers/rd/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

const EnumTable<RdModel>& rd_models() {
  static const EnumTable<RdModel> table = {
      {"linear", RdModel::Linear}, {"gray-scott", RdModel::GrayScott}, {"turing", RdModel::Turing}};
  return table;
}

using job::ValueType;

const EnumTable<bool>& rd_boundaries() {  // periodic?
  static const EnumTable<bool> table = {{"periodic", true}, {"neumann", false}};
  return table;
}
const EnumTable<bool>& rd_stencils() {  // 9-point?
  static const EnumTable<bool> table = {{"5-point", false}, {"9-point", true}};
  return table;
}

namespace {

const EnumTable<bool>& rd_solvers() {  // split (gaussian)?
  static const EnumTable<bool> table = {{"euler", false}, {"gaussian", true}};
  return table;
}
// Key `substeps`: "auto" (0), or a count.
int substeps_of(const job::Value& v) { return v.text.empty() ? int(v.numbers.at(0)) : 0; }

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

}  // namespace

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

namespace {

// The step, zero-padded to 4 digits (a documented contract: scripts glob `name_????.exr`).
std::string frame_name(std::int64_t step) {
  std::string s = concat(step);
  return s.size() < 4 ? std::string(4 - s.size(), '0') + s : s;
}

}  // namespace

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
