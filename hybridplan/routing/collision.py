"""Exact footprint collision and clearance queries against a world, with python-fcl.

The obstacles become convex prisms (``fcl.Convex``) in a ``DynamicAABBTreeCollisionManager``;
the robot footprint (a convex polygon about the rear axle, or the centre of a disc or point
robot) is a prism over the same z-range, so that the 3-D distances FCL reports are the planar
ones. The world bounds are handled exactly and analytically (see :class:`FootprintChecker`).
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from ..errors import RoutingError
from ..world.model import World

__all__ = ["FootprintChecker"]

#: Circumradius [m] of the tiny prism standing in for the centre of a disc or point robot.
_POINT_RADIUS = 1e-9
_TRIANGLE = np.array([[1.0, 0.0], [-0.5, 0.5 * math.sqrt(3.0)], [-0.5, -0.5 * math.sqrt(3.0)]])


def _prism(polygon: np.ndarray, half_height: float):
    """An ``fcl.Convex`` prism over a CCW convex polygon ``(K, 2)``, z in [-h, h]."""
    import fcl

    poly = np.asarray(polygon, dtype=float)
    n = len(poly)
    vertices = np.vstack(
        [
            np.column_stack([poly, np.full(n, -half_height)]),
            np.column_stack([poly, np.full(n, half_height)]),
        ]
    )
    faces: list[int] = [n, *range(n - 1, -1, -1)]  # bottom cap, outward normal -z
    faces += [n, *range(n, 2 * n)]  # top cap, outward normal +z
    for k in range(n):
        k1 = (k + 1) % n
        faces += [4, k, k1, n + k1, n + k]  # side quad, CCW seen from outside
    return fcl.Convex(vertices, n + 2, faces)


#: Side [m] of the squares of the validity bounds (:meth:`FootprintChecker.is_valid`): for a
#: disc robot, and for a polygon footprint (whose discs need finer bounds). Measured in fresh
#: worlds (CPU time, medians): SE(2) routes on 40 random-heading worlds 13.4 ms with 0.5 m
#: squares, 17.0 ms with 0.25 m (16.3 ms before the bounds were filled a block at a time);
#: whole solves of 8 aisle worlds with elongated footprints 226 ms with 0.25 m, 272 ms with
#: 0.5 m (275 ms before the footprints had bounds).
LOWER_CELL = 0.5
FOOTPRINT_CELL = 0.25
#: What a square's bound must exceed the margin by [m]: more than the distance error of FCL's
#: exact test on polytopes (GJK, about 1e-9 m measured) and of the bound's own point distance
#: (shapely, exact to rounding), so that a bound never admits a state that the exact test
#: refuses.
LOWER_SLACK = 1e-6
#: Squares a side of a block of validity bounds computed at once.
BOUND_BLOCK = 8
#: Vertices of the obstacle union up to which the bounds are filled a block at a time.
BLOCK_VERTICES = 300
#: Vertices of the obstacle union up to which a point's distance is computed to the union
#: directly (a vectorised GEOS query whose cost grows with the vertices) instead of through
#: its index (whose nearest-neighbour search costs about 6 us a point: 0.4 ms a block).
DIRECT_VERTICES = 2000


#: Most discs of a polygon footprint's cover (:func:`_disc_cover`).
COVER_DISCS = 6


def _disc_cover(footprint: np.ndarray) -> list[tuple[float, float, float]]:
    """Discs ``(x, y, r)`` in the body frame whose union holds the convex ``footprint``: the
    polygon cut across its length into about square slabs (at most :data:`COVER_DISCS`),
    each slab in the disc about its box centre through its farthest vertex. A pose whose
    discs all keep the margin keeps it."""
    from shapely.geometry import Polygon, box

    poly = Polygon(footprint)
    x0, y0, x1, y1 = poly.bounds
    k = int(min(COVER_DISCS, max(1, math.ceil((x1 - x0) / max(y1 - y0, 1e-9)))))
    edges = np.linspace(x0, x1, k + 1)
    cover = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        piece = poly.intersection(box(a, y0 - 1.0, b, y1 + 1.0))
        if piece.is_empty:
            continue
        px0, py0, px1, py1 = piece.bounds
        cx, cy = 0.5 * (px0 + px1), 0.5 * (py0 + py1)
        xy = np.asarray(piece.exterior.coords) if piece.geom_type == "Polygon" else footprint
        r = float(np.max(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy))) + 1e-12
        cover.append((float(cx), float(cy), r))
    return cover


class FootprintChecker:
    """Validity and signed clearance of the robot footprint at planar poses.

    Built once per world; each query is then an AABB-tree broad phase plus exact GJK distances
    to the few obstacles near the pose (measured: :meth:`is_valid` 5 to 8 us,
    :meth:`distance` 9 to 12 us, on a 20 x 10 m world with 11 convex obstacles).

    A disc robot is its centre (a prism of circumradius 1e-9 m) with the radius subtracted
    from every distance: FCL's GJK converges only to ~1e-5 m on a cylinder but exactly on
    polytopes. The four bounds are treated as half-planes, exactly: the signed distance of a
    convex footprint to the boundary is the smallest slack of its vertices to the four sides
    (for a disc, the slack of its centre minus the radius). This is what thick walls just
    outside the bounds would give, but exact for any pose, however far outside, and cheaper.

    Not thread-safe: the FCL objects are moved in place by every query.

    Parameters
    ----------
    world : World
        The world whose obstacles, bounds and robot are used.
    inflate : float
        Extra margin [m] required by :meth:`is_valid` (the route uses ``world.safety_margin``).

    Attributes
    ----------
    world : World
    inflate : float
        The margin [m] used by :meth:`is_valid`.

    Raises
    ------
    RoutingError
        When ``inflate`` is negative or not finite, or FCL fails to build the geometry.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> checker = hp.FootprintChecker(world, inflate=world.safety_margin)
    >>> checker.is_valid(0.8, 0.8, 0.55), checker.is_valid(3.3, 2.0, 0.0)  # free, in a triangle
    (True, False)
    """

    def __init__(self, world: World, inflate: float = 0.0):
        import fcl

        inflate = float(inflate)
        if not math.isfinite(inflate) or inflate < 0:
            raise RoutingError(f"inflate must be a finite number >= 0 [m] (got {inflate!r})")
        self.world = world
        self.inflate = inflate
        self._bounds = tuple(float(v) for v in world.bounds)
        xmin, ymin, xmax, ymax = self._bounds
        robot = world.robot
        # Every body spans the same z-range [-h, h], so FCL's distances are the planar ones.
        # h stays small: FCL bounds a rotated object by a cube of its half-diagonal, and a
        # tall robot would defeat the broad phase. In collision the vertical overlap 2 h caps
        # the reported penetration depth at max(circumradius, 0.1 m).
        h = 0.5 * max(robot.circumradius, 0.1)
        try:
            self._objects = [fcl.CollisionObject(_prism(o, h)) for o in world.obstacles]
            self._manager = fcl.DynamicAABBTreeCollisionManager()
            if self._objects:
                self._manager.registerObjects(self._objects)
            self._manager.setup()
            if robot.footprint is not None:
                self._footprint = np.asarray(robot.footprint, dtype=float)
                self._radius = 0.0
                geom = _prism(self._footprint, h)
                self._pad = 0.0
            else:
                self._footprint = None
                self._radius = float(robot.radius)
                # GJK on a cylinder converges only to ~1e-5 m; a tiny triangular prism
                # about the centre is exact to _POINT_RADIUS, and the radius is subtracted.
                self._pad = self._radius
                geom = _prism(_POINT_RADIUS * _TRIANGLE, h)
            self._robot = fcl.CollisionObject(geom, fcl.Transform())
            # Broad-phase proxy for is_valid: an axis-aligned square (never rotated, so its AABB
            # is tight) about the footprint's box centre, holding the footprint grown by
            # `inflate` at every yaw; only obstacles whose AABBs overlap it are tested exactly.
            # Being a Box (the obstacles are Convex), it is also told apart in callbacks.
            shape = self._footprint if self._footprint is not None else _POINT_RADIUS * _TRIANGLE
            centre = 0.5 * (shape.min(axis=0) + shape.max(axis=0))
            half = float(np.max(np.linalg.norm(shape - centre, axis=1))) + inflate + self._pad
            self._proxy_offset = (float(centre[0]), float(centre[1]))
            side = 2.0 * half + 1e-9
            self._proxy = fcl.CollisionObject(fcl.Box(side, side, 2.0 * h), fcl.Transform())
            self._proxy_type = self._proxy.getNodeType()
        except Exception as e:  # FCL raises bare RuntimeError/TypeError on bad input
            raise RoutingError(f"could not build the FCL collision model: {e}") from e
        self._request = fcl.DistanceRequest(enable_signed_distance=True)
        self._plain_request = fcl.DistanceRequest()
        self._fcl = fcl
        self._pose: tuple[float, float, float] | None = None
        # Footprint vertices as Python floats: faster than NumPy for a handful of vertices.
        self._fp_list = None if self._footprint is None else self._footprint.tolist()
        # how far any point of the robot reaches from the reference point: a pose at least
        # that plus `inflate` inside every side keeps the bounds (no per-vertex test needed)
        reach = (
            self._radius
            if self._footprint is None
            else float(np.linalg.norm(self._footprint, axis=1).max())
        )
        self._inner = (
            xmin + reach + inflate,
            ymin + reach + inflate,
            xmax - reach - inflate,
            ymax - reach - inflate,
        )
        self._collision_data = fcl.CollisionData()  # reused: the callback only sets `done`
        # Validity bounds. A disc's validity depends on its centre only, and a polygon
        # footprint lies inside the disc of radius `reach` about the reference point. Per
        # square of LOWER_CELL metres (FOOTPRINT_CELL for a polygon), the distance from the
        # square's centre to the obstacles, minus `reach`, bounds every pose near it: distance
        # is 1-Lipschitz, so a pose within `d - inflate` of the centre keeps the margin at any
        # yaw, and so does the whole square when `d` exceeds the half diagonal plus the margin.
        # The distances are exact point distances (shapely, BOUND_BLOCK x BOUND_BLOCK squares
        # at a time, on the first query near them). Only valid poses are settled this way; the
        # others get FCL's exact test, so the answers are those of the exact test, only cheaper
        # where many states fall near one square (motion checks).
        self._reach = reach
        self._cover = None if self._footprint is None else _disc_cover(self._footprint)
        self._centre: dict[tuple[int, int], float] | None = None
        if self._objects:
            self._centre = {}
            self._cell = LOWER_CELL if self._footprint is None else FOOTPRINT_CELL
            self._inv_cell = 1.0 / self._cell
            self._half_diagonal = math.sqrt(0.5) * self._cell

    # ------------------------------------------------------------------ internals

    def _boundary_slack(self, x: float, y: float, c: float, s: float) -> float:
        """Signed distance [m] of the footprint at the pose to the boundary (half-planes)."""
        xmin, ymin, xmax, ymax = self._bounds
        if self._fp_list is None:
            return min(x - xmin, xmax - x, y - ymin, ymax - y) - self._radius
        lo_x = lo_y = math.inf
        hi_x = hi_y = -math.inf
        for fx, fy in self._fp_list:
            wx = x + c * fx - s * fy
            wy = y + s * fx + c * fy
            lo_x = min(lo_x, wx)
            hi_x = max(hi_x, wx)
            lo_y = min(lo_y, wy)
            hi_y = max(hi_y, wy)
        return min(lo_x - xmin, xmax - hi_x, lo_y - ymin, ymax - hi_y)

    def _place(self, x: float, y: float, yaw: float) -> None:
        """Move the footprint and its broad-phase proxy to the pose."""
        self._place_proxy(x, y, yaw)
        self._place_robot()

    def _place_proxy(self, x: float, y: float, yaw: float) -> None:
        """Move the broad-phase proxy; the footprint follows in :meth:`_place_robot`."""
        ox, oy = self._proxy_offset
        c, s = math.cos(yaw), math.sin(yaw)
        self._proxy.setTranslation(np.array([x + c * ox - s * oy, y + s * ox + c * oy, 0.0]))
        self._pose = (x, y, yaw)

    def _place_robot(self) -> None:
        """Move the footprint to the pose of the last :meth:`_place_proxy` (once per pose)."""
        if self._pose is None:
            return
        x, y, yaw = self._pose
        half = 0.5 * yaw
        q = [math.cos(half), 0.0, 0.0, math.sin(half)]
        self._robot.setTransform(self._fcl.Transform(q, [x, y, 0.0]))
        self._pose = None

    def _obstacle_distance(self, x: float, y: float, yaw: float) -> float:
        """Signed distance [m] of the footprint at the pose to the nearest obstacle."""
        if not self._objects:
            return math.inf
        return self._nearest(x, y, yaw, self._request) - self._pad

    def _nearest(self, x: float, y: float, yaw: float, request) -> float:
        """FCL's distance [m] of the robot's body at the pose to the nearest obstacle, with
        ``request`` (signed or not)."""
        fcl = self._fcl
        self._place(x, y, yaw)
        data = fcl.DistanceData(request, fcl.DistanceResult())
        self._manager.distance(self._robot, data, fcl.defaultDistanceCallback)
        return float(data.result.min_distance)

    # ------------------------------------------------------------------ queries

    def distance(self, x: float, y: float, yaw: float = 0.0) -> float:
        """Signed distance of the footprint to the nearest obstacle or boundary.

        Parameters
        ----------
        x, y : float
            Position of the reference point (rear axle centre) [m].
        yaw : float
            Heading [rad] (ignored for disc and point robots).

        Returns
        -------
        float
            The distance [m]: positive when free, negative in collision or outside the
            bounds. A negative value is minus a penetration depth (into one of the colliding
            obstacles, capped at ``max(circumradius, 0.1)``), not a distance.

        Raises
        ------
        RoutingError
            When the pose is not finite.
        """
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            raise RoutingError(f"pose must be finite (got x={x!r}, y={y!r}, yaw={yaw!r})")
        c, s = math.cos(yaw), math.sin(yaw)
        d_bound = self._boundary_slack(x, y, c, s)
        return min(d_bound, self._obstacle_distance(x, y, yaw))

    def is_valid(self, x: float, y: float, yaw: float = 0.0) -> bool:
        """Whether the footprint at the pose keeps at least ``inflate`` [m] from everything.

        Parameters
        ----------
        x, y : float
            Position of the reference point [m].
        yaw : float
            Heading [rad].

        Returns
        -------
        bool
            True when the footprint lies inside the bounds and its distance to every obstacle
            and to the boundary is >= ``inflate``. Non-finite poses are invalid.
        """
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            return False
        ix0, iy0, ix1, iy1 = self._inner
        if not (ix0 <= x <= ix1 and iy0 <= y <= iy1):  # near a side: the exact slack
            c, s = math.cos(yaw), math.sin(yaw)
            if self._boundary_slack(x, y, c, s) < self.inflate:
                return False
        if not self._objects:
            return True
        if self._centre is not None and self._surely_clear(x, y):
            return True  # every yaw keeps the margin (the disc of radius `reach` does)
        if self._cover is not None and self._centre is not None and self._cover_clear(x, y, yaw):
            return True  # this yaw keeps it (every disc of the footprint's cover does)
        # the footprint is only moved when the proxy meets an obstacle's box: in open space a
        # query costs one broad-phase test (about 2 of the 5 us of a query, measured)
        self._place_proxy(x, y, yaw)
        data = self._collision_data
        data.done = False
        self._manager.collide(self._proxy, data, self._narrow_phase)
        return not data.done

    def _square(self, x: float, y: float) -> tuple[float, float, float]:
        """The centre of the square holding ``(x, y)`` and its bound ``d`` [m]: the disc of
        radius ``reach`` centred there keeps ``d`` from every obstacle (-inf when the centre
        is in one)."""
        kx, ky = math.floor(x * self._inv_cell), math.floor(y * self._inv_cell)
        d = self._centre.get((kx, ky))
        if d is None:
            self._fill_block(kx, ky)
            d = self._centre[(kx, ky)]
        return (kx + 0.5) * self._cell, (ky + 0.5) * self._cell, d - self._reach

    def _cover_clear(self, x: float, y: float, yaw: float) -> bool:
        """Whether every disc of the footprint's cover, at the pose, keeps ``inflate`` from
        every obstacle by the squares' bounds (a sufficient test, for a polygon footprint)."""
        c, s = math.cos(yaw), math.sin(yaw)
        need = self.inflate + LOWER_SLACK - self._reach  # the squares' bounds are less reach
        for bx, by, r in self._cover:
            wx, wy = x + c * bx - s * by, y + s * bx + c * by
            cx, cy, d = self._square(wx, wy)
            if d - r - math.hypot(wx - cx, wy - cy) < need:
                return False
        return True

    def _fill_block(self, kx: int, ky: int) -> None:
        """The bounds of the block of :data:`BOUND_BLOCK` squares a side holding square
        ``(kx, ky)``. One distance, at the block's centre, bounds every square's centre from
        below (distance is 1-Lipschitz); where that settles every square of the block, it is
        kept, else the squares' own distances are computed, in one vectorised query."""
        block = self._block_side
        if block == 1:  # one square: one scalar query
            d = self._point_distance((kx + 0.5) * self._cell, (ky + 0.5) * self._cell)
            self._centre[(kx, ky)] = d if d > 0 and math.isfinite(d) else -math.inf
            return
        x0, y0 = kx - kx % block, ky - ky % block
        ks = np.arange(block)
        gx, gy = np.meshgrid(x0 + ks, y0 + ks, indexing="ij")
        gx, gy = gx.ravel(), gy.ravel()
        cell = self._cell
        cx, cy = (gx + 0.5) * cell, (gy + 0.5) * cell
        bx, by = (x0 + 0.5 * block) * cell, (y0 + 0.5 * block) * cell
        d = self._point_distances(np.array([bx]), np.array([by]))[0]
        lower = d - np.hypot(cx - bx, cy - by)
        need = self._reach + self._half_diagonal + self.inflate + LOWER_SLACK
        dist = lower if lower.min() >= need else self._point_distances(cx, cy)
        bound = np.where(np.isfinite(dist) & (dist > 0), dist, -np.inf)
        keys = zip(gx.tolist(), gy.tolist(), strict=True)
        self._centre.update(zip(keys, bound.tolist(), strict=True))

    def _point_distances(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Exact distances [m] of the points to the obstacles (0 inside one), by shapely: to
        the obstacle union directly when it has few vertices, else through its index."""
        import shapely

        pts = shapely.points(x, y)
        if self._few_vertices:
            return shapely.distance(pts, self.world.obstacle_region)
        return self.world.obstacle_distance(pts)

    def _point_distance(self, x: float, y: float) -> float:
        """:meth:`_point_distances` of one point (a scalar GEOS query: about 20 us on a
        512 x 512 street map's 1 625 vertices, against 60 us through the index)."""
        if self._few_vertices:
            from shapely.geometry import Point

            return float(self.world.obstacle_region.distance(Point(x, y)))
        return float(self._point_distances(np.array([x]), np.array([y]))[0])

    @cached_property
    def _vertices(self) -> int:
        """Vertices of the obstacle union (the union is made on the first use)."""
        import shapely

        return int(shapely.get_num_coordinates(self.world.obstacle_region))

    @property
    def _few_vertices(self) -> bool:
        return self._vertices <= DIRECT_VERTICES

    @property
    def _block_side(self) -> int:
        """Squares a side filled at once: :data:`BOUND_BLOCK` where a point's distance is cheap
        (few vertices), else one (a planner sampling a large map touches squares far apart)."""
        return BOUND_BLOCK if self._vertices <= BLOCK_VERTICES else 1

    def _surely_clear(self, x: float, y: float) -> bool:
        """Whether the footprint with its reference point anywhere in the square of
        ``(x, y)`` keeps ``inflate`` from every obstacle at every yaw (by the square's bound)."""
        return self._square(x, y)[2] - self._half_diagonal >= self.inflate + LOWER_SLACK

    @property
    def disc(self) -> bool:
        """Whether the robot is a disc (or a point): its validity does not depend on the yaw."""
        return self._footprint is None

    def surely_valid(self, x: float, y: float) -> bool:
        """A sufficient test: True when the footprint with its reference point at ``(x, y)``
        keeps ``inflate`` from the bounds and every obstacle at *every* yaw (by the square's
        bound, see :meth:`is_valid`); False means undecided, not invalid.

        Parameters
        ----------
        x, y : float
            Position of the reference point [m] (finite).

        Returns
        -------
        bool
            True only where :meth:`is_valid` is True for every yaw.
        """
        ix0, iy0, ix1, iy1 = self._inner
        if not (ix0 <= x <= ix1 and iy0 <= y <= iy1):
            return False
        if not self._objects:
            return True
        return self._surely_clear(x, y)

    def settled_radius(self, x: float, y: float) -> float:
        """The radius [m] about ``(x, y)`` within which the validity bounds settle every
        position (valid at every yaw, as :meth:`surely_valid`); 0 when they settle none.

        Parameters
        ----------
        x, y : float
            A position [m] (finite).

        Returns
        -------
        float
            The radius [m], >= 0: the distance to the nearer of the inner box's sides (the
            positions whose footprint keeps the bounds at every yaw) and the rim of the disc
            about the square's centre that keeps the margin.
        """
        ix0, iy0, ix1, iy1 = self._inner
        r = min(x - ix0, ix1 - x, y - iy0, iy1 - y)
        if r <= 0:
            return 0.0
        if not self._objects:
            return r
        cx, cy, d = self._square(x, y)
        r = min(r, d - self.inflate - LOWER_SLACK - math.hypot(x - cx, y - cy))
        return r if r > 0 else 0.0

    def unsettled(self, x1: float, y1: float, x2: float, y2: float, n: int) -> list[int]:
        """Of the positions ``p_i = p1 + (p2 - p1) * (i / n)``, ``0 < i < n``, those that the
        validity bounds do not settle (:meth:`surely_valid`, extended to the disc about
        each square's centre that keeps the margin): every other one is valid at every yaw.

        A motion check then tests only the returned indices exactly. In open space this is a
        few bound lookups per motion, however many states the motion has.

        Parameters
        ----------
        x1, y1, x2, y2 : float
            The segment's ends [m] (finite).
        n : int
            Number of intervals (>= 1).

        Returns
        -------
        list of int
            Increasing indices in ``[1, n - 1]``.
        """
        if not self._objects:
            return [
                i for i in range(1, n) if not self.surely_valid(*self._at(x1, y1, x2, y2, i, n))
            ]
        ix0, iy0, ix1, iy1 = self._inner
        dx, dy = x2 - x1, y2 - y1
        aa = dx * dx + dy * dy
        need = self.inflate + LOWER_SLACK
        rest = []
        i = 1
        while i < n:
            t = i / n
            x, y = x1 + dx * t, y1 + dy * t
            cx, cy, d = self._square(x, y)
            r = d - need
            ex, ey = x - cx, y - cy
            if r <= 0 or ex * ex + ey * ey > r * r or not (ix0 <= x <= ix1 and iy0 <= y <= iy1):
                rest.append(i)
                i += 1
                continue
            # the last index whose position is still in the disc: the larger root in t of
            # |p1 + t (p2 - p1) - c| = r, then stepped back until the index is in the disc and
            # the inner box (both convex: every index in between is then in them too)
            fx, fy = x1 - cx, y1 - cy
            b = dx * fx + dy * fy
            disc = b * b - aa * (fx * fx + fy * fy - r * r)
            t_out = (-b + math.sqrt(max(disc, 0.0))) / aa if aa > 0 else 1.0
            j = min(n - 1, max(i, int(t_out * n)))
            while j > i:
                x, y = x1 + dx * (j / n), y1 + dy * (j / n)
                ex, ey = x - cx, y - cy
                if ex * ex + ey * ey <= r * r and ix0 <= x <= ix1 and iy0 <= y <= iy1:
                    break
                j -= 1
            i = j + 1
        return rest

    @staticmethod
    def _at(x1: float, y1: float, x2: float, y2: float, i: int, n: int) -> tuple[float, float]:
        """Position ``i / n`` of the way from ``(x1, y1)`` to ``(x2, y2)``."""
        return x1 + (x2 - x1) * (i / n), y1 + (y2 - y1) * (i / n)

    def _narrow_phase(self, o1, o2, data) -> bool:
        """Collide callback: exact distance to an obstacle whose AABB meets the proxy's."""
        obstacle = o1 if o2.getNodeType() == self._proxy_type else o2
        self._place_robot()
        d = self._fcl.distance(self._robot, obstacle, self._plain_request)
        if d - self._pad < self.inflate:
            data.done = True
        return data.done

    def clearances(self, poses: np.ndarray) -> np.ndarray:
        """Signed clearance of the footprint at many poses.

        Parameters
        ----------
        poses : numpy.ndarray
            ``(N, 3)`` poses ``(x [m], y [m], yaw [rad])``; ``(N, 2)`` positions are accepted
            for disc and point robots (yaw 0).

        Returns
        -------
        numpy.ndarray
            ``(N,)`` signed distances [m], as :meth:`distance`.

        Raises
        ------
        RoutingError
            When ``poses`` is not an ``(N, 3)`` (or ``(N, 2)``) array of finite numbers.
        """
        P = np.asarray(poses, dtype=float)
        if P.ndim == 1 and P.shape[0] in (2, 3):
            P = P[None]
        if P.ndim != 2 or P.shape[1] not in (2, 3):
            raise RoutingError(f"poses must be an (N, 3) array of (x, y, yaw); got shape {P.shape}")
        if P.shape[1] == 2:
            if self._footprint is not None:
                raise RoutingError("poses must be (N, 3) with yaw for a polygon footprint")
            P = np.column_stack([P, np.zeros(len(P))])
        if not np.all(np.isfinite(P)):
            raise RoutingError("poses contain NaN or infinite values")
        return np.array([self.distance(x, y, t) for x, y, t in P.tolist()], dtype=float)


def shared_checker(world: World, inflate: float) -> FootprintChecker:
    """The :class:`FootprintChecker` of ``world``'s map and robot at ``inflate`` [m], built once
    per map (:meth:`~hybridplan.world.model.World.memo`: every query of a
    :class:`~hybridplan.planner.Planner` reuses its FCL objects and validity bounds)."""
    key = ("footprint-checker", float(inflate))
    return world.memo(key, lambda: FootprintChecker(world, inflate=inflate))
