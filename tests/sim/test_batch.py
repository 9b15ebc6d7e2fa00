"""Batch runs over parameter grids: executors agree with the in-process path and with simulate."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from jumboctl.errors import ParameterError
from jumboctl.sim import (
    batch_to_parquet,
    compute_metrics,
    expand_grid,
    load_scenario,
    run_batch,
    run_batch_fast,
    simulate,
)


def _short():
    # the whole paper run (the issue-25 boom joint rises in ~1 s: a shorter run ends mid-rise)
    return load_scenario("paper")


GRID = {"controller.pid.kp": [0.5, 1.0], "joint.load.mass": [1.0, 2.0]}  # factors of the file's


def _scaled_grid(sc):
    from jumboctl.hydraulics._params import load_joint

    base = {
        "controller.pid.kp": float(sc.controller.pid["kp"]),
        "joint.load.mass": load_joint(sc.resolve_joint()).load.mass,
    }
    return {k: [f * base[k] for f in v] for k, v in GRID.items()}


def test_expand_grid() -> None:
    pts = expand_grid({"a": [1, 2], "b": [3, 4, 5]})
    assert len(pts) == 6 and {"a": 2, "b": 5} in pts
    assert expand_grid([{"a": 1}]) == [{"a": 1}]
    with pytest.raises(ParameterError):
        expand_grid({"a": 3})


def test_batch_executors_agree_and_match_simulate(tmp_path: Path) -> None:
    sc = _short()
    grid = _scaled_grid(sc)
    fast = run_batch_fast(sc, grid, controllers=["pid"])
    with ThreadPoolExecutor(max_workers=2) as ex:
        threaded = run_batch(sc, grid, controllers=["pid"], executor=ex)
    assert [r.params for r in fast] == [r.params for r in threaded]
    for a, b in zip(fast, threaded, strict=True):
        assert a.metrics == pytest.approx(b.metrics, nan_ok=True)
    # a grid point equals a direct run of the updated scenario
    first = fast[0]
    sc1 = sc.with_updates({"controller.pid.kp": first.params["controller.pid.kp"]})
    from jumboctl.hydraulics._params import load_joint
    from jumboctl.sim._run import build_run, run_compiled

    joint = load_joint(sc1.resolve_joint()).with_changes(
        load={"mass": first.params["joint.load.mass"]}
    )
    direct = compute_metrics(run_compiled(build_run(sc1, "pid", joint=joint)), sc1)
    assert first.metrics == pytest.approx(direct, nan_ok=True)
    # the grid's effects have physical signs (computed, not tabulated):
    by = {(r.params["controller.pid.kp"], r.params["joint.load.mass"]): r.metrics for r in fast}
    kp_lo, kp_hi = grid["controller.pid.kp"]
    m_lo, m_hi = grid["joint.load.mass"]
    for kp in (kp_lo, kp_hi):
        # more inertia on the same hydraulic spring lowers the damping: more overshoot
        assert by[(kp, m_hi)]["overshoot_pct"] > by[(kp, m_lo)]["overshoot_pct"]
    for m in (m_lo, m_hi):
        # twice the proportional gain: a stiffer loop, so the 10 kN impact moves the rod less
        # (a purely static spring would halve it; the transient peak shrinks by 20 .. 60 %)
        ratio = (
            by[(kp_hi, m)]["disturbance_deviation_m"] / by[(kp_lo, m)]["disturbance_deviation_m"]
        )
        assert 0.4 < ratio < 0.8
    p = batch_to_parquet(fast, tmp_path / "b.parquet")
    table = pq.read_table(p)
    assert table.num_rows == 4
    assert "metric.rise_time" in table.column_names


def test_process_pool_default() -> None:
    sc = _short()
    rows = run_batch(sc, [{"controller.pid.kd": 0.0}], controllers=["pid", "fuzzy"])
    assert [r.controller for r in rows] == ["pid", "fuzzy"]
    direct = compute_metrics(simulate(sc.with_updates({"controller.pid.kd": 0.0}), "pid"), sc)
    assert rows[0].metrics == pytest.approx(direct, nan_ok=True)


def test_bad_grid_key() -> None:
    with pytest.raises(ParameterError):
        run_batch_fast(_short(), {"joint.mass": [1.0]})


def test_run_batch_fast_threads_agree_with_one_thread_and_reject_zero() -> None:
    # the nogil path (threads > 1, each thread its own packed FIS) gives the serial rows in order
    sc = _short()
    grid = _scaled_grid(sc)
    serial = run_batch_fast(sc, grid, controllers=["fuzzy"])
    threaded = run_batch_fast(sc, grid, controllers=["fuzzy"], threads=2)
    assert [r.params for r in serial] == [r.params for r in threaded]
    for a, b in zip(serial, threaded, strict=True):
        assert a.metrics == pytest.approx(b.metrics, nan_ok=True)
    with pytest.raises(ParameterError) as ei:
        run_batch_fast(sc, grid, threads=0)  # was silently run serially
    assert ei.value.key == "threads"
