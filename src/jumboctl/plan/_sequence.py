"""Hole sequencing: the drilling order that minimises the boom's positioning time.

Cost of a move from hole i to hole j (jumbo_domain.md §5): the planned time of the rig's
synchronised move between the IK solutions q_i and q_j, as the rig program plans it
(jumboctl.rig._program, 'sync' mode). Every actuator k moves |Δx_k| = |s_k(q_j) − s_k(q_i)| /
ratio_k (s = jumboctl.boom.joints_to_actuators; x the piston coordinate of the rig layout) on
the seed's three-phase profile (jumboctl.control.profile: accelerate at a_max to v_max, steady,
decelerate to the creep speed, creep over the creep distance, stop) with its drive's v_max,
a_max, v_creep, creep_distance and tolerance; the move lasts as long as the slowest profile,
stretched so the peak flows fit the pump's flow budget,

    T = max( max_k T_k,  Σ_k A_k·v_max,k·T_k / Q_budget )      (A_k: chamber area filled)

plus the settle time. `move_time` is the readable reference (ThreePhaseProfile objects);
`travel_time_matrix` the compiled path; a test holds them equal, and another holds them equal
to the plan of a real rig move.

Constraints: every hole has a precedence rank (default: cut and relief 0, stoping and lifters 1,
contour 2 — "cut first, contour last"; or the plan's own `order`). The order is an open path
from the boom's start pose; a move to a lower rank costs a penalty M larger than any feasible
path, so an optimal order never breaks the ranks. Solvers: 'lkh' (LKH-3 through elkai, on the
asymmetric matrix in milliseconds, the start as the depot with free return), 'nearest'
(nearest neighbour within the ranks), 'rows' (row by row: rank, then rows of ``row_height`` m
from the top, alternating direction), 'plan' (the plan's order).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numba import njit

from jumboctl.boom import (
    Boom,
    BoomMount,
    RigPose,
    UnreachableError,
    cylinder_params,
    frames,
    ik,
    joints_to_actuators_nb,
    transform_holes,
    tunnel_to_base,
)
from jumboctl.errors import ParameterError
from jumboctl.plan._model import TYPE_RANK, DrillPlan

Method = Literal["lkh", "nearest", "rows", "plan"]
METHODS: tuple[str, ...] = ("lkh", "nearest", "rows", "plan")
Precedence = Literal["types", "plan", "none"]


@dataclass(frozen=True)
class MotionLimits:
    """Move planning data of the 7 boom actuators (piston coordinates, SI): v_max, a_max,
    creep speed fraction, creep distance, tolerance, ratio, chamber areas for extending /
    retracting (m³ per m, or per rad for the motor), the pump flow budget (m³/s) and the settle
    time (s)."""

    names: tuple[str, ...]
    v_max: np.ndarray
    a_max: np.ndarray
    ratio: np.ndarray
    v_creep: np.ndarray = field(default_factory=lambda: np.zeros(7))
    creep_distance: np.ndarray = field(default_factory=lambda: np.zeros(7))
    tolerance: np.ndarray = field(default_factory=lambda: np.full(7, 1e-3))
    area_out: np.ndarray = field(default_factory=lambda: np.zeros(7))
    area_in: np.ndarray = field(default_factory=lambda: np.zeros(7))
    q_budget: float = 0.0
    settle: float = 0.0

    @staticmethod
    def from_rig(cfg: object | None = None) -> MotionLimits:
        """Planning data of a rig data set (default: the packaged rig), boom actuators only;
        the same numbers the rig program plans its moves with."""
        from jumboctl.hydraulics import load_pump
        from jumboctl.rig import load_rig, rig_layout

        c: Any = load_rig("default")[0] if cfg is None else cfg
        lay = rig_layout(c)
        idx = [i for i, a in enumerate(c.actuators) if a.name != "drill_travel"][:7]
        acts = [c.actuators[i] for i in idx]
        a_out, a_in = [], []
        for i in idx:
            hp = lay.params[i]
            if hp.is_motor:
                a = hp.motor.displacement / (2.0 * math.pi)
                a_out.append(a)
                a_in.append(a)
            else:
                a1 = math.pi * hp.cylinder.bore**2 / 4.0
                a_out.append(a1)
                a_in.append(a1 - math.pi * hp.cylinder.rod**2 / 4.0)
        pump = load_pump(c.pump.set)
        mot = pump.motor
        q_max = pump.pump.displacement * pump.inverter.f_max / mot.pole_pairs * (1 - mot.slip)
        return MotionLimits(
            names=tuple(a.name for a in acts),
            v_max=np.array([a.drive.v_max for a in acts], dtype=float),
            a_max=np.array([a.drive.a_max for a in acts], dtype=float),
            ratio=np.array([a.ratio for a in acts], dtype=float),
            v_creep=np.array([a.drive.v_creep for a in acts], dtype=float),
            creep_distance=np.array([a.drive.creep_distance for a in acts], dtype=float),
            tolerance=np.array([a.drive.tolerance for a in acts], dtype=float),
            area_out=np.array(a_out),
            area_in=np.array(a_in),
            q_budget=float(c.motion.flow_share * q_max),
            settle=float(c.motion.settle_time),
        )


@dataclass(frozen=True)
class Targets:
    """Holes of a plan in the boom base frame with their IK solutions.

    index: plan hole indices that are reachable (rows of q); skipped: {hole id: reason}.
    """

    plan: DrillPlan
    boom: Boom
    collars: np.ndarray
    directions: np.ndarray
    q: np.ndarray
    index: np.ndarray
    skipped: dict[str, str] = field(default_factory=dict)


def default_pose(boom: Boom, standoff: float = 7.5) -> tuple[RigPose, BoomMount]:
    """Rig on the tunnel axis with the boom pivot ``standoff`` (m) behind the face."""
    return RigPose(x=-standoff), BoomMount.for_boom(boom)


def plan_targets(
    plan: DrillPlan,
    boom: Boom,
    pose: RigPose | None = None,
    mount: BoomMount | None = None,
    q_start: np.ndarray | None = None,
    envelope: RigEnvelope | None = None,
    tunnel_clearance: Callable[[np.ndarray], float] | None = None,
    clear_m: float = 0.3,
    inward: np.ndarray | None = None,
) -> Targets:
    """Transform the plan into the boom base frame and solve IK per hole (warm-started along
    the plan order); an unreachable hole is recorded in `skipped` with its reason. With an
    `envelope` (`rig_envelope`) the IK runs inside the rig's software limits, and a solution
    that still leaves them (coupled rear-arm cylinders) is skipped with that reason.

    Feed roll (``tunnel_clearance``: q -> the clearance, m, of the boom's parts that the roll
    moves, e.g. boom and cradle against the tunnel wall; ``inward`` (n_holes, 3): per hole the
    direction toward the tunnel's inside, tunnel frame): the IK leaves the redundancy at the
    warm start's roll, which for roof and upper-wall holes puts the boom head (the wrist, a_f
    from the feed axis along the cradle's z_6) between the feed and the wall. Real rigs roll
    the feed there so that the boom lies inside the feed, toward the tunnel axis (the feed
    rotation's purpose on face-drilling booms: the contour drilled with the boom inside the
    feed). Where the clearance of the first solution is below ``clear_m``, the IK is solved for
    feed rolls every 15 deg over the joint's range less 30 deg at each end (near its end stops
    the packaged rotation motor faults on a move's overshoot) (`ik(feed_roll=...)`, inside the
    envelope)
    and the roll whose z_6 points most along ``inward`` is taken, at the preferred or the
    longest feed extension (the second redundant joint: a longer extension puts the wrist
    further back, where a perimeter hole's look-out has brought the feed axis further inside),
    whichever is clearer; the first solution stays if neither is clearer than it.
    """
    if envelope is not None:
        boom = envelope.boom
    p0, m0 = default_pose(boom)
    T = tunnel_to_base(pose or p0, mount or m0)
    collars, dirs = transform_holes(T, plan.collars(), plan.directions())
    qs, idx, skipped = [], [], {}
    warm = None if q_start is None else np.asarray(q_start, dtype=float)
    for i, h in enumerate(plan.holes):
        try:
            res = ik(boom, collars[i], dirs[i], q0=warm)
        except UnreachableError as exc:
            skipped[h.hole_id] = exc.reason
            continue
        if envelope is not None and not envelope.feasible(res.q):
            skipped[h.hole_id] = "hole unreachable: IK solution outside the rig's software limits"
            continue
        q = res.q
        if tunnel_clearance is not None and inward is not None:
            q = _roll_for_clearance(boom, collars[i], dirs[i], q, tunnel_clearance, clear_m,
                                    envelope, T[:3, :3] @ inward[i])  # fmt: skip
        qs.append(q)
        idx.append(i)
        warm = q
    q = np.array(qs) if qs else np.zeros((0, 7))
    return Targets(plan, boom, collars, dirs, q, np.array(idx, dtype=np.int64), skipped)


ROLL_STEP_DEG = 15.0  # candidate feed rolls, deg apart
ROLL_LIMIT_MARGIN_DEG = 30.0  # candidates kept this far inside the feed rotation's range


def _roll_for_clearance(
    boom: Boom, collar: np.ndarray, direction: np.ndarray, q: np.ndarray,
    clearance: Callable[[np.ndarray], float], clear_m: float, envelope: RigEnvelope | None,
    inward: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """The feed-roll choice of `plan_targets` for one hole (its docstring)."""
    c0 = clearance(q)
    if c0 >= clear_m:
        return q
    lo = math.degrees(boom.lo[3]) + ROLL_LIMIT_MARGIN_DEG
    hi = math.degrees(boom.hi[3]) - ROLL_LIMIT_MARGIN_DEG
    rolls = np.arange(math.ceil(lo / ROLL_STEP_DEG), math.floor(hi / ROLL_STEP_DEG) + 1)
    best_a, best_r = -math.inf, None
    for r in rolls * math.radians(ROLL_STEP_DEG):
        try:
            res = ik(boom, collar, direction, feed_roll=float(r))
        except UnreachableError:
            continue
        if envelope is not None and not envelope.feasible(res.q):
            continue
        a = float(frames(boom, res.q)[6, :3, 2] @ inward)  # boom head's side of the feed
        if a > best_a:
            best_a, best_r = a, res.q
    if best_r is None:
        return q
    best, best_c = best_r, clearance(best_r)
    try:  # the second redundant joint: the longest feed extension
        res = ik(boom, collar, direction, feed_roll=float(best_r[3]),
                 feed_extension=float(boom.hi[6]))  # fmt: skip
        if envelope is None or envelope.feasible(res.q):
            c = clearance(res.q)
            if c > best_c:
                best, best_c = res.q, c
    except UnreachableError:
        pass
    return best if best_c > c0 else q


@njit(cache=True)
def _profile_time_nb(s: float, v: float, a: float, vc_f: float, cd0: float, tol0: float) -> float:
    """Duration (s) of the rig's three-phase profile over |distance| s (compiled)."""
    if s <= 1e-6:
        return 0.0
    vc = vc_f * v
    cd = min(cd0, s)
    tol = min(0.5 * tol0, 0.5 * cd)
    d = a
    if vc > 0.0:
        s_stop = tol
        a_stop = vc * vc / (2.0 * s_stop)
    else:
        s_stop = 0.0
        a_stop = d
    s_main = s - cd
    if s_main >= vc * vc / (2.0 * a):
        vp = math.sqrt((s_main + vc * vc / (2.0 * d)) / (1.0 / (2.0 * a) + 1.0 / (2.0 * d)))
        vp = min(v, max(vp, vc))
        s_acc = vp * vp / (2.0 * a)
        s_dec = (vp * vp - vc * vc) / (2.0 * d)
        s_st = max(s_main - s_acc - s_dec, 0.0)
        t = vp / a + (s_st / vp if vp > 0.0 else 0.0) + (vp - vc) / d
        if vc > 0.0:
            t += (cd - s_stop) / vc + vc / a_stop
        return t
    if s >= vc * vc / (2.0 * a) + s_stop:
        return vc / a + (s - vc * vc / (2.0 * a) - s_stop) / vc + vc / a_stop
    vp = math.sqrt(s / (1.0 / (2.0 * a) + 1.0 / (2.0 * a_stop)))
    return vp / a + vp / a_stop


@njit(cache=True)
def _time_matrix_nb(
    X: np.ndarray, v: np.ndarray, a: np.ndarray, vc: np.ndarray, cd: np.ndarray,
    tol: np.ndarray, a_out: np.ndarray, a_in: np.ndarray, q_budget: float, settle: float,
) -> np.ndarray:  # pragma: no cover - compiled  # fmt: skip
    n, m = X.shape
    out = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            t = 0.0
            qt = 0.0
            for k in range(m):
                dist = X[j, k] - X[i, k]
                if abs(dist) <= 1e-6:
                    continue
                tk = _profile_time_nb(abs(dist), v[k], a[k], vc[k], cd[k], tol[k])
                t = max(t, tk)
                qt += (a_out[k] if dist > 0.0 else a_in[k]) * v[k] * tk
            if t > 0.0 and q_budget > 0.0:
                t = max(t, qt / q_budget)
            out[i, j] = t + settle
    return out


def move_time(dx: np.ndarray, limits: MotionLimits) -> float:
    """Reference: planned duration (s) of a synchronised move by piston distances dx, from
    ThreePhaseProfile objects and the flow-budget stretch (module docstring)."""
    from jumboctl.control import ThreePhaseProfile

    L = limits
    t = 0.0
    qt = 0.0
    for k, dist in enumerate(np.asarray(dx, dtype=float)):
        if abs(dist) <= 1e-6:
            continue
        prof = ThreePhaseProfile(
            distance=float(dist), v_max=float(L.v_max[k]), a_max=float(L.a_max[k]),
            v_creep=float(L.v_creep[k] * L.v_max[k]),
            creep_distance=min(float(L.creep_distance[k]), abs(float(dist))),
            tolerance=None if L.v_creep[k] == 0 else min(
                0.5 * float(L.tolerance[k]),
                0.5 * min(float(L.creep_distance[k]), abs(float(dist))),
            ),
        )  # fmt: skip
        t = max(t, prof.duration)
        qt += (L.area_out[k] if dist > 0 else L.area_in[k]) * L.v_max[k] * prof.duration
    if t > 0.0 and L.q_budget > 0.0:
        t = max(t, qt / L.q_budget)
    return t + L.settle if t > 0.0 else 0.0


def piston_coords(boom: Boom, q: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """Piston coordinates x = s/ratio (n, 7) of joint rows q (offsets s0 cancel in Δx)."""
    cyl = cylinder_params(boom)
    S = np.array([joints_to_actuators_nb(np.ascontiguousarray(qi), cyl) for qi in q])
    return S / limits.ratio if len(S) else np.zeros((0, 7))


def travel_time_matrix(X: np.ndarray, limits: MotionLimits) -> np.ndarray:
    """Move times t_ij (s) between rows of piston coordinates X (n, 7) (compiled path)."""
    L = limits
    return _time_matrix_nb(
        np.ascontiguousarray(X, dtype=float), L.v_max, L.a_max, L.v_creep, L.creep_distance,
        L.tolerance, L.area_out, L.area_in, float(L.q_budget), float(L.settle),
    )  # fmt: skip


@dataclass(frozen=True)
class Sequence:
    """An order of the reachable holes: plan hole indices, per-move and total times (s)."""

    method: str
    order: np.ndarray
    move_times: np.ndarray
    total_time: float
    ranks: np.ndarray

    def hole_ids(self, plan: DrillPlan) -> list[str]:
        """Hole ids in drilling order."""
        return [plan.holes[i].hole_id for i in self.order]

    def summary(self, plan: DrillPlan) -> dict[str, object]:
        """JSON-able record."""
        return {
            "method": self.method,
            "holes": len(self.order),
            "total_positioning_s": round(self.total_time, 3),
            "mean_move_s": round(float(self.move_times.mean()), 3) if len(self.order) else None,
            "order": self.hole_ids(plan),
        }


def ranks_of(plan: DrillPlan, index: np.ndarray, precedence: Precedence = "types") -> np.ndarray:
    """Precedence rank per target (module docstring)."""
    if precedence == "none":
        return np.zeros(len(index), dtype=np.int64)
    if precedence == "plan":
        return np.array(
            [plan.holes[i].order if plan.holes[i].order is not None else 10**6 for i in index],
            dtype=np.int64,
        )
    if precedence != "types":
        raise ParameterError("precedence", precedence, "types | plan | none")
    return np.array([TYPE_RANK[plan.holes[i].hole_type] for i in index], dtype=np.int64)


def _path_cost(C: np.ndarray, start: np.ndarray, path: list[int]) -> tuple[np.ndarray, float]:
    if not path:
        return np.zeros(0), 0.0
    mt = np.empty(len(path))
    mt[0] = start[path[0]]
    for k in range(1, len(path)):
        mt[k] = C[path[k - 1], path[k]]
    return mt, float(mt.sum())


def _nearest(C: np.ndarray, start: np.ndarray, ranks: np.ndarray) -> list[int]:
    n = len(ranks)
    left = set(range(n))
    path: list[int] = []
    cur_cost = start.copy()
    while left:
        r = min(ranks[i] for i in left)
        cands = [i for i in left if ranks[i] == r]
        j = min(cands, key=lambda i: (cur_cost[i], i))
        path.append(j)
        left.remove(j)
        cur_cost = C[j]
    return path


def _rows(plan: DrillPlan, index: np.ndarray, ranks: np.ndarray, row_height: float) -> list[int]:
    z = np.array([plan.holes[i].collar[2] for i in index])
    y = np.array([plan.holes[i].collar[1] for i in index])
    path: list[int] = []
    for r in sorted(set(ranks.tolist())):
        sel = np.nonzero(ranks == r)[0]
        rows = np.floor((z[sel].max() - z[sel]) / row_height + 1e-9).astype(int)
        for k, row in enumerate(sorted(set(rows.tolist()))):
            members = sel[rows == row]
            members = members[np.argsort(y[members] * (1 if k % 2 == 0 else -1))]
            path.extend(int(m) for m in members)
    return path


def _lkh(C: np.ndarray, start: np.ndarray, ranks: np.ndarray, runs: int) -> list[int]:
    import elkai

    n = len(ranks)
    if n == 1:
        return [0]
    if n == 2:
        a = float(start[0] + C[0, 1]) if ranks[0] <= ranks[1] else math.inf
        b = float(start[1] + C[1, 0]) if ranks[1] <= ranks[0] else math.inf
        return [0, 1] if a <= b else [1, 0]
    # integer costs in ms, coarser only where a big plan would overflow LKH: its costs times
    # its internal precision (100) must fit a 32-bit int, and the rank penalty is
    # (max cost) x (n + 1); so the largest entry is kept below 1e7
    top = float(C.max(initial=0.0) + start.max(initial=0.0))
    scale = min(1000.0, 1.0e7 / max(top * (n + 2), 1e-9))
    ms = np.rint(scale * C).astype(np.int64)
    m0 = np.rint(scale * start).astype(np.int64)
    big = int(ms.max(initial=0) + m0.max(initial=0)) * (n + 1) + 1
    M = np.zeros((n + 1, n + 1), dtype=np.int64)
    M[0, 1:] = m0 + big * (ranks > ranks.min())  # start at the lowest rank
    M[1:, 1:] = ms + big * (ranks[None, :] < ranks[:, None])
    M[1:, 0] = 0  # free return to the depot: an open path
    np.fill_diagonal(M, 0)
    tour = elkai.DistanceMatrix(M.tolist()).solve_tsp(runs=runs)[:-1]  # closed: drop the repeat
    k = tour.index(0)
    return [i - 1 for i in tour[k + 1 :] + tour[:k]]


def sequence(
    targets: Targets,
    limits: MotionLimits,
    method: Method = "lkh",
    *,
    precedence: Precedence = "types",
    q_start: np.ndarray | None = None,
    row_height: float = 0.6,
    runs: int = 4,
) -> Sequence:
    """Order the reachable holes (module docstring); q_start: the boom's pose before the first
    move (default: the first target's own pose, i.e. no approach cost)."""
    if method not in METHODS:
        raise ParameterError("method", method, " | ".join(METHODS))
    boom_x = targets.q
    n = len(boom_x)
    ranks = ranks_of(targets.plan, targets.index, precedence)
    if n == 0:
        return Sequence(method, np.zeros(0, dtype=np.int64), np.zeros(0), 0.0, ranks)
    boom = targets.boom
    X = piston_coords(boom, boom_x, limits)
    C = travel_time_matrix(X, limits)
    if q_start is None:
        start = np.zeros(n)
    else:
        x0 = piston_coords(boom, np.asarray(q_start, dtype=float)[None, :], limits)[0]
        start = travel_time_matrix(np.vstack([x0, X]), limits)[0, 1:]
    if method == "nearest":
        path = _nearest(C, start, ranks)
    elif method == "rows":
        path = _rows(targets.plan, targets.index, ranks, row_height)
    elif method == "plan":
        path = sorted(range(n), key=lambda i: (ranks[i], i))
    else:
        path = _lkh(C, start, ranks, runs)
    mt, total = _path_cost(C, start, path)
    order = targets.index[np.array(path, dtype=np.int64)]
    return Sequence(method, order, mt, total, ranks[np.array(path, dtype=np.int64)])


@dataclass(frozen=True)
class RigEnvelope:
    """The rig's software limits on the boom actuators (piston coordinates, m | rad), as the
    rig program sets them: x_lo = (s_min − s0)/ratio + soft_margin, x_hi likewise
    (jumboctl.rig._program); `boom` has its joint limits narrowed so that each joint alone
    stays inside them (from the preferred pose, by bisection)."""

    boom: Boom
    s0: np.ndarray
    ratio: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray

    def feasible(self, q: np.ndarray) -> bool:
        """True if every boom actuator of joints q lies inside the software limits."""
        s = joints_to_actuators_nb(np.ascontiguousarray(q, dtype=float), cylinder_params(self.boom))
        x = (s - self.s0) / self.ratio
        return bool(np.all(x >= self.x_lo - 1e-12) and np.all(x <= self.x_hi + 1e-12))


def rig_envelope(cfg: object | None = None, margin: float = 1e-3) -> RigEnvelope:
    """The software-limit envelope of a rig data set (default: the packaged rig); ``margin``
    (m | rad, piston coordinates) more inside for the IK."""
    from jumboctl.rig import load_rig, rig_layout

    c: Any = load_rig("default")[0] if cfg is None else cfg
    lay = rig_layout(c)
    idx = [i for i, a in enumerate(c.actuators) if a.name != "drill_travel"][:7]
    s0 = lay.s0[idx]
    ratio = lay.ratio[idx]
    sm = np.array([c.actuators[i].drive.soft_margin for i in idx])
    x_lo = (lay.s_min[idx] - s0) / ratio + sm
    x_hi = (lay.s_max[idx] - s0) / ratio - sm
    base = lay.boom
    inner = RigEnvelope(base, s0, ratio, x_lo + margin, x_hi - margin)
    lo, hi = base.lo.copy(), base.hi.copy()
    for j in range(7):
        for side, lim in ((0, base.lo[j]), (1, base.hi[j])):
            q = base.pref.copy()
            q[j] = lim
            if inner.feasible(q):
                continue
            a, b = float(base.pref[j]), float(lim)  # a feasible, b not
            for _ in range(50):
                m = 0.5 * (a + b)
                q[j] = m
                if inner.feasible(q):
                    a = m
                else:
                    b = m
            (lo if side == 0 else hi)[j] = a
    for arr in (lo, hi):
        arr.setflags(write=False)
    narrowed = Boom(spec=base.spec, params=base.params._replace(lo=lo, hi=hi),
                    source=f"{base.source} (rig software limits)")  # fmt: skip
    return RigEnvelope(narrowed, s0, ratio, x_lo, x_hi)
