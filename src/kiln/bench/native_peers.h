#pragma once
// The native code kiln's bakers are timed against, at full strength: built -O3, in one version
// per instruction set (AVX-512, AVX2, baseline x86-64, chosen by the CPU at load time, so the
// binary still runs everywhere), on every core.
#include <cstdint>
#include <functional>

namespace kiln::bench {

// Runs `rows(y0, y1)` over [0, height) split into one band per core, `steps` times, with a
// barrier between steps and `between()` run once by the last thread to arrive.
void on_every_core(int height, int steps, const std::function<void(int, int)>& rows,
                   const std::function<void()>& between);

struct GrayScott {
  float du, dv, feed, kill, dt;
};

// One explicit Euler step of Gray-Scott, 5-point Laplacian (h = 1), on row y of periodic planes
// u, v (w x h) into nu, nv: the scheme of compute/rd.comp, as a vectorised loop.
void gray_scott_row(const float* u, const float* v, float* nu, float* nv, int w, int h, int y, const GrayScott& p);

// Cellular F1 (euclidean, jitter 1, untiled) of row y of a w x h texture, `cells` lattice cells
// across, from noise_field.comp's corner table of one octave: its definition and its search (the
// 3 x 3 block, then the cells two away that could still hold a nearer point), as a loop in float.
void cellular_f1_row(const std::uint32_t* table, int w, int h, float cells, int y, float* out);

}  // namespace kiln::bench
