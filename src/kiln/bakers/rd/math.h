#pragma once
// What the reaction-diffusion baker's CPU math (math.cpp) gives its run: the seeded uniform
// numbers, the initial state, and the bounds past which a run has blown up.
#include <cstdint>
#include <vector>

#include "kiln/bakers/rd/rd.h"

namespace kiln::bakers {

// A uniform number in [0, 1) from SplitMix64's next output (53 bits).
double uniform(std::uint64_t& state);

// The initial state as (U, V) pairs (the linear model's C in U). See docs/CONVENTIONS.md.
std::vector<float> initial_state(const job::Entry& e, RdSettings& s, const BakeInputs& in);

struct Bounds {
  float lo, hi;
};

// NaN, infinity or these: the run has blown up. Gray-Scott's exact solution stays in [0, 1].
Bounds model_bounds(const RdSettings& s, const std::vector<float>& state);

}  // namespace kiln::bakers
