"""The runtime host's carrier mode: the round on N booms and the carrier's status blocks.

`CarrierRound` is what the host runs as its round when it hosts a carrier
(`RuntimeConfig.carrier`): a `jumboctl.plan.CarrierRoundRunner` on the host's
`jumboctl.rig.CarrierRig` (hole allocation among the booms, per-boom state machines, moves
checked and replanned by the carrier rig), prepared before it is installed (off the loop),
started by ``round_start``, advanced by `on_tick` after every carrier tick (as the host
advances the single-boom `RoundRunner`), and aborted by a stop or an e-stop. It answers the
single-boom round's status keys (`jumboctl.plan.RoundRunner.status`: state, counts, the
per-hole state, ...) so that the page and OPC UA read it alike, plus a block per boom.

Measure while drilling: each hole a boom drills gives its MWD log (`jumboctl.plan.mwd.HoleMwd`,
the side model's samples on the 20 Hz grid, t_s on the round clock from the start of
collaring, its meta naming the boom) to ``on_mwd`` when the hole is recorded, as the
single-boom round does (the host writes it into run_dir/mwd, one file per hole).

Pause and resume (here: the carrier round runner has neither): a pause stops every boom's
move and stops advancing the runner; the round clock stands still while paused (the runner's
clock offset takes the pause out), so a boom drilling when paused drills the rest of its time
after the resume and a wait resumes where it was. A boom whose move the pause stopped goes back
to its hole's wait and moves again from where it stands (the stopped move is not counted as one
of its three tries). Resuming needs every boom active (after an e-stop: reset, pump start).

The round rolls the feed off the wall (``feed_roll``) and the host gives the carrier rig the
installed plan's profile as its tunnel zones (`CarrierRig.set_tunnel`). Nobody resets a faulted
boom by itself (``operator='hmi'``: the operator at the page does). Not here: drilling on the
rig's 1 ms task (the side model's drilling time, times drill_time_scale, holds the boom).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

#: the MWD logs' sample rate (Hz), the single-boom round's
MWD_RATE_HZ = 20.0

#: OR-Tools' search holds the interpreter lock for up to ~0.3 s at a time (measured on the
#: example plan): it runs before the loop starts; plans installed while the loop runs are
#: allocated with the simple split (`CarrierRound`'s allocation)
TIME_LIMIT = 2.0


class CarrierRound:
    """The round on the carrier (module docstring), prepared at construction.

    plan: the drill plan; crig: the host's CarrierRig; seed: the round's noise seed; memory:
    the status memory; allocation: 'ortools' | 'split' | a prior round's `Allocation` (a new
    round on the same plan: no search); drill_time_scale: 0..1 (the side model's drilling
    time scaled)."""

    def __init__(self, plan: Any, crig: Any, *, seed: int, memory: Any, allocation: Any,
                 drill_time_scale: float, seq: int = 0) -> None:  # fmt: skip
        from jumboctl.plan import RoundSettings
        from jumboctl.plan._carrier_round import CarrierRoundRunner

        self.plan = plan
        self.crig = crig
        self.memory = memory
        self.seed = seed
        self.drill_time_scale = drill_time_scale
        self.seq = seq  # the rounds on this plan before this one
        settings = RoundSettings(seed=seed)
        self.runner = CarrierRoundRunner(
            plan, settings, crig, memory=memory, allocation=allocation,
            drill_time_scale=drill_time_scale, time_limit=TIME_LIMIT, fast_holds=False,
            operator="hmi", feed_roll=True,
        )  # fmt: skip
        self.runner.prepare()
        al = self.runner.allocation
        assert al is not None
        self.allocation = al
        self.skipped_ik: dict[str, str] = dict(al.unreachable)
        self.boom_of = {h: b for b, hs in enumerate(al.per_boom) for h in hs}
        # the drilling order of the page: the schedule's, boom by boom interleaved in time
        sched = sorted((s.t_move, b, s.hole_id) for b, ss in enumerate(al.schedule) for s in ss)
        order = list(dict.fromkeys(h for _, _, h in sched))
        seen = set(order)
        self.order = order + [h for hs in al.per_boom for h in hs if h not in seen]
        self.state = "prepared"
        self.reason = ""
        #: called with each drilled hole's MWD log (module docstring); the logs kept in `mwd`
        self.on_mwd: Callable[[Any], None] | None = None
        self.mwd: list[Any] = []
        self._drilling: dict[str, tuple[int, Any, float]] = {}  # hole -> (boom, result, t0)
        self._logged = 0  # the runner's hole logs seen
        self.pauses = 0
        self._t_pause = math.nan  # the round clock when paused

    @property
    def round_id(self) -> str:
        return str(self.runner.round_id)

    @property
    def ended(self) -> bool:
        """True once the round is done or aborted (a new round needs `again`)."""
        return self.state in ("done", "aborted")

    def again(self) -> CarrierRound:
        """A new round on the same plan and allocation (no search; ~0.2 s: the IK of every
        boom to every hole and the split estimate; the host builds it off the loop)."""
        nxt = CarrierRound(self.plan, self.crig, seed=self.seed, memory=self.memory,
                           allocation=self.allocation, drill_time_scale=self.drill_time_scale,
                           seq=self.seq + 1)  # fmt: skip
        nxt.on_mwd = self.on_mwd
        return nxt

    # ---- commands --------------------------------------------------------------------------
    def start(self) -> tuple[bool, str]:
        """Start the prepared round (every boom active)."""
        if self.state != "prepared":
            return False, f"the round is {self.state}"
        bad = [f"{self.crig.carrier.booms[i].name} {pg.state}"
               for i, pg in enumerate(self.crig.programs) if pg.state != "active"]  # fmt: skip
        if bad:
            return False, "every boom must be active (" + ", ".join(bad) + ")"
        # the round's id from its start (a round prepared ahead would share its predecessor's)
        rid = f"{self.plan.plan_id}-{int(time.time())}" + (f"-{self.seq}" if self.seq else "")
        self.runner.round_id = rid
        self.runner.start()
        self.state = "running"
        n = [len(r) for r in self.allocation.per_boom]
        return True, (f"round {self.round_id} started: {sum(n)} holes on {len(n)} booms "
                      f"({', '.join(map(str, n))}; allocation {self.allocation.method})")

    def pause(self, reason: str) -> tuple[bool, str]:
        """Pause the running round (module docstring): every boom's move stopped; the 'pause'
        record."""
        if self.state != "running":
            return False, "no running round"
        self.crig.stop()
        self.state = "paused"
        self.reason = reason
        self.pauses += 1
        self._t_pause = self.runner.clock()
        if self.memory is not None:
            self.memory.event(self.crig.t, "round", "round", f"paused: {reason}")
            self.memory.commit()
        return True, f"round paused: {reason}"

    def resume(self) -> tuple[bool, str]:
        """Resume the paused round (every boom active; module docstring)."""
        if self.state != "paused":
            return False, f"the round is {self.state}, not paused"
        bad = [f"{self.crig.carrier.booms[i].name} {pg.state}"
               for i, pg in enumerate(self.crig.programs) if pg.state != "active"]  # fmt: skip
        bad += [f"{self.crig.carrier.booms[i].name} {pg.operation}"
                for i, pg in enumerate(self.crig.programs) if pg.operation != "auto"]  # fmt: skip
        if bad:
            return False, "every boom must be active in auto (" + ", ".join(bad) + ")"
        rn = self.runner
        rn.skipped -= rn.clock() - self._t_pause  # the round clock stood still while paused
        for bm in rn.booms:
            if bm.state == "moving":  # its move was stopped: wait, then move again (no try lost)
                bm.tries = max(0, bm.tries - 1)
            elif bm.state == "parking" and math.isfinite(bm.t_mark):  # its park move: again
                bm.t_mark = math.nan
                bm.t_retry = rn.clock()
        self.state = "running"
        self.reason = ""
        if self.memory is not None:
            self.memory.event(self.crig.t, "round", "round", "resumed")
            self.memory.commit()
        return True, f"round {self.round_id} resumed"

    def abort(self, reason: str) -> tuple[bool, str]:
        """End the running or paused round (every boom stopped); the 'abort' record."""
        if self.state not in ("running", "paused"):
            return False, "no running round"
        self.crig.stop()
        self.state = "aborted"
        self.reason = reason
        if self.memory is not None:
            self.memory.round(self.runner.clock(), self.round_id, "aborted",
                              data={"reason": reason, "holes": len(self.runner.logs)})  # fmt: skip
            self.memory.commit()
        return True, f"round aborted: {reason}"

    def on_tick(self) -> None:
        """After every carrier tick: advance the booms; note the end."""
        if self.state != "running":
            return
        self.runner.on_tick()
        self._follow_mwd()
        if self.runner.ended:
            self.state = "done"
            st = self._counts()
            self.reason = (f"{st['drilled']} drilled, {st['skipped']} skipped in "
                           f"{self.runner.t_end - self.runner.t0:.0f} s")  # fmt: skip

    def _follow_mwd(self) -> None:
        """Note each boom's drilling as it starts (the side model's result, the round clock)
        and hand a recorded drilled hole's MWD log to on_mwd (module docstring)."""
        from jumboctl.plan.mwd import HoleMwd, side_model_columns

        rn = self.runner
        for bm in rn.booms:
            if bm.state == "drilling" and bm.hole is not None and bm.pending is not None \
                    and bm.hole not in self._drilling:  # fmt: skip
                # started on this tick (the runner's drilling lasts many ticks): t0 = now
                self._drilling[bm.hole] = (bm.i, bm.pending[2], rn.clock())
        logs = rn.logs
        while self._logged < len(logs):
            g = logs[self._logged]
            self._logged += 1
            d = self._drilling.pop(g.hole_id, None)
            if d is None or g.status != "drilled":
                continue
            i, res, t0 = d
            p = rn.drill
            cols = side_model_columns(res.mwd, res.t_retract, rate_hz=MWD_RATE_HZ,
                                      feed_area=p.feed_area, collar_depth=p.collar_depth,
                                      v_retract=p.v_retract, t0=t0)  # fmt: skip
            toe = None if g.actual_toe is None else np.asarray(g.actual_toe, float)
            hm = HoleMwd(g.hole_id, cols, toe, "drilled", g.reason or None, MWD_RATE_HZ,
                         meta={"boom": self.crig.carrier.booms[i].name, "boom_index": i})
            self.mwd.append(hm)
            if self.on_mwd is not None:
                self.on_mwd(hm)

    # ---- views -----------------------------------------------------------------------------
    def targets_q(self, boom: int, hole_id: str) -> np.ndarray | None:
        """Boom ``boom``'s joint target at the hole (IK inside its soft limits) or None."""
        q = self.runner.q[boom].get(hole_id) if boom < len(self.runner.q) else None
        return None if q is None else np.asarray(q, float)

    def hole_states(self) -> dict[str, str]:
        """hole id -> planned | positioning | drilling | drilled | skipped."""
        st = {h.hole_id: "planned" for h in self.plan.holes}
        for h in self.skipped_ik:
            st[h] = "skipped"
        for g in self.runner.logs:
            st[g.hole_id] = "drilled" if g.status == "drilled" else "skipped"
        if self.state == "running":
            for bm in self.runner.booms:
                if bm.hole is not None and bm.state in ("waiting", "moving"):
                    st[bm.hole] = "positioning"
                elif bm.hole is not None and bm.state == "drilling":
                    st[bm.hole] = "drilling"
        return st

    def _counts(self, states: dict[str, str] | None = None) -> dict[str, int]:
        from jumboctl.plan._runner import HOLE_STATES

        c = {k: 0 for k in HOLE_STATES}
        for s in (states or self.hole_states()).values():
            c[s] += 1
        return c

    def boom_status(self, i: int) -> dict[str, Any]:
        """Boom i's part of the round: its state, hole, what it waits for (plan order,
        keep-apart, path blocked), its counts."""
        if not self.runner.booms:
            return {"state": None, "hole": None}
        bm = self.runner.booms[i]
        s = bm.stats
        running = self.state == "running"
        return {"state": bm.state if running else self.state, "hole": bm.hole,
                "waiting_for": bm.why if running and bm.state == "waiting" else "",
                "holes_planned": s.holes_planned, "holes_drilled": s.holes_drilled,
                "holes_skipped": s.holes_skipped}  # fmt: skip

    def status(self) -> dict[str, Any]:
        """JSON-able, in the single-boom round's keys (module docstring) plus ``booms``."""
        rn = self.runner
        states = self.hole_states()
        counts = self._counts(states)
        done = counts["drilled"] + counts["skipped"]
        running = self.state == "running"
        now = self._t_pause if self.state == "paused" else rn.clock()
        t_el = (now if running or self.state == "paused" else (
            rn.t_end if math.isfinite(rn.t_end) else rn.clock())) - rn.t0  # fmt: skip
        t_el = t_el if math.isfinite(t_el) else 0.0
        cur = [bm.hole for bm in rn.booms if bm.hole is not None] if running else []
        errors = {g.hole_id: g.collar_error for g in rn.logs if g.status == "drilled"}
        return {
            "round_id": self.round_id, "plan_id": self.plan.plan_id, "state": self.state,
            "reason": self.reason, "phase": "carrier" if running else "", "operator": "hmi",
            "current": cur[0] if cur else None, "current_per_boom": cur, "selected": None,
            "counts": counts, "holes": states, "order": list(self.order),
            "t_round_s": t_el, "t_rig_s": float(self.crig.t), "drilling_time_s": None,
            "pauses": self.pauses, "failures_in_a_row": 0, "collar_error_m": errors, "done": done,
            "left": len(states) - done, "t_elapsed_s": t_el,
            # the allocation's schedule end, at the model's drilling times (scaled: no estimate)
            "eta_s": max(0.0, self.allocation.makespan_s - t_el)
            if running and self.drill_time_scale == 1.0 else None,
            "next_hole": None,
            "carrier": True, "allocation": self.allocation.method,
            "booms": [self.boom_status(i) for i in range(len(rn.booms))],
            "min_distance_true_m": {k: (v if math.isfinite(v) else None)
                                    for k, v in rn.min_true.items()},
        }  # fmt: skip

    def view(self) -> dict[str, Any]:
        """The plan view (`jumboctl.runtime._plans.plan_view`'s keys) in boom 0's base frame
        (the estimated carrier pose and boom 0's mount: the frame of the 3D view), each hole
        with the boom it is allocated to (None: no boom reaches it)."""
        from jumboctl.boom._placement import tunnel_to_base
        from jumboctl.runtime._plans import _view

        T = tunnel_to_base(self.runner.estimated_pose, self.crig.carrier.booms[0].mount)
        reach = {h: True for b in self.runner.q for h in b}
        v = _view(self.plan, T, reach, self.skipped_ik, self.order)
        for h in v["holes"]:
            h["boom"] = self.boom_of.get(h["hole_id"])
        return v


def mount_dict(carrier: Any, i: int) -> dict[str, float]:
    """Boom i's mount on the carrier (the rig frame R: x forward, y left, z up; m, rad)."""
    m = carrier.booms[i].mount
    return {"x": float(m.x), "y": float(m.y), "z": float(m.z), "yaw": float(m.yaw)}


def carrier_info(carrier: Any) -> dict[str, Any]:
    """The carrier's static description (info.json): per boom its name, boom model, mount
    and base frame B_i in the rig frame R (T_R<-B, 4x4); the body box in R (or None)."""
    body = getattr(carrier, "body", None)
    return {
        "name": carrier.name, "description": carrier.description, "n": carrier.n,
        "booms": [{"name": b.name, "boom": carrier.boom_name(i), "mount": mount_dict(carrier, i),
                   "base_T": np.asarray(carrier.base_T(i), float).tolist()}
                  for i, b in enumerate(carrier.booms)],
        "body": None if body is None else {"size_m": list(body.size_m),
                                           "center_m": list(body.center_m)},
        "proximity": carrier.proximity.model_dump(),
    }  # fmt: skip
