"""Hole sequencing: joint-space move times, constraints, LKH against nearest neighbour."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from jumboctl.boom import load_boom
from jumboctl.errors import ParameterError
from jumboctl.plan import (
    DrillPlan,
    Hole,
    MotionLimits,
    example_plan,
    move_time,
    plan_targets,
    sequence,
    travel_time_matrix,
)
from jumboctl.plan._model import TYPE_RANK
from jumboctl.plan._sequence import piston_coords, rig_envelope


@pytest.fixture(scope="module")
def setup():  # type: ignore[no-untyped-def]
    boom = load_boom()
    plan = example_plan()
    return plan, plan_targets(plan, boom), MotionLimits.from_rig()


def test_example_fully_reachable(setup) -> None:  # type: ignore[no-untyped-def]
    plan, tg, _ = setup
    assert tg.skipped == {}
    assert len(tg.index) == plan.n_holes


def test_move_time_profile() -> None:
    lim = MotionLimits(("a", "b"), np.array([0.2, 1.0]), np.array([0.4, 1.0]), np.ones(2))
    # long move: d/v + v/a ; short move: 2 sqrt(d/a)
    assert move_time(np.array([1.0, 0.0]), lim) == pytest.approx(1.0 / 0.2 + 0.2 / 0.4)
    assert move_time(np.array([0.05, 0.0]), lim) == pytest.approx(2 * np.sqrt(0.05 / 0.4))
    assert move_time(np.array([0.0, 0.0]), lim) == 0.0
    # the slowest actuator sets the time
    assert move_time(np.array([0.1, 4.0]), lim) == pytest.approx(4.0 + 1.0)


def test_cost_is_the_rigs_own_plan(setup) -> None:  # type: ignore[no-untyped-def]
    """The cost of a move equals the plan of the same move by the rig program (+ settle)."""
    from jumboctl.rig import RigProgram, Runtime, SimulatedRig, load_rig

    plan, _tg, lim = setup
    cfg = load_rig()[0]
    env = rig_envelope(cfg)
    tg = plan_targets(plan, env.boom, envelope=env)
    assert all(env.feasible(q) for q in tg.q)
    pg = RigProgram(cfg)
    rt = Runtime(pg, SimulatedRig(cfg), record=False)
    assert rt.start_up()
    X = piston_coords(tg.boom, tg.q[[0, 20, 40]], lim)
    C = travel_time_matrix(X, lim)
    assert pg.move_joints(tg.q[0]).accepted
    rt.run_move()
    for a, b in ((0, 1), (1, 2)):
        ack = pg.move_joints(tg.q[[0, 20, 40][b]])
        assert ack.accepted, ack.reason
        assert pg.move is not None
        assert C[a, b] == pytest.approx(pg.move.planned + cfg.motion.settle_time, rel=2e-3)
        rt.run_move()


def test_matrix_equals_reference(setup) -> None:  # type: ignore[no-untyped-def]
    _plan, tg, lim = setup
    X = piston_coords(tg.boom, tg.q[:12], lim)
    C = travel_time_matrix(X, lim)
    for i in range(12):
        for j in range(12):
            assert C[i, j] == pytest.approx(move_time(X[j] - X[i], lim), rel=1e-12, abs=1e-15)
    assert np.all(np.diag(C) == 0.0)
    assert not np.allclose(C, C.T)  # extending fills the bore, retracting the annulus


@pytest.mark.parametrize("method", ["lkh", "nearest", "rows", "plan"])
def test_constraints(setup, method: str) -> None:  # type: ignore[no-untyped-def]
    plan, tg, lim = setup
    s = sequence(tg, lim, method)  # type: ignore[arg-type]
    assert sorted(s.order.tolist()) == list(range(plan.n_holes))  # every hole exactly once
    ranks = [TYPE_RANK[plan.holes[i].hole_type] for i in s.order]
    assert ranks == sorted(ranks)  # cut first, contour last
    assert s.total_time == pytest.approx(float(s.move_times.sum()))


def test_lkh_beats_nearest_and_rows(setup) -> None:  # type: ignore[no-untyped-def]
    _, tg, lim = setup
    t = {m: sequence(tg, lim, m).total_time for m in ("lkh", "nearest", "rows")}  # type: ignore[arg-type]
    assert t["lkh"] < t["nearest"]
    assert t["lkh"] < t["rows"]


def test_plan_order_precedence(setup) -> None:  # type: ignore[no-untyped-def]
    plan, _, lim = setup
    # the plan says: drill the contour holes first (order 0), the rest after (order 1)
    holes = [h.with_(order=0 if h.hole_type == "contour" else 1) for h in plan.holes]
    p2 = plan.with_holes(holes)
    tg = plan_targets(p2, load_boom())
    s = sequence(tg, lim, "lkh", precedence="plan")
    first = [p2.holes[i].hole_type for i in s.order[: sum(h.order == 0 for h in holes)]]
    assert set(first) == {"contour"}


def test_unreachable_skipped_with_reason() -> None:
    holes = (
        Hole("OK", "stoping", [0, 0.0, 2.0], [4, 0.0, 2.0]),
        Hole("FAR", "stoping", [0, 14.0, 2.0], [4, 14.0, 2.0]),
    )
    tg = plan_targets(DrillPlan(holes), load_boom())
    assert list(tg.skipped) == ["FAR"]
    assert "unreachable" in tg.skipped["FAR"]
    s = sequence(tg, MotionLimits.from_rig(), "lkh")
    assert s.order.tolist() == [0]


def test_bad_method(setup) -> None:  # type: ignore[no-untyped-def]
    _, tg, lim = setup
    with pytest.raises(ParameterError, match="method"):
        sequence(tg, lim, "random")  # type: ignore[arg-type]


def test_lkh_on_a_big_costly_plan_does_not_overflow() -> None:
    """300 holes with travel times up to 100 s: in ms the rank penalty (max x (n + 1)) passed
    LKH's 32-bit cost range and the solver aborted the process (an assertion in C)."""
    from jumboctl.plan._sequence import _lkh

    rng = np.random.default_rng(3)
    n = 300
    p = rng.uniform(0.0, 50.0, (n, 2))
    C = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2) * 2.0  # up to ~140 s
    start = C[0] + 1.0
    ranks = (np.arange(n) >= n // 2).astype(int)  # two ranks: the first half first
    order = _lkh(C, start, ranks, runs=1)
    assert sorted(order) == list(range(n))
    assert all(ranks[a] <= ranks[b] for a, b in itertools.pairwise(order))
