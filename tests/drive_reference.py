"""The pure-pursuit loop as it was before it ran on Python floats (NumPy on 2-vectors and
windows at every step), kept as the reference that the faster loop must reproduce float for
float. Only the loop is copied (nearest sample, look-ahead search, distance left, speed, the
regulated look-ahead's formulas, steering, the bicycle step, the stop at a cusp); the data
it works on (``DriveSetup``, ``GearReference``) is the library's. :func:`track_reference`
is :func:`hybridplan.tracking.pure_pursuit.track` with this loop in place of the library's.
:func:`bezier_distance` is the drive metrics' distance to a Bezier curve as it was.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

import numpy as np

import hybridplan.tracking.pure_pursuit as pp
from hybridplan.tracking.drive import CREEP_FRACTION, MAX_STOP_STEPS, STOP_TOLERANCE
from hybridplan.tracking.lookahead import reference_curvature


def bicycle_step(pose, v, steer, dt, wheelbase):
    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    dist = v * dt
    dyaw = dist * math.tan(steer) / wheelbase
    chord = dist * float(np.sinc(dyaw / (2.0 * math.pi)))
    mid = yaw + 0.5 * dyaw
    return np.array([x + chord * math.cos(mid), y + chord * math.sin(mid), yaw + dyaw])


def ad_speed(ad, v_limit, radius_ahead, dist_left, robot):
    rho = 1.0 / robot.kappa_max
    f_curv = min(1.0, max(radius_ahead / (ad.regulation_radius * rho), ad.min_speed_fraction))
    f_appr = min(1.0, max(dist_left / (ad.approach_distance * rho), ad.approach_min_fraction))
    return v_limit * min(1.0, f_curv, f_appr)


def ad_distance(ad, speed, robot):
    lo, hi = ad.distances(robot)
    return min(hi, max(lo, abs(speed) * ad.lookahead_time))


def ad_stop_lookahead(ad, speed, dist_left, robot):
    floor = ad.stop_min_distance / robot.kappa_max
    return max(floor, min(ad_distance(ad, speed, robot), dist_left))


@dataclass
class DriveState:
    pose: np.ndarray
    poses: list = field(default_factory=list)
    vs: list = field(default_factory=list)
    steers: list = field(default_factory=list)
    steer: float = 0.0
    step: int = 0
    stop_times: list = field(default_factory=list)

    def advance(self, setup, v, steer):
        self.vs.append(float(v))
        self.steers.append(steer)
        self.pose = bicycle_step(self.pose, v, steer, setup.dt, setup.model.wheelbase)
        self.poses.append(self.pose)
        self.step += 1


def steer_command(pose, target, direction, L):
    dx, dy = target - pose[:2]
    ld = math.hypot(dx, dy)
    if ld <= 1e-9:
        return 0.0
    heading = pose[2] if direction > 0 else pose[2] + math.pi
    alpha = math.atan2(dy, dx) - heading
    cmd = math.atan(2.0 * L * math.sin(alpha) / ld)
    return cmd if direction > 0 else -cmd


def speed(setup, g, t_local, curv_ahead, left):
    robot, dt = setup.robot, setup.dt
    if setup.profile is not None:
        prof_t, prof_s = setup.profile
        t0, t1 = g.window
        tp = t0 + t_local
        s0, s1 = np.interp([tp, min(tp + dt, t1)], prof_t, prof_s)
        v = (s1 - s0) / dt
        if tp + dt > t1:
            v = max(v, CREEP_FRACTION * robot.max_speed)
    else:
        v = g.v_limit
    if setup.adaptive is not None:
        radius = 1.0 / curv_ahead if curv_ahead > 0 else math.inf
        v = min(v, ad_speed(setup.adaptive, g.v_limit, radius, left, robot))
    return v


def drive_gear(setup, state, g):
    if setup.adaptive is not None:
        return drive_gear_adaptive(setup, state, g, setup.adaptive)
    ref, K, sp = g.ref, len(g.ref), setup.spacing
    L = setup.robot.wheelbase
    goal = ref[-1]
    end_dir = ref[-1] - ref[-2] if K > 1 else np.zeros(2)
    fixed = setup.fixed_distance
    ld_nominal = fixed if fixed is not None else setup.n_ahead * sp
    n_nom = int(math.ceil(ld_nominal / sp))
    window = n_nom + 10
    near_end = max(0, K - 1 - n_nom)
    step0 = state.step
    idx = 0
    reached = False
    while state.step < setup.n_max:
        pose = state.pose
        hi = min(K, idx + window + 1)
        idx = idx + int(np.argmin(np.sum((ref[idx:hi] - pose[:2]) ** 2, axis=1)))
        if idx >= near_end and at_end(pose, goal, end_dir, setup.goal_tolerance, g.last):
            reached = True
            break
        t_local = (state.step - step0) * setup.dt
        v = speed(setup, g, t_local, 0.0, 0.0)
        if setup.fixed_distance is None:
            j = min(idx + setup.n_ahead, K - 1)
        else:
            j = first_beyond(ref, idx, pose, setup.fixed_distance)
        cmd = steer_command(pose, ref[j], g.direction, L)
        state.steer = setup.model.saturate(cmd, state.steer, setup.dt)
        state.advance(setup, g.direction * v, state.steer)
    if not reached:
        pose = state.pose
        idx += int(np.argmin(np.sum((ref[idx : min(K, idx + window + 1)] - pose[:2]) ** 2, 1)))
        reached = idx >= near_end and at_end(pose, goal, end_dir, setup.goal_tolerance, g.last)
    return reached


def distance_left(g, arc, idx, pose):
    ref, K = g.ref, len(g.ref)
    if idx >= K - 2:
        return -float(np.dot(pose[:2] - ref[-1], g.tangent()))
    d = ref[idx + 1] - ref[idx]
    along = float(np.dot(pose[:2] - ref[idx], d)) / max(float(np.linalg.norm(d)), 1e-300)
    return float(arc[-1] - arc[idx]) - along


def drive_gear_adaptive(setup, state, g, ad):
    robot, sp = setup.robot, setup.spacing
    ref, K = g.ref, len(g.ref)
    ld_max = ad.distances(robot)[1]
    ext = g.extended(ld_max + sp, sp)
    curv = reference_curvature(ref)
    n_nom = int(math.ceil(ld_max / sp))
    window = n_nom + 10
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    step0, idx = state.step, 0
    while state.step < setup.n_max:
        pose = state.pose
        hi = min(K, idx + window + 1)
        idx = idx + int(np.argmin(np.sum((ref[idx:hi] - pose[:2]) ** 2, axis=1)))
        left = distance_left(g, arc, idx, pose)
        if left <= STOP_TOLERANCE and idx >= K - 1 - n_nom:
            return (not g.last) or math.hypot(*(pose[:2] - ref[-1])) <= setup.goal_tolerance
        t_local = (state.step - step0) * setup.dt
        c_ahead = float(curv[idx : idx + n_nom + 1].max())
        v = min(speed(setup, g, t_local, c_ahead, max(left, 0.0)), left / setup.dt)
        j = first_beyond(ext, idx, pose, ad_stop_lookahead(ad, v, left, robot))
        cmd = steer_command(pose, ext[j], g.direction, robot.wheelbase)
        state.steer = setup.model.saturate(cmd, state.steer, setup.dt)
        state.advance(setup, g.direction * v, state.steer)
    return False


def first_beyond(ref, idx, pose, dist, n=64):
    for lo, hi in ((idx, min(len(ref), idx + n)), (min(len(ref), idx + n), len(ref))):
        if lo >= hi:
            continue
        far = np.flatnonzero(np.linalg.norm(ref[lo:hi] - pose[:2], axis=1) >= dist)
        if len(far):
            return lo + int(far[0])
    return len(ref) - 1


def at_end(pose, goal, end_dir, tol, last):
    if math.hypot(*(pose[:2] - goal)) < tol:
        return True
    return (not last) and float(np.dot(pose[:2] - goal, end_dir)) >= 0.0


def stop_at_cusp(setup, state, nxt):
    state.stop_times.append(state.step * setup.dt)
    pose = state.pose
    ref = nxt.ref
    if setup.adaptive is not None:
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
        hi = setup.adaptive.distances(setup.robot)[1]
        ref = nxt.extended(hi + setup.spacing, setup.spacing)
        left = distance_left(nxt, arc, 0, pose)
        ld = ad_stop_lookahead(setup.adaptive, 0.0, left, setup.robot)
    else:
        ld = setup.fixed_distance or setup.n_ahead * setup.spacing
    j = first_beyond(ref, 0, pose, ld)
    cmd = setup.model.saturate(
        steer_command(pose, ref[j], nxt.direction, setup.robot.wheelbase), 0.0, 1e9
    )
    for k in range(MAX_STOP_STEPS):
        if state.step >= setup.n_max or (k and abs(state.steer - cmd) <= 1e-9):
            break
        state.steer = setup.model.saturate(cmd, state.steer, setup.dt)
        state.advance(setup, 0.0, state.steer)


@contextlib.contextmanager
def reference_loop():
    """Within the block, :func:`hybridplan.tracking.pure_pursuit.track` drives with this
    module's loop."""
    saved = pp.drive_gear, pp.stop_at_cusp, pp.DriveState
    pp.drive_gear, pp.stop_at_cusp, pp.DriveState = drive_gear, stop_at_cusp, DriveState
    try:
        yield
    finally:
        pp.drive_gear, pp.stop_at_cusp, pp.DriveState = saved


