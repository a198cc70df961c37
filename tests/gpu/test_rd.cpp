// The reaction-diffusion baker against exact amplification factors, a double-precision Gray-Scott
// reference written here, shift invariance and its stability limit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cfloat>
#include <cmath>
#include <filesystem>
#include <functional>

#include "gpu_environment.h"
#include "kiln/bakers/rd/rd.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using kiln::test::kPi;
using kiln::test::scratch_dir;
using Flags = std::vector<std::pair<std::string, std::string>>;
using kiln::concat;

namespace {

// An initial state: channel values from f(x, y) (one channel for linear, U and V for gray-scott).
fs::path state_file(const std::string& name, int w, int h, int channels,
                    const std::function<std::pair<double, double>(int, int)>& f) {
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  img.channels = channels == 1 ? std::vector<std::string>{"C"} : std::vector<std::string>{"U", "V"};
  img.pixels.resize(std::size_t(w) * h * channels);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      auto [a, b] = f(x, y);
      img.at(x, y, 0) = float(a);
      if (channels == 2) img.at(x, y, 1) = float(b);
    }
  fs::path p = scratch_dir() / (name + ".exr");
  kiln::io::write_exr(p, img, {});
  return p;
}

kiln::io::Image rd(Flags flags) { return test_session().compute(kiln::oneshot_job("rd", flags, "unused.exr"), "rd"); }

double cell_noise(int x, int y, int salt) {  // a deterministic hash in [0, 1)
  std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u ^ std::uint32_t(salt) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return (h & 0xffffff) / double(1 << 24);
}

}  // namespace

// With R = 0 a cosine mode is an eigenvector of explicit Euler: each step multiplies it by exactly
// g = 1 + dt (a^2 lambda / h^2 - b), lambda the stencil's eigenvalue (docs/CONVENTIONS.md, The exact Fourier-mode
// test). 300 steps of a 2-D mode, for both stencils; relative tolerance 1e-4 (float rounding over 300 steps is ~1e-5).
TEST(Rd, CosineModeDecaysByTheExactEulerFactor) {
  const int w = 64, h = 32, kx = 3, ky = 2, steps = 300;
  const double a2 = 1.0, b = 0.01, spacing = 1.5, dt = 0.3;
  const double tx = 2 * kPi * kx / w, ty = 2 * kPi * ky / h;
  const fs::path init = state_file("cosine", w, h, 1, [&](int x, int y) {
    return std::pair{std::cos(tx * x) * std::cos(ty * y), 0.0};
  });
  for (const char* stencil : {"5-point", "9-point"}) {
    const double cx = std::cos(tx), cy = std::cos(ty);
    const double lambda =
        std::string(stencil) == "5-point" ? 2 * cx + 2 * cy - 4 : (4 * (2 * cx + 2 * cy) + 4 * cx * cy - 20) / 6;
    const double g = 1 + dt * (a2 * lambda / (spacing * spacing) - b);
    if (std::string(stencil) == "5-point") {  // the 1-D form: 1 - dt (4 a^2 sin^2(pi k / N) / h^2 + b) per axis
      EXPECT_NEAR(lambda, -4 * std::pow(std::sin(kPi * kx / w), 2) - 4 * std::pow(std::sin(kPi * ky / h), 2), 1e-12);
    }
    auto img = rd({{"model", "linear"},
                   {"init", init.string()},
                   {"diffusion", "1"},
                   {"decay", "0.01"},
                   {"spacing", "1.5"},
                   {"dt", "0.3"},
                   {"steps", concat(steps)},
                   {"stencil", stencil}});
    const double amplitude = std::pow(g, steps);
    double worst = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        worst =
            std::max(worst, std::fabs(img.at(x, y, 0) - amplitude * std::cos(tx * x) * std::cos(ty * y)) / amplitude);
    std::printf("%s: g = %.9f, g^%d = %.6g, max relative error %.3g\n", stencil, g, steps, amplitude, worst);
    EXPECT_LT(worst, 1e-4) << stencil;
  }
}

