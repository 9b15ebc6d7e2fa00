"""The rock drill's circuits and data set (jumboctl.hydraulics._drilling) and the rock model."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from jumboctl.errors import ParameterError
from jumboctl.hydraulics import _drilling as hd
from jumboctl.hydraulics import load_joint
from jumboctl.plan.rock import RockProfile, RockZone, generate_rock, uniform_rock, zoned_rock


@pytest.fixture(scope="module")
def prm() -> hd.RockDrillParams:
    return hd.load_rock_drill()


def test_typical_values_of_the_data_set(prm: hd.RockDrillParams) -> None:
    """The steady figures fall in the cited bands (percussion 120-200 bar, feed 40-100 bar,
    rotation 40-80 bar, penetration 1-3 m/min in hard rock; COP 1838: 18-19 kW, <= 60 Hz)."""
    f = hd.steady_figures(prm)
    assert 12e6 <= prm.percussion.p_nominal <= 20e6 + 1e-6
    assert 12e6 <= prm.percussion.collar_fraction * prm.percussion.p_nominal <= 20e6
    assert 18e3 <= f.impact_power <= 19e3 and f.blow_frequency <= 60.0
    assert f.impact_power == pytest.approx(f.blow_energy * f.blow_frequency)
    feed = load_joint("drill_feed").cylinder
    a_a = math.pi * feed.bore**2 / 4
    p_feed = f.feed_force * 2.0 / a_a  # the 1:2 rope: the rod pushes twice the bit's force
    assert 4e6 <= p_feed <= 10e6
    assert 4e6 <= f.rotation_pressure <= 8e6
    assert 1.0 <= f.penetration_rate * 60 <= 3.0
    assert 150 <= f.rotation_speed * 60 / (2 * math.pi) <= 300


def test_percussion_scaling_laws(prm: hd.RockDrillParams) -> None:
    """E ~ p, f ~ sqrt(p), P ~ p^1.5 above p_start; nothing below it."""
    d = prm.pack()
    p1, p2 = 10e6, 20e6
    assert hd.blow_energy(p2, d) / hd.blow_energy(p1, d) == pytest.approx(2.0)
    assert hd.blow_frequency(p2, d) / hd.blow_frequency(p1, d) == pytest.approx(math.sqrt(2))
    assert hd.percussion_power(p2, d) / hd.percussion_power(p1, d) == pytest.approx(2**1.5)
    assert hd.percussion_power(0.9 * prm.percussion.p_start, d) == 0.0
    q = hd.percussion_flow(p2, d)
    assert q * p2 * prm.percussion.eta_hydraulic == pytest.approx(hd.percussion_power(p2, d))


def test_penetration_has_its_maximum_at_the_optimum_thrust(prm: hd.RockDrillParams) -> None:
    d = prm.pack()
    p = prm.percussion.p_nominal
    F = np.linspace(1e3, 40e3, 391)
    v = np.array([hd.penetration_rate(f, p, 200e6, d) for f in F])
    assert F[int(np.argmax(v))] == pytest.approx(prm.energy_transfer.f_opt_nominal, abs=100.0)
    area = math.pi * 0.045**2 / 4
    v0 = prm.energy_transfer.efficiency * prm.percussion.power_nominal / (200e6 * area)
    assert v.max() == pytest.approx(v0, rel=1e-4)  # Hustrulid-Fairhurst at the optimum
    # a harder rock drills slower in proportion
    f0 = prm.energy_transfer.f_opt_nominal
    assert hd.penetration_rate(f0, p, 400e6, d) == pytest.approx(v0 / 2, rel=1e-4)


def test_rotation_pressure_rises_with_thrust_and_jamming(prm: hd.RockDrillParams) -> None:
    d = prm.pack()
    a = hd.rotation_pressure(6e3, 0.0, d)
    b = hd.rotation_pressure(12e3, 0.0, d)
    c = hd.rotation_pressure(12e3, prm.rock.jam_torque, d)
    assert prm.rotation.p_no_load < a < b < c
    assert c > d[hd.D_PAJ]  # a fractured zone at full feed trips anti-jamming
    assert hd.rotation_pressure(12e3 * prm.rotation.refeed_fraction, prm.rock.jam_torque, d) < d[
        hd.D_PAJ
    ]  # re-feeding at reduced force passes the zone
    big = prm.pack(0.102)  # the bit-size setting: a reamer trips above its normal pressure
    assert hd.rotation_pressure(12e3, 0.0, big) < big[hd.D_PAJ] < prm.rotation.p_relief


def test_flushing_faults(prm: hd.RockDrillParams) -> None:
    d = prm.pack()
    p, q = hd.flushing_steady(hd.FLUSH_OK, True, d)
    assert (p, q) == (prm.flushing.p_nominal, prm.flushing.flow_nominal)
    p, q = hd.flushing_steady(hd.FLUSH_BLOCKED, True, d)
    assert p > prm.flushing.p_nominal and q < prm.flushing.flow_min
    assert hd.flushing_steady(hd.FLUSH_BROKEN, True, d) == (0.0, 0.0)
    assert hd.flushing_steady(hd.FLUSH_OK, False, d) == (0.0, 0.0)


def test_drill_plant_compiled_equals_reference(prm: hd.RockDrillParams) -> None:
    """Two paths, one truth: the compiled drilling circuits step as the reference does,
    through collaring, a fractured zone, a stuck zone being hammered free and a flushing fault."""
    d = prm.pack()
    rock = zoned_rock(2.0, 200e6, [(0.01, 0.02, {"jam": 0.9}),
                                   (0.03, 0.2, {"grip": 3e4, "t_free": 0.3})]).pack()  # fmt: skip
    a = hd.drill_plant_state()
    for k, v in ((hd.DS_ZCOL, 0.1), (hd.DS_ZB, 0.1), (hd.DS_ACTIVE, 1.0)):
        a[k] = v
    b = a.copy()
    dout = np.array([16e6, 1e-3, 1.0])
    dt = 1e-3
    jammed = 0.0
    for k in range(3000):
        if k == 2500:
            a[hd.DS_FLUSH_FAULT] = b[hd.DS_FLUSH_FAULT] = hd.FLUSH_BLOCKED
        z = a[hd.DS_ZB] + 4e-4  # the bit pressed 0.4 mm into the bottom (8 kN)
        fa = hd.drill_plant_ref(a, dout, d, rock, z, 0.0, dt)
        fb = hd.drill_plant(b, dout, d, rock, z, 0.0, dt)
        assert fa == fb
        np.testing.assert_array_equal(a, b)
        jammed = max(jammed, a[hd.DS_PROT])
    assert a[hd.DS_ZB] - a[hd.DS_ZCOL] > 0.04  # through the jam and the stuck zone
    assert jammed >= prm.rotation.p_relief - 1e3  # the stuck bit stalled the rotation
    assert a[hd.DS_FREED] >= 0.3 and a[hd.DS_QFL] < prm.flushing.flow_nominal


def test_bad_data_set_names_the_key(tmp_path: Path) -> None:
    src = (hd.DATA_DIR / "rock_drill.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(src.replace("p_nominal = 20.0e6", "p_nominal = -1.0"))
    with pytest.raises(ParameterError, match="p_nominal"):
        hd.load_rock_drill(bad)
    with pytest.raises(ParameterError, match="name"):
        hd.load_rock_drill("no_such_drill")
    with pytest.raises(ParameterError, match="bit_diameter"):
        hd.load_rock_drill().pack(2.0)


def test_rock_generator_is_seeded_and_covers_the_hole() -> None:
    a = generate_rock(4.5, np.random.default_rng(7))
    b = generate_rock(4.5, np.random.default_rng(7))
    assert a == b
    assert a.zones[0].z0 == 0.0 and a.zones[-1].z1 >= 4.5
    jams = [generate_rock(4.5, np.random.default_rng(s)).jam_zones for s in range(200)]
    share = np.mean([bool(j) for j in jams])
    assert 0.07 < share < 0.25  # jam_probability 0.15
    for j in jams:  # one fractured zone of 0.25 m (split where the drillability zones change)
        if j:
            assert sum(z1 - z0 for z0, z1 in j) == pytest.approx(0.25)
            assert j[0][0] >= 1.0 and j[-1][1] <= 4.5
    packed = a.pack()
    assert packed.shape == (len(a.zones), hd.N_ROCK)
    assert hd.rock_zone(4.49, packed) == len(a.zones) - 1


def test_rock_profile_rejects_gaps_and_bad_values() -> None:
    with pytest.raises(ParameterError, match="contiguous"):
        RockProfile((RockZone(0.0, 1.0, 2e8), RockZone(1.5, 2.0, 2e8)))
    with pytest.raises(ParameterError, match="specific_energy"):
        uniform_rock(1.0, 1.0)
