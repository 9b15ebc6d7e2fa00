"""Collision-free joint paths for one boom among the others: OMPL's RRT-Connect.

The planning problem: boom i's 7 actuator coordinates (the cylinders' lengths and the motor's
angle, m|rad: the space in which the rig runs each leg of a plan as a synchronised move, so that
a straight motion here is the rig's), its joints within their limits; a state
is valid when boom i there keeps at least stop + MARGIN from every other boom (held where it is
and where its move in progress goes) and from the carrier body, and tunnel_stop + TUNNEL_MARGIN
from the tunnel, each margin lowered to what the start and the goal keep (never below the bare stop
distance: a contour hole's pose has the feed a few cm inside the tunnel margin; nor below the
start's own for a start already inside a stop zone: a boom may move away)
(jumboctl.boom.geometry.CarrierGeometry.path_distances, the compiled query); the
motion between states is checked at a resolution of 0.5 % of the space's extent (OMPL's
discrete motion validator). Planner: RRT-Connect (Kuffner & LaValle, ICRA 2000), from OMPL
(Sucan, Moll & Kavraki, IEEE RAM 2012; its Python bindings, PyPI ``ompl``), then OMPL's path
simplifier (shortcutting); of ``attempts`` runs the shortest chain is kept (`path_cost`; the
first solutions of RRT-Connect vary). The result is checked again by the caller with path_clear
before the move starts (jumboctl.rig.CarrierRig.move_joints).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from jumboctl.boom._cylinders import actuators_to_joints_nb, joints_to_actuators_nb

if TYPE_CHECKING:
    from jumboctl.rig._carrier_rig import CarrierRig

MARGIN = 0.05  #: m kept beyond the boom-boom and boom-carrier stop distance by a planned path [E]
#: m kept beyond the tunnel stop distance by a planned path: a synchronised move near the wall
#: deviates up to about 5 cm from its straight actuator-space line (the joints' tracking
#: errors, measured in the two-boom round with the feed roll) [E]
TUNNEL_MARGIN = 0.10


@dataclass(frozen=True)
class PlanResult:
    """A planned joint path (k, 7) from start to goal, or None with the reason."""

    path: NDArray[np.float64] | None
    method: str
    reason: str = ""
    planning_time_s: float = 0.0


def plan_path(
    rig: CarrierRig, i: int, q_start: NDArray[np.float64], q_goal: NDArray[np.float64],
    *, time_limit: float = 2.0, seed: int = 1, margin: float = MARGIN,
    tunnel_margin: float = TUNNEL_MARGIN, attempts: int = 6,
) -> PlanResult:  # fmt: skip
    """A collision-free joint path of boom i from q_start to q_goal (module docstring)."""
    import time

    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed)
    geo = rig.geometry
    prox = rig.carrier.proximity
    stop = prox.stop_distance_m + margin
    t_stop = prox.tunnel_stop_distance_m + tunnel_margin
    others = rig._others(i)
    travel = float(rig.programs[i].travel_meas)
    boom = rig.programs[i].layout.boom
    lo, hi = boom.params.lo, boom.params.hi
    buf = np.empty((1, 7))

    def dist_q(q: NDArray[np.float64]) -> tuple[float, float]:
        buf[0] = q
        d_b = d_t = np.inf
        for qs in others:
            d = geo.path_distances(i, buf, qs, travel)
            d_b, d_t = min(d_b, float(d[0, 0])), min(d_t, float(d[0, 1]))
        return d_b, d_t

    # the thresholds: the stop distances + margin, lowered to what the start and the goal
    # keep (1 mm less) but not below the bare stop distances (a contour hole's pose keeps the
    # feed a few cm inside the tunnel margin: planning to it must still be possible), nor,
    # for a start already closer than those, below the start's own (a boom may move away)
    (s_b, s_t), (g_b, g_t) = dist_q(q_start), dist_q(q_goal)
    if g_b < stop - margin or g_t < t_stop - tunnel_margin:
        return PlanResult(None, "ompl.RRTConnect", "the goal pose is inside a stop zone")
    lim_b = min(stop, max(min(stop - margin, s_b - 1e-3), min(s_b, g_b) - 1e-3))
    lim_t = min(t_stop, max(min(t_stop - tunnel_margin, s_t - 1e-3), min(s_t, g_t) - 1e-3))

    def valid_q(q: NDArray[np.float64]) -> bool:
        buf[0] = q
        for qs in others:
            d = geo.path_distances(i, buf, qs, travel)
            if d[0, 0] < lim_b or d[0, 1] < lim_t:
                return False
        return True

    # the planning space: the actuator coordinates (the rig runs each leg as a synchronised
    # move, straight in actuator space: OMPL's straight motions are then the rig's)
    lay = rig.programs[i].layout
    cyl = lay.cyl
    s_lo, s_hi = lay.s_min[:7], lay.s_max[:7]
    s_start = np.clip(joints_to_actuators_nb(np.clip(q_start, lo, hi), cyl), s_lo, s_hi)
    s_goal = joints_to_actuators_nb(np.asarray(q_goal, dtype=float), cyl)
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for k in range(7):
        bounds.setLow(k, float(min(s_lo[k], s_goal[k])))
        bounds.setHigh(k, float(max(s_hi[k], s_goal[k])))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    s_arr = np.empty(7)
    guess = np.asarray(q_goal, dtype=float).copy()

    def joints_of(st: object) -> NDArray[np.float64] | None:
        for k in range(7):
            s_arr[k] = st[k]  # type: ignore[index]
        q = actuators_to_joints_nb(s_arr, cyl, guess)
        if np.max(np.abs(joints_to_actuators_nb(q, cyl) - s_arr)) > 1e-6:
            return None  # lengths the rear arm cannot take
        if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
            return None
        return q

    def valid(st: object) -> bool:
        q = joints_of(st)
        return q is not None and valid_q(q)

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.005)
    start = space.allocState()
    goal = space.allocState()
    for k in range(7):
        start[k] = float(s_start[k])
        goal[k] = float(s_goal[k])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(si))
    w0 = time.perf_counter()
    best: NDArray[np.float64] | None = None
    best_cost = np.inf
    for _attempt in range(attempts):  # RRT-Connect's first solutions vary: keep the shortest
        ss.clear()
        if not ss.solve(time_limit / attempts) or not ss.haveExactSolutionPath():
            continue
        ss.simplifySolution()
        pts = np.array([joints_of(st) for st in ss.getSolutionPath().getStates()])
        pts[0] = q_start
        pts[-1] = q_goal
        cost = path_cost(pts)
        if cost < best_cost:
            best, best_cost = pts, cost
    w = time.perf_counter() - w0
    if best is None:
        return PlanResult(None, "ompl.RRTConnect", f"no exact solution within {time_limit:g} s", w)
    return PlanResult(best, "ompl.RRTConnect", "", w)


def path_cost(path: NDArray[np.float64]) -> float:
    """A synchronised chain's length: the sum over legs of the largest joint change (rad|m;
    a sync move's time grows with its slowest joint's travel)."""
    return float(np.abs(np.diff(path, axis=0)).max(axis=1).sum())
