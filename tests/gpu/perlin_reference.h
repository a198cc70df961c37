#pragma once
// An independent double-precision reference for the tests: a line-by-line transcription of Ken
// Perlin's ImprovedNoise.java (2002), plus a periodic variant for tiling.
namespace ref {

// Perlin's reference noise(x, y, z), his permutation.
double perlin(double x, double y, double z);

// The same noise with a permutation of the caller's and lattice periods px, py (hash of X mod px).
double perlin_periodic(const int perm[256], double x, double y, double z, long px, long py);

extern const int kPerlinPermutation[256];

}  // namespace ref
