"""RoundRunner: the round as a tick-driven state machine on a rig someone else owns (an HMI's)."""

from __future__ import annotations

import contextlib
import json
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from jumboctl.boom import fk
from jumboctl.boom._placement import transform_directions, transform_points
from jumboctl.plan import RoundRunner, example_plan
from jumboctl.plan._round import RoundSettings as _RoundSettings
from jumboctl.plan._round import _rig
from jumboctl.rig import MemoryReader


def RoundSettings(**kw: Any) -> _RoundSettings:
    """These tests are of the round's logic: the coarse-step side model (drilling on the rig:
    tests/plan/test_drill_round.py)."""
    return _RoundSettings(**{"drill_model": "side", **kw})


def small_plan(k: int = 12):  # type: ignore[no-untyped-def]
    p = example_plan()
    return p.with_holes([h for i, h in enumerate(p.holes) if i % k == 0])


def two_holes():  # type: ignore[no-untyped-def]
    """Two 45 mm holes (a relief hole takes several times as long to drill)."""
    p = example_plan()
    return p.with_holes([h for h in p.holes if h.hole_id in ("CUT01", "STO01")])


class Rig:
    """One rig (program, runtime, simulated rig, memory) as the HMI's thread owns it."""

    def __init__(self, db: Path, seed: int = 3) -> None:
        self.db = db
        self.settings = RoundSettings(seed=seed, round_id="r1")
        self.pg, self.rt, self.sim, self.memory, _ = _rig(self.settings, db)

    def runner(self, plan: Any = None, **kw: Any) -> RoundRunner:
        kw = {"operator": "hmi", "settings": self.settings, **kw}
        return RoundRunner(
            plan if plan is not None else small_plan(), kw.pop("settings"), program=self.pg,
            runtime=self.rt, sim=self.sim, memory=self.memory, **kw,
        )  # fmt: skip

    def started(self, plan: Any = None, **kw: Any) -> RoundRunner:
        assert self.rt.start_up()
        r = self.runner(plan, **kw)
        assert r.prepare() == (True, "")
        assert r.start() == (True, "")
        return r

    def until(self, r: RoundRunner, pred: Callable[[], bool], timeout: float = 120.0) -> None:
        """The owner's loop: tick, then on_tick, until pred() holds (rig time timeout)."""
        t_end = self.rt.t + timeout
        while not pred():
            assert self.rt.t < t_end, f"not reached in {timeout} s of rig time: {r.status()}"
            self.rt.tick()
            n = self.rt.ticks
            r.on_tick()
            assert self.rt.ticks == n  # the runner never ticks the runtime

    def records(self) -> list[dict[str, Any]]:
        with contextlib.suppress(ValueError):  # closed: all on disk
            self.memory.commit()
        with MemoryReader(self.db) as m:
            return m.query("rounds")


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[Rig]:
    r = Rig(tmp_path / "hmi.db")
    yield r
    r.memory.close()


def hole_ids(rig: Rig) -> Counter[str]:
    return Counter(row["hole"] for row in rig.records() if row["phase"] == "hole")


def moving(r: RoundRunner, rig: Rig) -> bool:
    return (
        r.current is not None
        and r.hole_state(r.current) == "positioning"
        and bool(rig.pg.move is not None and rig.rt.t - rig.pg.move.t_start > 0.5)
    )


def test_prepare_gives_targets_on_the_plan_in_the_base_frame(rig: Rig) -> None:
    plan = small_plan()
    r = rig.runner(plan)
    assert r.state == "idle" and r.start()[0] is False  # not prepared
    assert r.prepare()[0] and r.state == "prepared"
    assert sorted(r.order) == sorted(h.hole_id for h in plan.holes)
    assert rig.rt.ticks == 0  # planning needs no rig time
    T = r.base_from_tunnel
    assert T is not None and T.shape == (4, 4)
    for h in plan.holes:
        q = r.targets_q(h.hole_id)
        assert q is not None and q.shape == (7,)
        pose = fk(rig.pg.layout.boom, q)
        c = transform_points(T, h.collar)
        u = transform_directions(T, h.direction)
        # the target's feed line is the hole's line (as the rig estimates its pose)
        off = c - pose.collar
        assert np.linalg.norm(off - off.dot(pose.direction) * pose.direction) < 2e-3
        assert float(u @ pose.direction) > np.cos(np.radians(0.2))
    assert all(s == "planned" for s in r.status()["holes"].values())


