#pragma once
// What the noise baker's keys share with its octave math (math.cpp): the most lattice cells
// float32 indexes exactly, and each octave's frequency scale.
namespace kiln::bakers {

// float32 indexes lattice cells exactly up to 2^24; keep a factor of two in hand for the carry.
inline constexpr double kMaxCellsAcross = 8388608.0;  // 2^23

// lacunarity^k, in long double: octave k's frequency over octave 0's.
long double octave_scale(double lacunarity, int k);

}  // namespace kiln::bakers
