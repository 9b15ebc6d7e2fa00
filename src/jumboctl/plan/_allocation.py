"""Hole allocation among the booms of one carrier: who drills which hole, in which order.

1. Reach: every boom i maps the plan into its own base frame (the rig pose and its mount,
   jumboctl.boom placement) and solves IK per hole inside its rig's software limits
   (`plan_targets` with `rig_envelope`, as the single-boom round's prepare step does). A hole
   no boom reaches is `unreachable`.
2. Times (s): the service time of a hole is the drilling model's estimate (`drill_estimate`:
   collaring, drilling and retract at the mean penetration rate of jumboctl.plan._drilling, no
   fractured zone); the travel time between two holes is boom i's planned synchronised move
   (`travel_time_matrix`: the rig program's three-phase profile durations, flow-budget stretch
   and settle time) from the boom's park pose to the first hole and between holes.
3. Keep-apart rule (the design, applied again at run time by the carrier round), from the
   geometric model rather than a fixed distance on the face: two booms never stand at once
   at poses whose capsules (jumboctl.boom.geometry: boom, cradle, feed beam, rock drill, at
   the IK solutions) come closer than the carrier's stop distance + 0.1 m, each rock drill
   taken anywhere on its feed (swept over its whole travel, as it moves while it drills)
   (`pose_conflicts`; closer, the rig would refuse the move or stop a boom). Two feeds side
   by side 0.38 m apart (CUT01/CUT02 of the example plan) clash; CUT09 and the relief holes,
   1.2 m apart, do not: the cut is no longer one serial resource. The former rule, collars
   closer than ``separation`` m on the face (`carrier_separation`: 2·feed radius + slow-down
   distance, 1.24 m, which put every cut and relief hole within reach of each other), is
   still there if a separation is given (default 0: off). Besides, a move's *path* is
   checked as the carrier rig checks it (`PathModel`: the straight path in actuator space of
   a 'sync' move against the other boom's capsules, stop distance + 5 cm). A boom stands at
   a hole from the start of its move there until it has arrived at its next hole (it waits
   there; a boom that is done goes to its park pose), and while it moves it is taken both
   where it comes from and where it goes. Lanes (optional, ``lane_band`` m, default
   inf: a boom may take every hole it reaches, since the pose and path rules see crossing
   arms): booms sorted by mount y from left to right, a boom takes a hole only if its face y
   lies between the midpoints of its mount y with its neighbours', widened by the band.
4. Precedence per boom: cut (and relief) holes first, stoping and lifters next, contour last
   (`TYPE_RANK`, the single-boom sequencer's ranks).
5. Solver ('ortools'): OR-Tools routing, vehicles = booms (start at the park pose, free end),
   one transit matrix per vehicle (service of the hole left + travel), a time dimension with
   waiting slack, the makespan as the global span cost, the ranks as a second dimension whose
   cumul is fixed to the hole's rank with non-negative slack (so ranks never decrease along a
   route), the allowed vehicles from reach (and lanes), and the static pose clashes as
   precedences on the time cumuls in the order of the start solution (c_j − pad_j ≥ c_i +
   d_i; fixed orders keep it a simple temporal network). The start is the better (by
   `schedule`) of the simple split and `cut_first_routes`; guided local search runs for
   ``time_limit`` s or ``solution_limit`` solutions; its routes are kept if `schedule` finds
   them no worse than the start (``improved``). OR-Tools does not see the booms standing at
   their holes nor the paths, so the routes are then polished by `improve_routes`: a local
   search judged by `schedule` itself (``polish`` evaluations, at most 4·time_limit s).
   One boom: the single-boom LKH-3 order itself (`sequence`), so a 1-boom allocation is
   exactly the single-boom round's order.
6. Comparison ('split'): the simple split, N vertical strips of equal hole counts by face y
   (left strip to the leftmost boom; a hole its strip's boom may not take goes to the nearest
   boom in y that may), each ordered by the single-boom LKH-3 sequencer.

Both are judged by the same `schedule` (`simulate`: a discrete-event simulation of the round
with the rules of step 3, so the comparison is fair): a boom starts its move to its next hole
when it has retracted from the last one and no other boom clashes with the target or blocks
the path; otherwise it waits for the next event (another boom arriving or retracting); a
deadlock (every boom waiting, none moving) skips a hole, at a penalty of SKIP_PENALTY s.
``makespan_s`` is that schedule's end; per boom its busy (moving + drilling) and idle time.
The round keeps the schedule's order of the booms that interact (`plan_order`). References:
the vehicle-routing formulation with a makespan objective is OR-Tools' "global span" (Google
OR-Tools routing documentation, "Vehicle routing with time windows"); the keep-apart rule is
the standard disjunctive (no-overlap) scheduling constraint (Baker, Introduction to
Sequencing and Scheduling, 1974, ch. 7); executing a multi-robot schedule by keeping its
order of dependent actions rather than its times is the action-dependency-graph execution of
Hönig et al. (IEEE RA-L 4(2), 2019)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from jumboctl.boom import BoomMount, RigPose
from jumboctl.boom._cylinders import actuators_to_joints_nb, joints_to_actuators_nb
from jumboctl.boom.geometry import BODY_PARTS, path_min_distance_nb, segment_segment_nb
from jumboctl.errors import ParameterError
from jumboctl.plan._drilling import DrillParams, penetration_rate
from jumboctl.plan._model import TYPE_RANK, DrillPlan, Hole
from jumboctl.plan._sequence import (
    MotionLimits,
    Targets,
    piston_coords,
    plan_targets,
    rig_envelope,
    sequence,
    travel_time_matrix,
)

if TYPE_CHECKING:
    from jumboctl.boom.geometry import FaceStep

ALLOCATION_METHODS = ("ortools", "split")
DEFAULT_SEPARATION = 1.2  # m, when the carrier data give no feed radius / slow-down distance
CLEARANCE_MARGIN = 0.1  # m beyond the carrier's stop distance: the static pose conflicts
SKIP_PENALTY = 1.0e4  # s added to a schedule's makespan per hole it has to skip (a deadlock)


def drill_estimate(hole: Hole, p: DrillParams | None = None) -> float:
    """Expected collaring + drilling + retract time (s) of a hole: the penetration rate of
    `penetration_rate` (Hustrulid & Fairhurst) at the rock's mean specific energy, collaring
    at ``collar_feed`` of the feed pressure over ``collar_depth``, full feed to depth, retract
    at ``v_retract``; no fractured zone (its chance is small and not known in advance)."""
    p = p or DrillParams()
    L = hole.length
    v_col = penetration_rate(p.collar_feed * p.p_feed * p.feed_area, p.specific_energy,
                             hole.diameter, p)  # fmt: skip
    v_full = penetration_rate(p.p_feed * p.feed_area, p.specific_energy, hole.diameter, p)
    dc = min(p.collar_depth, L)
    return dc / v_col + (L - dc) / v_full + L / p.v_retract


@dataclass(frozen=True)
class BoomSite:
    """One boom of the carrier as the allocation sees it: name, mount, the rig's software-limit
    envelope boom, its motion limits, park pose and IK targets of the plan."""

    name: str
    mount: BoomMount
    limits: MotionLimits
    q_start: np.ndarray
    targets: Targets

    @property
    def reach(self) -> dict[int, np.ndarray]:
        """Plan hole index -> joint solution (rad|m) of the holes this boom reaches."""
        return {int(i): self.targets.q[k] for k, i in enumerate(self.targets.index)}


@dataclass(frozen=True)
class Scheduled:
    """One hole in a boom's schedule (s from the round start): move start, drilling start,
    drilling end (retracted), the wait before the move (keep-apart rule) and the move time."""

    hole_id: str
    t_move: float
    t_drill: float
    t_end: float
    wait: float
    travel: float


@dataclass
class Allocation:
    """Which boom drills which hole, in order (module docstring).

    per_boom: hole ids per boom in drilling order (boom order of the carrier); unreachable:
    hole id -> reason (no boom reaches it); makespan_s: the `schedule`'s end (s); schedule:
    per boom its `Scheduled` holes; method: 'ortools' | 'split' | 'lkh' (one boom);
    separation_m: the keep-apart distance; objective_s: the solver's own makespan (None for
    the split); wall_s: the allocation's wall time.
    """

    method: str
    boom_names: list[str]
    per_boom: list[list[str]]
    unreachable: dict[str, str]
    makespan_s: float
    schedule: list[list[Scheduled]]
    separation_m: float
    objective_s: float | None = None
    wall_s: float = 0.0
    reach: dict[str, list[int]] = field(default_factory=dict)
    problem: Any = None  # the AllocationProblem (for the run-time rule; not in to_dict)
    improved: bool = True  # 'ortools': its routes beat its start in the schedule (else the start)
    order: dict[str, dict[int, int]] = field(default_factory=dict)  # `plan_order`
    skipped_in_schedule: int = 0  # holes the schedule cannot place even last (deadlocks)

    def busy_s(self) -> list[float]:
        """Per boom: moving + drilling time (s) of the schedule."""
        return [sum(s.t_end - s.t_move for s in sch) for sch in self.schedule]

    def idle_s(self) -> list[float]:
        """Per boom: makespan − busy time (s): waiting for a neighbour and done early."""
        return [self.makespan_s - b for b in self.busy_s()]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able record."""
        busy = self.busy_s()
        return {
            "method": self.method,
            "makespan_s": round(self.makespan_s, 3),
            "objective_s": None if self.objective_s is None else round(self.objective_s, 3),
            "separation_m": self.separation_m,
            "wall_s": round(self.wall_s, 3),
            "improved": self.improved,
            "skipped_in_schedule": self.skipped_in_schedule,
            "unreachable": dict(self.unreachable),
            "booms": [
                {
                    "name": name, "holes": len(ids), "order": list(ids),
                    "busy_s": round(b, 3), "idle_s": round(self.makespan_s - b, 3),
                    "wait_s": round(sum(s.wait for s in sch), 3),
                    "end_s": round(sch[-1].t_end if sch else 0.0, 3),
                    "utilisation": round(b / self.makespan_s, 4) if self.makespan_s else 0.0,
                }
                for name, ids, b, sch in zip(
                    self.boom_names, self.per_boom, busy, self.schedule, strict=True
                )
            ],
        }  # fmt: skip