def track_reference(*args, **kwargs):
    """:func:`hybridplan.tracking.pure_pursuit.track` with the reference loop."""
    with reference_loop():
        return pp.track(*args, **kwargs)


def bezier_candidates(P, X):
    from scipy.spatial import cKDTree

    cen = P.mean(axis=1)
    rad = np.max(np.linalg.norm(P - cen[:, None, :], axis=2), axis=1)
    on = np.vstack([P[:, 0], P[-1:, 2]])  # points of the curve
    _, k = cKDTree(on).query(X)
    ub = np.sqrt(np.sum((X - on[k]) ** 2, axis=-1))
    bound = ub * (1 + 1e-12) + 1e-12
    reach = bound + float(rad.max()) * (1 + 1e-9) + 1e-9
    lists = cKDTree(cen).query_ball_point(X, reach, return_sorted=True)
    counts = np.fromiter((len(a) for a in lists), dtype=np.intp, count=len(lists))
    mi = np.fromiter((m for a in lists for m in a), dtype=np.intp, count=int(counts.sum()))
    ni = np.repeat(np.arange(len(X)), counts)
    lb = np.linalg.norm(X[ni] - cen[mi], axis=-1) - rad[mi]
    keep = lb <= bound[ni]
    return ni[keep], mi[keep]