def test_start_is_refused_when_the_rig_is_not_active(rig: Rig) -> None:
    r = rig.runner()
    assert r.prepare()[0]
    ok, why = r.start()
    assert not ok and "not active" in why and r.state == "prepared"
    assert rig.rt.start_up()
    rig.pg.set_operation("manual")
    ok, why = r.start()
    assert not ok and "manual" in why
    rig.pg.set_operation("auto")
    assert r.start() == (True, "") and r.state == "running"
    assert [row["phase"] for row in rig.records()] == ["start"]


def test_pause_stops_the_move_and_resume_finishes_the_round(rig: Rig) -> None:
    plan = small_plan()
    r = rig.started(plan)
    rig.until(r, lambda: moving(r, rig))
    hid = r.current
    assert hid is not None and r.status()["holes"][hid] == "positioning"
    n_moves = len(rig.pg.moves)
    assert r.pause("lunch") == (True, "")
    assert r.state == "paused" and r.reason == "lunch"
    assert rig.pg.move is None and rig.pg.moves[-1].state == "aborted"
    assert r.hole_state(hid) == "planned"
    for _ in range(100):  # paused: the owner keeps ticking, nothing starts
        rig.rt.tick()
        r.on_tick()
    assert len(rig.pg.moves) == n_moves and r.state == "paused"
    assert r.resume() == (True, "")
    rig.until(r, lambda: r.ended, timeout=600.0)
    assert r.state == "done"
    assert all(r.hole_state(h.hole_id) == "drilled" for h in plan.holes)
    assert hole_ids(rig) == Counter(h.hole_id for h in plan.holes)  # each hole once
    res = r.result()
    assert res.state == "done" and len(res.pauses) == 1 and res.pauses[0]["reason"] == "lunch"
    assert res.pauses[0]["duration_s"] == pytest.approx(100 * rig.pg.ts, abs=1e-6)
    assert res.holes[0].hole_id == hid  # the paused hole was retried first
    st = r.status()
    json.dumps(st)
    assert st["counts"]["drilled"] == plan.n_holes and len(st["collar_error_m"]) == plan.n_holes
    assert all(e <= 0.05 for e in st["collar_error_m"].values())
    phases = [row["phase"] for row in rig.records()]
    assert phases[0] == "start" and phases[-1] == "done"


def test_a_fault_mid_move_pauses_and_resume_after_reset_continues(rig: Rig) -> None:
    plan = small_plan()
    r = rig.started(plan)
    rig.until(r, lambda: moving(r, rig))
    hid = r.current
    rig.sim.inject_fault("rear_left", "open_wire", rig.rt.t)
    rig.until(r, lambda: r.state != "running", timeout=5.0)
    assert r.state == "paused"
    assert hid is not None and hid in r.reason and "rear_left" in r.reason
    assert r.hole_state(hid) == "planned"
    ok, why = r.resume()  # the joint is still in fault
    assert not ok and "fault" in why
    # the human repairs the wire and resets the rig
    rig.sim.inject_fault("rear_left", "none", rig.rt.t)
    for _ in range(5):
        rig.rt.tick()
        r.on_tick()
    assert rig.pg.reset().accepted
    for _ in range(5):
        rig.rt.tick()
        r.on_tick()
    assert r.resume() == (True, "")
    rig.until(r, lambda: r.ended, timeout=600.0)
    assert r.state == "done"
    assert hole_ids(rig) == Counter(h.hole_id for h in plan.holes)
    log = next(h for h in r.result().holes if h.hole_id == hid)
    assert log.status == "drilled" and log.attempts >= 2


def test_an_estop_pauses_until_the_operator_restarts_the_rig(rig: Rig) -> None:
    r = rig.started(small_plan(24))
    rig.until(r, lambda: moving(r, rig))
    rig.sim.set_panel(estop_ok=False)
    rig.until(r, lambda: r.state != "running", timeout=2.0)
    assert r.state == "paused" and "e-stop" in r.reason
    rig.sim.set_panel(estop_ok=True)
    assert not r.resume()[0]  # the rig is in safe stop
    assert rig.rt.start_up()
    assert r.resume()[0]
    rig.until(r, lambda: r.ended, timeout=600.0)
    assert r.state == "done"