// solver = "gaussian" diffuses exactly: with R = 0 a cosine mode decays by exactly
// exp(-dt (a^2 (4 sin^2(pi kx / W) + 4 sin^2(pi ky / H)) / h^2 + b)) per step, its own amplification
// factor, at a dt 20 times the explicit limit; on both boundaries (zero flux takes the mode
// cos(pi k (x + 1/2) / N), an eigenvector of its Neumann Laplacian).
TEST(Rd, GaussianSolverDecaysModesByItsExactFactorFarPastTheExplicitLimit) {
  const int w = 64, h = 32;
  const double a2 = 0.7, b = 0.02, spacing = 1.25;
  kiln::bakers::RdSettings s;
  s.model = kiln::bakers::RdModel::Linear;
  s.diffusion = a2;
  s.decay = b;
  s.spacing = spacing;
  const double dt = 20 * kiln::bakers::rd_stability_limit(s);
  for (const char* boundary : {"periodic", "neumann"}) {
    const bool periodic = std::string(boundary) == "periodic";
    const int kx = 3, ky = 2;
    // periodic: cos(2 pi k x / N); zero flux: cos(pi k (x + 1/2) / N)
    const double tx = periodic ? 2 * kPi * kx / w : kPi * kx / w, ty = periodic ? 2 * kPi * ky / h : kPi * ky / h;
    const double ox = periodic ? 0 : 0.5, oy = periodic ? 0 : 0.5;
    auto mode = [&](int x, int y) { return std::cos(tx * (x + ox)) * std::cos(ty * (y + oy)); };
    const fs::path init = state_file(concat("gauss_", boundary), w, h, 1, [&](int x, int y) {
      return std::pair{mode(x, y), 0.0};
    });
    const double lambda = -4 * std::pow(std::sin(tx / 2), 2) - 4 * std::pow(std::sin(ty / 2), 2);
    const double g = std::exp(dt * (a2 * lambda / (spacing * spacing) - b));
    // as many steps as leave the mode at ~1e-3 of its start, above the float noise of the others
    const int steps = int(std::ceil(std::log(1e-3) / std::log(g)));
    auto img = rd({{"model", "linear"},
                   {"solver", "gaussian"},
                   {"init", init.string()},
                   {"diffusion", concat(a2)},
                   {"decay", concat(b)},
                   {"spacing", concat(spacing)},
                   {"dt", concat(dt)},
                   {"steps", concat(steps)},
                   {"boundary", boundary}});
    const double amplitude = std::pow(g, steps);
    double worst = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        worst = std::max(worst, std::fabs(img.at(x, y, 0) - amplitude * mode(x, y)) / amplitude);
    std::printf("gaussian %s: dt = %.4g (20x the explicit limit), g = %.9f, g^%d = %.4g, max relative error %.3g\n",
                boundary, dt, g, steps, amplitude, worst);
    EXPECT_LT(worst, 1e-4) << boundary;
  }
}

// The discrete Gaussian is exp(c [1 -2 1]): its Fourier transform is exp(-4 c sin^2(theta / 2)).
TEST(Rd, DiscreteGaussianKernelIsTheExactHeatKernel) {
  for (double c : {0.01, 0.7, 12.5, 400.0}) {
    const int n = 4096;  // long enough that nothing folds
    auto k = kiln::bakers::discrete_gaussian(c, n, true);
    double sum = k[0];
    for (std::size_t i = 1; i < k.size(); ++i) sum += 2 * k[i];
    EXPECT_NEAR(sum, 1.0, 2e-9) << c;  // the truncated tail is below 1e-9
    for (double theta : {0.1, 1.0, 2.5, kPi}) {
      double f = k[0];
      for (std::size_t i = 1; i < k.size(); ++i) f += 2 * k[i] * std::cos(theta * double(i));
      EXPECT_NEAR(f, std::exp(-4 * c * std::pow(std::sin(theta / 2), 2)), 2e-9) << c << " " << theta;
    }
  }
}

