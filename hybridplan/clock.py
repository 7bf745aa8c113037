"""Per-stage wall-clock timings of a plan."""

from __future__ import annotations

import time

__all__ = ["Clock"]


class Clock:
    """Accumulates wall time [s] per named stage; ``total()`` adds the time since creation."""

    def __init__(self) -> None:
        self.t: dict[str, float] = {}
        self._t0 = time.perf_counter()

    def lap(self, name: str, since: float) -> float:
        """Add the time since ``since`` (a ``time.perf_counter()`` value) to stage ``name``;
        returns now, to chain laps."""
        now = time.perf_counter()
        self.t[name] = self.t.get(name, 0.0) + now - since
        return now

    def total(self) -> dict[str, float]:
        """The stage timings with ``total`` (last) [s]."""
        self.t.pop("total", None)  # keep "total" last
        self.t["total"] = time.perf_counter() - self._t0
        return self.t