def test_the_simulated_operator_recovers_on_the_owners_ticks(rig: Rig) -> None:
    s = RoundSettings(seed=3, round_id="r1", estop_at=2.0, pause_time=1.0)
    plan = small_plan(24)
    r = rig.started(plan, settings=s, operator="simulated")
    rig.until(r, lambda: r.ended, timeout=600.0)
    assert r.state == "done"
    res = r.result()
    assert len(res.pauses) == 1 and res.pauses[0]["resumed"] and "e-stop" in res.pauses[0]["reason"]
    assert res.pauses[0]["duration_s"] >= s.pause_time
    assert hole_ids(rig) == Counter(h.hole_id for h in plan.holes)


def test_skip_a_planned_hole(rig: Rig) -> None:
    plan = small_plan()
    r = rig.started(plan)
    rig.until(r, lambda: moving(r, rig))
    cur = r.current
    assert cur is not None
    assert not r.skip(cur)[0]  # in progress
    last = r.order[-1]
    assert r.skip(last, "broken ground") == (True, "")
    assert r.hole_state(last) == "skipped"
    assert not r.skip(last)[0]  # not planned any more
    rig.until(r, lambda: r.ended, timeout=600.0)
    assert r.state == "done"
    res = r.result()
    skipped = [h for h in res.holes if h.status == "skipped"]
    assert [h.hole_id for h in skipped] == [last] and "broken ground" in skipped[0].reason
    assert hole_ids(rig) == Counter(h.hole_id for h in plan.holes)


def test_select_the_next_hole(rig: Rig) -> None:
    r = rig.started(small_plan())
    rig.until(r, lambda: moving(r, rig))
    first = r.current
    want = r.order[-1]
    assert r.select(want) == (True, "")
    rig.until(r, lambda: first is not None and r.hole_state(first) == "drilled", 120.0)
    rig.until(r, lambda: r.current is not None)
    assert r.current == want
    assert r.abort()[0]


def test_abort_stops_the_move_and_closes_the_round(rig: Rig) -> None:
    r = rig.started(small_plan())
    rig.until(r, lambda: moving(r, rig))
    n = len(rig.pg.moves)
    assert r.abort("operator abort") == (True, "")
    assert r.state == "aborted" and r.ended and rig.pg.move is None
    for _ in range(50):
        rig.rt.tick()
        r.on_tick()
    assert len(rig.pg.moves) == n
    assert not r.resume()[0] and not r.pause()[0]
    last = rig.records()[-1]
    assert last["phase"] == "aborted" and last["data"]["reason"] == "operator abort"
    assert r.result().state == "aborted"


def test_drilling_in_rig_time_holds_the_boom_for_the_drilling_duration(rig: Rig) -> None:
    plan = two_holes()
    r = rig.started(plan, drill_in_rig_time=True)
    rig.until(r, lambda: r.current is not None and r.hole_state(r.current) == "drilling")
    hid = r.current
    assert hid is not None
    t0 = rig.rt.t
    q0 = rig.pg.q_meas.copy()
    n_moves = len(rig.pg.moves)
    assert hole_ids(rig) == Counter()  # not recorded while drilling
    rig.until(r, lambda: r.hole_state(hid) != "drilling", timeout=1000.0)
    t1 = rig.rt.t
    assert r.hole_state(hid) == "drilled"
    log = r.result().holes[0]
    total = log.t_collar + log.t_drill + log.t_retract
    assert total > 10.0
    assert t1 - t0 == pytest.approx(total, abs=rig.pg.ts + 1e-9)  # rig time, to one tick
    # the boom held: no move while drilling (the next hole's move starts when it ends)
    # (a move's t_start is the program's clock: the supervised tick, one period behind rt.t)
    assert all(m.t_start >= t1 - rig.pg.ts - 1e-9 for m in rig.pg.moves[n_moves:])
    assert np.max(np.abs(rig.pg.q_meas - q0)) < 5e-3
    assert hole_ids(rig) == Counter([hid])
    # the round clock does not add the drilling time again
    assert r.status()["t_round_s"] == pytest.approx(rig.rt.t - r.t0)
    assert r.abort()[0]


