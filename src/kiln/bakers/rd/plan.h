#pragma once
// What the reaction-diffusion baker's files share and no other code includes: an entry's
// settings, its frames, the device's planes and coefficient fields, and the plan that plan.cpp
// makes and run.cpp runs.
#include <cstdint>
#include <set>
#include <vector>

#include "kiln/bakers/rd/rd.h"

namespace kiln::bakers {

// An entry's settings: its keys, with a preset's and turing's defaults for what it leaves out, and
// the substeps they come to.
RdSettings rd_settings(const job::Entry& e);

// Keys boundary and stencil: periodic? 9-point?
const EnumTable<bool>& rd_boundaries();
const EnumTable<bool>& rd_stencils();

// The steps that get a frame besides the last: multiples of `every`, and the `frames` list.
std::set<std::int64_t> frames_before_last(const RdSettings& s, std::int64_t steps);

// Quads (vec4s) per padded row of the device's planes.
inline int stride4(const RdSettings& s) { return (s.width + 3) / 4; }
// Floats of one of the device's planes.
inline std::uint64_t plane_floats(const RdSettings& s) { return std::uint64_t(stride4(s)) * 4 * s.height; }

// The last channel (V, or C) scaled from [0, its maximum] to [0, 1], for a preview image.
io::Image export_of(const io::Image& state);

// Per-cell coefficient planes (compute/rd_shared.h FIELD_*) from the keys: turing's beta field,
// and the maps given.
struct FieldMap {
  const char* key;
  int plane;
};
inline constexpr FieldMap kFieldMaps[] = {{"diffusion_map", shader::FIELD_DIFFUSION},
                                          {"feed_map", shader::FIELD_RATE},
                                          {"source_map", shader::FIELD_RATE},
                                          {"kill_map", shader::FIELD_KILL}};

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
  gpu::BufferList::Id state_a = 0, state_b = 0, status = 0, fields = 0, kernels = 0;
};

BakePlan prepare_rd(const job::Entry& e, const PlanInputs& in);
TaskResult run_rd(gpu::Context& ctx, const job::Entry& e, const RdPlan& plan, const BakeInputs& in, const Log& log);

}  // namespace kiln::bakers
