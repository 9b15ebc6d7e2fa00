"""Drilling on the rig (jumboctl.rig._drilling): force-controlled feed, collaring, anti-jamming,
flushing supervision, stuck bit, the MWD sample, and the compiled path against the reference."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from jumboctl import sensors as _s
from jumboctl.hydraulics import S_X
from jumboctl.hydraulics._drilling import DS_VPEN, load_rock_drill, penetration_rate
from jumboctl.plan.rock import uniform_rock, zoned_rock
from jumboctl.rig import MemoryReader, RigConfig
from jumboctl.rig import _drilling as dr
from jumboctl.rig._simrig import plant_cycle

from .conftest import Rig

MWD_FIELDS = ("t_s", "depth_m", "penetration_rate_m_s", "feed_pressure_Pa",
              "percussion_pressure_Pa", "rotation_pressure_Pa", "flushing_pressure_Pa",
              "flushing_flow_m3_s", "rotation_speed_rad_s", "feed_force_N", "phase")  # fmt: skip
E_S = 200e6


def _ready(cfg: RigConfig, db: Path | None = None, compiled: bool = True) -> Rig:
    rig = Rig(cfg, db=db, compiled=compiled).start()
    assert rig.pg.move_joints(rig.pg.q_meas, travel=0.03).accepted  # the drill to the rear
    assert rig.rt.run_move()
    return rig


def _drill(rig: Rig, length: float, rock: Any, until: Any = None, limit: float = 200.0,
           on_tick: Any = None) -> dict[str, Any]:  # fmt: skip
    """Drill on the rig; the MWD samples (one per supervision tick) and the truth."""
    rig.sim.set_rock(rock)
    ack = rig.pg.drill_start(length)
    assert ack.accepted, ack.reason
    rows, true_depth = [], []
    t0 = rig.rt.t
    while rig.pg.drill.active and rig.rt.t - t0 < limit:
        rig.rt.tick()
        st = rig.pg.drill_status()
        rows.append([st[k] for k in MWD_FIELDS])
        true_depth.append(rig.sim.drilling.truth()["depth_m"])
        if on_tick is not None:
            on_tick(rig, st)
        if until is not None and until(rig, st):
            break
    rig.rt.tick()  # the supervision task's records of the last phase change
    return {"mwd": np.array(rows), "true_depth": np.array(true_depth), "rig": rig,
            "result": rig.pg.drill.result}  # fmt: skip


@pytest.fixture(scope="module")
def uniform(cfg: RigConfig) -> dict[str, Any]:
    return _drill(_ready(cfg), 1.0, uniform_rock(1.0, E_S))


def test_hole_in_uniform_rock_reaches_its_length_and_the_mwd_sample(uniform: dict) -> None:
    res = uniform["result"]
    assert res["status"] == "drilled" and res["reason"] == "planned length reached"
    assert res["depth_m"] == pytest.approx(1.0, abs=0.01) and res["anti_jams"] == 0
    rig = uniform["rig"]
    assert not rig.pg.drill.active and rig.mode("drill_travel") == "hold"
    st = rig.pg.drill_status()
    assert tuple(st) == MWD_FIELDS and all(isinstance(v, float) for v in st.values())
    m = uniform["mwd"]
    phases = [int(p) for p in m[:, 10]]
    assert phases[0] == dr.PH_COLLAR and dr.PH_DRILL in phases and dr.PH_RETRACT in phases
    assert np.all(np.diff(m[:, 0]) > 0)
    # the depth the rig measures (draw-wire from the contact) against the plant's hole bottom
    drilling = m[:, 10] == dr.PH_DRILL
    err = np.abs(m[drilling, 1] - uniform["true_depth"][drilling])
    assert err.max() < 3e-3


def test_penetration_matches_the_model_in_uniform_rock(uniform: dict) -> None:
    """The rate over steady drilling (from the measured depth) against the energy-balance model
    at the measured feed force and percussion pressure, to 2 %."""
    m = uniform["mwd"]
    t, depth, phase = m[:, 0], m[:, 1], m[:, 10]
    steady = (phase == dr.PH_DRILL) & (t > t[np.argmax(phase == dr.PH_DRILL)] + 3.0)
    ts, ds = t[steady], depth[steady]
    rate = (ds[-1] - ds[0]) / (ts[-1] - ts[0])
    d = load_rock_drill().pack(0.045)
    F = float(np.mean(m[steady, 9]))
    p = float(np.mean(m[steady, 4]))
    model = penetration_rate(F, p, E_S, d)
    assert rate == pytest.approx(model, rel=0.02)
    assert 1.0 <= rate * 60 <= 3.0  # m/min, hard rock


def test_collaring_keeps_the_feed_force_below_its_set_point(uniform: dict) -> None:
    m = uniform["mwd"]
    prm = load_rock_drill()
    coll = (m[:, 10] == dr.PH_COLLAR) & (m[:, 1] < prm.feed.collar_depth)
    assert coll.sum() > 100
    F = m[coll, 9]
    assert F.max() < prm.feed.force_drilling  # below the drilling set-point while collaring
    f_coll = prm.feed.collar_fraction * prm.feed.force_drilling
    assert np.mean(F[len(F) // 2 :]) == pytest.approx(f_coll, rel=0.1)
    p_coll = prm.percussion.collar_fraction * prm.percussion.p_nominal
    assert m[coll, 4].max() < p_coll + 0.3e6  # reduced percussion
    drilling = m[:, 10] == dr.PH_DRILL
    assert np.mean(m[drilling, 9]) == pytest.approx(prm.feed.force_drilling, rel=0.05)


def test_a_jam_zone_triggers_anti_jamming_and_the_hole_reaches_its_length(
    cfg: RigConfig, tmp_path: Path
) -> None:
    rig = _ready(cfg, db=tmp_path / "j.db")
    rock = zoned_rock(1.0, E_S, [(0.45, 0.6, {"jam": load_rock_drill().rock.jam_torque})])
    seen: set[tuple[str, str]] = set()
    out = _drill(rig, 1.0, rock, on_tick=lambda r, st: seen.update(r.alarm_codes()))
    res = out["result"]
    assert res["anti_jams"] >= 1 and res["status"] == "drilled"
    assert res["depth_m"] == pytest.approx(1.0, abs=0.01)
    phases = set(out["mwd"][:, 10].astype(int))
    assert {dr.PH_ANTIJAM, dr.PH_REFEED} <= phases
    assert ("DRILL_ANTIJAM", "hole") in seen
    # the anti-jam retract begins where the rotation pressure passed the trip
    m = out["mwd"]
    k = int(np.argmax(m[:, 10] == dr.PH_ANTIJAM))
    assert m[k - 3 : k + 1, 5].max() > load_rock_drill().rotation.p_antijam
    assert 0.45 <= m[k, 1] <= 0.6
    rig.memory.commit()
    with MemoryReader(tmp_path / "j.db") as r:
        texts = [e["text"] for e in r.query("events") if e["kind"] == "drilling"]
    assert any("anti-jam retract" in x for x in texts)


def test_a_broken_flushing_stops_drilling(cfg: RigConfig) -> None:
    rig = _ready(cfg)
    prm = load_rock_drill()

    def inject(r: Rig, st: dict) -> None:
        if st["depth_m"] > 0.35 and r.sim.drilling.ds[13] == 0.0:
            r.sim.inject_flushing_fault("broken")
            inject.t = r.rt.t  # type: ignore[attr-defined]

    out = _drill(rig, 1.0, uniform_rock(1.0, E_S), on_tick=inject,
                 until=lambda r, st: st["phase"] == dr.PH_STOPPED)  # fmt: skip
    assert rig.pg.drill.phase == dr.PH_STOPPED
    res = out["result"]
    assert res["status"] == "incomplete" and res["reason"] == "flushing fault"
    assert rig.rt.t - inject.t < prm.flushing.t_fault + 0.5  # type: ignore[attr-defined]
    assert ("FLUSHING_LOW", "hole") in rig.alarm_codes()
    depth = rig.pg.drill_status()["depth_m"]
    rig.rt.run(1.0)  # stopped: no percussion, no feed, no penetration
    assert rig.pg.drill_status()["depth_m"] == pytest.approx(depth, abs=1e-3)
    assert rig.sim.drilling.ds[DS_VPEN] == 0.0 and rig.pg.drill.dout.max() == 0.0
    assert not rig.pg.move_joints(rig.pg.q_meas).accepted  # no move with the bit in the hole
    assert rig.pg.drill_retract().accepted
    rig.rt.run_until(lambda rt: not rt.program.drill.active, 10.0)
    rig.rt.tick()
    assert not rig.pg.drill.active and rig.mode("drill_travel") == "hold"


def test_a_stuck_bit_runs_the_sequence_then_stops(cfg: RigConfig) -> None:
    """A zone that grips the bit for good: anti-jam retract, the stuck-bit sequence (full
    percussion, pull back) for t_free, then stopped with DRILL_STUCK; the hole is marked."""
    rig = _ready(cfg)
    rock = zoned_rock(1.0, E_S, [(0.32, 1.0, {"grip": 5e4})])
    out = _drill(rig, 1.0, rock, until=lambda r, st: st["phase"] == dr.PH_STOPPED, limit=90.0)
    phases = set(out["mwd"][:, 10].astype(int))
    assert dr.PH_STUCK in phases
    res = out["result"]
    assert res["reason"] == "stuck bit not freed" and res["stuck_sequences"] >= 1
    assert res["depth_m"] < 0.4
    assert ("DRILL_STUCK", "hole") in rig.alarm_codes()


def test_drilling_compiled_equals_the_reference_path(cfg: RigConfig) -> None:
    """Two paths, one truth: `drill_tick` against the unfused cycle-by-cycle path with the
    readable references (motion task, drilling control, drilling circuits), through contact."""
    runs = []
    for compiled in (True, False):
        rig = Rig(cfg, seed=4).start()
        rig.rt.compiled = rig.rt.fused = compiled  # the drilling itself on the path under test
        rig.sim.set_rock(uniform_rock(1.0, E_S), gap=0.003)
        assert rig.pg.drill_start(1.0).accepted
        rig.rt.run(0.4)
        runs.append((rig.pg.drill.dc.copy(), rig.sim.js.copy(), rig.sim.drilling.ds.copy()))
    (a_dc, a_js, a_ds), (b_dc, b_js, b_ds) = runs
    assert a_ds[6] > 1e3  # the bit pressed on the face (DS_FC, N)
    np.testing.assert_allclose(a_js, b_js, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a_ds, b_ds, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a_dc, b_dc, rtol=1e-9, atol=1e-9, equal_nan=True)


def test_drill_tick_is_drill_chunk_bit_for_bit(cfg: RigConfig) -> None:
    """The runtime's entry (`drill_tick`: the arrays through an ArgTable, borrowed views)
    computes what `drill_chunk` on the same arrays computes, bit for bit."""
    from jumboctl._numba import ArgTable
    from jumboctl.sensors import seed_sensors

    rig = Rig(cfg, seed=4).start()
    rig.sim.set_rock(uniform_rock(1.0, E_S), gap=0.003)
    assert rig.pg.drill_start(1.0).accepted
    rig.rt.run(0.3)
    rt, pg, sim = rig.rt, rig.pg, rig.sim
    d, sd = pg.drill, sim.drilling
    arrays = rt._drill_arrays()
    start = [a.copy() for a in arrays]
    tab = ArgTable(arrays, dr.DRILL_SPEC)
    ends = []
    for entry in ("tick", "chunk"):
        for a, a0 in zip(arrays, start, strict=True):
            a[...] = a0
        seed_sensors(11)
        if entry == "tick":
            dr.drill_tick(tab.address, tab.size, 20, rt.t, pg.dt, sim.n_sub, 1, sim.n_boom, d.it,
                          d.ch_pa, d.ch_pb)  # fmt: skip
        else:
            dr.drill_chunk(
                20, rt.t, pg.dt, sim.n_sub, 1, rt.inputs.ai, rt.inputs.di, rt.outputs.ao,
                rt.outputs.do, *pg.fast_args(), *sim.plant_args()[2:], d.dc, d.dp, d.dai, d.it,
                d.ch_pa, d.ch_pb, d.sc_p, d.dsc, d.geo, d.dout, sd.ds, sd.rock,
                dr.DRILL_SOURCES, sd.dsp, sd.dss,
            )  # fmt: skip
        ends.append([a.copy() for a in arrays])
    changed = 0
    for a0, a, b in zip(start, *ends, strict=True):
        np.testing.assert_array_equal(a, b)  # NaN == NaN here
        changed += not np.array_equal(a0, a, equal_nan=True)
    assert changed >= 10  # the call did work: images, states, the drill's


def test_multirate_plant_is_plant_cycle_and_a_parked_boom_stays(cfg: RigConfig) -> None:
    """plant_cycle_multirate with n_sub_idle = n_sub is plant_cycle; with one substep for the
    parked boom's idle actuators the boom differs from n_sub's by < 1 µm over 5 s."""
    rig = Rig(cfg).start()
    rig.rt.run(1.0)
    sim = rig.sim
    ao, do = rig.rt.outputs.ao, rig.rt.outputs.do

    def run(fn: Any, n: int, **kw: Any) -> np.ndarray:
        args = [a.copy() if isinstance(a, np.ndarray) else a for a in sim.plant_args()]
        _s.seed_sensors(11)
        for k in range(n):
            fn(sim.t + k * 1e-3, 1e-3, sim.n_sub, *kw.values(), ao, do, *args)
        return args[2]  # js

    a = run(plant_cycle, 300)
    b = run(dr.plant_cycle_multirate, 300, idle=sim.n_sub)
    np.testing.assert_array_equal(a, b)
    a = run(dr.plant_cycle_multirate, 5000, idle=sim.n_sub)
    b = run(dr.plant_cycle_multirate, 5000, idle=1)
    assert np.abs(a[:7, S_X] - b[:7, S_X]).max() < 1e-6


def test_drill_start_refusals(cfg: RigConfig) -> None:
    rig = Rig(cfg)
    assert not rig.pg.drill_start(1.0).accepted  # not active
    rig.start()
    assert "outside" in rig.pg.drill_start(50.0).reason
    rig.sim.set_rock(uniform_rock(1.0, E_S))
    assert rig.pg.drill_start(1.0).accepted
    assert "already drilling" in rig.pg.drill_start(1.0).reason
    rig.pg.drill_stop()
    rig.rt.tick()
    assert rig.pg.drill.phase == dr.PH_STOPPED