// Gray-Scott from a random state against the same scheme in double precision, 100 steps, both
// boundaries and both stencils. Float rounding of the explicit scheme stays below 1e-6 here.
TEST(Rd, GrayScottMatchesADoublePrecisionReference) {
  const int w = 46, h = 40, steps = 100;  // 46: rows end inside a vec4 of the device's layout
  const double du = 0.12, dv = 0.06, feed = 0.04, kill = 0.06, dt = 0.9;
  const fs::path init = state_file("gs_random", w, h, 2, [&](int x, int y) {
    return std::pair{1 - 0.5 * cell_noise(x, y, 1), 0.4 * cell_noise(x, y, 2)};
  });
  for (const char* boundary : {"periodic", "neumann"})
    for (const char* stencil : {"5-point", "9-point"}) {
      std::vector<double> u(w * h), v(w * h);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          u[y * w + x] = float(1 - 0.5 * cell_noise(x, y, 1));
          v[y * w + x] = float(0.4 * cell_noise(x, y, 2));
        }
      const bool periodic = std::string(boundary) == "periodic", nine = std::string(stencil) == "9-point";
      auto idx = [&](int x, int y) {
        if (periodic) return ((y + h) % h) * w + (x + w) % w;
        return std::clamp(y, 0, h - 1) * w + std::clamp(x, 0, w - 1);  // zero flux: the ghost is the edge cell
      };
      auto lap = [&](const std::vector<double>& c, int x, int y) {
        const double e = c[idx(x + 1, y)] + c[idx(x - 1, y)] + c[idx(x, y + 1)] + c[idx(x, y - 1)];
        if (!nine) return e - 4 * c[idx(x, y)];
        const double k = c[idx(x + 1, y + 1)] + c[idx(x - 1, y + 1)] + c[idx(x + 1, y - 1)] + c[idx(x - 1, y - 1)];
        return (4 * e + k - 20 * c[idx(x, y)]) / 6;
      };
      for (int s = 0; s < steps; ++s) {
        std::vector<double> nu(w * h), nv(w * h);
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x) {
            const int i = y * w + x;
            const double uvv = u[i] * v[i] * v[i];
            nu[i] = u[i] + dt * (du * lap(u, x, y) - uvv + feed * (1 - u[i]));
            nv[i] = v[i] + dt * (dv * lap(v, x, y) + uvv - (feed + kill) * v[i]);
          }
        u.swap(nu);
        v.swap(nv);
      }
      auto img = rd({{"init", init.string()},
                     {"du", "0.12"},
                     {"dv", "0.06"},
                     {"feed", "0.04"},
                     {"kill", "0.06"},
                     {"dt", "0.9"},
                     {"steps", concat(steps)},
                     {"boundary", boundary},
                     {"stencil", stencil}});
      double worst = 0;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          worst =
              std::max({worst, std::fabs(img.at(x, y, 0) - u[y * w + x]), std::fabs(img.at(x, y, 1) - v[y * w + x])});
      std::printf("gray-scott %s %s: max |kiln - double| after %d steps %.3g\n", boundary, stencil, steps, worst);
      EXPECT_LT(worst, 2e-6) << boundary << " " << stencil;  // measured 3e-7
    }
}

// Turk's Turing model from a random state (beta_noise = 0: a uniform beta) against the same
// explicit scheme in double precision, V kept >= 0 as Turk does; and his steady state stays put.
TEST(Rd, TuringMatchesADoublePrecisionReference) {
  const int w = 36, h = 28, steps = 200;
  const double da = 0.125, db = 0.03125, scale = 0.0125, alpha = 16, beta = 12, dt = 1;
  auto f = [&](int x, int y) {
    return std::pair{4 + 2 * (cell_noise(x, y, 5) - 0.5), 4 + 2 * (cell_noise(x, y, 6) - 0.5)};
  };
  const fs::path init = state_file("turing_random", w, h, 2, f);
  std::vector<double> u(w * h), v(w * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) u[y * w + x] = float(f(x, y).first), v[y * w + x] = float(f(x, y).second);
  auto lap = [&](const std::vector<double>& c, int x, int y) {
    auto at = [&](int i, int j) { return c[((j + h) % h) * w + (i + w) % w]; };
    return at(x + 1, y) + at(x - 1, y) + at(x, y + 1) + at(x, y - 1) - 4 * at(x, y);
  };
  for (int s = 0; s < steps; ++s) {
    std::vector<double> nu(w * h), nv(w * h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int i = y * w + x;
        nu[i] = u[i] + dt * (da * lap(u, x, y) + scale * (alpha - u[i] * v[i]));
        nv[i] = std::max(0.0, v[i] + dt * (db * lap(v, x, y) + scale * (u[i] * v[i] - v[i] - beta)));
      }
    u.swap(nu);
    v.swap(nv);
  }
  auto img = rd({{"model", "turing"}, {"init", init.string()}, {"beta_noise", "0"}, {"steps", concat(steps)}});
  double worst = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      worst = std::max({worst, std::fabs(img.at(x, y, 0) - u[y * w + x]), std::fabs(img.at(x, y, 1) - v[y * w + x])});
  std::printf("turing: max |kiln - double| after %d steps %.3g\n", steps, worst);
  EXPECT_LT(worst, 1e-5);  // values ~4: measured 2.5e-6, float rounding over 200 steps
  auto steady = rd({{"model", "turing"}, {"beta_noise", "0"}, {"size", "16"}, {"steps", "500"}});
  for (float c : steady.pixels) ASSERT_EQ(c, 4.0f);  // U V = 16 = alpha, U V - V = 12 = beta: exactly
  auto a = rd({{"model", "turing"}, {"size", "32"}, {"steps", "300"}, {"seed", "7"}});
  auto b = rd({{"model", "turing"}, {"size", "32"}, {"steps", "300"}, {"seed", "7"}});
  auto c = rd({{"model", "turing"}, {"size", "32"}, {"steps", "300"}, {"seed", "8"}});
  EXPECT_TRUE(a.pixels == b.pixels);  // the beta field is seeded: same seed, same run
  EXPECT_FALSE(a.pixels == c.pixels);
}

