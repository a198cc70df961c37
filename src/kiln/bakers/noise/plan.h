#pragma once
// The noise kind's prepare(), for its registration (keys.cpp): plan_noise with run_noise bound.
#include "kiln/bakers/noise/noise.h"

namespace kiln::bakers {

BakePlan prepare_noise(const job::Entry& e, const PlanInputs& in);

}  // namespace kiln::bakers