def test_drill_time_scale_shortens_the_wait_not_the_record(rig: Rig) -> None:
    plan = two_holes()
    r = rig.started(plan, drill_in_rig_time=True, drill_time_scale=0.1)
    rig.until(r, lambda: r.current is not None and r.hole_state(r.current) == "drilling")
    hid = r.current
    assert hid is not None
    t0 = rig.rt.t
    rig.until(r, lambda: r.hole_state(hid) != "drilling", timeout=1000.0)
    log = r.result().holes[0]
    total = log.t_collar + log.t_drill + log.t_retract
    assert total > 10.0  # the record keeps the model's times
    assert rig.rt.t - t0 == pytest.approx(0.1 * total, abs=rig.pg.ts + 1e-9)
    assert r.abort()[0]


def test_pause_while_drilling_drills_the_hole_once_after_resume(rig: Rig) -> None:
    plan = two_holes()
    r = rig.started(plan, drill_in_rig_time=True)
    rig.until(r, lambda: r.current is not None and r.hole_state(r.current) == "drilling")
    hid = r.current
    assert hid is not None
    for _ in range(10):
        rig.rt.tick()
        r.on_tick()
    assert r.pause()[0] and r.hole_state(hid) == "planned"
    assert r.resume()[0]
    rig.until(r, lambda: r.hole_state(hid) == "drilled", timeout=1000.0)
    assert hole_ids(rig) == Counter([hid])
    assert r.abort()[0]


def test_bad_operator_is_a_parameter_error(rig: Rig) -> None:
    with pytest.raises(ValueError, match="operator"):
        RoundRunner(
            small_plan(), rig.settings, program=rig.pg, runtime=rig.rt, sim=rig.sim,
            memory=rig.memory, operator="robot",
        )  # fmt: skip


def test_an_interrupted_hmi_round_resumes_in_batch(rig: Rig) -> None:
    """interrupt(): no closing record; resume_round drills the rest, no hole twice."""
    from jumboctl.plan import resume_round

    plan = small_plan()
    r = rig.started(plan)
    first = r.order[0]
    rig.until(r, lambda: r.hole_state(first) == "drilled")
    rig.until(r, lambda: moving(r, rig))
    assert r.interrupt("server shut down") == (True, "")
    assert r.state == "interrupted" and rig.pg.move is None
    assert rig.records()[-1]["phase"] == "hole"
    rig.memory.close()
    rest = resume_round(rig.db)
    assert rest.state == "done"
    assert hole_ids(rig) == Counter(h.hole_id for h in plan.holes)
    assert rest.holes[0].hole_id == first


def test_status_gives_the_rounds_progress(rig: Rig) -> None:
    plan = small_plan()
    n = plan.n_holes
    r = rig.started(plan)
    rig.until(r, lambda: moving(r, rig))
    st = r.status()
    assert (st["done"], st["left"]) == (0, n)
    assert st["eta_s"] is None  # no hole finished yet: no estimate
    assert st["current"] == r.order[0] and st["next_hole"] == r.order[1]
    assert st["t_elapsed_s"] == pytest.approx(rig.rt.t - r.t0 + r.drill_time)
    # the operator's choice is the next hole
    assert r.select(r.order[2]) == (True, "")
    assert r.status()["next_hole"] == r.order[2]
    rig.until(r, lambda: r.status()["done"] == 1, timeout=300.0)
    st = r.status()
    assert (st["done"], st["left"]) == (1, n - 1)
    assert st["eta_s"] == pytest.approx(st["t_elapsed_s"] / 1 * (n - 1), rel=1e-9)
    # a pause does not count as work: the estimate stays while the clock runs on
    rig.until(r, lambda: moving(r, rig))
    assert r.pause("tea") == (True, "")
    before = r.status()
    for _ in range(200):
        rig.rt.tick()
        r.on_tick()
    st = r.status()
    assert st["eta_s"] == pytest.approx(before["eta_s"], rel=1e-9)
    assert st["t_elapsed_s"] == pytest.approx(before["t_elapsed_s"] + 200 * rig.pg.ts)
    assert r.resume() == (True, "")
    rig.until(r, lambda: r.ended, timeout=600.0)
    st = r.status()
    assert (st["done"], st["left"], st["eta_s"], st["next_hole"]) == (n, 0, 0.0, None)
    json.dumps(st)
