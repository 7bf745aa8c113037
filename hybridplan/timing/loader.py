"""Load toppra without paying for matplotlib.

``import toppra`` imports ``matplotlib.pyplot`` (for toppra's own plotting helpers, which
hybridplan never calls): about 0.4 s of a cold ``hybridplan solve --no-plot``. While toppra is
first imported, ``matplotlib`` and ``matplotlib.pyplot`` are stand-ins (:class:`_Deferred`)
that import the real module on their first attribute access; they are removed from
``sys.modules`` as soon as toppra is loaded, so every later ``import matplotlib...`` (the
plotting module, user code) gets the real one, and toppra's own ``plt`` becomes the real
pyplot the first time toppra would draw.
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType

__all__ = ["import_toppra"]

_DEFERRED = ("matplotlib", "matplotlib.pyplot")


class _Deferred(ModuleType):
    """A module that imports the real one (``self.__name__``) when an attribute is read."""

    __spec__ = None

    def __getattr__(self, attr: str):
        if attr.startswith("__"):
            raise AttributeError(attr)
        if sys.modules.get(self.__name__) is self:
            del sys.modules[self.__name__]
        return getattr(importlib.import_module(self.__name__), attr)


def import_toppra() -> ModuleType:
    """``toppra`` with ``toppra.algorithm`` and ``toppra.constraint`` imported."""
    if "toppra.algorithm" in sys.modules:
        return sys.modules["toppra"]
    placed = [n for n in _DEFERRED if n not in sys.modules]
    for name in placed:
        sys.modules[name] = _Deferred(name)
    if "matplotlib" in placed:
        sys.modules["matplotlib"].pyplot = sys.modules.get("matplotlib.pyplot")
    try:
        importlib.import_module("toppra.algorithm")
        importlib.import_module("toppra.constraint")
    finally:
        for name in placed:
            if isinstance(sys.modules.get(name), _Deferred):
                del sys.modules[name]
    return sys.modules["toppra"]
