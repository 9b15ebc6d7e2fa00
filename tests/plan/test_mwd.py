"""Measure while drilling: the recorder, Parquet per hole, the IREDES-style log, the round's MWD."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from jumboctl.cli.main import app
from jumboctl.errors import ConfigFormatError, ParameterError, PlanFormatError
from jumboctl.plan import load_plan
from jumboctl.plan._drilling import DrillParams, drill_hole
from jumboctl.plan.mwd import (
    MWD_FIELDS,
    PHASES,
    UNITS,
    HoleMwd,
    MwdRecorder,
    mwd_iredes_bytes,
    read_mwd_iredes,
    read_mwd_parquet,
    side_model_columns,
    side_model_samples,
    write_mwd_iredes,
    write_mwd_parquet,
)

DR = "{http://www.iredes.org/xml/DrillRig}"
IR = "{http://www.iredes.org/xml}"
JC = "{urn:jumboctl:drillplan:1}"


PLAN_FILE = Path(__file__).parent / "data" / "mwd_two_holes.json"


@pytest.fixture(scope="module")
def plan() -> Any:
    """Two holes of the example plan shortened to 1 m (CUT01, CON05; saved from `example_plan`,
    which takes seconds to design; a 4.5 m hole drilled on the rig is 150 s of rig time)."""
    return load_plan(PLAN_FILE)


def synthetic(hole_id: str = "H1", n: int = 200, rate: float = 20.0) -> HoleMwd:
    """A physical-looking hole: constant feed, a rotation-pressure spike, NaN flushing flow."""
    rec = MwdRecorder(hole_id, rate)
    for k in range(n):
        t = 10.0 + k / rate
        d = 0.04 * (t - 10.0)
        rec.sample(t, {
            "depth_m": d, "penetration_rate_m_s": 0.04, "feed_pressure_Pa": 7.5e6,
            "percussion_pressure_Pa": 1.6e7, "rotation_pressure_Pa": 6e6 + (4e6 if k == 50 else 0),
            "flushing_pressure_Pa": 1.2e6, "rotation_speed_rad_s": 21.0, "feed_force_N": 1.2e4,
            "phase": 1 if d < 0.3 else 2,
        })  # fmt: skip
    return rec.finish([4.5, -0.2, 2.0], "drilled", "a remark <&>")


# ---- the recorder --------------------------------------------------------------------------
def test_the_recorder_keeps_its_rate_from_a_faster_task() -> None:
    rec = MwdRecorder("A", 20.0)
    kept = [rec.sample(k * 0.02, {"depth_m": k * 1e-3}) for k in range(501)]  # 50 Hz, 10 s
    h = rec.finish(None, "drilled")
    assert sum(kept) == h.n == 201  # 20 Hz on average from a 50 Hz task
    assert h.rate_hz() == pytest.approx(20.0, rel=1e-9)
    assert np.all(np.diff(h.columns["t_s"]) <= 0.06 + 1e-9)  # never more than one tick late
    assert np.all(np.isnan(h.columns["feed_pressure_Pa"]))  # not offered -> NaN
    assert h.columns["phase"].dtype == np.int8
    assert set(h.columns) == set(MWD_FIELDS) and set(UNITS) == set(MWD_FIELDS)
    assert not rec.sample(10.01, {})  # faster than the rate: dropped
    with pytest.raises(ParameterError, match="rate_hz"):
        MwdRecorder("B", 5.0)  # below the 10 Hz the issue asks for
    with pytest.raises(ParameterError, match=r"mwd\.t"):
        rec.sample(3.0, {})  # back in time
    with pytest.raises(ParameterError, match="end_point"):
        rec.finish([1.0, 2.0], "drilled")


def test_the_side_model_on_the_recorders_grid() -> None:
    p = DrillParams(jam_probability=1.0)
    res = drill_hole(4.5, 0.048, p, np.random.default_rng(3))
    assert res.anti_jams == 1
    rec = MwdRecorder("J", 20.0)
    for t, v in side_model_samples(res.mwd, res.t_retract, rate_hz=20.0, feed_area=p.feed_area,
                                   collar_depth=p.collar_depth, v_retract=p.v_retract):  # fmt: skip
        assert rec.sample(t, v)
    h = rec.finish(None, "drilled")
    c = h.columns
    assert h.rate_hz() == pytest.approx(20.0)
    assert c["t_s"][-1] == pytest.approx(res.total, abs=0.05)
    assert np.nanmax(c["depth_m"]) == pytest.approx(4.5, abs=0.04 * 0.05 + 1e-6)
    phases = set(np.unique(c["phase"]).tolist())
    assert {1, 2, 3, 4, 5} <= phases  # collaring, drilling, anti-jam, re-feed, retract
    col = c["phase"] == 1
    assert np.all(c["depth_m"][col] <= p.collar_depth + 0.02)  # to the end of its last step
    assert np.allclose(c["feed_pressure_Pa"][col], p.collar_feed * p.p_feed)
    assert np.all(c["penetration_rate_m_s"][c["phase"] == 3] < 0)
    assert np.all(c["feed_force_N"] == pytest.approx(c["feed_pressure_Pa"] * p.feed_area))
    assert np.all(np.isnan(c["percussion_pressure_Pa"]))  # the side model has none
    # what the round uses, computed at once, is what the recorder kept
    at_once = side_model_columns(res.mwd, res.t_retract, rate_hz=20.0, feed_area=p.feed_area,
                                 collar_depth=p.collar_depth, v_retract=p.v_retract)  # fmt: skip
    for f in MWD_FIELDS:
        assert np.array_equal(at_once[f], c[f], equal_nan=True), f
    assert len(PHASES) == 8


# ---- files ----------------------------------------------------------------------------------
def test_parquet_round_trip_with_units_and_metadata(tmp_path: Path) -> None:
    a, b = synthetic("CUT/01"), synthetic("CUT_01", n=30)  # names that collide once made safe
    paths = write_mwd_parquet([a, b], tmp_path, plan_id="P1", round_id="R1")
    assert len({p.name for p in paths.values()}) == 2
    t = pq.read_table(paths["CUT/01"])  # read by pyarrow itself, not our reader
    assert t.schema.field("feed_pressure_Pa").metadata[b"unit"] == b"Pa"
    assert t.schema.field("rotation_speed_rad_s").metadata[b"unit"] == b"rad/s"
    meta = json.loads(t.schema.metadata[b"jumboctl.mwd"])
    assert meta["hole_id"] == "CUT/01" and meta["plan_id"] == "P1" and meta["round_id"] == "R1"
    assert meta["end_point_tunnel_m"] == [4.5, -0.2, 2.0]
    back = read_mwd_parquet(paths["CUT/01"])
    assert back.hole_id == "CUT/01" and back.status == "drilled" and back.reason == "a remark <&>"
    assert np.allclose(back.end_point, a.end_point)
    for f in MWD_FIELDS:
        assert np.array_equal(back.columns[f], a.columns[f], equal_nan=True), f
    assert read_mwd_parquet(paths["CUT_01"]).n == 30
    bad = tmp_path / "x.parquet"
    bad.write_bytes(b"not parquet")
    with pytest.raises(ConfigFormatError, match=r"x\.parquet: not a readable Parquet"):
        read_mwd_parquet(bad)
    pq.write_table(t.replace_schema_metadata({}), tmp_path / "nometa.parquet")
    with pytest.raises(ConfigFormatError, match=r"no jumboctl\.mwd schema metadata"):
        read_mwd_parquet(tmp_path / "nometa.parquet")


def test_iredes_round_trip_and_an_independent_parse(tmp_path: Path, plan: Any) -> None:
    holes = [synthetic("CUT01"), synthetic("CON05", n=40)]
    p = write_mwd_iredes(holes, tmp_path / "mwd.xml", plan, round_id="R7")
    log = read_mwd_iredes(p)
    assert (log.plan_id, log.report_id, log.warnings) == (plan.plan_id, "R7", [])
    for a, b in zip(holes, log.holes, strict=True):
        assert (b.hole_id, b.status, b.reason) == (a.hole_id, a.status, a.reason)
        assert np.allclose(b.end_point, a.end_point, rtol=1e-12)
        for f in MWD_FIELDS:
            assert np.allclose(b.columns[f], a.columns[f], rtol=1e-9, atol=1e-6,
                               equal_nan=True), f  # fmt: skip
        assert b.rate_hz() == pytest.approx(20.0, rel=1e-6)
    # the Python standard library reads it as any IREDES tool would: names, units, rows
    root = ET.parse(p).getroot()
    assert root.tag == f"{DR}DRMWD" and root.get("IRVersion") == "V 1.0"
    assert root.find(f"{IR}PlanIdRef").text == plan.plan_id
    h0 = root.findall(f"{JC}MWDhole")[0]
    assert h0.find(f"{DR}MWDholeId").text == "CUT01"
    params = h0.findall(f"{DR}CompactMWDdata/{DR}MWDparams/{DR}Parameter")
    full = {e.get("Full"): e.get("Unit") for e in params}
    assert full["PenetrRate"] == "m/min" and full["FeedPressure"] == "Bar"
    rows = h0.findall(f"{DR}CompactMWDdata/{DR}Sample")
    assert len(rows) == 200
    vals = rows[10].find(f"{DR}Val").text.split()
    k = [e.get("Full") for e in params].index("FeedPressure")
    assert float(vals[k]) == pytest.approx(75.0)  # 7.5 MPa in bar
    k = [e.get("Full") for e in params].index("PenetrRate")
    assert float(vals[k]) == pytest.approx(2.4)  # 0.04 m/s in m/min


REAL_WORLD = """\ufeff<?xml version="1.0" encoding="UTF-8"?>\r
<DRMWD xmlns="http://www.iredes.org/xml/DrillRig" xmlns:IR="http://www.iredes.org/xml"
       IRVersion="V 1.0" IRDownwCompat="V 1.0" DRMWDVersion="V 1.0">
  <IR:GenHead><IR:FileCreateDate>2025-03-01T06:00:00</IR:FileCreateDate></IR:GenHead>
  <IR:ReportId>2025-03-01T06:12:00</IR:ReportId>
  <IR:StartLogTime>2025-03-01T06:10:00</IR:StartLogTime>
  <IR:EndLogTime>2025-03-01T06:12:00</IR:EndLogTime>
  <IR:PlanIdRef>DEMO-R001</IR:PlanIdRef>
  <MWDholeId>1</MWDholeId>
  <SampleDistance>1.000000</SampleDistance>
  <CompactMWDdata>
    <MWDparams>
      <Parameter Unit="m" Full="LengthTag">LT</Parameter>
      <Parameter Unit="m/min" Full="PenetrRate">PR</Parameter>
      <Parameter Unit="Bar" Full="PercPressure">PP</Parameter>
      <Parameter Unit="Bar" Full="FeedPressure">FP</Parameter>
      <Parameter Unit="Bar" Full="DampPressure">DP</Parameter>
      <Parameter Unit="Bar" Full="RotPressure">RP</Parameter>
      <Parameter Unit="Bar" Full="FlushPressure">FLP</Parameter>
    </MWDparams>
    <Sample><TiStamp>2025-03-01T06:10:00</TiStamp>
      <Val>0.000 1.0 150.0 40.0 100.0 55.0 6.0 </Val></Sample>
    <Sample><TiStamp>2025-03-01T06:10:00.5</TiStamp>
      <Val>0.020 2.4 160.0 45.0 101.0 57.5 6.1 </Val></Sample>
    <Sample><TiStamp>2025-03-01T06:10:01</TiStamp>
      <Val>0.040 2.4 160.0 45.0 101.0 58.0 6.1</Val></Sample>
  </CompactMWDdata>
  <IR:GenTrailer>
    <IR:FileCloseDate>2025-03-01T06:12:00</IR:FileCloseDate><IR:ChkSum>0</IR:ChkSum>
  </IR:GenTrailer>
