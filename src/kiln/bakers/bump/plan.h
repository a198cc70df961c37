#pragma once
// What the bump baker's files share and no other code includes: the passes of a bake, each
// planned before it runs (its buffers, band by band), the plan of a bake made of them, and the
// map's channels. plan.cpp makes the plans, run.cpp runs them.
#include <cstdint>
#include <string>
#include <vector>

#include "kiln/bakers/bump/bump.h"
#include "kiln/bakers/noise/noise.h"
#include "kiln/gpu/resources.h"

namespace kiln::bakers {

// Whether the map is of the displaced surface (normals, positions), not its derivatives.
inline bool surface_map(const BumpSettings& s) { return s.map != shader::BUMP_MAP_DERIVATIVES; }

// The map's channels: dDdu, dDdv; or R, G, B (X, Y, Z for positions) and the fold and angle asked for.
std::vector<std::string> map_channels(const BumpSettings& s);

// ---- The passes, each planned before it runs: its buffers, band by band.

// bump.comp over a height map (and bump_surface.comp after it, for surface maps), band by band.
struct HeightsPass {
  gpu::BufferList buffers;
  std::vector<gpu::BufferList::Id> heights, derivatives, displacements;  // per band
  int stride4 = 0;                                                       // vec4s per padded input row
};

// spectral_row.comp over `count` rows of `n` samples.
struct SpectralPass {
  gpu::BufferList buffers;
  gpu::BandLayout bands;
  gpu::BufferList::Id twiddles = 0;
  std::vector<gpu::BufferList::Id> rows_in, rows_out;  // per band
  int n = 0;
};

// bump_surface.comp over fields D, dD/du, dD/dv computed on the host (from noise, or spectral).
struct FieldsPass {
  gpu::BufferList buffers;
  std::vector<gpu::BufferList::Id> derivatives, displacements;  // per band
};

// The surface map's pass over W x H fields from the host (no device work when the derivatives are the map).
FieldsPass plan_fields(const gpu::DeviceProfile& device, int W, int H, const BumpSettings& s);

// A bump bake's plan: from a fused noise entry, a height map by differences, or spectrally.
struct BumpPlan {
  enum class From { Noise, Heights, Spectral };
  From from = From::Heights;
  BumpSettings settings;
  int width = 0, height = 0;
  NoisePlan noise;             // From::Noise
  HeightsPass heights;         // From::Heights
  SpectralPass rows, columns;  // From::Spectral: along rows, then along columns
  FieldsPass fields;           // Noise and Spectral: the surface map from the fields
  std::vector<gpu::BufferList> phases() const {
    switch (from) {
      case From::Noise: return {noise.buffers, fields.buffers};
      case From::Spectral: return {rows.buffers, columns.buffers, fields.buffers};
      default: return {heights.buffers};
    }
  }
};

// The plan of a W x H height map's bake, after the checks it must pass (exit 3 or 5).
BumpPlan plan_from_heights(const gpu::DeviceProfile& device, int W, int H, const BumpSettings& s);

BakePlan prepare_bump(const job::Entry& e, const PlanInputs& in);
TaskResult run_bump(gpu::Context& ctx, const job::Entry& e, const BumpPlan& plan, const BakeInputs& in, const Log& log);

// The twiddles e^(-2 pi i k / n), k < n / 2, as (re, im) pairs in float (math.cpp).
void fft_twiddles(int n, float* w);

}  // namespace kiln::bakers