// Space-varying coefficients: Gray-Scott with F, k and a diffusion factor m read from maps, against
// the same scheme in double (diffusion conservatively, div(m grad C) with face factors the mean of
// the two cells'), 100 steps, both boundaries.
TEST(Rd, CoefficientMapsMatchADoublePrecisionReference) {
  const int w = 38, h = 30, steps = 100;
  const double du = 0.12, dv = 0.06, dt = 0.8;
  auto field = [&](const std::string& name, const std::function<double(int, int)>& f) {
    return state_file(name, w, h, 1, [&](int x, int y) { return std::pair{f(x, y), 0.0}; });
  };
  auto feed = [&](int x, int) { return 0.03 + 0.02 * x / double(w); };
  auto kill = [&](int, int y) { return 0.055 + 0.01 * y / double(h); };
  auto factor = [&](int x, int y) { return 0.5 + cell_noise(x, y, 9); };
  const fs::path feed_map = field("feed_map", feed), kill_map = field("kill_map", kill),
                 factor_map = field("factor_map", factor);
  const fs::path init = state_file("maps_init", w, h, 2, [&](int x, int y) {
    return std::pair{1 - 0.5 * cell_noise(x, y, 7), 0.4 * cell_noise(x, y, 8)};
  });
  for (const char* boundary : {"periodic", "neumann"}) {
    const bool periodic = std::string(boundary) == "periodic";
    auto idx = [&](int x, int y) {
      if (periodic) return ((y + h) % h) * w + (x + w) % w;
      return std::clamp(y, 0, h - 1) * w + std::clamp(x, 0, w - 1);
    };
    std::vector<double> u(w * h), v(w * h), m(w * h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        u[y * w + x] = float(1 - 0.5 * cell_noise(x, y, 7));
        v[y * w + x] = float(0.4 * cell_noise(x, y, 8));
        m[y * w + x] = float(factor(x, y));
      }
    auto lap = [&](const std::vector<double>& c, int x, int y) {
      const int i = idx(x, y);
      double sum = 0;
      for (auto [dx, dy] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        const int j = idx(x + dx, y + dy);
        sum += 0.5 * (m[i] + m[j]) * (c[j] - c[i]);
      }
      return sum;
    };
    for (int s = 0; s < steps; ++s) {
      std::vector<double> nu(w * h), nv(w * h);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const int i = y * w + x;
          const double uvv = u[i] * v[i] * v[i], f = float(feed(x, y)), k = float(kill(x, y));
          nu[i] = u[i] + dt * (du * lap(u, x, y) - uvv + f * (1 - u[i]));
          nv[i] = v[i] + dt * (dv * lap(v, x, y) + uvv - (f + k) * v[i]);
        }
      u.swap(nu);
      v.swap(nv);
    }
    auto img = rd({{"init", init.string()},
                   {"du", concat(du)},
                   {"dv", concat(dv)},
                   {"dt", concat(dt)},
                   {"steps", concat(steps)},
                   {"boundary", boundary},
                   {"feed_map", feed_map.string()},
                   {"kill_map", kill_map.string()},
                   {"diffusion_map", factor_map.string()}});
    double worst = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        worst = std::max({worst, std::fabs(img.at(x, y, 0) - u[y * w + x]), std::fabs(img.at(x, y, 1) - v[y * w + x])});
    std::printf("maps %s: max |kiln - double| after %d steps %.3g\n", boundary, steps, worst);
    EXPECT_LT(worst, 2e-6) << boundary;
  }
}