def bezier_distance(P, X):
    # B(t) = P0 + 2 t a + t^2 d, and g(t) = (B(t) - x).B'(t) / 2 = c3 t^3 + c2 t^2 + c1 t + c0
    a = P[:, 1] - P[:, 0]
    d = P[:, 2] - 2.0 * P[:, 1] + P[:, 0]
    c3 = np.einsum("ij,ij->i", d, d)
    c2 = 3.0 * np.einsum("ij,ij->i", a, d)
    c1a = 2.0 * np.einsum("ij,ij->i", a, a)
    tg = np.linspace(0.0, 1.0, 16 + 1)
    out = np.full(len(X), np.inf)
    NI, MI = bezier_candidates(P, X)
    step = max(1, 200_000 // (16 + 1))
    for k in range(0, len(NI), step):
        ni, mi = NI[k : k + step], MI[k : k + step]
        w = P[mi, 0] - X[ni]  # (K, 2): P0 - x
        c1 = c1a[mi] + np.einsum("kj,kj->k", w, d[mi])
        c0 = np.einsum("kj,kj->k", w, a[mi])
        # squared distance and g on the bracketing grid: (K, 17)
        am, dm = a[mi], d[mi]
        q = w[:, None, :] + 2.0 * tg[None, :, None] * am[:, None, :]
        q = q + (tg**2)[None, :, None] * dm[:, None, :]
        best = np.sum(q**2, axis=-1).min(axis=1)
        tt = tg[None, :]
        C3, C2 = c3[mi][:, None], c2[mi][:, None]
        gv = ((C3 * tt + C2) * tt + c1[:, None]) * tt + c0[:, None]
        # a local minimum of the squared distance lies where g changes sign from - to +
        pi, ji = np.nonzero((gv[:, :-1] < 0) & (gv[:, 1:] >= 0))
        if len(pi):
            C3, C2, C1, C0 = c3[mi[pi]], c2[mi[pi]], c1[pi], c0[pi]
            lo, hi = tg[ji], tg[ji + 1]
            t = 0.5 * (lo + hi)
            for _ in range(40):  # safeguarded Newton (bisection when a step leaves the bracket)
                gt = ((C3 * t + C2) * t + C1) * t + C0
                neg = gt < 0
                lo = np.where(neg, t, lo)
                hi = np.where(neg, hi, t)
                slope = (3.0 * C3 * t + 2.0 * C2) * t + C1
                with np.errstate(divide="ignore", invalid="ignore"):
                    tn = t - gt / slope
                t_new = np.where((slope > 0) & (tn > lo) & (tn < hi), tn, 0.5 * (lo + hi))
                done = np.max(np.abs(t_new - t)) < 1e-15
                t = t_new
                if done:
                    break
            r = w[pi] + 2.0 * t[:, None] * am[pi] + (t**2)[:, None] * dm[pi]
            np.minimum.at(best, pi, np.sum(r**2, axis=1))
        np.minimum.at(out, ni, best)
    return np.sqrt(out)
