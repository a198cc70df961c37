"""What the Python module costs over the work itself: import time, the first call (the device
opens), and a call against the same bake by the command line, a process per bake.

    PYTHONPATH=build/python python3 docs/bench/python_overhead.py build/kiln

Prints medians of repeated runs (milliseconds). docs/BENCHMARKS.md records its figures.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time

KILN = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "build/kiln")


def median_ms(run, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def python(code):
    return lambda: subprocess.run([sys.executable, "-c", code], check=True, env=dict(os.environ))


print(f"{'what':58s} {'median ms':>10s}")
for label, code in [("python3 -c pass", "pass"), ("python3 -c 'import numpy'", "import numpy"),
                    ("python3 -c 'import kiln' (numpy included)", "import kiln")]:
    print(f"{label:58s} {median_ms(python(code), 15):10.1f}")
print(f"{'import kiln, first kiln.noise(size=16) (opens the device)':58s} "
      f"{median_ms(python('import kiln; kiln.noise(size=16)'), 9):10.1f}")

import numpy as np  # noqa: E402

import kiln  # noqa: E402

kiln.noise(size=16)  # the device is open from here on
out = tempfile.mkdtemp()
for size, octaves in [(16, 1), (256, 4), (2048, 8)]:
    py = median_ms(lambda: kiln.noise(size=size, octaves=octaves), 15 if size < 2048 else 5)
    cli = median_ms(lambda: subprocess.run([KILN, "noise", "--size", str(size), "--octaves", str(octaves), "-f",
                                            "-o", os.path.join(out, "n.exr")], check=True, capture_output=True),
                    15 if size < 2048 else 5)
    print(f"{f'noise {size}^2, {octaves} octaves: kiln.noise':58s} {py:10.1f}")
    print(f"{f'noise {size}^2, {octaves} octaves: kiln noise -o (a process, EXR written)':58s} {cli:10.1f}")
height = np.random.default_rng(0).random((2048, 2048)).astype(np.float32)
print(f"{'bump of a 2048^2 float32 array (copied once): kiln.bump':58s} "
      f"{median_ms(lambda: kiln.bump(height, filter='central'), 5):10.1f}")
print(f"{'the copy alone: np.array(height, copy=True)':58s} {median_ms(lambda: np.array(height, copy=True), 5):10.1f}")
