"""The N-boom rig: one RigProgram + SimulatedRig per boom on one carrier, collision avoidance.

Schedule, per supervision period Ts (the booms' common period):

    proximity check          measured joints of every boom -> CarrierGeometry.distances; per
                             boom a speed override (below), the BOOM_PROXIMITY alarm and record
    every boom: supervise    its RigProgram's supervision task (unchanged)
    every boom: Ts/dt fast   its motion task + plant: one compiled chunk per boom
    cycles                   (jumboctl.rig.Runtime's fused path) when it has a pump station of
                             its own; booms on a SHARED station run cycle by cycle, interleaved,
                             so that the station's node sees the sum of their valve flows in the
                             same step (jumboctl.rig._simrig E_Q_EXT / E_PUMP_EXT)
    loads, oil temperature   per boom (a shared station: one tank, the losses summed)

A carrier of one boom is today's rig (its synchronised moves straight: jumboctl.rig._carrier):
one Runtime ticked as before, the override never set (no other boom; the tunnel check acts
only if a profile is given).

Collision avoidance (per boom i, every supervision tick; distances d from the measured joints):

- d_i: the distance of boom i to its nearest other boom or the carrier body, with the zones
  (slow, stop) = proximity.slow/stop_distance_m; the tunnel distance with the tunnel zones;
- approaching: boom i's own commanded motion closes the gap: the distance with boom i moved a
  small step along its commanded direction (the remaining path of its profiles, or its jog
  velocity) is smaller than now. Only approaching motion is slowed: a boom may always move
  away, and a boom at rest is never moved;
- the predicted distance d_p = d - v_c (Ts + tau_lag + k/(2 R)): v_c the closing speed of
  the gap now (both booms' commanded motion), k the override factor in force, R = the fast
  task's override rate (jumboctl.rig._motion _OVR_RATE; the reference stops from k in k/R s,
  travelling v_c k/(2R)), tau_lag the joints' lag behind their reference [E];
- inside the slow zone the CLOSING speed is limited, linearly from slow_speed_m_s at the slow
  distance to 0 at the stop distance: v_allow = slow_speed·clip((d_p - stop)/(slow - stop),
  0, 1); the override factor k* = min(1, v_allow / v_f), v_f the closing speed at full
  override of every boom closing that gap (two booms share the allowance); motion along the
  gap (not closing it) keeps its speed; the smaller of the boom and tunnel zones' factors;
  the program's fast task ramps to it (GS_OVR_SET = 1 - k*); below K_MIN = 0.05 k* = 0 (no
  endless creep toward the stop distance); while the boom approaches, k* rises by at most
  K_RISE = 0.5 per s (it falls at once): the distance of a lightly damped boom at full reach
  swings by centimetres, and an override that followed it at once would drive that swing (a
  loop through the boom's first mode); a stopped boom stays stopped while it would
  approach, until its distance exceeds stop + max(0.25 (slow - stop), 0.1 m) and the distance
  at the stop + 0.1 m (hysteresis: the boom's own bounce after the stop does not release it).
  k* = 0 stops the boom short: BOOM_PROXIMITY (value: d), a memory record ("safety"); the
  move's deadline is extended by the time it is held back, and a move held stopped for
  wait_limit s is aborted ("stopped short") so that a planted conflict ends with both booms
  at rest.

Moves (`move_joints`, `move_to_hole`): the direct joint path (sync: straight in actuator space;
sequenced: its phases) is checked with `CarrierGeometry.path_clear` against the other booms
(where they are and where their moves go); a blocked path is replanned in joint space
(jumboctl.rig._planner: OMPL's RRT-Connect), the plan checked again with path_clear before it
starts, and run as a chain of synchronised moves.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jumboctl.boom import (
    RigPose,
    UnreachableError,
    actuators_to_joints_nb,
    ik,
    joints_to_actuators,
)
from jumboctl.boom._placement import transform_holes, tunnel_to_base
from jumboctl.boom.geometry import CarrierGeometry, Proximity
from jumboctl.errors import ParameterError
from jumboctl.rig import _motion as mo
from jumboctl.rig._alarms import AlarmManager
from jumboctl.rig._carrier import CarrierConfig
from jumboctl.rig._memory import StatusMemory
from jumboctl.rig._program import Ack, RigProgram
from jumboctl.rig._runtime import Runtime
from jumboctl.rig._simrig import (
    E_G_EXT,
    E_G_VALVES,
    E_LOSS,
    E_PUMP_EXT,
    E_Q_EXT,
    E_Q_VALVES,
    E_T_OIL,
    SimulatedRig,
)

TAU_LAG = 0.15  #: s, the joints' lag behind their reference in the stopping prediction [E]
WAIT_LIMIT = 3.0  #: s a move may be held stopped by the proximity check before it is aborted
K_MIN = 0.05  #: the smallest override factor; below it the boom stops (no endless creep)
K_RISE = 0.5  #: 1/s, the fastest rise of the override factor while a boom approaches
_RELEASE = 0.25  #: a stopped boom is released beyond stop + max(0.25 (slow - stop), 0.1 m)
_PROBE = 0.01  #: the probe step along a boom's commanded direction (m or rad, largest actuator)


@dataclass
class _Plan:
    """A replanned move being run as a chain of synchronised moves (joint waypoints)."""

    waypoints: list[NDArray[np.float64]]
    travel: float | None
    k: int = 0
    move_id: int | None = None
    done: bool = False
    failed: str = ""


@dataclass
class _BoomGuard:
    """Per-boom state of the proximity check."""

    d_prev: float = math.inf
    t_prev: float = math.inf
    k_set: float = 1.0
    stopped: bool = False
    t_stopped: float = 0.0
    d_stop: float = 0.0  #: the distance at which it was stopped (m)
    v_full: float = 0.2  #: the reference speed at full override (piston units/s), last seen
    moves_aborted: int = 0


class CarrierRig:
    """N booms on one carrier (module docstring).

    carrier: the data set; rig_pose: the rig in the tunnel frame; tunnel: the tunnel profile
    (jumboctl.plan.TunnelProfile) or None; seed: sensor noise (boom i uses seed + i); q0: start
    poses (default the park poses); memories: one StatusMemory per boom or None; record: keep
    each boom's Recorder; avoid: run the collision avoidance (False: the bare booms, for
    comparisons); wait_limit: s a move may stay held before it is aborted; tunnel_offset (m):
    the walls this far outside the profile (CarrierGeometry: the previous round's look-out);
    face_step: the excavated step at the face (jumboctl.boom.geometry.FaceStep, e.g.
    jumboctl.plan.face_step(plan)) or None.
    """

    def __init__(
        self,
        carrier: CarrierConfig,
        *,
        rig_pose: RigPose | None = None,
        tunnel: Any = None,
        seed: int = 0,
        q0: Sequence[NDArray[np.float64] | None] | None = None,
        memories: Sequence[StatusMemory | None] | None = None,
        record: bool = False,
        avoid: bool = True,
        wait_limit: float = WAIT_LIMIT,
        tunnel_offset: float = 0.0,
        face_step: Any = None,
    ) -> None:
        self.carrier = carrier
        self.n = carrier.n
        self.rig_pose = rig_pose if rig_pose is not None else RigPose()
        self.tunnel_offset = float(tunnel_offset)
        self.geometry = CarrierGeometry(carrier, tunnel, self.rig_pose,
                                        tunnel_offset=tunnel_offset,
                                        face_step=face_step)  # fmt: skip
        n = self.n
        q0s = list(q0) if q0 is not None else [None] * n
        mems = list(memories) if memories is not None else [None] * n
        if len(q0s) != n or len(mems) != n:
            raise ParameterError("q0/memories", (len(q0s), len(mems)), f"{n} entries, one per boom")
        self.cfgs = [carrier.rig_config(i) for i in range(n)]
        ts = {c.timing.supervision_period for c in self.cfgs}
        dts = {c.timing.fast_period for c in self.cfgs}
        if len(ts) != 1 or len(dts) != 1:
            raise ParameterError("timing", sorted(ts | dts), "one timing for every boom")
        self.rigs: list[SimulatedRig] = [
            SimulatedRig(self.cfgs[i], q0=q0s[i], seed=seed + i) for i in range(n)
        ]
        self.programs: list[RigProgram] = [
            RigProgram(self.cfgs[i], memory=mems[i], alarms=AlarmManager()) for i in range(n)
        ]
        self.runtimes = [Runtime(self.programs[i], self.rigs[i], record=record) for i in range(n)]
        self.ts = self.programs[0].ts
        self.dt = self.programs[0].dt
        self.avoid = avoid
        self.wait_limit = float(wait_limit)
        # pump stations: the first boom on a station owns its pump; the others share its node
        self.groups: list[list[int]] = []
        for i in range(n):
            g = carrier.sharing(i)
            if g[0] == i:
                self.groups.append(g)
        for g in self.groups:
            owner = self.rigs[g[0]]
            for k in g[1:]:
                sim = self.rigs[k]
                sim.ps = owner.ps  # one pressure node: the same state array
                sim.env[E_PUMP_EXT] = 1.0
        self.t = 0.0
        self.guards = [_BoomGuard() for _ in range(n)]
        self.plans: list[_Plan | None] = [None] * n
        self.proximity: Proximity = self.true_proximity()  # until the programs have measured
        self.min_seen: dict[str, float] = {"boom_boom_m": math.inf, "boom_tunnel_m": math.inf,
                                           "boom_body_m": math.inf}  # fmt: skip
        self._note(self.proximity)
        self.wall_proximity = 0.0
        self.ticks = 0

    def set_tunnel(self, tunnel: Any, face_step: Any = None) -> None:
        """A new plan's tunnel profile (or None: no tunnel zones) and face step for the
        proximity check and the move planning, from the next tick."""
        self.geometry = CarrierGeometry(self.carrier, tunnel, self.rig_pose,
                                        tunnel_offset=self.tunnel_offset,
                                        face_step=face_step)  # fmt: skip

    # ---- state ---------------------------------------------------------------------------------
    def _q_meas(self) -> list[NDArray[np.float64]]:
        return [pg.q_meas for pg in self.programs]

    def _travels(self) -> list[float]:
        return [float(pg.travel_meas) for pg in self.programs]

    def true_joints(self) -> list[NDArray[np.float64]]:
        """The true joints of every boom (the simulated plant's; for reports and tests)."""
        return [sim.truth().q for sim in self.rigs]

    def true_proximity(self) -> Proximity:
        """Distances from the true poses (the plant's, not the program's view)."""
        tr = [sim.truth() for sim in self.rigs]
        return self.geometry.distances([x.q for x in tr], [x.travel for x in tr])

    def _note(self, p: Proximity) -> None:
        ms = self.min_seen
        ms["boom_boom_m"] = min(ms["boom_boom_m"], p.boom_boom_m)
        ms["boom_tunnel_m"] = min(ms["boom_tunnel_m"], p.boom_tunnel_m)
        ms["boom_body_m"] = min(ms["boom_body_m"], p.boom_body_m)

    # ---- the schedule --------------------------------------------------------------------------
    def step(self) -> None:
        """One supervision period of the carrier (module docstring): the proximity check, then
        every boom's supervision and its Ts/dt fast periods (the same 1 ms motion task each)."""
        w0 = time.perf_counter()
        if self.avoid and all(pg._have_all for pg in self.programs):  # every boom measured
            self._supervise_proximity()
        self._advance_plans()
        self.wall_proximity += time.perf_counter() - w0
        for g in self.groups:
            if len(g) == 1:
                self.runtimes[g[0]].tick()
            else:
                self._tick_shared(g)
        self.t = self.runtimes[0].t
        self.ticks += 1

    tick = step

    def _tick_shared(self, g: list[int]) -> None:
        """One supervision period of the booms on one shared station: their supervision, then
        their fast cycles interleaved (members first, the owner last with their flows)."""
        rts = [self.runtimes[k] for k in g]
        for rt in rts:
            rt.program.supervise(rt.t, rt.inputs, rt.outputs)
        owner = self.rigs[g[0]]
        members = [self.rigs[k] for k in g[1:]]
        for _ in range(rts[0].program.steps_per_tick):
            for rt in rts[1:]:
                rt._fast(1)
            owner.env[E_Q_EXT] = sum(m.env[E_Q_VALVES] for m in members)
            owner.env[E_G_EXT] = sum(m.env[E_G_VALVES] for m in members)
            rts[0]._fast(1)
        ts = rts[0].program.ts
        for k in g:
            self.rigs[k].update_loads()
        owner.env[E_LOSS] += sum(m.env[E_LOSS] for m in members)  # one tank
        owner.advance_slow(ts)
        for m in members:
            m.env[E_T_OIL] = owner.env[E_T_OIL]
        for rt in rts:
            if rt.recorder is not None:
                rt.recorder.add(rt)
            rt.ticks += 1

    def run(self, seconds: float) -> None:
        """Run for ``seconds`` of rig time (whole supervision periods)."""
        if not (math.isfinite(seconds) and seconds >= 0.0):
            raise ParameterError("seconds", seconds, "a finite number of seconds >= 0")
        for _ in range(math.ceil(seconds / self.ts - 1e-9)):
            self.step()

    def run_until(self, pred: Callable[[CarrierRig], bool], timeout: float) -> bool:
        """Step until pred(self) holds or ``timeout`` s pass; returns pred's value."""
        t_end = self.t + timeout
        while self.t < t_end - 1e-12:
            if pred(self):
                return True
            self.step()
        return bool(pred(self))

    def start_up(self, timeout: float = 10.0) -> bool:
        """Reset every boom, start every pump station, wait until all are ACTIVE."""
        self.step()
        for pg in self.programs:
            pg.reset()
        self.step()
        for pg in self.programs:
            pg.pump_start()
        return self.run_until(lambda c: all(pg.state == "active" for pg in c.programs), timeout)

    def idle(self, i: int | None = None) -> bool:
        """No move in progress or planned on boom i (None: on any boom)."""
        idx = range(self.n) if i is None else [i]
        return all(
            self.programs[k].move is None and (self.plans[k] is None or self.plans[k].done)
            for k in idx
        )

    # ---- collision avoidance -------------------------------------------------------------------
    def _direction(self, i: int) -> NDArray[np.float64] | None:
        """Boom i's commanded direction in actuator space (piston coordinates; None: at rest):
        the remaining path of its running profiles, else its jog velocity."""
        cs = self.programs[i].cs
        mode = cs[:, mo.CS_MODE].tolist()
        on = cs[:, mo.CS_PROF_ON].tolist()
        auto = [m == mo.MODE_AUTO and p != 0.0 for m, p in zip(mode, on, strict=True)]
        if any(auto):
            d = np.where(auto, cs[:, mo.CS_TARGET] - cs[:, mo.CS_R], 0.0)
        elif mo.MODE_MANUAL in mode:
            d = np.where(cs[:, mo.CS_MODE] == mo.MODE_MANUAL, cs[:, mo.CS_V], 0.0)
        else:
            return None
        m = max(abs(x) for x in d.tolist())
        return None if m < 1e-6 else d / m

    def _probe_q(self, i: int, d: NDArray[np.float64]) -> NDArray[np.float64]:
        """Boom i's joints a probe step along the actuator direction d from where it is."""
        pg = self.programs[i]
        lay = pg.layout
        nb = lay.n_boom
        s = lay.s0[:nb] + lay.ratio[:nb] * (pg.cs[:nb, mo.CS_Y] + _PROBE * d[:nb])
        return np.asarray(actuators_to_joints_nb(s, lay.cyl, pg.q_meas.copy()))

    def _supervise_proximity(self) -> None:
        qs = self._q_meas()
        tr = self._travels()
        geo = self.geometry
        p = geo.distances(qs, tr)
        self.proximity = p
        self._note(p)
        prox = self.carrier.proximity
        n = self.n
        d_b = np.minimum(p.per_boom_m, p.per_boom_body_m)
        d_t = p.per_boom_tunnel_m
        # pass 1: each boom's own commanded closing speed on the boom and the tunnel gaps
        own_b = np.zeros(n)
        own_t = np.zeros(n)
        app_b = np.zeros(n, dtype=bool)
        app_t = np.zeros(n, dtype=bool)
        full_b = np.zeros(n)
        full_t = np.zeros(n)
        qs_a = np.asarray(qs, dtype=float)
        tr_a = np.asarray(tr, dtype=float)
        near = [d_b[i] < prox.slow_distance_m + 1.0 or d_t[i] < prox.tunnel_slow_distance_m + 1.0
                for i in range(n)]  # fmt: skip
        for i in range(n):
            direction = self._direction(i) if near[i] else None
            if direction is None:
                continue
            db_a, dt_a = geo.boom_distances(i, self._probe_q(i, direction), qs_a, tr_a)
            gb = (d_b[i] - db_a) / _PROBE
            gt = (d_t[i] - dt_a) / _PROBE if math.isfinite(d_t[i]) else 0.0
            pg = self.programs[i]
            speed = max(abs(x) for x in pg.cs[:, mo.CS_V].tolist())
            k_now = 1.0 - float(pg.gs[mo.GS_OVR])
            gd = self.guards[i]
            if k_now > 0.2 and speed > 0.0:
                gd.v_full = speed / k_now  # the reference speed at full override
            app_b[i] = gb > 1e-5
            app_t[i] = gt > 1e-5
            own_b[i] = max(gb, 0.0) * speed
            own_t[i] = max(gt, 0.0) * speed
            full_b[i] = max(gb, 0.0) * gd.v_full
            full_t[i] = max(gt, 0.0) * gd.v_full
        # pass 2: the override of each boom from its predicted distances
        span_b = prox.slow_distance_m - prox.stop_distance_m
        span_t = prox.tunnel_slow_distance_m - prox.tunnel_stop_distance_m
        for i in range(n):
            pg = self.programs[i]
            gd = self.guards[i]
            k_now = 1.0 - float(pg.gs[mo.GS_OVR])
            horizon = self.ts + TAU_LAG + k_now / (2.0 * mo._OVR_RATE)
            vc = own_b[i]
            vf = full_b[i]
            if n > 1 and p.per_boom_m[i] <= p.per_boom_body_m[i]:
                j = int(np.argmin(self._other_row(i)))
                vc += own_b[j]  # the nearest boom closes the same gap: the allowance is shared
                vf += full_b[j]
            z_b = (d_b[i] - vc * horizon - prox.stop_distance_m) / span_b
            z_t = (d_t[i] - own_t[i] * horizon - prox.tunnel_stop_distance_m) / span_t
            k_set = 1.0
            if app_b[i] and vf > 0.0 and z_b < 1.0:  # inside the slow zone (predicted)
                k_set = min(k_set, prox.slow_speed_m_s * max(z_b, 0.0) / vf)
                if gd.stopped and d_b[i] < max(
                    prox.stop_distance_m + max(_RELEASE * span_b, 0.1), gd.d_stop + 0.1
                ):
                    k_set = 0.0  # stopped: held until released (hysteresis)
            if app_t[i] and full_t[i] > 0.0 and z_t < 1.0:
                k_set = min(k_set, prox.tunnel_slow_speed_m_s * max(z_t, 0.0) / full_t[i])
                if gd.stopped and d_t[i] < max(
                    prox.tunnel_stop_distance_m + max(_RELEASE * span_t, 0.1), gd.d_stop + 0.1
                ):
                    k_set = 0.0
            k_set = 0.0 if k_set < K_MIN else min(k_set, 1.0)  # no creeping: below K_MIN, stop
            if (app_b[i] or app_t[i]) and k_set > gd.k_set:  # approaching: speed up slowly
                k_set = min(k_set, gd.k_set + K_RISE * self.ts)
            gd.k_set = k_set
            pg.gs[mo.GS_OVR_SET] = 1.0 - k_set
            if pg.move is not None and k_now < 1.0:  # held back: the move's time limit waits
                pg.move.deadline += (1.0 - k_now) * self.ts
            stopped = k_set <= 0.0
            tunnel = d_t[i] - prox.tunnel_stop_distance_m < d_b[i] - prox.stop_distance_m
            value = float(d_t[i] if tunnel else d_b[i])
            pg.alarms.update(self.t, "BOOM_PROXIMITY", self.carrier.booms[i].name, stopped, value)
            if stopped and not gd.stopped:
                gd.t_stopped = self.t
                gd.d_stop = value
                what = "the tunnel" if tunnel else "another boom or the carrier"
                pg._log(
                    "safety", "proximity",
                    f"boom stopped short: {value:.3f} m (nearest: {what})",
                    {"distance_m": value, "boom_boom_m": float(p.per_boom_m[i]),
                     "boom_body_m": float(p.per_boom_body_m[i]),
                     "boom_tunnel_m": float(d_t[i]), "closing_speed_m_s": float(vc)},
                )  # fmt: skip
            elif not stopped and gd.stopped:
                pg._log("safety", "proximity", "boom released", {"distance_m": value})
            gd.stopped = stopped
            if (
                stopped and pg.move is not None and k_now <= 1e-9
                and self.t - gd.t_stopped >= self.wait_limit
            ):  # fmt: skip
                pg._abort_move("stopped short: boom proximity")
                gd.moves_aborted += 1
                plan = self.plans[i]
                if plan is not None and not plan.done:
                    plan.done, plan.failed = True, "stopped short: boom proximity"

    def _other_row(self, i: int) -> NDArray[np.float64]:
        """Boom i's distances to every boom (inf to itself), from the last query."""
        return self.geometry._bb[i].copy()

    # ---- moves ---------------------------------------------------------------------------------
    def direct_path(
        self, i: int, q: NDArray[np.float64], mode: str = "sync", n: int = 24
    ) -> NDArray[np.float64]:
        """The joint path (k, 7) of a direct move of boom i from where it is to q: sync moves
        are straight in actuator space, sequenced moves follow their phases (retract, boom,
        wrist, feed); mode 'chain': q holds waypoints (k, 7), each reached by a sync move."""
        pg = self.programs[i]
        boom = pg.layout.boom
        q0 = pg.q_meas.copy()
        q1 = np.asarray(q, dtype=float)
        if mode == "sync":
            legs = [(q0, q1)]
        elif mode == "chain":  # q (k, 7): waypoints run as synchronised moves
            wp = [q0, *np.atleast_2d(q1)]
            legs = list(itertools.pairwise(wp))
        else:
            lo = boom.params.lo
            a = q0.copy()
            a[6] = lo[6]
            b = a.copy()
            b[:3] = q1[:3]
            c = b.copy()
            c[3:6] = q1[3:6]
            legs = [(q0, a), (a, b), (b, c), (c, q1)]
        from jumboctl.boom import actuators_to_joints

        pts = [q0]
        for a, b in legs:
            sa = joints_to_actuators(boom, a)
            sb = joints_to_actuators(boom, b)
            for lam in np.linspace(0.0, 1.0, n + 1)[1:]:
                pts.append(actuators_to_joints(boom, sa + lam * (sb - sa)))
        return np.asarray(pts)

    def _others(self, i: int) -> list[list[NDArray[np.float64]]]:
        """Poses of the other booms to check boom i's path against: where they are, and where
        their moves in progress (or plans) go."""
        now = [q.copy() for q in self._q_meas()]
        ends = [q.copy() for q in now]
        for k, pg in enumerate(self.programs):
            if k != i and pg.move is not None:
                ends[k] = pg.move.q_target.copy()
            plan = self.plans[k]
            if k != i and plan is not None and not plan.done:
                ends[k] = plan.waypoints[-1].copy()
        return [now, ends]

    def path_clear(self, i: int, path: NDArray[np.float64]) -> tuple[bool, float]:
        """Boom i's joint path against the other booms (now and at their targets), the body and
        the tunnel (CarrierGeometry.path_clear with the carrier's stop distances)."""
        ok_all, m_all = True, math.inf
        for qs in self._others(i):
            ok, m = self.geometry.path_clear(i, path, qs, travel=self.programs[i].travel_meas)
            ok_all &= ok
            m_all = min(m_all, m)
        return ok_all, m_all

    def move_joints(
        self, i: int, q: NDArray[np.float64] | list[float], *, mode: str = "sync",
        travel: float | None = None, replan: bool = True,
    ) -> Ack:  # fmt: skip
        """Move boom i to joints q (rad|m): the direct path if it is clear of the stop zones,
        else a collision-free plan (module docstring); refused if neither exists."""
        if not 0 <= i < self.n:
            return Ack("move", False, f"no boom {i}; 0..{self.n - 1}")
        qa = np.asarray(q, dtype=float).reshape(-1)
        if qa.shape != (7,) or not np.all(np.isfinite(qa)):
            return Ack("move", False, "target needs 7 finite joint values")
        self.plans[i] = None
        if not self.avoid:
            return self.programs[i].move_joints(qa, mode=mode, travel=travel)
        path = self.direct_path(i, qa, mode)
        ok, m = self.path_clear(i, path)
        if ok:
            return self.programs[i].move_joints(qa, mode=mode, travel=travel)
        if not replan:
            return Ack("move", False, f"direct path blocked (min distance {m:.3f} m)")
        from jumboctl.rig._planner import plan_path

        res = plan_path(self, i, self.programs[i].q_meas.copy(), qa)
        if res.path is None:
            return Ack("move", False, f"direct path blocked (min distance {m:.3f} m) and no "
                       f"collision-free path found ({res.reason})")  # fmt: skip
        # the plan as the program will run it (sync legs, straight in actuator space)
        ok, m2 = self.path_clear(i, self.direct_path(i, res.path[1:], "chain"))
        if not ok:  # the plan is checked against the geometric model before it starts
            return Ack("move", False, f"the planned path is not clear (min distance {m2:.3f} m)")
        plan = _Plan([np.asarray(w) for w in res.path[1:]], travel)
        self.plans[i] = plan
        ack = self._next_waypoint(i, plan)
        return Ack("move", ack.accepted, f"replanned ({res.method}, {len(plan.waypoints)} "
                   f"waypoints, min distance {m2:.3f} m); {ack.reason}", ack.move_id)  # fmt: skip

    def _next_waypoint(self, i: int, plan: _Plan) -> Ack:
        last = plan.k == len(plan.waypoints) - 1
        ack = self.programs[i].move_joints(
            plan.waypoints[plan.k], mode="sync", travel=plan.travel if last else None
        )
        if not ack.accepted:
            plan.done, plan.failed = True, ack.reason
        plan.move_id = ack.move_id
        return ack

    def _advance_plans(self) -> None:
        for i, plan in enumerate(self.plans):
            if plan is None or plan.done:
                continue
            pg = self.programs[i]
            if pg.move is not None:
                continue
            last = pg.moves[-1] if pg.moves else None
            if last is None or last.move_id != plan.move_id or last.state != "done":
                plan.done = True
                plan.failed = plan.failed or (last.reason if last else "no move")
                continue
            plan.k += 1
            if plan.k >= len(plan.waypoints):
                plan.done = True
                continue
            self._next_waypoint(i, plan)

    def move_to_hole(
        self, i: int, collar: NDArray[np.float64] | list[float],
        direction: NDArray[np.float64] | list[float], *, frame: str = "base",
        mode: str = "sequenced", feed_extension: float | None = None,
        travel: float | None = None,
    ) -> Ack:  # fmt: skip
        """IK of boom i to a hole (collar point m, direction) given in boom i's base frame
        (frame='base') or the tunnel frame (frame='tunnel', placed by the rig pose and boom
        i's mount), then `move_joints` (collision-checked, replanned if blocked)."""
        if frame not in ("base", "tunnel"):
            return Ack("move_to_hole", False, f"unknown frame {frame!r}; allowed: base, tunnel")
        c = np.asarray(collar, dtype=float)
        d = np.asarray(direction, dtype=float)
        if frame == "tunnel":
            T = tunnel_to_base(self.rig_pose, self.carrier.booms[i].mount)
            c, d = transform_holes(T, c, d)
        pg = self.programs[i]
        try:
            res = ik(pg.layout.boom, c, d, q0=pg.q_meas, feed_extension=feed_extension)
        except (UnreachableError, ParameterError) as exc:
            return Ack("move_to_hole", False, str(exc))
        ack = self.move_joints(i, res.q, mode=mode, travel=travel)
        return Ack("move_to_hole", ack.accepted, ack.reason, ack.move_id)

    def stop(self, i: int | None = None) -> None:
        """Stop boom i's move (None: every boom's) and drop its plan."""
        for k in range(self.n) if i is None else [i]:
            self.plans[k] = None
            self.programs[k].stop()

    def status(self) -> dict[str, Any]:
        """JSON-able status: per boom its program's brief status, override and guard; the
        proximity and the minima since start (SI)."""
        booms = []
        for i, pg in enumerate(self.programs):
            st = pg.status(brief=True)
            st["name"] = self.carrier.booms[i].name
            st["speed_override"] = 1.0 - float(pg.gs[mo.GS_OVR])
            st["stopped_by_proximity"] = self.guards[i].stopped
            plan = self.plans[i]
            st["plan"] = None if plan is None else {
                "waypoints": len(plan.waypoints), "next": plan.k, "done": plan.done,
                "failed": plan.failed,
            }  # fmt: skip
            booms.append(st)
        return {
            "t_s": self.t,
            "carrier": self.carrier.name,
            "booms": booms,
            "proximity": self.proximity.to_dict(),
            "min_seen": {k: (v if math.isfinite(v) else None) for k, v in self.min_seen.items()},
        }
