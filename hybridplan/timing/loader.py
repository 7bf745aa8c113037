"""Load toppra without paying for matplotlib's pyplot.

``import toppra`` imports ``matplotlib.pyplot`` (for toppra's own plotting helpers, which
hybridplan never calls): about half a second of a cold ``hybridplan solve --no-plot``. While
toppra is first imported, ``matplotlib.pyplot`` is registered as a lazy module
(:class:`importlib.util.LazyLoader`): it is loaded, in full, on its first attribute access,
so the plotting module (and any user code) gets the real pyplot when it uses it.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from types import ModuleType

__all__ = ["import_toppra"]


def _lazy(name: str) -> None:
    """Register module ``name`` as lazy unless it is loaded already."""
    if name in sys.modules:
        return
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:  # pragma: no cover - matplotlib is a dependency
        return
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)


def import_toppra() -> ModuleType:
    """``toppra`` with ``toppra.algorithm`` and ``toppra.constraint`` imported."""
    if "toppra.algorithm" not in sys.modules:
        _lazy("matplotlib.pyplot")
        importlib.import_module("toppra.algorithm")
        importlib.import_module("toppra.constraint")
    return sys.modules["toppra"]
