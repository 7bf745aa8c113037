"""Every exported name imports; every public function has a docstring."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import hybridplan

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(hybridplan.__path__, "hybridplan.")
    if not m.name.endswith("__main__")
)


def test_lazy_top_level_names_resolve():
    for name in hybridplan.__all__:
        assert getattr(hybridplan, name) is not None, name


@pytest.mark.parametrize("name", MODULES)
def test_module_exports_exist_and_are_documented(name):
    mod = importlib.import_module(name)
    assert mod.__doc__, f"{name} has no module docstring"
    for attr in getattr(mod, "__all__", []):
        obj = getattr(mod, attr)  # AttributeError if __all__ names something that is gone
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert obj.__doc__, f"{name}.{attr} has no docstring"


def test_import_is_light():
    """``import hybridplan`` must not load the heavy dependencies (CLI start-up time)."""
    import subprocess
    import sys

    code = (
        "import sys, hybridplan; heavy = [m for m in ('ompl', 'fcl', 'proxsuite', 'toppra', "
        "'matplotlib', 'shapely', 'scipy') if m in sys.modules]; print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
