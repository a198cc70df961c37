#include "kiln/bench/native_peers.h"

#include <algorithm>
#include <barrier>
#include <cmath>
#include <thread>
#include <vector>

// One clone per instruction set, picked at load time (GCC's ifunc): -march=native's speed
// without a binary that faults on another CPU.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define KILN_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define KILN_CLONES
#endif

namespace kiln::bench {

void on_every_core(int height, int steps, const std::function<void(int, int)>& rows,
                   const std::function<void()>& between) {
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::barrier sync(threads, [&]() noexcept { between(); });
  auto work = [&](int t) {
    const int y0 = height * t / threads, y1 = height * (t + 1) / threads;
    for (int s = 0; s < steps; ++s) {
      rows(y0, y1);
      sync.arrive_and_wait();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
}

namespace {

inline void gray_scott_cell(const float* __restrict um, const float* __restrict u0, const float* __restrict up,
                            const float* __restrict vm, const float* __restrict v0, const float* __restrict vp,
                            float* __restrict ou, float* __restrict ov, int x, int xm, int xp, const GrayScott& p) {
  const float lu = u0[xm] + u0[xp] + um[x] + up[x] - 4 * u0[x];
  const float lv = v0[xm] + v0[xp] + vm[x] + vp[x] - 4 * v0[x];
  const float uvv = u0[x] * v0[x] * v0[x];
  ou[x] = u0[x] + p.dt * (p.du * lu - uvv + p.feed * (1 - u0[x]));
  ov[x] = v0[x] + p.dt * (p.dv * lv + uvv - (p.feed + p.kill) * v0[x]);
}

KILN_CLONES void gray_scott_interior(const float* __restrict um, const float* __restrict u0, const float* __restrict up,
                                     const float* __restrict vm, const float* __restrict v0, const float* __restrict vp,
                                     float* __restrict ou, float* __restrict ov, int w, GrayScott p) {
  for (int x = 1; x < w - 1; ++x) gray_scott_cell(um, u0, up, vm, v0, vp, ou, ov, x, x - 1, x + 1, p);
}

}  // namespace

void gray_scott_row(const float* u, const float* v, float* nu, float* nv, int w, int h, int y, const GrayScott& p) {
  const auto row = [&](int r) { return std::size_t((r + h) % h) * std::size_t(w); };
  const float *um = u + row(y - 1), *u0 = u + row(y), *up = u + row(y + 1);
  const float *vm = v + row(y - 1), *v0 = v + row(y), *vp = v + row(y + 1);
  float *ou = nu + row(y), *ov = nv + row(y);
  gray_scott_cell(um, u0, up, vm, v0, vp, ou, ov, 0, w - 1, 1, p);
  gray_scott_interior(um, u0, up, vm, v0, vp, ou, ov, w, p);
  gray_scott_cell(um, u0, up, vm, v0, vp, ou, ov, w - 1, w - 2, 0, p);
}

KILN_CLONES void cellular_f1_row(const std::uint32_t* table, int w, int h, float cells, int y, float* out) {
  const float py = (y + 0.5f) * cells / h;
  const int cy = int(std::floor(py));
  const float fy = py - cy;
  for (int x = 0; x < w; ++x) {
    const float px = (x + 0.5f) * cells / w;
    const int cx = int(std::floor(px));
    const float fx = px - cx;
    float best = 1e30f;
    for (int ring = 1; ring <= 2; ++ring)
      for (int dy = -ring; dy <= ring; ++dy)
        for (int dx = -ring; dx <= ring; ++dx) {
          if (ring == 2) {
            if (std::max(std::abs(dx), std::abs(dy)) < 2) continue;
            const float gx = std::max({0.0f, dx - fx, fx - dx - 1.0f}), gy = std::max({0.0f, dy - fy, fy - dy - 1.0f});
            if (gx * gx + gy * gy >= best * best) continue;
          }
          const std::uint32_t word = table[((cx + dx) & 255) + 256 * ((cy + dy) & 255)];
          const float ox = ((word >> 16) & 255u) * (1.0f / 256) + (0.5f / 256),
                      oy = (word >> 24) * (1.0f / 256) + (0.5f / 256);
          const float rx = fx - (dx + ox), ry = fy - (dy + oy);
          best = std::min(best, std::sqrt(rx * rx + ry * ry));
        }
    out[std::size_t(y) * w + x] = best;
  }
}

}  // namespace kiln::bench
