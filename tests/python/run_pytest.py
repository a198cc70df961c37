"""ctest's python.pytest: the Python module's tests by pytest, or, where this interpreter cannot
run them, the suite reported skipped (exit 77, the test's SKIP_RETURN_CODE) with the reason, so
that ctest's summary shows it rather than a suite that silently is not there."""

import importlib.util
import sys

missing = [name for name in ("numpy", "pytest") if importlib.util.find_spec(name) is None]
if missing:
    print(f"python.pytest skipped: {sys.executable} has no {' and no '.join(missing)}; install them for it "
          "(Debian: apt-get install python3-numpy python3-pytest) or configure a build folder with "
          "-DPython_EXECUTABLE=/path/to/python3 naming an interpreter that has them")
    sys.exit(77)

import pytest  # noqa: E402 (after the check above)

sys.exit(pytest.main(sys.argv[1:]))