</DRMWD>
"""  # written by hand after the DRMWD files of jumbo_domain.md §2.2, not by our writer


def test_a_real_world_style_drmwd_file_parses(tmp_path: Path) -> None:
    p = tmp_path / "hole1.xml"
    p.write_bytes(REAL_WORLD.encode("utf-8"))
    log = read_mwd_iredes(p)
    assert log.plan_id == "DEMO-R001" and len(log.holes) == 1
    h = log.holes[0]
    assert h.hole_id == "1" and h.end_point is None and h.n == 3
    c = h.columns
    assert np.allclose(c["t_s"], [0.0, 0.5, 1.0])  # from the hole's first TiStamp
    assert np.allclose(c["depth_m"], [0.0, 0.02, 0.04])
    assert np.allclose(c["penetration_rate_m_s"], [1 / 60, 0.04, 0.04])
    assert np.allclose(c["percussion_pressure_Pa"], [150e5, 160e5, 160e5])
    assert np.allclose(c["rotation_pressure_Pa"], [55e5, 57.5e5, 58e5])
    assert np.all(np.isnan(c["rotation_speed_rad_s"]))
    assert any("DampPressure" in w for w in log.warnings)  # not ours: listed, skipped
    assert h.rate_hz() == pytest.approx(2.0)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda s: s.replace("<MWDholeId>1</MWDholeId>", "<MWDholeId>1</MWDholeId"),
         r"hole1\.xml:\d+: not well-formed XML"),
        (lambda s: s.replace("<?xml", '<!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/passwd">]><?xml'),
         r"hole1\.xml:1: DOCTYPE / entity"),
        (lambda s: s.replace("0.020 2.4", "0.020 fast"), r"hole1\.xml:\d+: <Val>: 'fast' is not"),
        (lambda s: s.replace("58.0 6.1</Val>", "</Val>"), r"<Val>: 5 values for 7 parameters"),
        (lambda s: s.replace('Unit="m/min"', 'Unit="furlong"'), r"<Parameter>: unit 'furlong'"),
        (lambda s: s.replace("06:10:01</TiStamp>", "soon</TiStamp>"),
         r"'2025-03-01Tsoon' is not an ISO"),
        (lambda s: s.replace("<MWDholeId>1</MWDholeId>", ""), r"missing MWDholeId"),
        (lambda s: s.replace("DRMWD", "DRPPlan"), r"an MWD log is DRMWD"),
    ],
)  # fmt: skip
def test_malformed_mwd_logs_name_file_line_and_problem(
    tmp_path: Path, edit: Any, match: str
) -> None:
    p = tmp_path / "hole1.xml"
    p.write_bytes(edit(REAL_WORLD).encode("utf-8"))
    with pytest.raises(PlanFormatError, match=match) as e:
        read_mwd_iredes(p)
    assert "\n" not in str(e.value)


# ---- the round: recorded on a drilled hole, written, reported -----------------------------
@pytest.fixture(scope="module")
def cli_round(tmp_path_factory: pytest.TempPathFactory, plan: Any) -> dict[str, Any]:
    """`jumboctl round` on a two-hole plan with --mwd and --json (one round for the module; the
    round drills on the rig, so the MWD is the rig's sensors')."""
    d = tmp_path_factory.mktemp("mwd_round")
    r = CliRunner().invoke(app, ["round", str(PLAN_FILE), "--db", str(d / "r.db"),
                                 "--outdir", str(d / "out"), "--mwd", str(d / "mwd"),
                                 "--seed", "4", "--json"])  # fmt: skip
    assert r.exit_code == 0, r.output
    return {"dir": d, "out": json.loads(r.output), "plan": plan}


def test_every_drilled_hole_has_mwd_at_ten_hz_or_more(cli_round: dict[str, Any]) -> None:
    out, d = cli_round["out"], cli_round["dir"]
    md = out["mwd"]
    assert out["holes_drilled"] == 2 and set(md["holes"]) == {"CUT01", "CON05"}
    assert Path(md["dir"]) == d / "mwd" and Path(md["iredes"]).is_file()
    toes = {r["hole_id"]: r for r in pq.read_table(d / "out" / "as_drilled.parquet").to_pylist()}
    for hid, info in md["holes"].items():
        h = read_mwd_parquet(info["path"])
        assert h.n == info["samples"] > 300 and h.rate_hz() >= 10.0  # issue 24 item 5
        assert info["rate_hz"] == pytest.approx(h.rate_hz(), abs=1e-3)
        t = toes[hid]
        assert np.allclose(h.end_point, [t["actual_toe_x_m"], t["actual_toe_y_m"],
                                         t["actual_toe_z_m"]])  # fmt: skip
        assert np.nanmax(h.columns["depth_m"]) == pytest.approx(t["depth_m"], abs=0.01)
        assert h.meta["plan_id"] == cli_round["plan"].plan_id
        assert h.meta["round_id"] == out["round_id"]
        assert np.all(np.diff(h.columns["t_s"]) > 0)
        drilling = h.columns["phase"] == 2
        for f in MWD_FIELDS:  # every field a sensor's while drilling on the rig
            assert np.all(np.isfinite(h.columns[f][drilling])), f
    log = read_mwd_iredes(md["iredes"])
    assert [h.hole_id for h in log.holes] == list(md["holes"])
    for h in log.holes:
        a = read_mwd_parquet(md["holes"][h.hole_id]["path"])
        assert h.n == a.n and np.allclose(h.end_point, a.end_point)
        assert np.allclose(h.columns["depth_m"], a.columns["depth_m"], atol=1e-9)


def test_the_report_shows_the_mwd(cli_round: dict[str, Any]) -> None:
    from matplotlib.image import imread

    o = cli_round["dir"] / "out"
    rep = (o / "report.md").read_text()
    assert "## Measure while drilling" in rep and "mwd_hole.png" in rep
    for name in ("mwd_hole.png", "mwd_overview.png"):
        img = imread(o / name)
        assert img.shape[0] > 300 and img.shape[1] > 600
        assert float(np.std(img[..., :3])) > 0.05  # something drawn, not a blank page
    assert cli_round["out"]["files"]["mwd_iredes"].endswith("mwd_iredes.xml")


def test_mwd_live_in_rig_time_and_from_the_rigs_own_sensors(tmp_path: Path, plan: Any) -> None:
    """One rig, two rounds of one 1 m hole: the side model held for its drilling time (its values
    live), then the hole drilled on the rig through the 1 ms fast task, recorded from
    RigProgram.drill_status each supervision period (50 Hz offered, 20 Hz kept)."""
    from jumboctl.plan import RoundRunner
    from jumboctl.plan._round import RoundSettings, _rig

    s = RoundSettings(seed=3, round_id="r1")
    pg, rt, sim, mem, _ = _rig(s, tmp_path / "m.db")
    plan = plan.with_holes([plan.hole("CUT01")])
    got: list[HoleMwd] = []

    def run(r: RoundRunner) -> list[dict[str, float]]:
        r.on_mwd = got.append
        assert r.prepare()[0] and r.start()[0]
        live: list[dict[str, float]] = []
        t_end = rt.t + 200.0
        while not r.ended and rt.t < t_end:
            rt.tick()
            r.on_tick()
            v = r.drill_values()
            if v is not None:
                live.append(v)
        assert r.state == "done", r.status()
        assert r.drill_values() is None  # nothing drilled now
        return live

    try:
        assert rt.start_up()
        live = run(RoundRunner(plan, s, program=pg, runtime=rt, sim=sim, memory=mem,
                               operator="hmi", drill_in_rig_time=True, drill_time_scale=0.1,
                               drill_model="side"))  # fmt: skip
        assert len(got) == 1 and got[0].hole_id == "CUT01"
        # a tick of rig time is ts / scale = 0.2 s of drilling here: the top to ~0.01 m
        top = float(np.nanmax(got[0].columns["depth_m"]))
        assert len(live) > 100 and max(v["depth_m"] for v in live) == pytest.approx(top, abs=0.02)
        assert {int(v["phase"]) for v in live} >= {1, 2, 5}
        assert math.isclose(got[0].rate_hz(), 20.0, rel_tol=1e-6)
        # ---- the same hole drilled on the rig: the runner's recorder reads its sensors
        r = RoundRunner(plan, replace(s, round_id="r2"), program=pg, runtime=rt, sim=sim,
                        memory=mem, operator="hmi", drill_model="rig")  # fmt: skip
        live = run(r)
        assert len(got) == 2 and r.mwd == [got[1]]
        h, rec = got[1], r.result().holes[-1]
        assert h.status == "drilled" and 10.0 <= h.rate_hz() == pytest.approx(20.0, rel=1e-3)
        assert np.allclose(h.end_point, rec.actual_toe)  # the as-drilled end point
        c = h.columns
        assert np.nanmax(c["depth_m"]) == pytest.approx(rec.depth, abs=0.01)
        assert {1, 2, 5} <= set(np.unique(c["phase"]).tolist())
        drilling = c["phase"] == 2
        for f in MWD_FIELDS:  # every field measured by a sensor while drilling
            assert np.all(np.isfinite(c[f][drilling])), f
        assert np.all(c["percussion_pressure_Pa"][drilling] > 5e6)
        assert np.all(c["rotation_speed_rad_s"][drilling] > 0)
        assert len(live) > 100 and {int(v["phase"]) for v in live} >= {1, 2, 5}
        assert all(np.isfinite(v["percussion_pressure_Pa"]) for v in live)  # live: the rig's
    finally:
        mem.close()


def test_timestamps_follow_the_time_origin(plan: Any) -> None:
    from datetime import UTC, datetime

    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    a = mwd_iredes_bytes([synthetic()], plan, origin=t0)
    assert b"<jc:TimeOrigin>2026-01-01T00:00:00.000000</jc:TimeOrigin>" in a
    assert b"<TiStamp>2026-01-01T00:00:10.000000</TiStamp>" in a  # t_s = 10 s
