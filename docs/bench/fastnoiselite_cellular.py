#!/usr/bin/env python3
"""FastNoiseLite's cellular F1 on the workload of `kiln bench noise`'s row D, timed by hand.

FastNoiseLite is no Debian package: this uses the pyfastnoiselite wheel from PyPI (FastNoiseLite
compiled by the wheel, called through Cython), outside the project:

    python3 -m venv /tmp/fnl && /tmp/fnl/bin/pip install pyfastnoiselite
    /tmp/fnl/bin/python docs/bench/fastnoiselite_cellular.py [SIZE]

One call over every texel's coordinates, one thread (gen_from_coords is a plain loop). Its
feature points are its own (a hash and a 256-entry vector table), so it is timed, not compared.
"""
import sys
import time

import numpy as np
from pyfastnoiselite.pyfastnoiselite import (CellularDistanceFunction, CellularReturnType, FastNoiseLite,
                                             NoiseType)

size = int(sys.argv[1]) if len(sys.argv) > 1 else 2048
noise = FastNoiseLite(1337)
noise.noise_type = NoiseType.NoiseType_Cellular
noise.cellular_distance_function = CellularDistanceFunction.CellularDistanceFunction_Euclidean
noise.cellular_return_type = CellularReturnType.CellularReturnType_Distance
noise.cellular_jitter = 1.0
noise.frequency = 1.0  # coordinates below are in cells: 16 across the texture
axis = (np.arange(size, dtype=np.float32) + 0.5) * (16.0 / size)
x, y = np.meshgrid(axis, axis)
coords = np.stack([x.ravel(), y.ravel()]).astype(np.float32)
times = []
for _ in range(3):
    start = time.perf_counter()
    values = noise.gen_from_coords(coords)
    times.append((time.perf_counter() - start) * 1e3)
times.sort()
print(f"FastNoiseLite cellular F1 (pyfastnoiselite), {size}^2, one thread: {times[1]:.1f} ms median of 3, "
      f"{size * size / (times[1] * 1e3):.1f} Msamples/s; values {values.min():.3f}..{values.max():.3f}")
