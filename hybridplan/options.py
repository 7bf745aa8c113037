"""Every planning option in one frozen, validated value: :class:`Options`.

The CLI, the Python API (:func:`hybridplan.solve`, :func:`hybridplan.smooth`), sweep suites and
``result.json`` (its ``options``) all go through it, so an unknown or invalid option is found in
one place, before any work, with one message that names the option, the value and what is
valid. Names are case-insensitive (``"PWB"`` and ``"RRTConnect"`` are accepted and stored in
lower case). The weight lambda is spelt ``lambda`` everywhere a string names it (CLI
``--lambda``, suites, ``result.json``, ``Options.from_mapping({"lambda": 5})``, and
``hp.solve(world, **{"lambda": 5})``); the attribute is ``lam`` because ``lambda`` is a Python
keyword, and ``lam=`` is accepted as a keyword argument too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from .errors import HybridPlanError

__all__ = [
    "Options",
    "OptionsError",
    "METHODS",
    "ROUTES",
    "PLANNERS",
    "SPACES",
    "KINDS",
    "POLYTOPES",
    "LOOKAHEADS",
    "MAX_SEED",
    "NL_SOLVERS",
    "DEGREES",
]

#: ``pwb``: the paper's piece-wise Bezier QP; ``pwl``: the piece-wise linear QP baseline;
#: ``pwb-nl`` / ``pwl-nl``: their nonlinear baselines.
METHODS = ("pwb", "pwl", "pwb-nl", "pwl-nl")
#: ``ompl``: an OMPL sampling planner; ``graph``: graph search over the cells.
ROUTES = ("ompl", "graph")
#: OMPL planners (names of :data:`hybridplan.routing.ompl_route.PLANNERS`).
PLANNERS = ("rrtconnect", "rrtstar", "bitstar", "prmstar")
#: OMPL state spaces of the route.
SPACES = ("se2", "reedsshepp", "dubins")
#: Cell decompositions.
KINDS = ("merged", "triangular")
#: ``eroded``: cells of the free space eroded by the margin (safe by construction, default);
#: ``paper``: the paper's safe polytopes, rows of the exact cells shifted by the margin.
POLYTOPES = ("eroded", "paper")
#: Pure-pursuit look-ahead rules: ``adaptive`` (regulated by the path's curvature and the
#: speed, default), ``tight`` (the same rule with shorter look-aheads and lower speeds, for
#: paths close to obstacles) or ``paper`` (the paper's 15 reference samples).
LOOKAHEADS = ("adaptive", "tight", "paper")
#: Solvers of the nonlinear baselines: ``ipopt`` (through CasADi, the optional extra ``nl``;
#: SLSQP when CasADi is missing, and the result's ``nl_note`` says so) or scipy's ``slsqp``.
NL_SOLVERS = ("ipopt", "slsqp")
#: Degrees of the PWB segments: 2, the paper's quadratic segments joined C1 (default); 3,
#: cubic segments joined C2 (curvature continuous; quadratic as the fallback).
DEGREES = (2, 3)
#: Largest seed (OMPL receives ``seed + 1`` and refuses 0; its generator takes int32).
MAX_SEED = 2**31 - 2

_CHOICES = {
    "method": METHODS,
    "route": ROUTES,
    "planner": PLANNERS,
    "space": SPACES,
    "kind": KINDS,
    "polytopes": POLYTOPES,
    "lookahead": LOOKAHEADS,
    "nl_solver": NL_SOLVERS,
}


class OptionsError(HybridPlanError, ValueError):
    """An unknown or invalid option (the message names the option, the value and what is
    valid). The CLI exits with status 2.

    Also a ``ValueError``; raised when an :class:`Options` is made, before any work.

    Examples
    --------
    >>> import hybridplan as hp
    >>> hp.Options(method="spline")
    Traceback (most recent call last):
        ...
    hybridplan.options.OptionsError: unknown method 'spline'; valid: pwb, pwl, pwb-nl, pwl-nl
    """


def _closest(name: str, valid) -> str:
    import difflib

    near = difflib.get_close_matches(name, list(valid), n=1)
    return f" (did you mean {near[0]}?)" if near else ""


def _lam_key(d: dict[str, Any]) -> dict[str, Any]:
    """``d`` with the weight's name ``lambda`` as the attribute name ``lam``."""
    if "lambda" not in d:
        return dict(d)
    if "lam" in d:
        raise OptionsError("give the weight once, as lambda or lam, not both")
    out = {k: v for k, v in d.items() if k != "lambda"}
    out["lam"] = d["lambda"]
    return out


