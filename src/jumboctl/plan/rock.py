"""The rock along a blasthole: zones of specific energy, fractured (jamming) and stuck zones.

A `RockProfile` is a list of zones by depth from the collar (m): specific energy E_s (J/m^3,
the drillability of the energy balance in jumboctl.hydraulics._drilling), the extra bit-torque
factor of a fractured zone (jam, the rotation pressure rises: what anti-jamming reacts to), and
a stuck zone's grip (N) and the hammering time that frees the bit (s; inf: never). The
simulated rig drills it (`SimulatedRig.set_rock`); the control program never sees it.

`generate_rock(length, rng)`: the data set's rock (hydraulics/data/rock_drill.toml [rock]):
zones of zone_length with E_s = E_s0 (1 + spread N(0,1)) clipped to 0.5..2 E_s0, and with
probability jam_probability one fractured zone of jam_length between 1 m and length - 0.4 m.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from jumboctl.errors import ParameterError
from jumboctl.hydraulics._drilling import (
    N_ROCK,
    R_ES,
    R_GRIP,
    R_JAM,
    R_TFREE,
    R_Z0,
    R_Z1,
    RockDrillParams,
    load_rock_drill,
)


@dataclass(frozen=True)
class RockZone:
    """One zone [z0, z1) by depth from the collar (m)."""

    z0: float
    z1: float
    specific_energy: float
    jam: float = 0.0
    grip: float = 0.0
    t_free: float = math.inf


@dataclass(frozen=True)
class RockProfile:
    """Zones covering 0 .. the last zone's end (the last zone continues beyond)."""

    zones: tuple[RockZone, ...]

    def __post_init__(self) -> None:
        if not self.zones:
            raise ParameterError("rock.zones", 0, "at least one zone")
        z = 0.0
        for i, r in enumerate(self.zones):
            if not (abs(r.z0 - z) < 1e-9 and r.z1 > r.z0):
                raise ParameterError(f"rock.zones[{i}]", (r.z0, r.z1), f"contiguous from {z} m")
            if not (1e6 < r.specific_energy < 5e9):
                raise ParameterError(f"rock.zones[{i}].specific_energy", r.specific_energy,
                                     "1e6 .. 5e9 J/m^3")  # fmt: skip
            if not (r.jam >= 0.0 and r.grip >= 0.0 and r.t_free > 0.0):
                raise ParameterError(f"rock.zones[{i}]", (r.jam, r.grip, r.t_free),
                                     "jam >= 0, grip >= 0 N, t_free > 0 s")  # fmt: skip
            z = r.z1

    def pack(self) -> NDArray[np.float64]:
        """(n, N_ROCK) array for the simulated rig (R_* columns)."""
        a = np.zeros((len(self.zones), N_ROCK))
        for k, r in enumerate(self.zones):
            a[k, R_Z0], a[k, R_Z1], a[k, R_ES] = r.z0, r.z1, r.specific_energy
            a[k, R_JAM], a[k, R_GRIP], a[k, R_TFREE] = r.jam, r.grip, r.t_free
        return a

    @property
    def jam_zones(self) -> list[tuple[float, float]]:
        """(z0, z1) of the fractured zones."""
        return [(r.z0, r.z1) for r in self.zones if r.jam > 0.0]

    def to_dict(self) -> list[dict[str, float]]:
        """JSON-able zones (SI)."""
        return [dict(r.__dict__) for r in self.zones]


def uniform_rock(length: float, specific_energy: float) -> RockProfile:
    """One zone of ``specific_energy`` (J/m^3) over ``length`` m (and beyond)."""
    return RockProfile((RockZone(0.0, float(length), float(specific_energy)),))


def zoned_rock(
    length: float, specific_energy: float, zones: list[tuple[float, float, dict[str, float]]]
) -> RockProfile:
    """Uniform rock with special zones (z0, z1, {'jam': .., 'grip': .., 't_free': ..,
    'specific_energy': ..}) in increasing depth."""
    out: list[RockZone] = []
    z = 0.0
    for z0, z1, kw in zones:
        if z0 > z:
            out.append(RockZone(z, z0, specific_energy))
        kw = dict(kw)
        es = float(kw.pop("specific_energy", specific_energy))
        out.append(RockZone(z0, z1, es, **kw))
        z = z1
    if z < length:
        out.append(RockZone(z, float(length), specific_energy))
    return RockProfile(tuple(out))


def generate_rock(
    length: float, rng: np.random.Generator, params: RockDrillParams | None = None
) -> RockProfile:
    """Seeded rock along a hole of ``length`` m (module docstring)."""
    if not (math.isfinite(length) and length > 0):
        raise ParameterError("length", length, "> 0 m")
    rp = (params or load_rock_drill()).rock
    n = max(1, math.ceil(length / rp.zone_length))
    es = rp.specific_energy * np.clip(1.0 + rp.spread * rng.standard_normal(n), 0.5, 2.0)
    jam = None
    if rng.random() < rp.jam_probability and length > 1.5:
        z0 = float(rng.uniform(1.0, length - 0.4))
        jam = (z0, z0 + rp.jam_length)
    edges = sorted({*(k * rp.zone_length for k in range(n)), length,
                    *((jam[0], jam[1]) if jam else ())})  # fmt: skip
    edges = [e for e in edges if e <= max(length, jam[1] if jam else 0.0) + 1e-12]
    zones = []
    for a, b in itertools.pairwise(edges):
        if b - a < 1e-9:
            continue
        k = min(int((a + 1e-9) / rp.zone_length), n - 1)
        j = rp.jam_torque if jam and jam[0] - 1e-9 <= a < jam[1] - 1e-9 else 0.0
        zones.append(RockZone(a, b, float(es[k]), jam=j))
    return RockProfile(tuple(zones))
