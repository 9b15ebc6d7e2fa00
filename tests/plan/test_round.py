"""Execution of a round on the rig: completion, accuracy, pause/resume, kill/resume, outputs."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from lxml import etree

from jumboctl.plan import example_plan
from jumboctl.plan._drilling import DrillParams, drill_hole, penetration_rate
from jumboctl.plan._report import write_outputs
from jumboctl.plan._round import RoundSettings as _RoundSettings
from jumboctl.plan._round import resume_round, run_round
from jumboctl.rig import MemoryReader


def RoundSettings(**kw: Any) -> _RoundSettings:
    """These tests are of the round's logic: the coarse-step side model (drilling on the rig:
    tests/plan/test_drill_round.py)."""
    return _RoundSettings(**{"drill_model": "side", **kw})


def small_plan(k: int = 8):  # type: ignore[no-untyped-def]
    p = example_plan()
    return p.with_holes([h for i, h in enumerate(p.holes) if i % k == 0])


def hole_records(db: Path) -> list[dict]:
    with MemoryReader(db) as r:
        return [row for row in r.query("rounds") if row["phase"] == "hole"]


def test_round_completes_within_tolerance(tmp_path: Path) -> None:
    plan = small_plan()
    res = run_round(plan, RoundSettings(seed=3), tmp_path / "r.db")
    assert res.state == "done"
    assert [h.status for h in res.holes] == ["drilled"] * plan.n_holes
    s = res.summary()
    assert s["holes_drilled"] == plan.n_holes
    for h in res.holes:
        assert h.collar_error is not None and h.collar_error <= 0.05
        assert h.direction_error is not None and np.degrees(h.direction_error) < 1.0
        assert h.depth == pytest.approx(plan.hole(h.hole_id).length)
        assert h.t_position > 0 and h.t_drill > 0
    # 'done' and the report agree: the rig's tolerance is met on the collar the rig measures
    # (a hole accepted within accept_tolerance says so in its reason), and the true collar
    # error is bounded by the measured one plus the stated measurement error
    tol = s["collar_tolerance_m"]
    for h in res.holes:
        assert h.collar_error_measured is not None and h.measurement_error is not None
        assert h.collar_error_measured <= tol + 1e-6 or "not met in time" in h.reason
        assert h.collar_error <= h.collar_error_measured + h.measurement_error + 1e-12
        assert 0.0 < h.measurement_error < 0.03  # laser positioning + joint sensors, mm-scale
    assert s["within_tolerance_plus_measurement"] == plan.n_holes
    assert s["within_tolerance_measured"] == sum(
        h.collar_error_measured <= tol + 1e-9 for h in res.holes
    )
    # cut first, contour last in the drilling order
    kinds = [h.hole_type for h in res.holes]
    assert kinds.index("contour") > max(i for i, k in enumerate(kinds) if k in ("cut", "relief"))
    recs = hole_records(tmp_path / "r.db")
    assert sorted(r["hole"] for r in recs) == sorted(h.hole_id for h in plan.holes)
    files = write_outputs(res, tmp_path / "out")
    report = Path(files["report"]).read_text()
    assert report.startswith("# Drilling round")
    assert "judged on the collar as the rig measures it" in report and "measurement error" in report
    for k in ("face", "times", "collar_error"):
        assert Path(files[k]).read_bytes()[:4] == b"\x89PNG"
    t = pq.read_table(files["parquet"])
    assert t.num_rows == plan.n_holes
    assert pq.read_table(files["mwd"]).num_rows > 10 * plan.n_holes
    q = etree.fromstring(Path(files["quality_log"]).read_bytes())
    assert len(q.findall("{http://www.iredes.org/xml/DrillRig}HoleQuality")) == plan.n_holes
    assert json.loads(Path(files["summary"]).read_text())["holes_drilled"] == plan.n_holes


def test_estop_pauses_and_resumes(tmp_path: Path) -> None:
    plan = small_plan()
    res = run_round(plan, RoundSettings(seed=1, estop_at=12.0), tmp_path / "e.db")
    assert res.state == "done"
    assert len(res.pauses) == 1 and res.pauses[0]["resumed"]
    assert "e-stop" in res.pauses[0]["reason"]
    assert all(h.status == "drilled" for h in res.holes)
    with MemoryReader(tmp_path / "e.db") as r:
        texts = [e["text"] for e in r.query("events") if e["kind"] == "round"]
        alarms = {a["code"] for a in r.query("alarms")}
    assert any(t.startswith("paused") for t in texts) and "resumed" in texts
    assert "ESTOP" in alarms


def test_killed_round_resumes_without_duplicates(tmp_path: Path) -> None:
    plan = small_plan()
    db = tmp_path / "k.db"
    first = run_round(plan, RoundSettings(seed=2), db, max_holes=2)
    assert first.state == "interrupted"
    assert len(hole_records(db)) == 2
    rest = resume_round(db)
    assert rest.state == "done"
    ids = [r["hole"] for r in hole_records(db)]
    assert Counter(ids) == Counter(h.hole_id for h in plan.holes)  # each hole exactly once
    assert [h.hole_id for h in rest.holes][:2] == [h.hole_id for h in first.holes]
    with pytest.raises(ValueError, match="already finished"):
        resume_round(db)


def test_sensor_fault_pauses_and_skips(tmp_path: Path) -> None:
    plan = small_plan(12)
    s = RoundSettings(seed=4, faults=(("rear_left", "stuck", 3.0),), max_failures=2)
    res = run_round(plan, s, tmp_path / "f.db")
    assert res.pauses and res.pauses[0]["reason"].startswith("hole")
    assert res.state == "aborted"
    assert any(h.status == "skipped" and "move failed" in h.reason for h in res.holes)


def test_penetration_model() -> None:
    p = DrillParams()
    rates = [penetration_rate(f, p.specific_energy, 0.045, p) for f in np.linspace(1e3, 3e4, 59)]
    f_best = np.linspace(1e3, 3e4, 59)[int(np.argmax(rates))]
    assert abs(f_best - p.f_opt) <= 500.0  # optimum thrust
    v0 = p.efficiency * p.impact_power / (p.specific_energy * np.pi * 0.045**2 / 4)
    assert max(rates) == pytest.approx(v0, rel=1e-3)


def test_anti_jamming() -> None:
    p = DrillParams(jam_probability=1.0)
    r = drill_hole(4.5, 0.045, p, np.random.default_rng(0))
    assert r.anti_jams == 1
    assert r.depth == pytest.approx(4.5)
    # the spike is in the MWD record once: after the retract the drill re-feeds at reduced
    # pressure through the zone and the rotation pressure stays below the trip
    assert np.sum(r.mwd[:, 4] > p.p_rot_trip) == 1
    quiet = drill_hole(4.5, 0.045, DrillParams(jam_probability=0.0), np.random.default_rng(0))
    assert quiet.anti_jams == 0 and r.t_drill > quiet.t_drill * 0.9


def test_kill_9_then_resume(tmp_path: Path) -> None:
    """A real killed process (SIGKILL mid-round) resumes without drilling a hole twice."""
    import signal
    import sqlite3
    import subprocess
    import sys
    import time

    from jumboctl.plan import save_plan

    plan = small_plan(2)
    p = save_plan(plan, tmp_path / "p.json")
    db = tmp_path / "kill.db"
    cmd = [sys.executable, "-m", "jumboctl.cli.main", "round", str(p), "--db", str(db),
           "--outdir", str(tmp_path / "o1"), "--drill-model", "side", "--json"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    n = 0
    deadline = time.monotonic() + 240.0
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if db.exists():
                try:
                    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as c:
                        n = c.execute("SELECT COUNT(*) FROM rounds WHERE phase='hole'").fetchone()[
                            0
                        ]
                except sqlite3.Error:
                    n = 0
                if n >= 2:
                    proc.send_signal(signal.SIGKILL)
                    break
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the round finished before it could be killed"
    before = hole_records(db)
    assert 2 <= len(before) < plan.n_holes
    res = resume_round(db)
    assert res.state == "done"
    ids = [r["hole"] for r in hole_records(db)]
    assert Counter(ids) == Counter(h.hole_id for h in plan.holes)


def test_round_time_is_the_sum_of_its_parts(tmp_path: Path) -> None:
    plan = small_plan(12)
    db = tmp_path / "t.db"
    a = run_round(plan, RoundSettings(seed=5), db, max_holes=2)
    b = resume_round(db)
    sa, sb = a.summary(), b.summary()
    parts = sum(h.t_position + h.t_collar + h.t_drill + h.t_retract for h in b.holes)
    assert sb["round_time_s"] == pytest.approx(parts, abs=1e-2)
    # the resumed summary covers the first run's holes too
    assert sb["round_time_s"] > sa["round_time_s"]
    assert sb["holes_drilled"] == plan.n_holes
    # this run's drilling time + the first run's equals the holes' drilling phases
    drill = sum(h.t_collar + h.t_drill + h.t_retract for h in b.holes)
    assert a.drill_time + b.drill_time == pytest.approx(drill, rel=1e-9)


def test_a_round_over_the_canopen_bus_drills_like_the_direct_rig(tmp_path) -> None:
    """`jumboctl round --bus virtual`: the same holes, through the bus nodes, within tolerance."""
    from jumboctl.plan._round import run_round

    plan = example_plan()
    res = {}
    for bus in (None, "virtual"):
        res[bus] = run_round(plan, RoundSettings(bus=bus), tmp_path / f"{bus}.db", max_holes=2)
    for bus, r in res.items():
        drilled = [h for h in r.holes if h.status == "drilled"]
        assert len(drilled) == 2, bus
        assert all(h.collar_error <= 0.02 for h in drilled), bus
    a = [h.hole_id for h in res[None].holes]
    b = [h.hole_id for h in res["virtual"].holes]
    assert a == b  # the same sequence