@dataclass(frozen=True)
class AllocationProblem:
    """The data both allocators share (built by `allocation_problem`)."""

    plan: DrillPlan
    sites: list[BoomSite]
    holes: list[int]  # plan indices of the holes some boom reaches
    service: np.ndarray  # (len(holes),) s
    travel: list[np.ndarray]  # per boom (len(holes)+1)^2, row/col 0 the park pose; inf: no reach
    allowed: list[list[int]]  # per hole: the booms that may take it (reach and lane)
    ranks: np.ndarray  # (len(holes),)
    conflict: np.ndarray  # (len(holes), len(holes)) bool: closer than the separation
    separation: float
    pad: np.ndarray  # (len(holes),) s: the shortest move into each hole
    unreachable: dict[str, str]
    pose_conflict: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    paths: PathModel | None = None

    def clash(self, k: int, b: int, h: int, ob: int) -> bool:
        """May boom b not occupy hole k while boom ob occupies hole h?"""
        if self.conflict[k, h]:
            return True
        return self.pose_clash(b, k + 1, ob, h + 1)

    def pose_clash(self, b: int, pk: int, ob: int, ph: int) -> bool:
        """Do boom b at pose pk and boom ob at pose ph clash (positions + 1, 0 the start)?"""
        if b == ob or not self.pose_conflict:
            return False
        return bool(self.pose_conflict[(b, ob)][pk, ph] if b < ob
                    else self.pose_conflict[(ob, b)][ph, pk])  # fmt: skip

    def any_clash(self) -> np.ndarray:
        """(m, m) bool: holes that clash for some pair of different booms allowed there."""
        out = self.conflict.copy()
        for (a, b), C in self.pose_conflict.items():
            ok_a = np.array([a in al for al in self.allowed])
            ok_b = np.array([b in al for al in self.allowed])
            M = C[1:, 1:] & ok_a[:, None] & ok_b[None, :]
            out |= M | M.T
        np.fill_diagonal(out, False)
        return out

    @property
    def n(self) -> int:
        """Number of booms."""
        return len(self.sites)


def carrier_separation(carrier: Any) -> float:
    """The default keep-apart distance (m): 2·feed_radius_m + slow_distance_m of the carrier's
    data set (two parallel feed beams then stay out of each other's slow-down zone)."""
    env = getattr(carrier, "envelope", None)
    prox = getattr(carrier, "proximity", None)
    r_feed = getattr(env, "feed_radius_m", None)
    slow = getattr(prox, "slow_distance_m", None)
    if slow is None or r_feed is None:
        return DEFAULT_SEPARATION
    return float(2.0 * r_feed + slow)


PERIMETER_TYPES = ("contour", "lifter")


def face_step(plan: DrillPlan) -> FaceStep | None:
    """The excavated step at the face left by the previous round (the same plan), for
    `CarrierGeometry(face_step=...)` (jumboctl.boom.geometry); None without a profile or if a
    perimeter hole does not end outside it.

    Each perimeter (contour, lifter) hole runs from its collar (inside the profile by the
    plan's inset) outward along its look-out; the previous round's hole left a half-cast from
    this face (x = 0, its toe, ``out_k`` = the toe's distance outside the profile) back to its
    collar, crossing the profile s_k = L_x out_k / (out_k - collar_out_k) m behind the face (L_x
    the hole's length along x, collar_out_k < 0 the collar's). The toes (y, z, out_k) and
    zone = min s_k: each edge's line step (1 - s/zone) lies inside its nearest holes'
    half-casts (straight holes; the blasted perimeter between holes taken to follow the toes).
    """
    from jumboctl.boom.geometry import FaceStep

    prof = plan.profile
    if prof is None:
        return None
    toes, zones = [], []
    for h in plan.holes:
        if h.hole_type not in PERIMETER_TYPES:
            continue
        toe = h.collar + h.length * h.direction
        out = -prof.distance_inside(float(toe[1]), float(toe[2]))
        c_out = -prof.distance_inside(float(h.collar[1]), float(h.collar[2]))
        if out <= 0.0 or out <= c_out:
            return None  # a perimeter hole that does not end outside: no step to count on
        toes.append((float(toe[1]), float(toe[2]), min(out, 1.0)))
        zones.append(h.length * float(h.direction[0]) * out / (out - c_out))
    if not toes:
        return None
    return FaceStep(0.0, min(zones), np.array(toes))


ROLL_PARTS = (0, 1)  # boom, cradle: the parts whose wrist end the feed roll moves (PART_NAMES)
ROLL_MARGIN = 0.05  # m: the feed is rolled where they come closer than tunnel stop + this


def inward_normals(geo: Any, plan: DrillPlan) -> np.ndarray:
    """Per plan hole (n_holes, 3), tunnel frame: the inward unit normal of the wall edge of
    ``geo`` (a CarrierGeometry with a profile) nearest the hole's collar."""
    e = geo.edges
    yz = plan.collars()[:, 1:]
    k = np.argmin(yz @ e[:, :2].T + e[:, 2], axis=1)  # the nearest edge of each collar
    return np.column_stack([np.zeros(len(k)), e[k, 0], e[k, 1]])


def boom_sites(
    plan: DrillPlan, carrier: Any, rig_pose: RigPose, q_start: list[np.ndarray] | None = None,
    *, feed_roll: bool = False,
) -> list[BoomSite]:
    """IK of the plan for every boom of ``carrier`` (a jumboctl.rig CarrierConfig) inside its
    rig's software limits, from its park pose (or ``q_start[i]``). feed_roll (with a plan
    profile): roll the feed (boom inside the feed, toward the tunnel's inside: the inward normal
    of the profile edge nearest the collar) where the boom or the cradle would come closer than
    the carrier's tunnel stop distance + ROLL_MARGIN to the wall (`plan_targets`'
    tunnel_clearance and inward; the wall of `CarrierGeometry` with the plan's `face_step`).
    The feed beam and the rock drill are not in the criterion: they lie on the hole's axis,
    which the plan fixes (no joint choice moves them off the wall); the face step is what keeps
    their front ends clear at a perimeter collar."""
    from jumboctl.boom.geometry import CarrierGeometry

    geo = None
    if feed_roll and plan.profile is not None:
        geo = CarrierGeometry(carrier, plan.profile, rig_pose, face_step=face_step(plan))
    clear = float(carrier.proximity.tunnel_stop_distance_m) + ROLL_MARGIN
    inward = None if geo is None else inward_normals(geo, plan)
    sites = []
    for i, b in enumerate(carrier.booms):
        cfg = carrier.rig_config(i)
        env = rig_envelope(cfg)
        q0 = np.asarray(cfg.motion.q_park if q_start is None else q_start[i], dtype=float)
        fn = None
        if geo is not None:
            def fn(q: np.ndarray, i: int = i, g: Any = geo) -> float:
                return float(min(g.part_tunnel_distances(i, q)[k] for k in ROLL_PARTS))
        tg = plan_targets(plan, env.boom, rig_pose, b.mount, q_start=q0, envelope=env,
                          tunnel_clearance=fn, clear_m=clear, inward=inward)  # fmt: skip
        sites.append(BoomSite(b.name, b.mount, MotionLimits.from_rig(cfg), q0, tg))
    return sites


def allocation_problem(
    plan: DrillPlan,
    sites: list[BoomSite],
    *,
    separation: float = DEFAULT_SEPARATION,
    drill: DrillParams | None = None,
    lane_band: float = 1.0,
    carrier: Any = None,
    clearance: float | None = None,
    paths: bool = True,
) -> AllocationProblem:
    """Reach, service and travel times and the keep-apart conflicts (module docstring)."""
    if not (math.isfinite(separation) and 0.0 <= separation <= 10.0):
        raise ParameterError("separation", separation, "0 .. 10 m")
    reach = [s.reach for s in sites]
    holes = [i for i in range(plan.n_holes) if any(i in r for r in reach)]
    unreachable = {}
    for i, h in enumerate(plan.holes):
        if i not in holes:
            why = "; ".join(f"{s.name}: {s.targets.skipped.get(h.hole_id, '?')}" for s in sites)
            unreachable[h.hole_id] = f"no boom reaches it ({why})"
    m = len(holes)
    service = np.array([drill_estimate(plan.holes[i], drill) for i in holes])
    travel = []
    for s, r in zip(sites, reach, strict=True):
        boom = s.targets.boom
        ok = [k for k, i in enumerate(holes) if i in r]
        q = np.array([s.q_start] + [r[holes[k]] for k in ok])
        X = piston_coords(boom, q, s.limits)
        C = travel_time_matrix(X, s.limits)
        T = np.full((m + 1, m + 1), np.inf)
        sel = np.array([0] + [k + 1 for k in ok])
        T[np.ix_(sel, sel)] = C
        travel.append(T)
    ranks = np.array([TYPE_RANK[plan.holes[i].hole_type] for i in holes], dtype=np.int64)
    yz = np.array([plan.holes[i].collar[1:] for i in holes]).reshape(m, 2)
    d = np.hypot(yz[:, None, 0] - yz[None, :, 0], yz[:, None, 1] - yz[None, :, 1])
    conflict = d < separation  # 0: no rule on the face distance (the poses' rule alone)
    np.fill_diagonal(conflict, False)
    pad = np.array([min(_min_in(T, k) for T in travel) for k in range(m)])
    allowed = _lanes(plan, sites, holes, reach, lane_band)
    pc = {} if carrier is None else pose_conflicts(carrier, sites, holes, clearance)
    pm = None if carrier is None or len(sites) < 2 or not paths else PathModel(
        carrier, sites, holes)  # fmt: skip
    return AllocationProblem(plan, sites, holes, service, travel, allowed, ranks, conflict,
                             float(separation), pad, unreachable, pc, pm)  # fmt: skip


def pose_conflicts(
    carrier: Any, sites: list[BoomSite], holes: list[int], clearance: float | None = None
) -> dict[tuple[int, int], np.ndarray]:
    """Per pair of booms (a < b): C[k, h] (positions + 1; row/column 0 the boom's start pose)
    = boom a at its IK pose of hole k and boom b at its pose of hole h come closer than
    ``clearance`` (default the carrier's stop distance + 0.1 m, where the carrier rig would
    refuse a move or stop a boom): the capsules of jumboctl.boom.geometry with each rock drill
    swept over its whole travel (0 .. travel_max: the drill anywhere on its feed while it
    drills), so the rule holds while both booms drill. A hole a boom does not reach: False."""
    n, m = len(sites), len(holes)
    if n < 2:
        return {}
    segs = [_pose_segments(carrier, b, s, holes) for b, s in enumerate(sites)]
    env = carrier.envelope
    radii = np.array([env.boom_radius_m, env.cradle_radius_m, env.feed_radius_m,
                      env.drill_radius_m])  # fmt: skip
    clr = float(carrier.proximity.stop_distance_m + CLEARANCE_MARGIN
                if clearance is None else clearance)  # fmt: skip
    out = {}
    for a in range(n):
        for b in range(a + 1, n):
            D = np.empty((m + 1, m + 1))
            _pair_distances_nb(segs[a], segs[b], radii, D)
            out[(a, b)] = clr > D
    return out


def _pose_segments(carrier: Any, b: int, site: BoomSite, holes: list[int]) -> np.ndarray:
    """(m + 1, 4, 2, 3) capsule segments (rig frame) of boom b at its start pose and at its IK
    pose of every hole (NaN where it does not reach), the drill swept over its travel."""
    from jumboctl.boom.geometry import CarrierGeometry

    geo = CarrierGeometry(carrier, None)
    boom = geo.booms[b]
    t_max = float(boom.spec.drill.travel_max_m)
    r = site.reach
    qs = [site.q_start] + [r.get(i) for i in holes]
    out = np.full((len(qs), 4, 2, 3), np.nan)
    for k, q in enumerate(qs):
        if q is None:
            continue
        c0 = geo.capsules(b, q, 0.0)
        c1 = geo.capsules(b, q, t_max)
        for p in range(3):
            out[k, p, 0], out[k, p, 1] = c0[p].a, c0[p].b
        out[k, 3, 0], out[k, 3, 1] = c0[3].a, c1[3].b  # the drill from rear to front
    return out


@njit(cache=True)
def _pair_distances_nb(
    sa: np.ndarray, sb: np.ndarray, radii: np.ndarray, out: np.ndarray
) -> None:  # fmt: skip
    """out[k, h] = the capsule distance (m) of pose k of sa with pose h of sb (inf: NaN)."""
    for k in range(sa.shape[0]):
        for h in range(sb.shape[0]):
            if math.isnan(sa[k, 0, 0, 0]) or math.isnan(sb[h, 0, 0, 0]):
                out[k, h] = math.inf
                continue
            best = math.inf
            for p in range(4):
                for q in range(4):
                    d = segment_segment_nb(sa[k, p, 0], sa[k, p, 1], sb[h, q, 0],
                                           sb[h, q, 1]) - radii[p] - radii[q]  # fmt: skip
                    if d < best:
                        best = d
            out[k, h] = best


class PathModel:
    """Would the carrier rig refuse boom b's move from pose j to pose k (positions + 1, 0 the
    start pose) while boom ob stands at pose h? The move's path as the rig program runs a
    'sync' move (straight in actuator space, `samples` points) against ob's capsules (drill
    retracted) and the carrier body, blocked when closer than the stop distance + ``margin``
    (the rig checks the same path with the stop distance, jumboctl.rig.CarrierRig.path_clear).
    Results are cached."""

    def __init__(self, carrier: Any, sites: list[BoomSite], holes: list[int], *,
                 samples: int = 16, margin: float = 0.05) -> None:  # fmt: skip
        from jumboctl.boom._cylinders import cylinder_params
        from jumboctl.boom.geometry import CarrierGeometry

        self.geo = CarrierGeometry(carrier, None)
        self.stop = float(carrier.proximity.stop_distance_m + margin)
        self.n = len(sites)
        self.q: list[list[np.ndarray | None]] = []
        for s in sites:
            r = s.reach
            self.q.append([np.asarray(s.q_start, float)] + [r.get(i) for i in holes])
        self.cyl = [cylinder_params(b) for b in self.geo.booms]
        self.lam = np.linspace(0.0, 1.0, samples + 1)[1:]
        self._paths: dict[tuple[int, int, int], np.ndarray] = {}
        self._hit: dict[tuple[int, int, int, int, int], bool] = {}
        self._out = np.empty((samples, 2))
        self._edges = np.zeros((0, 3))

    def path(self, b: int, j: int, k: int) -> np.ndarray:
        """Boom b's joint path (samples, 7) from pose j to pose k (the start excluded)."""
        key = (b, j, k)
        p = self._paths.get(key)
        if p is None:
            qa, qb = self.q[b][j], self.q[b][k]
            assert qa is not None and qb is not None
            sa = joints_to_actuators_nb(qa, self.cyl[b])
            sb = joints_to_actuators_nb(qb, self.cyl[b])
            p = np.array([actuators_to_joints_nb(sa + x * (sb - sa), self.cyl[b], qa)
                          for x in self.lam])  # fmt: skip
            self._paths[key] = p
        return p

    def blocked(self, b: int, j: int, k: int, ob: int, h: int) -> bool:
        """Is boom b's path j -> k closer than the stop distance + margin to boom ob at h?"""
        key = (b, j, k, ob, h)
        r = self._hit.get(key)
        if r is None:
            qh = self.q[ob][h]
            if qh is None or j == k:
                r = False
            else:
                g = self.geo
                idx = np.array([b, ob])
                qs = np.stack([self.q[b][k], qh])  # row 0 replaced along the path
                path_min_distance_nb(
                    0, self.path(b, j, k), 0.0, qs, np.zeros(2), g.geos[idx], g.Ts[idx],
                    g.shapes[idx], g.radii, g.body_lo, g.body_hi, BODY_PARTS, g.T_NR,
                    self._edges, 0.0, self._out, g.face,
                )  # fmt: skip
                r = bool(self._out[:, 0].min() < self.stop)
            self._hit[key] = r
        return r


def _lanes(
    plan: DrillPlan, sites: list[BoomSite], holes: list[int], reach: list[dict[int, Any]],
    band: float,
) -> list[list[int]]:  # fmt: skip
    """Allowed booms per hole (module docstring, step 3): reach, and the boom's lane of face
    y: from the midpoint between its mount y and its right neighbour's, less ``band`` m, to the
    midpoint with its left neighbour's, plus ``band`` (a hole no lane admits: every boom that
    reaches it)."""
    n = len(sites)
    order = sorted(range(n), key=lambda b: -sites[b].mount.y)  # left (y > 0) first
    my = [sites[b].mount.y for b in order]
    hi = [math.inf] + [0.5 * (my[k - 1] + my[k]) + band for k in range(1, n)]
    lo = [0.5 * (my[k] + my[k + 1]) - band for k in range(n - 1)] + [-math.inf]
    out = []
    for i in holes:
        y = float(plan.holes[i].collar[1])
        can = [b for b in range(n) if i in reach[b]]
        lane = [order[k] for k in range(n) if lo[k] <= y <= hi[k]]
        out.append([b for b in can if b in lane] or can)
    return out


def _min_in(T: np.ndarray, k: int) -> float:
    """The shortest finite move into hole k (column k+1) from another hole or the park pose."""
    col = np.delete(T[:, k + 1], k + 1)
    col = col[np.isfinite(col)]
    return float(col.min()) if len(col) else math.inf


def _strip_bounds(ys: np.ndarray, n: int) -> np.ndarray:
    """n + 1 face-y bounds (descending) of n strips with equal hole counts."""
    s = np.sort(ys)[::-1]
    b = [math.inf]
    for k in range(1, n):
        j = round(k * len(s) / n)
        b.append(0.5 * (s[j - 1] + s[j]) if 0 < j < len(s) else (s[-1] if j >= len(s) else s[0]))
    b.append(-math.inf)
    return np.array(b)


# ---------------------------------------------------------------- the common schedule
@dataclass
class _Sim:
    """The state of one boom in `simulate`."""

    pos: int = 0  # pose: 0 the start pose, k + 1 hole k
    prev: int = 0  # the pose it moves from (while moving)
    t_move: float = -math.inf
    t_drill: float = -math.inf
    t_free: float = 0.0  # when it may start its next move (its last retract ended)
    t_try: float = 0.0  # its next attempt
    nxt: int = 0


def simulate(
    prob: AllocationProblem, routes: list[list[int]]
) -> tuple[list[list[Scheduled]], float, list[tuple[int, int]]]:
    """The run-time rule applied to routes (per boom, positions into ``prob.holes``), as a
    discrete-event simulation of the carrier round: a boom tries to start its next move when
    its last hole is retracted; it waits while another boom's pose clashes with its target
    (`pose_clash`: the swept capsules; also the face-distance rule if a separation is set) or
    blocks its path there (`PathModel`), that other boom taken where it stands: at the hole
    it drills, at the hole it has drilled and not yet left (a boom waiting for its next move),
    or, while it moves, both where it comes from and where it goes; a boom that is done goes
    to its park pose (as the round's booms do: jumboctl.plan._carrier_round), taken at both
    ends while it moves there. A waiting boom tries again at the next event (another boom
    arriving at a hole, retracting from one, starting a move or parking).
    If every boom that is not done waits and nothing is under way (a deadlock, as the rig
    would meet it) the hole of the first of them is skipped, as the round skips a hole it
    cannot reach. Returns per boom its `Scheduled` holes, the makespan (s) and the skipped
    (boom, position) pairs."""
    n = prob.n
    st = [_Sim() for _ in range(n)]
    out: list[list[Scheduled]] = [[] for _ in range(n)]
    skipped: list[tuple[int, int]] = []
    pm = prob.paths
    face = bool(prob.conflict.any())

    def parked(ob: int) -> float:
        """When boom ob is at its park pose (inf: it has holes left)."""
        o = st[ob]
        if o.nxt < len(routes[ob]):
            return math.inf
        tr = float(prob.travel[ob][o.pos, 0])
        return o.t_free + (tr if math.isfinite(tr) else 0.0)

    def clear(b: int, pj: int, pk: int, t: float) -> bool:
        for ob in range(n):
            if ob == b:
                continue
            o = st[ob]
            t_park = parked(ob)
            if t >= t_park:
                here: tuple[int, ...] = (0,)
            elif t >= o.t_free and math.isfinite(t_park):
                here = (o.pos, 0)  # on its way to the park pose
            else:
                here = (o.prev, o.pos) if o.t_move <= t < o.t_drill else (o.pos,)
            for ph in here:
                if prob.pose_clash(b, pk, ob, ph):
                    return False
                if face and ph > 0 and prob.conflict[pk - 1, ph - 1]:
                    return False
                if pm is not None and pm.blocked(b, pj, pk, ob, ph):
                    return False
        return True

    while True:
        cand = [b for b in range(n) if st[b].nxt < len(routes[b])]
        if not cand:
            break
        b = min(cand, key=lambda v: (st[v].t_try, v))
        s = st[b]
        t = s.t_try
        k = routes[b][s.nxt]
        if clear(b, s.pos, k + 1, t):
            tr = float(prob.travel[b][s.pos, k + 1])
            t_dr = t + tr
            t_end = t_dr + float(prob.service[k])
            out[b].append(Scheduled(prob.plan.holes[prob.holes[k]].hole_id, t, t_dr, t_end,
                                    t - s.t_free, tr))  # fmt: skip
            s.prev, s.pos = s.pos, k + 1
            s.t_move, s.t_drill, s.t_free, s.t_try = t, t_dr, t_end, t_end
            s.nxt += 1
            for o in st:  # a move starts: the booms that wait for one try again
                if o.t_try == math.inf:
                    o.t_try = t
            continue
        # wait for the next event of another boom: an arrival or a retract
        ev = [x for ob in range(n) if ob != b for x in (st[ob].t_drill, st[ob].t_free, parked(ob))
              if t + 1e-9 < x < math.inf]  # fmt: skip
        if ev:
            s.t_try = min(ev)
            continue
        s.t_try = math.inf  # until another boom starts a move
        if all(st[v].t_try == math.inf for v in cand):
            v = min(cand)  # a deadlock: nothing under way, every boom waits
            skipped.append((v, st[v].nxt))
            st[v].nxt += 1
            for v in cand:
                st[v].t_try = t
    return out, max((x[-1].t_end for x in out if x), default=0.0), skipped


def schedule(
    prob: AllocationProblem, routes: list[list[int]]
) -> tuple[list[list[Scheduled]], float]:
    """`simulate`'s schedule and makespan (s); a skipped hole costs SKIP_PENALTY s."""
    sch, mk, skipped = simulate(prob, routes)
    return sch, mk + SKIP_PENALTY * len(skipped)


def plan_order(prob: AllocationProblem, sch: list[list[Scheduled]]) -> dict[str, dict[int, int]]:
    """The schedule's order of the booms that interact, for the round to keep (a boom that
    drills faster or slower than planned would otherwise meet the others in another order,
    and could wait where the plan did not, or deadlock). For boom b's move to a hole (from the
    pose it stands at, j, to k): for every other boom ob, of the poses ob had left for good
    in the schedule before that move started (it had arrived at the next hole: its start pose
    and its holes before the one it was at or moving from), the last one that interacts with
    the move (`pose_clash` of k, or the path j -> k blocked, `PathModel`): ob must have
    arrived at its next hole. Returns hole id -> {ob: the number of moves ob must have
    completed} (only the booms with a need)."""
    n = prob.n
    pos = {prob.plan.holes[i].hole_id: k + 1 for k, i in enumerate(prob.holes)}
    pm = prob.paths
    face = bool(prob.conflict.any())
    out: dict[str, dict[int, int]] = {}
    for b in range(n):
        for p, x in enumerate(sch[b]):
            j = 0 if p == 0 else pos[sch[b][p - 1].hole_id]
            k = pos[x.hole_id]
            need: dict[int, int] = {}
            for ob in range(n):
                if ob == b:
                    continue
                # ob's moves that had arrived by then: 0 .. A-1; the poses left for good
                A = sum(1 for y in sch[ob] if y.t_drill <= x.t_move + 1e-9)
                poses = [0] + [pos[sch[ob][q].hole_id] for q in range(A - 1)]
                for q in range(len(poses) - 1, -1, -1):  # poses[q]: left by ob's move q
                    ph = poses[q]
                    hit = prob.pose_clash(b, k, ob, ph) or (
                        face and ph > 0 and bool(prob.conflict[k - 1, ph - 1])) or (
                        pm is not None and pm.blocked(b, j, k, ob, ph))  # fmt: skip
                    if hit:
                        need[ob] = q + 1
                        break
            if need:
                out[x.hole_id] = need
    return out


def _result(
    prob: AllocationProblem, routes: list[list[int]], method: str, objective: float | None,
    wall: float,
) -> Allocation:  # fmt: skip
    sch, mk, skipped = simulate(prob, routes)
    # a hole the schedule had to skip (a deadlock) goes to the end of its boom's route
    for b, p in sorted(skipped, reverse=True):
        routes = [list(r) for r in routes]
        routes[b].append(routes[b].pop(p))
    if skipped:
        sch, mk, skipped = simulate(prob, routes)  # those it still cannot place: counted
    ids = [[prob.plan.holes[prob.holes[k]].hole_id for k in r] for r in routes]
    reach = {prob.plan.holes[i].hole_id: prob.allowed[k] for k, i in enumerate(prob.holes)}
    out = Allocation(method, [s.name for s in prob.sites], ids, dict(prob.unreachable), mk, sch,
                     prob.separation, objective, wall, reach, prob)  # fmt: skip
    out.skipped_in_schedule = len(skipped)
    out.order = plan_order(prob, sch) if prob.n > 1 else {}
    return out


# ---------------------------------------------------------------- the simple split
def split_routes(prob: AllocationProblem, runs: int = 4) -> list[list[int]]:
    """The simple split's routes (module docstring), positions into ``prob.holes``."""
    n = prob.n
    plan = prob.plan
    order = sorted(range(n), key=lambda b: -prob.sites[b].mount.y)
    ys = np.array([plan.holes[i].collar[1] for i in prob.holes])
    bounds = _strip_bounds(ys, n)
    mount_y = np.array([s.mount.y for s in prob.sites])
    assign: list[list[int]] = [[] for _ in range(n)]
    for k in range(len(prob.holes)):
        strip = next(s for s in range(n) if bounds[s + 1] < ys[k] <= bounds[s]) if n > 1 else 0
        b = order[strip]
        if b not in prob.allowed[k]:
            can = prob.allowed[k]
            b = min(can, key=lambda v: (abs(mount_y[v] - ys[k]), v))
        assign[b].append(k)
    return [_lkh_route(prob, b, assign[b], runs) for b in range(n)]


def _lkh_route(prob: AllocationProblem, b: int, ks: list[int], runs: int = 4) -> list[int]:
    """Boom b's holes ks ordered by the single-boom sequencer (LKH-3, ranks)."""
    if not ks:
        return []
    s = prob.sites[b]
    tg = s.targets
    pos = {int(i): j for j, i in enumerate(tg.index)}
    rows = [pos[prob.holes[k]] for k in ks]
    sub = Targets(tg.plan, tg.boom, tg.collars, tg.directions, tg.q[rows],
                  tg.index[rows], {})  # fmt: skip
    seq = sequence(sub, s.limits, "lkh", q_start=s.q_start, runs=runs)
    back = {prob.holes[k]: k for k in ks}
    return [back[int(i)] for i in seq.order]


def cut_first_routes(prob: AllocationProblem, runs: int = 4) -> list[list[int]]:
    """A start for the search: every rank-0 (cut, relief) hole on the one boom nearest the
    cut in face y that reaches them all (the cut holes lie within the separation of each
    other, so two booms in the cut would wait on each other), the other holes in strips of
    face y from left to right filled to equal estimated loads (service + mean move)."""
    n, m = prob.n, len(prob.holes)
    ys = np.array([prob.plan.holes[i].collar[1] for i in prob.holes])
    cut = [k for k in range(m) if prob.ranks[k] == 0]
    can = [b for b in range(n) if all(b in prob.allowed[k] for k in cut)]
    if not cut or not can:
        return split_routes(prob, runs)
    yc = float(ys[cut].mean())
    c = min(can, key=lambda b: (abs(prob.sites[b].mount.y - yc), b))
    load = np.zeros(n)
    assign: list[list[int]] = [[] for _ in range(n)]
    mean_move = float(np.mean(prob.pad)) if m else 0.0
    for k in cut:
        assign[c].append(k)
        load[c] += prob.service[k] + mean_move
    rest = [k for k in np.argsort(-ys, kind="stable").tolist() if prob.ranks[k] != 0]
    target = (float(prob.service.sum()) + m * mean_move) / n
    order = sorted(range(n), key=lambda b: -prob.sites[b].mount.y)
    s = 0
    for k in rest:
        while s < n - 1 and load[order[s]] + prob.service[k] > target + 0.5 * prob.service[k]:
            s += 1
        b = order[s] if order[s] in prob.allowed[k] else min(
            prob.allowed[k], key=lambda v: (load[v], v))  # fmt: skip
        assign[b].append(k)
        load[b] += prob.service[k] + mean_move
    return [_lkh_route(prob, b, assign[b], runs) for b in range(n)]


# ---------------------------------------------------------------- local search
def improve_routes(
    prob: AllocationProblem, routes: list[list[int]], *, evaluations: int = 4000,
    time_limit: float = 10.0, seed: int = 0, threshold: float = 60.0,
) -> tuple[list[list[int]], int]:  # fmt: skip
    """Local search on the routes judged by `schedule` itself (the simulated round, so the
    pose and path rules, the waits and the booms standing at their holes count): random
    moves of one hole to another boom or another place in its route, or swaps of two holes
    of two booms, each kept only if the ranks stay non-decreasing along every route and the
    hole's new boom is allowed; a move is accepted if the makespan grows by less than a
    threshold that falls linearly from ``threshold`` s to 0 over the evaluations (threshold
    accepting, Dueck & Scheuer, J. Comput. Phys. 90, 1990), the best routes seen are kept.
    Bounded by ``evaluations`` schedules and ``time_limit`` s. Returns the best routes and the
    number of schedules evaluated. (Relocate/exchange neighbourhoods of vehicle routing:
    Savelsbergh, ORSA J. Computing 4, 1992.)"""
    rng = np.random.default_rng(seed)
    n = prob.n
    cur = [list(r) for r in routes]
    best_c = cur_c = schedule(prob, cur)[1]
    best = [list(r) for r in cur]
    w0 = time.perf_counter()
    done = 0
    m = len(prob.holes)
    if m == 0 or n < 2:
        return cur, 0
    where = {k: b for b, r in enumerate(cur) for k in r}

    def spots(r: list[int], k: int) -> list[int]:
        rk = prob.ranks[k]
        return [i for i in range(len(r) + 1)
                if (i == 0 or prob.ranks[r[i - 1]] <= rk)
                and (i == len(r) or rk <= prob.ranks[r[i]])]  # fmt: skip

    while done < evaluations and time.perf_counter() - w0 < time_limit:
        cand = [list(r) for r in cur]
        k = int(rng.integers(m))
        if k not in where:
            continue
        b = where[k]
        if rng.random() < 0.7:  # relocate k
            nb = int(rng.choice(prob.allowed[k]))
            cand[b].remove(k)
            sp = spots(cand[nb], k)
            if not sp:
                continue
            cand[nb].insert(int(rng.choice(sp)), k)
            moved = {k: nb}
        else:  # swap k with a hole of another boom, each in the other's place
            others = [h for h in range(m) if h in where and where[h] != b
                      and b in prob.allowed[h] and where[h] in prob.allowed[k]]  # fmt: skip
            if not others:
                continue
            h = int(rng.choice(others))
            ob = where[h]
            i, j = cand[b].index(k), cand[ob].index(h)
            cand[b][i], cand[ob][j] = h, k
            if any(list(prob.ranks[r]) != sorted(prob.ranks[r]) for r in (cand[b], cand[ob])):
                continue
            moved = {k: ob, h: b}
        c = schedule(prob, cand)[1]
        done += 1
        if c <= cur_c + threshold * max(0.0, 1.0 - done / (0.8 * evaluations)) + 1e-9:
            cur_c = c
            cur = cand
            where.update(moved)
            if c < best_c - 1e-9:
                best_c, best = c, [list(r) for r in cand]
    return best, done


# ---------------------------------------------------------------- OR-Tools
_MS = 1000.0  # integer time unit of the routing model: ms


def _ortools_routes(
    prob: AllocationProblem, initial: list[list[int]], time_limit: float, solution_limit: int,
) -> tuple[list[list[int]], float | None]:  # fmt: skip
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n, m = prob.n, len(prob.holes)
    sch0, _ = schedule(prob, initial)
    t0 = {s.hole_id: s.t_move for b in sch0 for s in b}
    key = [(t0.get(prob.plan.holes[i].hole_id, math.inf), k) for k, i in enumerate(prob.holes)]
    starts = list(range(n))
    ends = list(range(n, 2 * n))
    nodes = 2 * n + m
    mgr = pywrapcp.RoutingIndexManager(nodes, n, starts, ends)
    routing = pywrapcp.RoutingModel(mgr)
    big = int(10 * _MS * (prob.service.sum() + 3600.0))
    svc = np.rint(prob.service * _MS).astype(np.int64)

    def pos(node: int) -> int:  # node -> row of the travel matrix (0 the park pose)
        return 0 if node < 2 * n else node - 2 * n + 1

    cbs = []
    for b in range(n):
        T = prob.travel[b]
        Tm = np.where(np.isfinite(T), np.rint(T * _MS), big).astype(np.int64)

        def transit(i: int, j: int, Tm: np.ndarray = Tm) -> int:
            a, c = mgr.IndexToNode(i), mgr.IndexToNode(j)
            s = int(svc[a - 2 * n]) if a >= 2 * n else 0
            if n <= c < 2 * n:  # to the free end
                return s
            return s + int(Tm[pos(a), pos(c)])

        cbs.append(routing.RegisterTransitCallback(transit))
        routing.SetArcCostEvaluatorOfVehicle(cbs[-1], b)
    horizon = big
    routing.AddDimensionWithVehicleTransits(cbs, horizon, horizon, True, "time")
    tdim = routing.GetDimensionOrDie("time")
    tdim.SetGlobalSpanCostCoefficient(100)
    zero = routing.RegisterTransitCallback(lambda i, j: 0)
    rmax = int(prob.ranks.max(initial=0))
    routing.AddDimension(zero, rmax, rmax, True, "rank")
    rdim = routing.GetDimensionOrDie("rank")
    solver = routing.solver()
    rank_lr = [0] * n
    for pos_lr, b in enumerate(sorted(range(n), key=lambda b: -prob.sites[b].mount.y)):
        rank_lr[b] = pos_lr
    for k in range(m):
        idx = mgr.NodeToIndex(2 * n + k)
        rdim.CumulVar(idx).SetValue(int(prob.ranks[k]))
        if len(prob.allowed[k]) < n:
            routing.VehicleVar(idx).SetValues([int(b) for b in prob.allowed[k]])
    # the keep-apart rule as precedences: of two conflicting holes, the one earlier in
    # ``key`` (its move's start in the initial schedule) is left before the other begins
    pad = np.rint(prob.pad * _MS).astype(np.int64)
    ii, jj = np.nonzero(np.triu(prob.any_clash(), 1))
    for i, j in zip(ii.tolist(), jj.tolist(), strict=True):
        a_, c_ = (i, j) if key[i] <= key[j] else (j, i)
        ca = tdim.CumulVar(mgr.NodeToIndex(2 * n + a_))
        cc = tdim.CumulVar(mgr.NodeToIndex(2 * n + c_))
        solver.Add(cc >= ca + int(svc[a_]) + int(pad[c_]))
    for b in range(n):
        routing.AddVariableMinimizedByFinalizer(tdim.CumulVar(routing.End(b)))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = (
        routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    )
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(time_limit * 1000))
    params.solution_limit = int(solution_limit)
    sol = None
    init = [[mgr.NodeToIndex(2 * n + k) for k in r] for r in initial]
    start = routing.ReadAssignmentFromRoutes(init, True)
    if start is not None:
        sol = routing.SolveFromAssignmentWithParameters(start, params)
    if sol is None:
        sol = routing.SolveWithParameters(params)
    if sol is None:
        return [], None
    routes = []
    ends_t = []
    for b in range(n):
        r = []
        idx = routing.Start(b)
        idx = sol.Value(routing.NextVar(idx))
        while not routing.IsEnd(idx):
            r.append(mgr.IndexToNode(idx) - 2 * n)
            idx = sol.Value(routing.NextVar(idx))
        routes.append(r)
        ends_t.append(sol.Min(tdim.CumulVar(routing.End(b))) / _MS)
    return routes, max(ends_t, default=0.0)