// On a periodic grid, shifting the initial state shifts the result, bit for bit: every cell's
// arithmetic is the same wherever it is.
TEST(Rd, PeriodicShiftMovesTheResultBitForBit) {
  const int w = 40, h = 24, dx = 7, dy = 5;
  auto f = [&](int x, int y) { return std::pair{1 - 0.5 * cell_noise(x, y, 3), 0.3 * cell_noise(x, y, 4)}; };
  const fs::path a = state_file("shift_a", w, h, 2, f);
  const fs::path b =
      state_file("shift_b", w, h, 2, [&](int x, int y) { return f((x - dx + w) % w, (y - dy + h) % h); });
  for (const char* stencil : {"5-point", "9-point"}) {
    auto ra = rd({{"init", a.string()}, {"steps", "200"}, {"stencil", stencil}});
    auto rb = rd({{"init", b.string()}, {"steps", "200"}, {"stencil", stencil}});
    int differ = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 2; ++c) differ += ra.at(x, y, c) != rb.at((x + dx) % w, (y + dy) % h, c);
    EXPECT_EQ(differ, 0) << stencil;
  }
}

// At 0.98 of the explicit limit the checkerboard, the fastest mode, still decays (|g| < 1) for
// 10^4 steps; past it the bake is refused, and substeps = "auto" keeps it bounded.
TEST(Rd, StableAtNinetyEightPercentOfTheLimitAndRefusedPastIt) {
  const int n = 16;
  const fs::path init = state_file("checker", n, n, 1, [&](int x, int y) {
    return std::pair{(x + y) % 2 ? 1.0 : -1.0, 0.0};
  });
  kiln::bakers::RdSettings s;
  s.model = kiln::bakers::RdModel::Linear;
  s.diffusion = 1;
  s.decay = 0.05;
  const double limit = kiln::bakers::rd_stability_limit(s);
  EXPECT_NEAR(limit, 2.0 / (8 + 0.05), 1e-15);  // 2 h^2 / (8 a^2 + b h^2)
  for (double fraction : {0.98}) {
    auto img = rd({{"model", "linear"},
                   {"init", init.string()},
                   {"decay", "0.05"},
                   {"dt", concat(fraction * limit)},
                   {"steps", "10000"}});
    const double g = std::fabs(1 - fraction * limit * (8 + 0.05));  // the checkerboard's factor
    double worst = 0;
    for (float v : img.pixels) worst = std::max(worst, double(std::fabs(v)));
    EXPECT_LE(worst, 1.0);
    // and it decays by exactly g per step: after 50 steps its amplitude is g^50 (0.13)
    auto early = rd({{"model", "linear"},
                     {"init", init.string()},
                     {"decay", "0.05"},
                     {"dt", concat(fraction * limit)},
                     {"steps", "50"}});
    EXPECT_NEAR(std::fabs(early.at(3, 5, 0)), std::pow(g, 50), std::pow(g, 50) * 1e-4);
  }
  EXPECT_THROW(rd({{"model", "linear"},
                   {"init", init.string()},
                   {"decay", "0.05"},
                   {"dt", concat(1.02 * limit)},
                   {"steps", "10"}}),
               kiln::Error);
  auto img = rd({{"model", "linear"},
                 {"init", init.string()},
                 {"decay", "0.05"},
                 {"dt", concat(3 * limit)},
                 {"steps", "2000"},
                 {"substeps", "auto"}});
  for (float v : img.pixels) ASSERT_LE(std::fabs(v), 1.0f);
}

