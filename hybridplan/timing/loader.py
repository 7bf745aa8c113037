"""Load toppra without paying for matplotlib and scipy.interpolate.

``import toppra`` imports ``matplotlib.pyplot`` (for toppra's own plotting helpers, which
hybridplan never calls): about 0.4 s of a cold ``hybridplan solve --no-plot``. While toppra is
first imported, ``matplotlib`` and ``matplotlib.pyplot`` are stand-ins (:class:`_Deferred`)
that import the real module on their first attribute access; they are removed from
``sys.modules`` as soon as toppra is loaded, so every later ``import matplotlib...`` (the
plotting module, user code) gets the real one, and toppra's own ``plt`` becomes the real
pyplot the first time toppra would draw.

toppra's interpolators also import ``UnivariateSpline``, ``CubicSpline``, ``PPoly`` and
``BPoly`` from ``scipy.interpolate`` (about 0.35 s more, with the parts of scipy it pulls in);
hybridplan's own path adapter and the constant-acceleration parametrizer use none of them.
While toppra is first imported, ``scipy.interpolate`` is a stand-in too
(:class:`_DeferredNames`) whose names are :class:`_DeferredName` objects: calling one, or
reading one of its attributes (``BPoly.from_derivatives``), imports the real
``scipy.interpolate`` and uses the real class. The stand-in module is removed from
``sys.modules`` as soon as toppra is loaded.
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


class _DeferredName:
    """Stands for ``module.name`` until it is used: a call, or reading an attribute, imports
    ``module`` and forwards to the real object."""

    def __init__(self, module: str, name: str) -> None:
        self._module, self._name = module, name

    def _target(self):
        return getattr(importlib.import_module(self._module), self._name)

    def __call__(self, *args, **kwargs):
        return self._target()(*args, **kwargs)

    def __getattr__(self, attr: str):
        if attr.startswith("__"):
            raise AttributeError(attr)
        return getattr(self._target(), attr)

    def __repr__(self) -> str:
        return f"<deferred {self._module}.{self._name}>"


class _DeferredNames(ModuleType):
    """A module whose every public name is a :class:`_DeferredName` of the real module."""

    __spec__ = None

    def __getattr__(self, attr: str):
        if attr.startswith("__"):
            raise AttributeError(attr)
        return _DeferredName(self.__name__, attr)


#: Modules that toppra only takes names from, at import, and that hybridplan never calls.
_DEFERRED_NAMES = ("scipy.interpolate",)


def import_toppra() -> ModuleType:
    """``toppra`` with ``toppra.algorithm`` and ``toppra.constraint`` imported, without
    importing matplotlib or scipy.interpolate (see the module's description).

    Returns
    -------
    module
        The ``toppra`` package.
    """
    if "toppra.algorithm" in sys.modules:
        return sys.modules["toppra"]
    placed = [n for n in _DEFERRED if n not in sys.modules]
    for name in placed:
        sys.modules[name] = _Deferred(name)
    named = [n for n in _DEFERRED_NAMES if n not in sys.modules]
    for name in named:
        sys.modules[name] = _DeferredNames(name)
        placed.append(name)
    if "matplotlib" in placed:
        sys.modules["matplotlib"].pyplot = sys.modules.get("matplotlib.pyplot")
    try:
        importlib.import_module("toppra.algorithm")
        importlib.import_module("toppra.constraint")
    finally:
        for name in placed:
            if isinstance(sys.modules.get(name), (_Deferred, _DeferredNames)):
                del sys.modules[name]
    return sys.modules["toppra"]
