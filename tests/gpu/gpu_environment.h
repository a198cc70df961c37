#pragma once
// One kiln session for the whole GPU test binary, with the validation layer on; every test
// fails if the layer reported anything during it.
#include <gtest/gtest.h>

#include "kiln/kiln.h"

kiln::Session& test_session();

// A session (validation on too) whose results are split into bands of at most `band_bytes`: tests
// of band edges choose their bands, so that a change of the default cannot stop them probing one.
kiln::Session& banded_session(std::uint64_t band_bytes);

// Bakes a one-shot noise entry from flag values and returns the image (no file written).
kiln::io::Image bake_noise_flags(const std::vector<std::pair<std::string, std::string>>& flags);
