"""toppra is loaded without matplotlib, and matplotlib still works fully afterwards."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
from hybridplan.timing.loader import import_toppra
import_toppra()
assert "matplotlib" not in sys.modules and "matplotlib.pyplot" not in sys.modules
import toppra.parametrizer as tp
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
assert type(plt).__name__ == "module" and plt.figure is not None
assert tp.plt.subplot is plt.subplot  # toppra's stand-in resolves to the real pyplot
print("ok")
"""


def test_toppra_without_matplotlib_then_the_real_pyplot():
    p = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr


CODE_SCIPY = """
import sys
import numpy as np
from hybridplan.timing.loader import import_toppra
toppra = import_toppra()
assert "scipy.interpolate" not in sys.modules  # neither the real module nor the stand-in
import toppra.interpolator as ti
import toppra.simplepath as tsp
path = ti.SplineInterpolator([0.0, 1.0, 2.0], [[0.0], [1.0], [4.0]])  # CubicSpline, deferred
import scipy.interpolate as si
assert type(si).__name__ == "module" and isinstance(path.cspl, si.CubicSpline)
assert np.allclose(path([0.5, 1.5]), si.CubicSpline([0, 1, 2], [[0], [1], [4]])([0.5, 1.5]))
simple = tsp.SimplePath([0.0, 1.0], np.array([[0.0], [1.0]]))  # BPoly.from_derivatives
assert np.allclose(simple([0.0, 1.0]), [[0.0], [1.0]])
print("ok")
"""


def test_toppra_without_scipy_interpolate_until_a_spline_is_used():
    p = subprocess.run(
        [sys.executable, "-c", CODE_SCIPY], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr
