"""A drilling round on the N booms of one carrier (jumboctl.rig.CarrierRig), at full fidelity.

1. Laser positioning as the single-boom round (jumboctl.plan._runner.prepare_round): the
   carrier stands at a true pose near the stand-off; the estimated pose maps the plan into
   every boom's base frame (its mount).
2. Allocation (`allocate_holes`, jumboctl.plan._allocation): who drills which hole, in which
   order, from IK inside each boom's software limits; 'ortools' or the simple 'split'.
3. Per boom, a small state machine advanced after every carrier tick (`on_tick`):
   next -> (keep-apart wait) -> moving -> drilling -> next ... -> parking -> done.
   - the plan order (`Allocation.order`, jumboctl.plan._allocation.plan_order): a boom starts
     its move to a hole only when every boom that the schedule had moved away first (from a
     pose that clashes with this move's target or path) has arrived at its next hole, so
     the booms meet in the schedule's order whatever the drilling times (no deadlock the
     schedule did not have); then keep-apart (the allocation's run-time rule): no other boom
     occupies (is moving to or drilling) a hole whose pose clashes with its target (the
     swept capsules, `pose_conflicts`), first come, first served;
   - the move is `CarrierRig.move_joints` ('sync', to the IK target with the feed extension
     inside the software limits): checked against the other booms and replanned around them
     by the carrier rig; a refused move (no clear path now) waits `retry_s` and tries again,
     up to `max_wait_s`, then the hole goes to the end of the boom's queue once (then it is
     skipped); a move that fails (timeout, stopped short, fault) is re-issued up to
     twice; a move that fails (or is refused) with a joint in fault gets the simulated
     operator's recovery (``operator='simulated'``, as the single-boom round: pause_time,
     acknowledge, reset, the pump restarted if it stopped, the hole retried once; at an HMI,
     'hmi', nobody resets automatically); a hole that still fails is skipped with the reason;
   - a boom whose holes are done goes to its park pose (`_step_parking`), out of the way of
     the booms still drilling (a boom standing at its last hole can block another's hole);
   - drilling holds the boom for the coarse-step drilling model's time (jumboctl.plan._drilling)
     of rig time, times ``drill_time_scale`` (0..1, a shorter wait for tests; the records keep
     the model's times), while the other booms go on moving and drilling;
   - the as-drilled data come from the TRUE joints and the TRUE carrier pose (as
     `RoundRunner`), one 'hole' record per hole in the status memory (round id + boom name).
4. Every ``sample_every`` ticks (default 5: 0.1 s) the true distances (the plant's joints and
   the true pose against the plan's profile, `CarrierGeometry`) are kept: the minimum
   boom-boom, boom-body and boom-tunnel distances over the round, the samples with a collision
   (boom-boom or boom-body <= 0) and with tunnel contact (boom-tunnel <= 0), and which boom,
   part and hole came closest to the tunnel. The carrier rig's own minima (from the measured
   joints, every tick) are reported beside them.

With ``feed_roll=True`` the hole poses roll the feed so that the boom lies inside the feed,
toward the tunnel's inside, wherever the boom or the cradle would come within the tunnel stop
distance + 5 cm of the wall (`boom_sites`, jumboctl.plan._sequence.plan_targets); the tunnel
wall is the plan's profile with the previous round's step at the face (`face_step`,
`CarrierGeometry`). At every hole pose of the example plan every part then keeps >= the
tunnel stop distance. With the feed roll the moves to and from those holes have approach legs
(``approach_m``, default APPROACH_M = 0.3 m): a hole whose pose keeps a part within the tunnel
slow distance of the wall has an approach pose, its collar moved approach_m inward (the nearest
wall edge's normal) and approach_m back along the hole (or one of the two, whichever is
clearest; `_approach_poses`), same direction, roll and extension; a
move leaves such a hole through its approach pose and arrives through the new hole's, so the
long moves (the roll unwinding across the roof, wall to wall) start and end 0.3 m off the wall
and the face, where the tracking error of a synchronised move has room, and only the short
legs in and out run inside the tunnel slow zone (each leg checked and replanned by the
carrier rig). `run_carrier_round` (and `jumboctl round --booms N`) turns both the roll and
the rig's tunnel zones (``tunnel_check``) on by default; a `CarrierRoundRunner` alone has the
roll off (``feed_roll``), and a `CarrierRig` without a profile has no tunnel zones. Without
them the direct moves between perimeter holes whose rolls differ much (across the roof, where
the roll unwinds from about +150 to -150 deg) sweep the feed and the boom head through the
wall. With both on the example plan is drilled on one, two and three booms with every part
>= the tunnel stop distance (README). The boom-tunnel distance is measured and reported either
way.

Holds (``fast_holds``, default on): while no boom moves (every boom drilling, waiting or done)
the rig is not ticked: the round clock jumps to the next event (a drilling end, a wait's
retry), as the single-boom round adds its drilling time without ticking (jumboctl.plan._round,
step 4). The booms hold still then (no move in progress; the carrier rig is idle), so only
their holding is left out; as soon as any boom has a move to make, every boom is ticked at
full fidelity again. ``fast_holds=False`` ticks through the holds too.

The round time is the carrier's: from the start until the last boom has retracted from its
last hole and parked. Per boom: holes drilled, positioning (parking included), drilling,
waiting (per reason: plan order, keep-apart, path blocked, i.e. a move the carrier rig refused)
and idle time (waiting + done early), utilisation = (positioning + drilling) / round time,
the moves the rig replanned and refused, the operator's recoveries. Not here (single-boom
round only): e-stop and fault injection, resume, the CANopen bus.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl.boom import RigPose, base_in_tunnel, fk
from jumboctl.boom._placement import transform_directions, transform_points
from jumboctl.errors import ParameterError
from jumboctl.plan._allocation import Allocation, allocate_holes, boom_sites, face_step
from jumboctl.plan._drilling import DrillParams, drill_hole
from jumboctl.plan._model import DrillPlan
from jumboctl.plan._positioning import LaserSetup, estimate_pose, measure
from jumboctl.plan._round import HoleLog, RoundResult, RoundSettings, alarm_activations
from jumboctl.rig import _motion as mo

BOOM_STATES = ("next", "waiting", "moving", "drilling", "recovering", "parking", "done")
_MODE, _FAULT = mo.CS_MODE, mo.MODE_FAULT
APPROACH_M = 0.3  #: m, the contour holes' approach offset, inward and back (module docstring) [E]
APPROACH_GAIN_M = 0.05  #: m an approach pose must be clearer of the wall than its hole's pose


@dataclass
class BoomStats:
    """One boom's round (s of rig time; drilling at the model's times)."""

    name: str
    holes_planned: int = 0
    holes_drilled: int = 0
    holes_skipped: int = 0
    positioning_s: float = 0.0
    drilling_s: float = 0.0
    waiting_s: float = 0.0
    end_s: float = 0.0
    order: list[str] = field(default_factory=list)
    waits: dict[str, float] = field(default_factory=dict)  # s waited per reason
    replanned_moves: int = 0
    refused_moves: int = 0
    recoveries: int = 0  #: the simulated operator's fault recoveries

    def to_dict(self, round_time: float) -> dict[str, Any]:
        """JSON-able, with idle time and utilisation against the round time."""
        busy = self.positioning_s + self.drilling_s
        return {
            "name": self.name, "holes_planned": self.holes_planned,
            "holes_drilled": self.holes_drilled, "holes_skipped": self.holes_skipped,
            "positioning_s": round(self.positioning_s, 3), "drilling_s": round(self.drilling_s, 3),
            "waiting_s": round(self.waiting_s, 3), "idle_s": round(max(round_time - busy, 0.0), 3),
            "end_s": round(self.end_s, 3),
            "utilisation": round(busy / round_time, 4) if round_time > 0 else 0.0,
            "waits_s": {k: round(v, 3) for k, v in sorted(self.waits.items())},
            "replanned_moves": self.replanned_moves, "refused_moves": self.refused_moves,
            "recoveries": self.recoveries, "order": list(self.order),
        }  # fmt: skip


class _Boom:
    """Per-boom state of the carrier round (module docstring, step 3)."""

    def __init__(self, i: int, name: str, order: list[str]) -> None:
        self.i = i
        self.stats = BoomStats(name, holes_planned=len(order), order=list(order))
        self.queue = list(order)
        self.state = "next"
        self.hole: str | None = None
        self.log: HoleLog | None = None
        self.tries = 0
        self.t_mark = 0.0
        self.t_wait0 = math.nan
        self.t_retry = 0.0
        self.t_end = 0.0
        self.t_occ = math.nan
        self.pending: tuple[Any, ...] | None = None
        self.deferred: set[str] = set()
        self.progress = 0  # holes it has arrived at (or skipped, deferred): the plan order
        self.why = ""  # the reason of the wait in progress, since t_why
        self.t_why = math.nan
        self.legs: list[np.ndarray] = []  # the move's joint targets still to go (approach legs)
        self.at: str | None = None  # the hole it last drilled (its pose, until it moves)
        self.recovered = False  # the operator recovered a fault at this hole already
        self.rec_phase = 0
        self.t_rec_end = 0.0
        self.why_failed = ""


class CarrierRoundRunner:
    """A round on a `CarrierRig` (module docstring), advanced by `on_tick` after each
    `rig.step()`.

    plan, settings: as `RoundRunner` (seed, standoff, pose noise, round id); rig: the
    CarrierRig (built on the TRUE pose: ``true_pose`` gives it); memory: the status memory or
    None; allocation: 'ortools' | 'split' or an `Allocation` made already; separation: a
    keep-apart distance on the face (m, default 0: the poses' rule alone); drill_time_scale:
    0..1 (module docstring); time_limit: the OR-Tools search (s); sample_every: the true
    distances every that many ticks; fast_holds: `skip_holds` (module docstring); feed_roll:
    the hole poses with the feed rolled off the tunnel wall (`boom_sites`; module docstring);
    approach_m: the contour holes' approach offset (m; default APPROACH_M with feed_roll, else
    0: off; module docstring); operator: 'simulated' (a faulted boom is reset and its hole
    retried once, step 3) or 'hmi' (no automatic reset: a person at the HMI decides)."""

    def __init__(
        self,
        plan: DrillPlan,
        settings: RoundSettings,
        rig: Any,
        *,
        memory: Any = None,
        allocation: str | Allocation = "ortools",
        separation: float | None = None,
        drill_time_scale: float = 1.0,
        time_limit: float = 5.0,
        retry_s: float = 2.0,
        max_wait_s: float = 300.0,
        sample_every: int = 5,
        fast_holds: bool = True,
        feed_roll: bool = False,
        approach_m: float | None = None,
        operator: str = "simulated",
    ) -> None:
        if not (math.isfinite(drill_time_scale) and 0.0 < drill_time_scale <= 1.0):
            raise ParameterError("drill_time_scale", drill_time_scale, "0 < scale <= 1")
        if operator not in ("simulated", "hmi"):
            raise ParameterError("operator", operator, "simulated | hmi")
        self.operator = operator
        self.plan = plan
        self.settings = settings
        self.round_id = settings.round_id or f"{plan.plan_id}-{int(time.time())}"
        self.rig = rig
        self.carrier = rig.carrier
        self.memory = memory
        self.alloc_in = allocation
        self.separation = separation
        self.drill_time_scale = float(drill_time_scale)
        self.time_limit = float(time_limit)
        self.retry_s = float(retry_s)
        self.max_wait_s = float(max_wait_s)
        self.rng = np.random.default_rng(settings.seed)
        self.drill = DrillParams()
        self.state = "idle"
        self.allocation: Allocation | None = None
        self.split: Allocation | None = None
        self.booms: list[_Boom] = []
        self.logs: list[HoleLog] = []
        # (boom, hole, from the first move's start, to the hole's record) s from the start
        self.occupations: list[tuple[int, str, float, float]] = []
        self.q: list[dict[str, np.ndarray]] = []
        self.true_pose, self.estimated_pose = true_pose(plan, settings)
        self.t0 = math.nan
        self.t_end = math.nan
        self.min_true: dict[str, float] = {"boom_boom_m": math.inf, "boom_body_m": math.inf,
                                           "boom_tunnel_m": math.inf}  # fmt: skip
        self.collision_samples = 0
        self.tunnel_contact_samples = 0
        self.samples = 0
        self.current_tunnel: tuple[float, str, str, str] | None = (math.inf, "", "", "")
        self.sample_every = int(sample_every)
        self.fast_holds = bool(fast_holds)
        self.feed_roll = bool(feed_roll)
        am = (APPROACH_M if feed_roll else 0.0) if approach_m is None else float(approach_m)
        if not (math.isfinite(am) and 0.0 <= am <= 1.0):
            raise ParameterError("approach_m", approach_m, "0 .. 1 m")
        self.approach_m = am
        self.q_in: list[dict[str, np.ndarray]] = []
        self.skipped = 0.0
        self._ticks = 0
        from jumboctl.boom.geometry import CarrierGeometry

        self.geometry = CarrierGeometry(self.carrier, plan.profile, self.true_pose,
                                        face_step=face_step(plan))  # fmt: skip
        self._yz = {h.hole_id: h.collar[1:].copy() for h in plan.holes}

    # ---- planning ------------------------------------------------------------------------------
    def prepare(self) -> None:
        """Laser positioning, IK per boom, the allocation, the joint targets."""
        from jumboctl.plan._runner import _soft_clip

        rd = measure(self.true_pose, self.plan.reference_point, self.plan.reference_direction,
                     LaserSetup(), self.rng)  # fmt: skip
        self.estimated_pose = estimate_pose(rd, self.plan.reference_point,
                                            self.plan.reference_direction)  # fmt: skip
        q0 = [pg.q_meas.copy() for pg in self.rig.programs]
        sites = boom_sites(self.plan, self.carrier, self.estimated_pose, q0,
                           feed_roll=self.feed_roll)  # fmt: skip
        if isinstance(self.alloc_in, Allocation):
            self.allocation = self.alloc_in
        else:
            self.allocation = allocate_holes(
                self.plan, self.carrier, self.estimated_pose, method=self.alloc_in,
                separation=self.separation, sites=sites, time_limit=self.time_limit,
            )  # fmt: skip
        self.separation = self.allocation.separation_m
        pr = self.allocation.problem
        self._pos = {} if pr is None else {
            self.plan.holes[i].hole_id: k for k, i in enumerate(pr.holes)}  # fmt: skip
        self.split = allocate_holes(self.plan, self.carrier, self.estimated_pose, method="split",
                                    separation=self.separation, sites=sites)  # fmt: skip
        self.q = []
        for b, site in enumerate(sites):
            pg = self.rig.programs[b]
            self.q.append({self.plan.holes[int(i)].hole_id: _soft_clip(pg, q)
                           for i, q in site.reach.items()})  # fmt: skip
        self.q_in = self._approach_poses(sites) if self.approach_m > 0.0 else [
            {} for _ in sites]  # fmt: skip
        self.booms = [_Boom(b, self.carrier.booms[b].name, self.allocation.per_boom[b])
                      for b in range(self.carrier.n)]  # fmt: skip
        self.state = "prepared"

    def _approach_poses(self, sites: list[Any]) -> list[dict[str, np.ndarray]]:
        """Per boom, {hole id: the approach pose} of the holes whose pose keeps a part within
        the tunnel slow distance of the wall (module docstring): the collar moved approach_m
        inward (the nearest wall edge's normal) and approach_m back along the hole, or only one
        of the two, the same direction, feed roll and extension (IK inside the software
        limits), whichever keeps the boom clearest of the wall; a hole whose candidates are not
        APPROACH_GAIN_M clearer than its own pose is approached directly."""
        from jumboctl.boom import UnreachableError, ik
        from jumboctl.boom._placement import transform_holes, tunnel_to_base
        from jumboctl.plan._allocation import inward_normals
        from jumboctl.plan._runner import _soft_clip
        from jumboctl.plan._sequence import rig_envelope

        if self.plan.profile is None:
            return [{} for _ in sites]
        slow = float(self.carrier.proximity.tunnel_slow_distance_m)
        n_in = inward_normals(self.geometry, self.plan)
        a = self.approach_m
        out: list[dict[str, np.ndarray]] = []
        for b, site in enumerate(sites):
            env = rig_envelope(self.carrier.rig_config(b))
            T = tunnel_to_base(self.estimated_pose, self.carrier.booms[b].mount)
            pg = self.rig.programs[b]
            poses: dict[str, np.ndarray] = {}
            for k, q in site.reach.items():
                d_hole = float(self.geometry.part_tunnel_distances(b, q).min())
                if d_hole >= slow:
                    continue
                h = self.plan.holes[k]
                best, d_best = None, d_hole + APPROACH_GAIN_M
                for a_in, a_back in ((a, a), (a, 0.0), (0.0, a)):  # the clearest of these
                    c, d = transform_holes(
                        T, (h.collar + a_in * n_in[k] - a_back * h.direction)[None, :],
                        h.direction[None, :])  # fmt: skip
                    try:
                        r = ik(env.boom, c[0], d[0], feed_roll=float(q[3]),
                               feed_extension=float(q[6]))  # fmt: skip
                    except (UnreachableError, ParameterError):
                        continue
                    if not env.feasible(r.q):
                        continue
                    qa = _soft_clip(pg, r.q)
                    d_a = float(self.geometry.part_tunnel_distances(b, qa).min())
                    if d_a > d_best:
                        best, d_best = qa, d_a
                if best is not None:
                    poses[h.hole_id] = best
            out.append(poses)
        return out

    def _legs(self, bm: _Boom) -> list[np.ndarray]:
        """The joint targets of boom bm's move to its hole from where it is: its last hole's
        approach pose first (depart) if it stands at that hole, the new hole's approach pose
        (unless it is there), then the hole."""
        assert bm.hole is not None
        q_now = self.rig.programs[bm.i].q_meas
        legs = []
        qi = self.q_in[bm.i]
        if bm.at is not None and bm.at in qi and bm.at in self.q[bm.i] and float(
                np.max(np.abs(q_now - self.q[bm.i][bm.at]))) < 0.05:  # fmt: skip
            legs.append(qi[bm.at])
        if bm.hole in qi and float(np.max(np.abs(q_now - qi[bm.hole]))) > 0.02:
            legs.append(qi[bm.hole])
        legs.append(self.q[bm.i][bm.hole])
        return legs

    def start(self) -> None:
        """Start the prepared round (the rig active); the 'start' record."""
        if self.state != "prepared":
            raise RuntimeError(f"round is {self.state}; prepare() first")
        self.t0 = self.clock()
        if self.memory is not None:
            assert self.allocation is not None
            self.memory.round(self.clock(), self.round_id, "start", data={
                "plan": self.plan.to_dict(), "settings": self.settings.to_dict(),
                "carrier": self.carrier.name, "allocation": self.allocation.to_dict(),
                "true_pose": self.true_pose.__dict__,
                "estimated_pose": self.estimated_pose.__dict__,
            })  # fmt: skip
            self.memory.commit()
        self.state = "running"

    def clock(self) -> float:
        """The round clock (s): rig time plus the time skipped while every boom held still."""
        return float(self.rig.t) + self.skipped

    def skip_holds(self) -> float:
        """If no boom moves (each drills, waits or is done) and ``fast_holds`` is on, advance
        the round clock to the next event (a drilling end, a wait's retry) without ticking the
        rig, and return the time skipped (s; 0 when a boom moves or has a move to issue)."""
        if not self.fast_holds or self.state != "running":
            return 0.0
        ev = []
        for bm in self.booms:
            if bm.state == "drilling":
                ev.append(bm.t_end)
            elif bm.state == "waiting":
                ev.append(bm.t_retry)
            elif bm.state != "done":
                return 0.0
        if not ev or not self.rig.idle():
            return 0.0
        dt = min(ev) - self.clock()
        if dt <= self.rig.ts:
            return 0.0
        dt = math.floor(dt / self.rig.ts) * self.rig.ts  # whole ticks: events stay on the grid
        self.skipped += dt
        return dt

    @property
    def ended(self) -> bool:
        """True once every boom is done."""
        return self.state == "done"

    # ---- the machine ---------------------------------------------------------------------------
    def on_tick(self) -> None:
        """Advance every boom after a carrier tick; keep the true distances."""
        if self.state != "running":
            return
        self._ticks += 1
        if self._ticks % self.sample_every == 0 or self.state != "running":
            self._sample()
        for bm in self.booms:
            while self._step(bm):
                pass
        if all(bm.state == "done" for bm in self.booms):
            self._sample()
            self.t_end = self.clock()
            self.state = "done"
            if self.memory is not None:
                self.memory.round(self.clock(), self.round_id, "done",
                                  data={"holes": sum(len(r) for r in self.allocation.per_boom)
                                        if self.allocation else 0})  # fmt: skip
                self.memory.commit()

    def _sample(self) -> None:
        """The true distances now (the plant's joints and drill travels, the true pose, the
        plan's tunnel profile)."""
        tr = [sim.truth() for sim in self.rig.rigs]
        p = self.geometry.distances([x.q for x in tr], [x.travel for x in tr])
        m = self.min_true
        m["boom_boom_m"] = min(m["boom_boom_m"], p.boom_boom_m)
        m["boom_body_m"] = min(m["boom_body_m"], p.boom_body_m)
        m["boom_tunnel_m"] = min(m["boom_tunnel_m"], p.boom_tunnel_m)
        if p.boom_boom_m <= 0.0 or p.boom_body_m <= 0.0:
            self.collision_samples += 1
        if p.boom_tunnel_m <= 0.0:
            self.tunnel_contact_samples += 1
        ct = self.current_tunnel
        if ct is not None and p.boom_tunnel_part is not None and p.boom_tunnel_m < ct[0]:
            b = p.boom_tunnel_part[0]
            self.current_tunnel = (p.boom_tunnel_m, self.carrier.booms[b].name,
                                   p.boom_tunnel_part[1], self.booms[b].hole or "")
        self.samples += 1

    def _clashes(self, bm: _Boom) -> bool:
        """The keep-apart rule: another boom occupies (moves to or drills) a hole too close on
        the face, or whose pose clashes with bm's pose at its hole (the allocation's rule)."""
        assert bm.hole is not None
        prob = self.allocation.problem if self.allocation is not None else None
        pos = self._pos
        sep = float(self.separation or 0.0)
        for o in self.booms:
            if o is bm or o.hole is None or o.state not in ("moving", "drilling"):
                continue
            if prob is not None and bm.hole in pos and o.hole in pos:
                if prob.clash(pos[bm.hole], bm.i, pos[o.hole], o.i):
                    return True
            elif np.linalg.norm(self._yz[bm.hole] - self._yz[o.hole]) < sep:
                return True
        return False

    def _step(self, bm: _Boom) -> bool:
        """One transition of boom bm; False when it waits for rig time."""
        rig = self.rig
        t = self.clock()
        if bm.state == "next":
            if not bm.queue:
                bm.stats.end_s = bm.t_end - self.t0 if bm.stats.order else 0.0
                bm.state = "parking"
                bm.t_retry = t
                bm.t_wait0 = t
                bm.t_mark = math.nan
                return True
            bm.hole = bm.queue.pop(0)
            h = self.plan.hole(bm.hole)
            bm.log = HoleLog(bm.hole, h.hole_type, "skipped", planned_collar=h.collar.tolist(),
                             planned_toe=h.toe.tolist())  # fmt: skip
            bm.tries = 0
            bm.recovered = False
            bm.t_wait0 = t
            bm.t_retry = t
            bm.state = "waiting"
            return True
        if bm.state == "waiting":
            assert bm.hole is not None and bm.log is not None
            if t < bm.t_retry - 1e-9:
                return False
            need = self.allocation.order.get(bm.hole, {}) if self.allocation else {}
            if any(self.booms[ob].progress < v for ob, v in need.items()):
                return self._wait_more(bm, t, "plan order")
            if self._clashes(bm):
                return self._wait_more(bm, t, "keep-apart")
            bm.legs = self._legs(bm)
            ack = rig.move_joints(bm.i, bm.legs[0], mode="sync")
            if not ack.accepted and self._may_recover(bm):
                return self._recover(bm, t, ack.reason)  # a joint faulted while it stood
            if not ack.accepted:
                bm.stats.refused_moves += 1
                return self._wait_more(bm, t, "path blocked" if "blocked" in ack.reason
                                       or "not clear" in ack.reason else ack.reason)
            bm.legs.pop(0)
            if ack.reason.startswith("replanned"):
                bm.stats.replanned_moves += 1
            self._note_wait(bm, t)
            bm.stats.waiting_s += t - bm.t_wait0
            if bm.tries == 0:
                bm.t_occ = t
            bm.tries += 1
            bm.log.attempts += 1
            bm.t_mark = t
            bm.state = "moving"
            return False
        if bm.state == "moving":
            if not rig.idle(bm.i):
                return False
            assert bm.log is not None
            bm.log.t_position += t - bm.t_mark
            bm.stats.positioning_s += t - bm.t_mark
            pg = rig.programs[bm.i]
            last = pg.moves[-1] if pg.moves else None
            plan = rig.plans[bm.i]
            ok = last is not None and last.state == "done" and (plan is None or not plan.failed)
            if ok and bm.legs:  # an approach leg reached: the next one (checked by the rig)
                bm.at = None
                ack = rig.move_joints(bm.i, bm.legs[0], mode="sync")
                if ack.accepted:
                    bm.legs.pop(0)
                    bm.stats.replanned_moves += ack.reason.startswith("replanned")
                    bm.t_mark = t
                    return False
                bm.stats.refused_moves += 1
                bm.t_wait0 = t
                bm.t_retry = t + self.retry_s
                bm.state = "waiting"
                self._note_wait(bm, t, "path blocked")
                return False
            if ok:
                bm.progress += bm.hole not in bm.deferred  # arrived (a deferred one: counted)
                return self._drill_start(bm)
            why = (plan.failed if plan is not None and plan.failed else
                   (last.reason or last.state) if last is not None else "no move")  # fmt: skip
            faulted = self._faulted(bm.i)
            if bm.tries < 3 and not faulted:
                bm.t_wait0 = t
                bm.t_retry = t
                bm.state = "waiting"
                return True
            if faulted and self._may_recover(bm):
                return self._recover(bm, t, why)
            bm.log.reason = f"move failed: {why}"
            return self._record(bm)
        if bm.state == "recovering":
            return self._step_recovery(bm, t)
        if bm.state == "parking":
            return self._step_parking(bm, t)
        if bm.state == "drilling":
            if t < bm.t_end - 1e-9:
                return False
            return self._drill_end(bm)
        return False

    def _step_parking(self, bm: _Boom, t: float) -> bool:
        """Its holes done, the boom goes to its park pose, out of the others' way (the move
        checked and replanned by the rig; a refused one retried every retry_s up to
        max_wait_s, then it stays where it is)."""
        rig = self.rig
        pg = rig.programs[bm.i]
        if math.isfinite(bm.t_mark):  # the park move is running
            if not rig.idle(bm.i):
                return False
            bm.stats.positioning_s += t - bm.t_mark
            bm.state = "done"
            return False
        if t < bm.t_retry - 1e-9:
            return False
        mo_ = pg.cfg.motion
        q = np.asarray(mo_.q_park, dtype=float)
        at_park = float(np.max(np.abs(pg.q_meas - q))) < 0.02
        if at_park or t - bm.t_wait0 > self.max_wait_s or pg.state != "active":
            bm.state = "done"
            return False
        ack = rig.move_joints(bm.i, q, mode="sync", travel=mo_.travel_park)
        if not ack.accepted:
            bm.stats.refused_moves += 1
            bm.t_retry = t + self.retry_s
            return False
        bm.stats.replanned_moves += ack.reason.startswith("replanned")
        bm.t_mark = t
        return False

    def _faulted(self, i: int) -> bool:
        """Boom i's program is not active, or a joint of it is in fault."""
        pg = self.rig.programs[i]
        return pg.state != "active" or bool(np.any(pg.cs[:, _MODE] == _FAULT))

    def _may_recover(self, bm: _Boom) -> bool:
        """The simulated operator recovers a faulted boom once per hole; at an HMI the real
        operator does (the hole fails with its reason, as before)."""
        return self.operator == "simulated" and not bm.recovered and self._faulted(bm.i)

    def _recover(self, bm: _Boom, t: float, why: str) -> bool:
        """The simulated operator (as `RoundRunner`): after pause_time, acknowledge, reset,
        start the pump if it stopped, then retry the hole once."""
        bm.state = "recovering"
        bm.rec_phase = 0
        bm.t_retry = t + self.settings.pause_time
        bm.why_failed = why
        bm.stats.recoveries += 1
        pg = self.rig.programs[bm.i]
        pg._log("round", "operator", f"{bm.stats.name}: recovering at {bm.hole}: {why}",
                {"boom": bm.stats.name, "hole": bm.hole, "reason": why})  # fmt: skip
        return False

    def _step_recovery(self, bm: _Boom, t: float) -> bool:
        pg = self.rig.programs[bm.i]
        if t < bm.t_retry - 1e-9:
            return False
        if bm.rec_phase == 0:  # acknowledge and reset (the faults clear at the next tick)
            pg.acknowledge()
            pg.reset()
            bm.rec_phase = 1
            bm.t_retry = t + self.rig.ts
            bm.t_rec_end = t + 20.0
            return False
        if bm.rec_phase == 1:
            if pg.pump.state != "running":
                pg.pump_start()
            bm.rec_phase = 2
            return False
        if not self._faulted(bm.i):
            bm.recovered = True
            bm.t_wait0 = t
            bm.t_retry = t
            bm.state = "waiting"
            return True
        if t >= bm.t_rec_end:
            assert bm.log is not None
            bm.log.reason = f"move failed: {bm.why_failed}; not recovered ({pg.state})"
            return self._record(bm)
        return False

    def _note_wait(self, bm: _Boom, t: float, why: str = "") -> None:
        """Book the wait since the last retry to its reason; ``why`` the reason from now."""
        if bm.why and math.isfinite(bm.t_why):
            bm.stats.waits[bm.why] = bm.stats.waits.get(bm.why, 0.0) + t - bm.t_why
        bm.why, bm.t_why = why, t

    def _wait_more(self, bm: _Boom, t: float, why: str) -> bool:
        self._note_wait(bm, t, why)
        if t - bm.t_wait0 > self.max_wait_s:
            self._note_wait(bm, t)
            assert bm.log is not None and bm.hole is not None
            if bm.hole not in bm.deferred and bm.queue:  # try it again after the others
                bm.deferred.add(bm.hole)
                bm.stats.waiting_s += t - bm.t_wait0
                bm.queue.append(bm.hole)
                bm.progress += 1
                bm.hole, bm.log = None, None
                bm.state = "next"
                return True
            bm.stats.waiting_s += t - bm.t_wait0
            bm.log.reason = f"waited {t - bm.t_wait0:.0f} s: {why}"
            return self._record(bm)
        bm.t_retry = t + self.retry_s
        return False

    def _drill_start(self, bm: _Boom) -> bool:
        assert bm.hole is not None
        h = self.plan.hole(bm.hole)
        mount = self.carrier.booms[bm.i].mount
        boom = self.rig.programs[bm.i].layout.boom
        T = base_in_tunnel(self.true_pose, mount)
        pose = fk(boom, self.rig.rigs[bm.i].truth().q)
        c = transform_points(T, pose.collar)
        u = transform_directions(T, pose.direction)
        u = u / np.linalg.norm(u)
        res = drill_hole(h.length, h.diameter, self.drill, self.rng)
        dev = self.rng.normal(0.0, self.drill.deviation * res.depth, 3)
        dev -= dev.dot(u) * u
        Te = base_in_tunnel(self.estimated_pose, mount)
        c_meas = transform_points(Te, fk(boom, self.rig.programs[bm.i].q_meas).collar)
        bm.pending = (c, u, res, c + res.depth * u + dev, c_meas)
        bm.at = bm.hole
        bm.t_end = self.clock() + res.total * self.drill_time_scale
        bm.state = "drilling"
        return True

    def _drill_end(self, bm: _Boom) -> bool:
        assert bm.pending is not None and bm.log is not None and bm.hole is not None
        c, u, res, toe, c_meas = bm.pending
        bm.pending = None
        h = self.plan.hole(bm.hole)
        g = bm.log
        g.status = "drilled"
        g.actual_collar, g.actual_toe = c.tolist(), toe.tolist()
        g.collar_error = float(np.linalg.norm((c - h.collar)[1:]))
        g.collar_error_measured = float(np.linalg.norm((c_meas - h.collar)[1:]))
        g.measurement_error = float(np.linalg.norm((c - c_meas)[1:]))
        g.toe_error = float(np.linalg.norm(toe - h.toe))
        g.direction_error = float(math.acos(min(1.0, float(u @ h.direction))))
        g.t_collar, g.t_drill, g.t_retract = res.t_collar, res.t_drill, res.t_retract
        g.anti_jams, g.depth = res.anti_jams, res.depth
        g.mwd = np.round(res.mwd[:, 1:], 5).tolist()
        bm.stats.drilling_s += res.total * self.drill_time_scale
        return self._record(bm)

    def _record(self, bm: _Boom) -> bool:
        assert bm.log is not None
        g = bm.log
        self.logs.append(g)
        if g.status == "drilled":
            bm.stats.holes_drilled += 1
        else:
            bm.stats.holes_skipped += 1
        if self.memory is not None:
            self.memory.round(self.clock(), self.round_id, "hole", hole=g.hole_id,
                              data={**g.to_dict(), "boom": bm.stats.name})  # fmt: skip
            self.memory.commit()
        bm.t_end = self.clock()
        if g.status != "drilled" and bm.hole not in bm.deferred:
            bm.progress += 1  # skipped: the others need not wait for it
        if math.isfinite(bm.t_occ):
            self.occupations.append((bm.i, g.hole_id, bm.t_occ - self.t0, bm.t_end - self.t0))
        bm.t_occ = math.nan
        bm.hole, bm.log = None, None
        bm.state = "next"
        return True

    # ---- results -------------------------------------------------------------------------------
    def result(self, *, wall_time: float = 0.0, db: str = "", alarms: list[Any] | None = None
               ) -> CarrierRoundResult:  # fmt: skip
        """The round (state 'done' or 'interrupted')."""
        t_now = self.t_end if math.isfinite(self.t_end) else self.clock()
        rt = t_now - self.t0 if math.isfinite(self.t0) else 0.0
        for bm in self.booms:
            if bm.state != "done":
                bm.stats.end_s = rt
        drill_time = sum(g.t_collar + g.t_drill + g.t_retract for g in self.logs)
        res = RoundResult(
            round_id=self.round_id, plan=self.plan, holes=list(self.logs),
            state="done" if self.ended else "interrupted", true_pose=self.true_pose,
            estimated_pose=self.estimated_pose, rig_time=rt, drill_time=drill_time, pauses=[],
            alarms=alarms or [], wall_time=wall_time, db=db, settings=self.settings,
            skipped_ik=dict(self.allocation.unreachable) if self.allocation else {},
        )  # fmt: skip
        assert self.allocation is not None
        return CarrierRoundResult(
            round=res, carrier=self.carrier.name, round_time=rt,
            booms=[bm.stats for bm in self.booms], allocation=self.allocation,
            split_estimate=None if self.split is None else self.split.makespan_s,
            min_true=dict(self.min_true), min_measured=dict(self.rig.min_seen),
            collision_samples=self.collision_samples, samples=self.samples,
            tunnel_contact_samples=self.tunnel_contact_samples,
            closest_tunnel=self.current_tunnel,
            stop_distance=float(self.carrier.proximity.stop_distance_m),
            tunnel_stop_distance=float(self.carrier.proximity.tunnel_stop_distance_m),
            drill_time_scale=self.drill_time_scale,
            occupations=list(self.occupations),
            proximity_stops=sum(int(g.moves_aborted) for g in getattr(self.rig, "guards", [])),
        )  # fmt: skip


def true_pose(plan: DrillPlan, s: RoundSettings) -> tuple[RigPose, RigPose]:
    """The carrier's true pose (the settings' noise, as `prepare_round`) and a placeholder
    estimate (the laser measurement in `prepare` replaces it)."""
    nx, ny, nh = s.pose_noise
    g = np.random.default_rng(s.seed + 1000)
    true = RigPose(x=-s.standoff + float(g.normal(0, nx)), y=float(g.normal(0, ny)),
                   heading=float(g.normal(0, nh)))  # fmt: skip
    return true, true


@dataclass
class CarrierRoundResult:
    """A round on N booms: the merged `RoundResult` (every hole, in completion order), the
    per-boom statistics, the allocation and the distances over the round (m)."""

    round: RoundResult
    carrier: str
    round_time: float
    booms: list[BoomStats]
    allocation: Allocation
    split_estimate: float | None
    min_true: dict[str, float]
    min_measured: dict[str, float]
    collision_samples: int
    samples: int
    tunnel_contact_samples: int
    closest_tunnel: tuple[float, str, str, str] | None
    stop_distance: float
    tunnel_stop_distance: float
    drill_time_scale: float = 1.0
    occupations: list[tuple[int, str, float, float]] = field(default_factory=list)
    proximity_stops: int = 0

    def summary(self) -> dict[str, Any]:
        """JSON-able: the single-boom summary's fields plus the carrier's."""
        s = self.round.summary()

        def f(x: float) -> float | None:
            return round(x, 4) if math.isfinite(x) else None

        s["round_time_s"] = round(self.round_time, 3)  # the carrier's: start to last retract
        s["carrier"] = {
            "name": self.carrier, "booms": len(self.booms),
            "round_time_s": round(self.round_time, 3),
            "drill_time_scale": self.drill_time_scale,
            "per_boom": [b.to_dict(self.round_time) for b in self.booms],
            "allocation": {k: v for k, v in self.allocation.to_dict().items() if k != "booms"},
            "split_estimate_s": None if self.split_estimate is None else round(
                self.split_estimate, 3),
            "min_distance_true_m": {k: f(v) for k, v in self.min_true.items()},
            "min_distance_measured_m": {k: f(v) for k, v in self.min_measured.items()},
            "stop_distance_m": self.stop_distance,
            "tunnel_stop_distance_m": self.tunnel_stop_distance,
            "distance_samples": self.samples,
            "collision_samples": self.collision_samples,
            "tunnel_contact_samples": self.tunnel_contact_samples,
            "closest_to_tunnel": None if self.closest_tunnel is None else {
                "distance_m": f(self.closest_tunnel[0]), "boom": self.closest_tunnel[1],
                "part": self.closest_tunnel[2], "hole": self.closest_tunnel[3]},
            "moves_stopped_short": self.proximity_stops,
        }  # fmt: skip
        return s


def run_carrier_round(
    plan: DrillPlan,
    carrier: Any,
    settings: RoundSettings | None = None,
    db: str | Path | None = "out/round.db",
    *,
    allocation: str | Allocation = "ortools",
    separation: float | None = None,
    drill_time_scale: float = 1.0,
    time_limit: float = 5.0,
    progress: Any = None,
    max_rig_time: float | None = None,
    tunnel_check: bool = True,
    fast_holds: bool = True,
    feed_roll: bool = True,
    approach_m: float | None = None,
) -> CarrierRoundResult:
    """Run a round on the carrier's booms (module docstring) on a CarrierRig of its own:
    `rig.step(); runner.on_tick()` until every boom is done (or ``max_rig_time`` s).
    tunnel_check: give the carrier rig the plan's profile (with the plan's `face_step`), so
    that its proximity check and move planning keep the booms off the tunnel (module
    docstring); feed_roll: the hole poses with the feed rolled off the wall (module docstring);
    both on by default (a plan without a profile has no tunnel to check); approach_m: the
    contour holes' approach offset (module docstring)."""
    from jumboctl.rig import CarrierRig, StatusMemory

    s = settings or RoundSettings()
    w0 = time.perf_counter()
    rid = s.round_id or f"{plan.plan_id}-{int(time.time())}"
    s = RoundSettings(**{**s.__dict__, "round_id": rid})
    if s.controller != "fuzzy":
        raise ParameterError("controller", s.controller, "fuzzy (the carrier's rig data)")
    mem = None
    if db is not None:
        db = Path(db)
        db.parent.mkdir(parents=True, exist_ok=True)
        mem = StatusMemory(db, rig=carrier.name, config={"command": "round", **s.to_dict(),
                                                         "carrier": carrier.name})  # fmt: skip
    tp, _ = true_pose(plan, s)
    rig = CarrierRig(carrier, rig_pose=tp, tunnel=plan.profile if tunnel_check else None,
                     face_step=face_step(plan) if tunnel_check else None, seed=s.seed,
                     memories=[mem] * carrier.n)  # fmt: skip
    runner = CarrierRoundRunner(plan, s, rig, memory=mem, allocation=allocation,
                                separation=separation, drill_time_scale=drill_time_scale,
                                time_limit=time_limit, fast_holds=fast_holds,
                                feed_roll=feed_roll, approach_m=approach_m)  # fmt: skip
    try:
        if not rig.start_up():
            raise RuntimeError("the carrier's booms did not start: "
                               + ", ".join(pg.state for pg in rig.programs))  # fmt: skip
        runner.prepare()
        runner.start()
        runner.on_tick()
        assert runner.allocation is not None
        limit = max_rig_time if max_rig_time is not None else (
            3.0 * runner.allocation.makespan_s * drill_time_scale + 1800.0)  # fmt: skip
        n_done = 0
        while not runner.ended and runner.clock() - runner.t0 < limit:
            if runner.skip_holds() <= 0.0:
                rig.step()
            runner.on_tick()
            if progress is not None and len(runner.logs) != n_done:
                n_done = len(runner.logs)
                progress(n_done, sum(len(r) for r in runner.allocation.per_boom), runner.clock())
        if mem is not None:
            mem.commit()
    finally:
        if mem is not None:
            mem.close()
    alarms = alarm_activations(db, mem.run_id) if mem is not None and db is not None else []
    return runner.result(wall_time=time.perf_counter() - w0, db=str(db or ""), alarms=alarms)