// A point diffuses into an ellipse with the tensor's axes and ratio. The standard stencil is exact
// on quadratics, so the second moments grow by exactly 2 dt A per step: after n steps the
// covariance is 2 n dt A (a^2 = 1), whatever the grid, while the spread stays far from the edges.
TEST(Rd, APointDiffusesIntoAnEllipseWithTheTensorsAxesAndRatio) {
  const int n = 128, steps = 300;
  const double angle = 30, ratio = 0.25, dt = 0.3;  // limit 2 / (4 (1 + 0.25)) = 0.4
  const fs::path init = state_file("point", n, n, 1, [&](int x, int y) {
    return std::pair{x == 64 && y == 64 ? 1.0 : 0.0, 0.0};
  });
  auto img = rd({{"model", "linear"},
                 {"init", init.string()},
                 {"anisotropy", concat(angle, ",", ratio)},
                 {"dt", concat(dt)},
                 {"steps", concat(steps)}});
  double mass = 0, mx = 0, my = 0, sxx = 0, sxy = 0, syy = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double c = img.at(x, y, 0), dx = x - 64, dy = y - 64;
      mass += c, mx += c * dx, my += c * dy, sxx += c * dx * dx, sxy += c * dx * dy, syy += c * dy * dy;
    }
  const double t = steps * dt, a = angle * kPi / 180;
  const double axx = std::cos(a) * std::cos(a) + ratio * std::sin(a) * std::sin(a);
  const double ayy = std::sin(a) * std::sin(a) + ratio * std::cos(a) * std::cos(a);
  const double axy = (1 - ratio) * std::cos(a) * std::sin(a);
  EXPECT_NEAR(mass, 1.0, 1e-5);
  EXPECT_NEAR(mx, 0.0, 1e-4);
  EXPECT_NEAR(my, 0.0, 1e-4);
  EXPECT_NEAR(sxx, 2 * t * axx, 2 * t * 1e-4);
  EXPECT_NEAR(sxy, 2 * t * axy, 2 * t * 1e-4);
  EXPECT_NEAR(syy, 2 * t * ayy, 2 * t * 1e-4);
  // the ellipse's axes: the covariance's eigenvectors lie along 30 degrees, its eigenvalues 4:1
  const double major_angle = 0.5 * std::atan2(2 * sxy, sxx - syy) * 180 / kPi;
  const double mean = 0.5 * (sxx + syy), half = std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  EXPECT_NEAR(major_angle, angle, 0.05);
  EXPECT_NEAR((mean - half) / (mean + half), ratio, 1e-4);
}

// An anisotropy map: the same tensor everywhere gives the constant tensor's result bit for bit;
// left and right halves with perpendicular tensors spread a point in each along its own axis.
TEST(Rd, AnAnisotropyMapSetsTheTensorPerCell) {
  const int w = 128, h = 64, steps = 150;
  auto tensor = [&](const std::string& name, const std::function<std::pair<double, double>(int, int)>& f) {
    return state_file(name, w, h, 2, f);
  };
  const fs::path uniform = tensor("tensor_uniform", [&](int, int) { return std::pair{30.0, 0.25}; });
  const fs::path halves = tensor("tensor_halves", [&](int x, int) { return std::pair{x < w / 2 ? 0.0 : 90.0, 0.2}; });
  const fs::path points = state_file("two_points", w, h, 1, [&](int x, int y) {
    return std::pair{(x == 32 || x == 96) && y == 32 ? 1.0 : 0.0, 0.0};
  });
  auto constant = rd({{"model", "linear"},
                      {"init", points.string()},
                      {"anisotropy", "30,0.25"},
                      {"dt", "0.3"},
                      {"steps", concat(steps)}});
  auto mapped = rd({{"model", "linear"},
                    {"init", points.string()},
                    {"anisotropy_map", uniform.string()},
                    {"dt", "0.3"},
                    {"steps", concat(steps)}});
  EXPECT_TRUE(constant.pixels == mapped.pixels);
  auto split = rd({{"model", "linear"},
                   {"init", points.string()},
                   {"anisotropy_map", halves.string()},
                   {"dt", "0.3"},
                   {"steps", concat(steps)}});
  // second moments about each point, over its own half: along x on the left, along y on the right
  for (int side = 0; side < 2; ++side) {
    double sxx = 0, syy = 0, mass = 0;
    for (int y = 0; y < h; ++y)
      for (int x = side * w / 2; x < (side + 1) * w / 2; ++x) {
        const double c = split.at(x, y, 0), dx = x - (side ? 96 : 32), dy = y - 32;
        mass += c, sxx += c * dx * dx, syy += c * dy * dy;
      }
    const double t = steps * 0.3, along = side ? syy : sxx, across = side ? sxx : syy;
    EXPECT_NEAR(along / mass, 2 * t, 2 * t * 0.02) << side;               // rate 1 along the tensor's axis
    EXPECT_NEAR(across / mass, 2 * t * 0.2, 2 * t * 0.2 * 0.02) << side;  // ratio 0.2 across it
  }
}

