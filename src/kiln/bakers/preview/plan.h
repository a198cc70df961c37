#pragma once
// What the preview baker's files share and no other code includes: the scene an entry's keys make
// and the plan that plan.cpp makes and run.cpp runs.
#include "kiln/bakers/preview/preview.h"

namespace kiln::bakers {

// The scene of an entry's settings, the camera framing the object where the keys leave it out.
PreviewScene scene_of(const PreviewSettings& k);

// A preview's plan: its render (once, or twice side by side for bump_method = both).
struct PreviewPlan {
  RenderPlan render;
  bool side_by_side = false;      // bump_method = both: Blinn left, exact right
  bool reference_beside = false;  // pbr: the split sum left, the brute force right
  int mips = 0;                   // pbr: the specular chain's levels
  PreviewSettings settings;
};

BakePlan prepare_preview(const job::Entry& e, const PlanInputs& in);
TaskResult run_preview(gpu::Context& ctx, const job::Entry& e, const PreviewPlan& plan, const BakeInputs& in,
                       const Log& log);

}  // namespace kiln::bakers
