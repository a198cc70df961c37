#pragma once
// The envmap kind's plan, made by plan.cpp and run by run.cpp: one conversion.
#include "kiln/bakers/envmap/envmap.h"

namespace kiln::bakers {

struct EnvmapPlan {
  ConversionPlan conversion;
};

TaskResult run_envmap(gpu::Context& ctx, const job::Entry& e, const EnvmapPlan& plan, const BakeInputs& in,
                      const Log& log);

BakePlan prepare_envmap(const job::Entry& e, const PlanInputs& in);

}  // namespace kiln::bakers
