"""The carrier data set: bundled carriers, per-boom rig data sets, clear errors on bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jumboctl.boom import BoomMount
from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.rig import load_carrier, load_rig
from jumboctl.rig._carrier import CARRIER_DIR

TWO = (CARRIER_DIR / "two_boom.toml").read_text()


@pytest.mark.parametrize("name,n", [("one_boom", 1), ("two_boom", 2), ("three_boom", 3)])
def test_bundled_carriers(name: str, n: int) -> None:
    c, p = load_carrier(name)
    assert p.name == f"{name}.toml" and c.n == n
    assert len({b.name for b in c.booms}) == n
    for i in range(n):
        assert isinstance(c.booms[i].mount, BoomMount)
        T = c.base_T(i)
        m = c.booms[i].mount
        assert np.allclose(T[:3, 3], [m.x, m.y, m.z])
        assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3))
        assert c.rig_config(i).boom == "default"
        assert c.boom_model(i).pivot_height == pytest.approx(1.8)


def test_one_boom_is_todays_rig_with_straight_synchronised_moves() -> None:
    c, _ = load_carrier("one_boom")
    base, _ = load_rig("default")
    cfg = c.rig_config(0)
    assert cfg.pump == base.pump
    assert base.motion.sync_path == "time_scaled" and cfg.motion.sync_path == "straight"
    assert cfg.motion == base.motion.model_copy(update={"sync_path": "straight"})
    assert cfg.actuators == base.actuators
    assert cfg.timing == base.timing
    m = c.booms[0].mount
    assert m == BoomMount.for_boom(c.boom_model(0))


def test_shared_station_divides_the_flow_share() -> None:
    c, _ = load_carrier("two_boom_shared")
    base, _ = load_rig("default")
    assert c.sharing(0) == [0, 1] == c.sharing(1)
    for i in range(2):
        assert c.rig_config(i).motion.flow_share == pytest.approx(base.motion.flow_share / 2)
    own, _ = load_carrier("two_boom")
    assert own.sharing(1) == [1]
    assert own.rig_config(1).motion.flow_share == base.motion.flow_share


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "old,new,key,allowed",
    [
        ('stop_distance_m = 0.3', 'stop_distance_m = 1.5', "proximity.stop_distance_m",
         "< slow_distance_m"),
        ('pump = "pp_right"', 'pump = "nope"', "booms.1.pump", "pp_left | pp_right"),
        ("y = -0.8, z = 1.8", "y = -0.8, z = -1.0", "booms.1.mount.z", ">= 0.0"),
        ("y = -0.8, z = 1.8", "y = 0.7, z = 1.8", "booms.1.mount", "2 x boom_radius_m"),
        ('name = "right"', 'name = "left"', "booms.1.name", "each boom name once"),
        ("size_m = [11.0, 2.5, 2.4]", "size_m = [11.0, -2.5, 2.4]", "body.size_m.1", "0.1 .. 40"),
        ("slow_distance_m = 1.0", "slow_distance_m = 1.0\nbogus = 1", "proximity.bogus",
         "no such key"),
        ('rig = "default"', 'rig = "nonexistent_rig"', "rig", "TOML path"),
    ],
)  # fmt: skip
def test_bad_key_one_clear_error(
    tmp_path: Path, old: str, new: str, key: str, allowed: str
) -> None:
    assert old in TWO
    p = _write(tmp_path, TWO.replace(old, new, 1))
    with pytest.raises(ParameterError) as ei:
        load_carrier(p)
    e = ei.value
    assert e.key == key, str(e)
    assert allowed in e.allowed
    assert str(p) in str(e)


def test_unknown_name_and_missing_booms(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="two_boom"):
        load_carrier("five_boom")
    p = _write(tmp_path, 'name = "x"\n')
    with pytest.raises(ConfigFormatError, match="booms"):
        load_carrier(p)
    five = TWO + "".join(
        f'\n[[booms]]\nname = "b{k}"\nmount = {{ x = 0.0, y = {3 + k}.0, z = 1.8 }}\n'
        'pump = "pp_left"\n'
        for k in range(3)
    )
    with pytest.raises(ParameterError) as ei:
        load_carrier(_write(tmp_path, five))
    assert ei.value.key == "booms"
