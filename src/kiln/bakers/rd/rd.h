#pragma once
// Reaction-diffusion (docs/CONVENTIONS.md, Reaction-diffusion): the course notes' linear equation,
// Gray-Scott and Turk's spots, stepped by explicit Euler in compute/rd.comp or split into exact
// diffusion (rd_diffuse.comp) and reaction (rd_react.comp), many steps per submission, frames
// written as they come. The kernels' contract with the host: compute/rd_shared.h.
#include <cstdint>
#include <string>
#include <vector>

#include "compute/rd_shared.h"
#include "kiln/bakers/baker.h"
#include "kiln/core/enum_table.h"

namespace kiln::bakers {

enum class RdModel {
  Linear = shader::MODEL_LINEAR,
  GrayScott = shader::MODEL_GRAY_SCOTT,
  Turing = shader::MODEL_TURING
};
// Key `model`: "linear", "gray-scott", "turing".
const EnumTable<RdModel>& rd_models();

struct RdSettings {
  RdModel model = RdModel::GrayScott;
  int width = 256, height = 256;
  double spacing = 1;       // h, grid units per cell
  bool nine_point = false;  // the isotropic 9-point Laplacian instead of the 5-point one
  bool periodic = true;     // else zero flux (Neumann)
  double dt = 1;            // time per step
  int substeps = 1;         // explicit Euler steps of dt / substeps per step
  bool split = false;       // solver = gaussian: exact diffusion, reaction by Strang splitting
  double tensor_angle = 0;  // degrees from +x (rightwards) towards +y (down the rows)
  double tensor_ratio = 1;  // diffusion across that direction / along it
  bool anisotropic() const { return tensor_ratio != 1; }
  // The largest values of the coefficient maps given (for the stability limit).
  double diffusion_factor_max = 1, feed_max = 0, kill_max = 0, tensor_ratio_max = 0;
  std::int64_t steps = 1000;
  double diffusion = 1, decay = 0, source = 0;                     // linear: a^2, b, R
  double du = 0.16, dv = 0.08, feed = 0.035, kill = 0.065;         // gray-scott (du, dv: turing too)
  double scale = 0.0125, alpha = 16, beta = 12, beta_noise = 0.1;  // turing (Turk 1991)
  // Keys that the model above comes from, or that choose the run's start and frames:
  std::string preset = "none";  // a named gray-scott regime, for what the entry leaves at its default
  int substeps_key = 1;         // substeps as given; 0: auto
  std::int64_t seed = 1;        // of init's random spots or noise
  std::vector<double> frames;   // steps that get a frame besides the last
  std::int64_t every = 0;       // a frame each N steps; 0: the last only
};

// The kind's keys, each bound to its member of the settings.
const job::SettingsKeys<RdSettings>& rd_keys();

// The largest stable explicit Euler step for the model and stencil (docs/CONVENTIONS.md), and the
// formula it came from, for messages and docs.
double rd_stability_limit(const RdSettings& s);
std::string rd_limit_formula(const RdSettings& s);

// T_0 .. T_r of the discrete Gaussian T_n = e^{-2c} I_n(2c), the kernel of exp(c [1 -2 1]) on an
// infinite line, folded onto an axis of n cells (periodic, or reflecting about its ends), with
// r <= n / 2 (periodic) or n (reflecting) and the tail beyond r below 1e-9. Double precision.
std::vector<double> discrete_gaussian(double c, int n, bool periodic);

Baker rd_baker();

}  // namespace kiln::bakers
