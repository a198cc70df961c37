// The noise baker's host-side preparation: exact coordinate splitting and permutations.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "kiln/bakers/noise/noise.h"

using namespace kiln::bakers;

TEST(NoiseHost, TexelStepSplitIsExactForEveryTexel) {
  // (2i+1) * hi must be exact in float for every texel, or far-out texels lose bits.
  for (int width : {1, 7, 256, 1000, 4096, 16384, 65536}) {
    for (double freq : {1.0, 3.0, 8.0, 1e-3, 0.1, 12345.678}) {
      NoiseSettings s;
      s.width = s.height = width;
      s.frequency_x = s.frequency_y = freq;
      s.octaves = 4;
      for (const auto& o : prepare_octaves(s)) {
        const float hi = o.step[0], lo = o.step[1];
        // hi + lo reproduces the half step to float precision of the step.
        const double half = double(o.scale[0]) / width / 2;
        EXPECT_NEAR(double(hi) + double(lo), half, half * 1e-7);
        for (int i : {0, 1, width / 2, width - 1}) {
          if (i >= width) continue;
          const float t = float(2 * i + 1);
          EXPECT_EQ(double(t * hi), double(t) * double(hi)) << "width " << width << " freq " << freq;
        }
      }
    }
  }
}

TEST(NoiseHost, FarOriginsSplitIntoExactCellsAndFractions) {
  // origin = 2^24 + 0.375 at octave 0: cell 2^24 mod 256 = 0, fraction 0.375 exactly.
  NoiseSettings s;
  s.origin[0] = 16777216.0 + 0.375;
  s.origin[1] = -1048576.0 - 0.25;  // -2^20 - 0.25: cell (-2^20 - 1) mod 256 = 255, fraction 0.75
  s.origin[2] = 0.5;
  auto o = prepare_octaves(s)[0];
  EXPECT_EQ(o.cell[0], 0.0f);
  EXPECT_EQ(o.origin[0], 0.375f);
  EXPECT_EQ(o.cell[1], 255.0f);
  EXPECT_EQ(o.origin[1], 0.75f);
  EXPECT_EQ(o.origin[2], 0.5f);
  // With a tiling period of 3, the cell reduces modulo 3: 2^24 mod 3 = 1.
  s.tileable = true;
  s.frequency_x = 3;
  EXPECT_EQ(prepare_octaves(s)[0].cell[0], 1.0f);
}

TEST(NoiseHost, OctaveZeroIsUnshiftedAndLaterOctavesAreOffset) {
  EXPECT_EQ(octave_offset(0), (std::array<double, 3>{0, 0, 0}));
  for (int k = 1; k < 8; ++k) {
    auto o = octave_offset(k);
    EXPECT_GT(std::fabs(o[0] - std::round(o[0])), 0.01) << k;  // x, y lattices never line up
    EXPECT_GT(std::fabs(o[1] - std::round(o[1])), 0.01) << k;
    EXPECT_EQ(o[2], 37.0 * k);  // a whole-cell z shift keeps integer slices on lattice planes
  }
}

TEST(NoiseHost, TooManyCellsForFloatIsRefusedAsUnsupported) {
  NoiseSettings s;
  s.frequency_x = s.frequency_y = 1 << 20;
  s.octaves = 5;
  try {
    prepare_octaves(s);
    FAIL();
  } catch (const kiln::Error& e) {
    EXPECT_EQ(e.code(), kiln::ExitCode::Unsupported);
  }
}

TEST(NoiseHost, SeededPermutationsArePermutationsAndDependOnTheSeed) {
  std::set<std::array<int, 256>> seen;
  for (std::uint64_t seed : {0ull, 1ull, 2ull, 12345ull, ~0ull}) {
    auto p = seeded_permutation(seed);
    auto sorted = p;
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < 256; ++i) ASSERT_EQ(sorted[i], i);
    EXPECT_EQ(p, seeded_permutation(seed));
    seen.insert(p);
  }
  EXPECT_EQ(seen.size(), 5u);
}

TEST(NoiseHost, SeededShuffleFollowsTheDocumentedAlgorithm) {
  // docs/CONVENTIONS.md: SplitMix64 from the seed; for i = 255..1 swap p[i] with p[next() % (i+1)].
  // The first SplitMix64 output for seed 0 is the published 0xe220a8397b1dcdaf, so with p = 0..255
  // the first swap exchanges p[255] with p[0xe220a8397b1dcdaf % 256] = p[175].
  auto p = seeded_permutation(0);
  EXPECT_EQ(p[255], int(0xe220a8397b1dcdafull % 256));
}

TEST(NoiseHost, NormalisationMapsTheAmplitudeSum) {
  NoiseSettings s;
  s.octaves = 3;
  s.gain = 0.5;  // amplitude sum 1.75
  s.normalize = Normalize::Amplitude;
  EXPECT_FLOAT_EQ(normalization(s).first, 1 / 1.75f);
  s.normalize = Normalize::Unit;
  EXPECT_FLOAT_EQ(normalization(s).first, 0.5f / 1.75f);
  EXPECT_FLOAT_EQ(normalization(s).second, 0.5f);
  s.normalize = Normalize::None;
  EXPECT_EQ(normalization(s), (std::pair<float, float>{1, 0}));
}