// A decaying field is flushed to zero below the smallest normal float, never left subnormal.
TEST(Rd, DecayingFieldsAreFlushedNotSubnormal) {
  const fs::path init = state_file("decay", 16, 16, 1, [&](int x, int y) {
    return std::pair{1e-30 * (1 + x + y), 0.0};
  });
  auto img = rd({{"model", "linear"},
                 {"init", init.string()},
                 {"decay", "1"},
                 {"diffusion", "0.1"},
                 {"dt", "0.5"},
                 {"steps", "40"}});
  int subnormal = 0, zero = 0;
  for (float v : img.pixels) {
    subnormal += v != 0 && std::fabs(v) < FLT_MIN;
    zero += v == 0;
  }
  EXPECT_EQ(subnormal, 0);
  EXPECT_EQ(zero, 256);  // 1e-30 * 0.5^40 ~ 1e-42 is below FLT_MIN: flushed everywhere
}

// Stress (docs/HARDENING.md): at 0.9999 of the explicit limit the checkerboard (the fastest mode,
// |g| = 0.9998 per step) stays bounded by its start for 10^4 steps; a stiff decay (b = 1000, a limit
// of 2e-3) run explicitly at 0.999 of its limit stays bounded and finite; the splitting solver takes
// a step 500x that limit and lands on the exact steady state R / b; Gray-Scott at 0.999 of its limit
// keeps U and V within [0, 1] for 5000 steps.
TEST(RdStress, AtTheStabilityBoundaryAndWithStiffParameters) {
  const int n = 16;
  const fs::path checker = state_file("stress_checker", n, n, 1, [&](int x, int y) {
    return std::pair{(x + y) % 2 ? 1.0 : -1.0, 0.0};
  });
  kiln::bakers::RdSettings s;
  s.model = kiln::bakers::RdModel::Linear;
  s.diffusion = 1;
  s.decay = 0.05;
  auto edge = rd({{"model", "linear"},
                  {"init", checker.string()},
                  {"decay", "0.05"},
                  {"dt", concat(0.9999 * kiln::bakers::rd_stability_limit(s))},
                  {"steps", "10000"}});
  for (float v : edge.pixels) ASSERT_TRUE(std::isfinite(v) && std::fabs(v) <= 1.0f);

  s.decay = 1000;
  const double stiff = kiln::bakers::rd_stability_limit(s);
  EXPECT_NEAR(stiff, 2.0 / (8 + 1000), 1e-15);
  auto explicit_run = rd({{"model", "linear"},
                          {"init", checker.string()},
                          {"decay", "1000"},
                          {"source", "5"},
                          {"dt", concat(0.999 * stiff)},
                          {"steps", "2000"}});
  for (float v : explicit_run.pixels) {
    ASSERT_TRUE(std::isfinite(v) && std::fabs(v) <= 1.0f);
    ASSERT_TRUE(v == 0.0f || std::fabs(v) >= std::numeric_limits<float>::min());  // flushed, never subnormal
  }
  auto split = rd({{"model", "linear"},
                   {"init", checker.string()},
                   {"decay", "1000"},
                   {"source", "5"},
                   {"dt", concat(500 * stiff)},
                   {"steps", "3"},
                   {"solver", "gaussian"}});
  for (float v : split.pixels) ASSERT_NEAR(v, 5.0 / 1000, 1e-8);  // e^-(b dt) = e^-991: one step reaches R / b

  const fs::path spots = state_file("stress_spots", 32, 32, 2, [&](int x, int y) {
    const bool seed = std::abs(x - 16) < 3 && std::abs(y - 16) < 3;
    return std::pair{seed ? 0.5 : 1.0, seed ? 0.25 : 0.0};
  });
  kiln::bakers::RdSettings gs;
  gs.model = kiln::bakers::RdModel::GrayScott;
  gs.du = 0.2097;
  gs.dv = 0.105;
  gs.feed = 0.1;  // the largest feed and kill of the (F, k) atlases
  gs.kill = 0.07;
  auto gray = rd({{"model", "gray-scott"},
                  {"init", spots.string()},
                  {"du", "0.2097"},
                  {"dv", "0.105"},
                  {"feed", "0.1"},
                  {"kill", "0.07"},
                  {"dt", concat(0.999 * kiln::bakers::rd_stability_limit(gs))},
                  {"steps", "5000"}});
  for (float v : gray.pixels) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f && v <= 1.0f);
}