@dataclass(frozen=True)
class Options:
    """How to plan: every option of :func:`hybridplan.solve` / :func:`hybridplan.smooth`.

    Attributes
    ----------
    method : {"pwb", "pwl", "pwb-nl", "pwl-nl"}
        Piece-wise Bezier QP (the paper), piece-wise linear QP, or their nonlinear baselines.
    route : {"ompl", "graph"}
        Coarse route that selects the cells: an OMPL planner, or graph search over cells.
        (:func:`hybridplan.smooth` takes the user's route and ignores it.)
    planner : {"rrtconnect", "rrtstar", "bitstar", "prmstar"}
        OMPL planner.
    space : {"se2", "reedsshepp", "dubins"}
        OMPL state space of the route.
    time_limit : float
        OMPL planning time limit [s], in (0, 3600].
    seed : int
        Random seed of the planner in [0, 2**31 - 2] (same seed, same world: same result).
    kind : {"merged", "triangular"}
        Cell decomposition.
    lam : float or None
        Weight lambda of the PWB objective [1], in [0, 1e4] (None: the world's
        ``smoother.lambda``).
    curvature_limit : bool
        Bound every segment's curvature by the robot's ``kappa_max = tan(delta_max) / L``
        [1/m] when the plain PWB path exceeds it.
    track : bool
        Time-parameterise (TOPPRA) and drive (pure pursuit) the path, adding the metrics.
    verbose : bool
        Show OMPL's log (and, on the CLI, the attempts).
    lookahead : {"adaptive", "tight", "paper"}
        Pure-pursuit look-ahead rule: regulated by the path's curvature and the speed
        (default; keeps the driven path within the margin on the bundled worlds; when its
        drive touches an obstacle or misses the goal, the path is driven again with
        ``tight`` and the result says so), ``tight`` alone
        (:data:`~hybridplan.tracking.lookahead.TIGHT`), or the paper's 15 reference samples
        (1.5 m at 1 m/s and 0.1 s).
    lookahead_distance : float or None
        A fixed pure-pursuit look-ahead [m] (overrides ``lookahead``).
    polytopes : {"eroded", "paper"}
        Safe cells: of the eroded free space (default), or the paper's literal safe polytopes
        (no clearance guarantee: the independent check then reports an ``error``).
    deadline : float
        Total time budget of one solve [s], in (0, 3600] (default 30). Checked between the
        stages and between the attempts; OMPL's time limit is cut to what remains. When it
        runs out the result's status is ``timeout`` and its message names the stage.
    nl_solver : {"ipopt", "slsqp"}
        Solver of the nonlinear baselines ``pwb-nl`` / ``pwl-nl``: IPOPT through CasADi with
        exact derivatives (default; SLSQP, with a note in the result, when CasADi is not
        installed) or scipy's SLSQP.
    degree : {2, 3}
        Degree of the PWB segments (``method="pwb"`` only): 2, the paper's quadratic segments
        joined C1 (default); 3, cubic segments joined C2, whose curvature never jumps; when no
        (curvature-bounded) cubic path is found in a route's cells, the quadratic one is
        returned and ``metrics.degree_fallback`` says why.

    Examples
    --------
    >>> import hybridplan as hp
    >>> opts = hp.Options(route="graph", planner="RRTstar", track=False)
    >>> opts.route, opts.planner, opts.deadline
    ('graph', 'rrtstar', 30.0)
    >>> hp.Options.from_mapping({"lambda": 5}).lam   # lambda as a file spells it
    5.0
    """

    method: str = "pwb"
    route: str = "ompl"
    planner: str = "rrtconnect"
    space: str = "se2"
    time_limit: float = 1.0
    seed: int = 0
    kind: str = "merged"
    lam: float | None = None
    curvature_limit: bool = True
    track: bool = True
    verbose: bool = False
    lookahead_distance: float | None = None
    polytopes: str = "eroded"
    lookahead: str = "adaptive"
    deadline: float = 30.0
    nl_solver: str = "ipopt"
    degree: int = 2

    def __post_init__(self) -> None:
        for name, valid in _CHOICES.items():
            v = getattr(self, name)
            if not isinstance(v, str) or v.strip().lower() not in valid:
                raise OptionsError(f"unknown {name} {v!r}; valid: {', '.join(valid)}")
            object.__setattr__(self, name, v.strip().lower())
        for name in ("curvature_limit", "track", "verbose"):
            if not isinstance(getattr(self, name), bool):
                raise OptionsError(f"{name} must be true or false (got {getattr(self, name)!r})")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise OptionsError(f"seed must be an integer in [0, {MAX_SEED}] (got {seed!r})")
        d = self.degree
        if isinstance(d, bool) or not isinstance(d, int) or d not in DEGREES:
            raise OptionsError(f"degree must be one of {', '.join(map(str, DEGREES))} (got {d!r})")
        if d != 2 and self.method != "pwb":
            raise OptionsError(f"degree {d} needs method pwb (got method {self.method!r})")
        self._number("time_limit")
        self._number("deadline")
        if self.lam is not None:
            self._number("lam", label="lambda")
        if self.lookahead_distance is not None:
            self._number("lookahead_distance")

    def _number(self, name: str, label: str | None = None) -> None:
        """Check a numeric option against its range in the one table of plausible ranges
        (:data:`hybridplan.world.ranges.RANGES`, key ``options.<label>``)."""
        from .world.ranges import RANGES

        v = getattr(self, name)
        label = label or name
        rng = RANGES[f"options.{label}"]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not (ok and rng.contains(v)):
            raise OptionsError(f"{label} must be a number in {rng.describe()} (got {v!r})")
        object.__setattr__(self, name, float(v))

    @classmethod
    def from_mapping(cls, values: dict[str, Any] | None = None, **kw: Any) -> Options:
        """Options from a mapping and/or keywords (``lambda`` or ``lam`` for the weight).

        Raises
        ------
        OptionsError
            For every unknown name at once (each with the closest valid name), or an invalid
            value.
        """
        merged = {**_lam_key(values or {}), **_lam_key(kw)}
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(merged) - known)
        if unknown:
            names = sorted(known - {"lam"} | {"lambda"})
            raise OptionsError(
                "unknown option"
                + ("s " if len(unknown) > 1 else " ")
                + ", ".join(f"{k!r}{_closest(k, names)}" for k in unknown)
                + f"; valid: {', '.join(names)}"
            )
        return cls(**merged)

    @classmethod
    def build(cls, options: Options | dict | None = None, **kw: Any) -> Options:
        """``options`` (an :class:`Options`, a mapping or None) updated by the keywords."""
        if isinstance(options, Options):
            if not kw:
                return options
            options = {f.name: getattr(options, f.name) for f in fields(options)}
        return cls.from_mapping(options, **kw)

    def resolved_lambda(self, world) -> float:
        """lambda: this option, or the world's ``smoother.lambda``."""
        return world.lam if self.lam is None else float(self.lam)

    def to_dict(self, world, user_route: bool = False) -> dict[str, Any]:
        """The ``options`` of ``result.json`` (lambda resolved against ``world``).

        With ``user_route`` (a post-smoothed user route), the route options that did not
        apply are left out and ``route`` is ``"user"``.
        """
        d = {
            "method": self.method,
            "route": "user" if user_route else self.route,
            "planner": self.planner,
            "space": self.space,
            "time_limit": self.time_limit,
            "seed": self.seed,
            "kind": self.kind,
            "lambda": self.resolved_lambda(world),
            "curvature_limit": self.curvature_limit,
            "track": self.track,
            "lookahead": self.lookahead,
            "lookahead_distance": self.lookahead_distance,
            "polytopes": self.polytopes,
            "deadline": self.deadline,
            "nl_solver": self.nl_solver,
        }
        if self.degree != 2:  # absent: the quadratic segments
            d["degree"] = self.degree
        if user_route:  # the route options did not apply
            for k in ("planner", "space", "time_limit", "seed"):
                del d[k]
        return d
