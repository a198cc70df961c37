// The bump baker's CPU math: where a stencil's row or column falls under a wrap mode, and the
// spectral filter's twiddles, computed in double.
#include <algorithm>
#include <cmath>

#include "kiln/bakers/bump/plan.h"

namespace kiln::bakers {

int wrap_index(int r, int n, Wrap w) {
  switch (w) {
    case Wrap::Clamp: return std::clamp(r, 0, n - 1);
    case Wrap::Mirror: {  // mirrored repeat, as GL_MIRRORED_REPEAT: ... 1 0 | 0 1 ... n-1 | n-1 ...
      int m = ((r % (2 * n)) + 2 * n) % (2 * n);
      return m < n ? m : 2 * n - 1 - m;
    }
    default: return ((r % n) + n) % n;
  }
}

void fft_twiddles(int n, float* w) {
  const double two_pi = 6.283185307179586476925;
  for (int k = 0; k < n / 2; ++k) {
    w[2 * k] = float(std::cos(two_pi * k / n));
    w[2 * k + 1] = float(-std::sin(two_pi * k / n));
  }
}

}  // namespace kiln::bakers