def allocate_holes(
    plan: DrillPlan,
    carrier: Any,
    rig_pose: RigPose | None = None,
    *,
    method: str = "ortools",
    separation: float | None = None,
    q_start: list[np.ndarray] | None = None,
    drill: DrillParams | None = None,
    time_limit: float = 5.0,
    solution_limit: int = 400,
    sites: list[BoomSite] | None = None,
    lane_band: float = math.inf,
    poses: bool = True,
    clearance: float | None = None,
    paths: bool = True,
    polish: int = 20000,
    seed: int = 0,
) -> Allocation:
    """Allocate the plan's holes to the carrier's booms (module docstring).

    carrier: a jumboctl.rig CarrierConfig; rig_pose: the carrier's pose in the tunnel frame
    (default 7.5 m behind the face on the axis); method: 'ortools' | 'split'; separation: a
    keep-apart distance on the face (m; default 0: the poses' rule alone; `carrier_separation`
    gives the former 1.24 m); lane_band: the lanes' widening (m; default inf: no lanes);
    poses: the swept pose conflicts (`pose_conflicts`, closer than ``clearance`` m) in the
    rule; paths: the path rule (`PathModel`); polish: `improve_routes` evaluations ('ortools';
    0: none), seed its random moves;
    q_start: per boom the pose before the first move (default its park pose); time_limit (s)
    and solution_limit bound the OR-Tools search; sites: `boom_sites` computed already."""
    if method not in ALLOCATION_METHODS:
        raise ParameterError("method", method, " | ".join(ALLOCATION_METHODS))
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise ParameterError("time_limit", time_limit, "> 0 s")
    if separation is not None and not (math.isfinite(separation) and 0 <= separation <= 10):
        raise ParameterError("separation", separation, "0 .. 10 m")
    w0 = time.perf_counter()
    pose = rig_pose or RigPose(x=-7.5)
    if sites is None:
        sites = boom_sites(plan, carrier, pose, q_start)
    sep = 0.0 if separation is None else float(separation)
    if not (math.isfinite(lane_band) or lane_band == math.inf) or lane_band < 0:
        raise ParameterError("lane_band", lane_band, ">= 0 m (inf: no lanes)")
    prob = allocation_problem(plan, sites, separation=sep, drill=drill, lane_band=lane_band,
                              carrier=carrier if poses else None, clearance=clearance,
                              paths=paths)  # fmt: skip
    if not prob.holes:
        return _result(prob, [[] for _ in sites], method, None, time.perf_counter() - w0)
    split = split_routes(prob)
    if method == "split":
        return _result(prob, split, "split", None, time.perf_counter() - w0)
    if prob.n == 1:
        return _result(prob, split, "lkh", None, time.perf_counter() - w0)
    cut = cut_first_routes(prob)
    initial = split if schedule(prob, split)[1] <= schedule(prob, cut)[1] else cut
    routes, obj = _ortools_routes(prob, initial, time_limit, solution_limit)
    improved = bool(routes) and schedule(prob, routes)[1] <= schedule(prob, initial)[1]
    if not improved:  # the search's own makespan is not the schedule's: keep the better start
        routes = initial
    if polish > 0:
        routes, _ = improve_routes(prob, routes, evaluations=polish, time_limit=4.0 * time_limit,
                                   seed=seed)  # fmt: skip
    out = _result(prob, routes, "ortools", obj, time.perf_counter() - w0)
    out.improved = improved
    return out


def given_allocation(
    plan: DrillPlan, carrier: Any, per_boom: list[list[str]], rig_pose: RigPose | None = None,
    **kw: Any,
) -> Allocation:  # fmt: skip
    """An allocation of the given order per boom (hole ids), judged by the same `schedule`
    and with its `plan_order` (method 'given'; ``kw`` as `allocation_problem`'s)."""
    w0 = time.perf_counter()
    pose = rig_pose or RigPose(x=-7.5)
    sites = kw.pop("sites", None) or boom_sites(plan, carrier, pose)
    prob = allocation_problem(plan, sites, carrier=carrier, separation=kw.pop("separation", 0.0),
                              **kw)  # fmt: skip
    pos = {plan.holes[i].hole_id: k for k, i in enumerate(prob.holes)}
    if len(per_boom) != prob.n or any(h not in pos for r in per_boom for h in r):
        raise ParameterError("per_boom", per_boom, f"{prob.n} lists of reachable hole ids")
    routes = [[pos[h] for h in r] for r in per_boom]
    return _result(prob, routes, "given", None, time.perf_counter() - w0)


def split_holes(plan: DrillPlan, carrier: Any, rig_pose: RigPose | None = None,
                **kw: Any) -> Allocation:  # fmt: skip
    """The simple split (module docstring): `allocate_holes` with method='split'."""
    return allocate_holes(plan, carrier, rig_pose, method="split", **kw)
