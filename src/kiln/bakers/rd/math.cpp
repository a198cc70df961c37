// The reaction-diffusion baker's CPU math, in double: the explicit Euler stability limit and its
// formula, the discrete Gaussian of the split solver's exact diffusion, the seeded initial states
// (docs/CONVENTIONS.md) and the bounds of a run that has not blown up.
#include <algorithm>
#include <cmath>

#include "kiln/bakers/rd/math.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

namespace {

// Most negative eigenvalue of h^2 lap: the checkerboard mode, -8 (5-point) or -16/3 (9-point).
double laplacian_extreme(const RdSettings& s) { return s.nine_point ? 16.0 / 3.0 : 8.0; }

std::uint64_t splitmix(std::uint64_t& state) {  // SplitMix64 (Steele, Lea, Flood 2014)
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

double uniform(std::uint64_t& state) { return double(splitmix(state) >> 11) * 0x1.0p-53; }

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

Bounds model_bounds(const RdSettings& s, const std::vector<float>& state) {
  if (s.model == RdModel::GrayScott) return {-0.5f, 1.5f};
  if (s.model == RdModel::Turing) return {-100.0f, 1000.0f};  // steady state (4, 4) for Turk's values
  float biggest = 0;
  for (std::size_t k = 0; k < state.size(); k += 2) biggest = std::max(biggest, std::fabs(state[k]));
  // A stable linear run stays within max |C0| + |R| t (+ R / b): far beyond that, it has blown up.
  const double bound = 1e3 * (1 + biggest + std::fabs(s.source) * s.dt * double(s.steps));
  return {float(-bound), float(bound)};
}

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

}  // namespace kiln::bakers
