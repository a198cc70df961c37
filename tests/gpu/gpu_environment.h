#pragma once
// One kiln session for the whole GPU test binary, with the validation layer on; every test
// fails if the layer reported anything during it.
#include <gtest/gtest.h>

#include "kiln/kiln.h"

kiln::Session& test_session();

// Bakes a one-shot noise entry from flag values and returns the image (no file written).
kiln::io::Image bake_noise_flags(const std::vector<std::pair<std::string, std::string>>& flags);
