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
