// kiln bench rd: Gray-Scott throughput beside a native C++ loop of the same scheme, and accuracy
// against time for explicit Euler and the split (exact-diffusion) solver on a refined grid.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <thread>

#include "kiln/bench/bench.h"
#include "kiln/bench/native_peers.h"
#include "kiln/core/text.h"
#include "kiln/io/images.h"
#include "kiln/kiln.h"

namespace kiln::bench {

namespace {

namespace fs = std::filesystem;

struct Run {
  io::Image image;
  double wall_ms = 0, gpu_ms = 0;
};

// A one-shot rd bake to a float EXR in `dir`, read back.
Run bake_rd(Session& session, const std::vector<std::pair<std::string, std::string>>& flags, const fs::path& dir) {
  const fs::path out = dir / "rd.exr";
  job::Job job = oneshot_job("rd", flags, out);
  Run run;
  BakeReport report;
  run.wall_ms = time_ms([&] { report = session.bake(job, {}, {.force = true}); });  // each repeat bakes
  run.gpu_ms = report.tasks.at(0).gpu_ms;
  run.image = io::read_image(out);
  return run;
}

double max_difference(const io::Image& a, const io::Image& b) {
  double worst = 0;
  for (std::size_t k = 0; k < a.pixels.size(); ++k)
    worst = std::max(worst, double(std::fabs(a.pixels[k] - b.pixels[k])));
  return worst;
}

// The same explicit scheme as compute/rd.comp (5-point, periodic, float), at full strength.
void native_gray_scott(io::Image& state, int steps, double du, double dv, double feed, double kill, double dt) {
  const int w = state.width, h = state.height;
  std::vector<float> u(std::size_t(w) * h), v(u.size()), nu(u.size()), nv(u.size());
  for (std::size_t k = 0; k < u.size(); ++k) u[k] = state.pixels[2 * k], v[k] = state.pixels[2 * k + 1];
  const GrayScott p{float(du), float(dv), float(feed), float(kill), float(dt)};
  on_every_core(
      h, steps,
      [&](int y0, int y1) {
        for (int y = y0; y < y1; ++y) gray_scott_row(u.data(), v.data(), nu.data(), nv.data(), w, h, y, p);
      },
      [&] {
        u.swap(nu);
        v.swap(nv);
      });
  for (std::size_t k = 0; k < u.size(); ++k) state.pixels[2 * k] = u[k], state.pixels[2 * k + 1] = v[k];
}

}  // namespace

namespace {

std::vector<BenchRow> bench_rd(Session& session, const BenchOptions& options) {
  std::vector<BenchRow> rows;
  const fs::path dir = fs::temp_directory_path() / concat("kiln-bench-rd-", ::getpid());
  fs::create_directories(dir);
  const int n = options.quick ? 256 : 1024, steps = options.quick ? 200 : 2000;
  const std::string workload = concat("gray-scott ", n, "^2, ", steps, " steps (dt 1, 5-point, periodic)");
  const double cell_steps = double(n) * n * steps;

  // Throughput: kiln against the native loop, from the same initial state (kiln's 0 steps).
  const auto start =
      bake_rd(session, {{"size", concat(n)}, {"init", "spots"}, {"steps", "1"}, {"dt", "1e-12"}}, dir).image;
  Run kiln_run;
  std::vector<double> walls, gpus;
  for (int r = 0; r < options.repeats; ++r) {
    kiln_run = bake_rd(session, {{"size", concat(n)}, {"init", "spots"}, {"steps", concat(steps)}}, dir);
    walls.push_back(kiln_run.wall_ms);
    gpus.push_back(kiln_run.gpu_ms);
  }
  io::Image native = start;
  std::vector<double> native_walls;
  for (int r = 0; r < std::min(options.repeats, 2); ++r) {
    native = start;
    native_walls.push_back(time_ms([&] { native_gray_scott(native, steps, 0.16, 0.08, 0.035, 0.065, 1.0); }));
  }
  BenchRow row{workload, "kiln, explicit Euler"};
  row.gpu_ms = median(gpus);
  row.wall_ms = median(walls);
  row.msamples_per_s = cell_steps / (row.wall_ms * 1e3);
  row.max_error = max_difference(kiln_run.image, native);
  row.note = "";
  rows.push_back(row);
  BenchRow loop{workload, "C++ loop of the same scheme: -O3, AVX-512/AVX2 clones, a thread per core"};
  loop.wall_ms = median(native_walls);
  loop.msamples_per_s = cell_steps / (loop.wall_ms * 1e3);
  loop.note = "(the baseline)";
  rows.push_back(loop);

  // Accuracy against time on a 2x refined grid (h = 1/2: 256^2 cells over the same 128^2 area),
  // to t = 100: explicit Euler near its limit against the split solver's larger steps. The
  // reference is explicit Euler at dt = 0.005, whose error (first order) is far below the others'.
  const int m = options.quick ? 128 : 256;
  const double t_end = options.quick ? 20 : 100;
  const std::string refined =
      concat("gray-scott ", m, "^2 at h = 1/2 to t = ", format_double(t_end), ", error vs dt 0.005");
  auto run_to = [&](const std::string& solver, double dt) {
    return bake_rd(session,
                   {{"size", concat(m)},
                    {"spacing", "0.5"},
                    {"init", "square"},
                    {"solver", solver},
                    {"dt", concat(dt)},
                    {"steps", concat(std::llround(t_end / dt))}},
                   dir);
  };
  const Run reference = run_to("euler", 0.005);
  for (auto [solver, dt] : std::vector<std::pair<std::string, double>>{{"euler", 0.35},
                                                                       {"euler", 0.175},
                                                                       {"gaussian", 0.35},
                                                                       {"gaussian", 1.0},
                                                                       {"gaussian", 2.0},
                                                                       {"gaussian", 4.0}}) {
    const Run r = run_to(solver, dt);
    BenchRow b{refined, concat("kiln ", solver, ", dt ", format_double(dt))};
    b.gpu_ms = r.gpu_ms;
    b.wall_ms = r.wall_ms;
    b.msamples_per_s = double(m) * m * (t_end / dt) / (r.wall_ms * 1e3);
    b.max_error = max_difference(r.image, reference.image);
    rows.push_back(b);
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  return rows;
}

}  // namespace

BenchSuite rd_bench() { return {"rd", "max difference", bench_rd}; }

}  // namespace kiln::bench
