"""The carrier data set: N booms (1-4) on one carrier, their pump stations and proximity zones.

A carrier TOML file (``jumboctl/rig/data/carriers/*.toml``) places each boom's root pivot on the
carrier (a jumboctl.boom.BoomMount in the rig frame R: x forward toward the face, y left, z up,
origin at the rig reference point on the floor), names the pump station each boom draws from
(several booms may share one), the carrier body (a box, for collisions with the booms), the
capsule radii of the boom parts and the proximity zones of the collision avoidance.

Each boom runs the per-boom rig data set of jumboctl/rig/data (``rig``: actuators, drives,
timing) with its pump table replaced by its station's and its flow share divided among the
booms on that station (`CarrierConfig.rig_config`), and its synchronised moves run straight
in actuator space (motion.sync_path = 'straight': the path the collision check models,
jumboctl.rig._carrier_rig). Flow sharing on a shared station: each
boom's coordinated moves plan their peak flow into flow_share·Q_max/n (n booms on the station;
the single-boom rig's budget, jumboctl.rig._program `_durations`), so that the booms together
never plan more than the station's share of its maximum flow; the plant sums every boom's valve
flows into the one station's pressure node (hydraulics_anchors.md §5, "several joints drawing at
once: pass the SUM of their flows", jumboctl.hydraulics._pump).

Validation as the project's other loaders: unknown keys rejected, ParameterError naming the
file, the key, the value and the allowed range.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field, PrivateAttr, field_validator, model_validator

from jumboctl._config import StrictModel, data_set_path, load_toml, validate
from jumboctl.boom import Boom, BoomMount, load_boom
from jumboctl.boom._placement import homogeneous, rotation_hpr
from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.rig._config import Pump, RigConfig, check_rig_semantics, load_rig

CARRIER_DIR = Path(__file__).parent / "data" / "carriers"
MAX_BOOMS = 4


class MountSpec(StrictModel):
    """A boom root pivot in the rig frame (m) and its yaw about z (rad)."""

    x: float = Field(ge=-20.0, le=20.0)
    y: float = Field(ge=-10.0, le=10.0)
    z: float = Field(ge=0.0, le=10.0)
    yaw: float = Field(default=0.0, ge=-math.pi, le=math.pi)


class CarrierBoom(StrictModel):
    """One boom on the carrier: unique name, mount (BoomMount), the pump station it draws from,
    and optional per-boom rig / boom data sets (names or paths; default: the carrier's)."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    name: str = Field(min_length=1, max_length=32, pattern=r"^[A-Za-z0-9_\-]+$")
    mount: BoomMount
    pump: str = Field(min_length=1, max_length=64)
    rig: str | None = Field(default=None, min_length=1, max_length=4096)
    boom: str | None = Field(default=None, min_length=1, max_length=4096)

    @field_validator("mount", mode="before")
    @classmethod
    def _mount(cls, v: Any) -> BoomMount:
        if isinstance(v, BoomMount):
            return v
        if not isinstance(v, dict):
            raise ParameterError("mount", v, "a table {x, y, z, yaw} (m, rad)")
        m = validate(MountSpec, v)
        return BoomMount(m.x, m.y, m.z, m.yaw)


class CarrierPump(Pump):
    """A pump station: a name and the single-boom rig's [pump] table (jumboctl.rig._config.Pump)."""

    name: str = Field(min_length=1, max_length=64)

    def as_pump(self) -> Pump:
        """The station as the single-boom rig's pump table."""
        return Pump(**{k: getattr(self, k) for k in Pump.model_fields})


class Body(StrictModel):
    """The carrier body, a box in the rig frame: edge lengths and centre (m)."""

    size_m: list[float] = Field(min_length=3, max_length=3)
    center_m: list[float] = Field(min_length=3, max_length=3)

    @field_validator("size_m")
    @classmethod
    def _size(cls, v: list[float]) -> list[float]:
        for k, s in enumerate(v):
            if not (math.isfinite(s) and 0.1 <= s <= 40.0):
                raise ParameterError(str(k), s, "0.1 .. 40 m")
        return v

    @field_validator("center_m")
    @classmethod
    def _center(cls, v: list[float]) -> list[float]:
        for k, s in enumerate(v):
            if not (math.isfinite(s) and abs(s) <= 40.0):
                raise ParameterError(str(k), s, "-40 .. 40 m")
        return v


class ProximitySpec(StrictModel):
    """Proximity zones (m): inside slow the speeds scale down (the closing speed limited,
    linearly from slow_speed_m_s at slow to 0 at stop), the booms stop before stop; boom-boom
    (and boom-carrier body) and boom-tunnel separately."""

    slow_distance_m: float = Field(default=1.0, gt=0.0, le=10.0)
    stop_distance_m: float = Field(default=0.3, gt=0.0, le=5.0)
    tunnel_slow_distance_m: float = Field(default=0.3, gt=0.0, le=10.0)
    tunnel_stop_distance_m: float = Field(default=0.05, gt=0.0, le=5.0)
    slow_speed_m_s: float = Field(default=0.5, gt=0.0, le=5.0)
    tunnel_slow_speed_m_s: float = Field(default=0.3, gt=0.0, le=5.0)

    @model_validator(mode="after")
    def _order(self) -> ProximitySpec:
        if self.stop_distance_m >= self.slow_distance_m:
            raise ParameterError(
                "stop_distance_m", self.stop_distance_m,
                f"< slow_distance_m = {self.slow_distance_m:g}",
            )  # fmt: skip
        if self.tunnel_stop_distance_m >= self.tunnel_slow_distance_m:
            raise ParameterError(
                "tunnel_stop_distance_m", self.tunnel_stop_distance_m,
                f"< tunnel_slow_distance_m = {self.tunnel_slow_distance_m:g}",
            )  # fmt: skip
        return self


class Envelope(StrictModel):
    """Capsule radii of the boom parts (m; the part's cross-section plus hoses) and the rock
    drill's length along the feed (m)."""

    boom_radius_m: float = Field(default=0.2, gt=0.0, le=1.0)
    cradle_radius_m: float = Field(default=0.18, gt=0.0, le=1.0)
    feed_radius_m: float = Field(default=0.12, gt=0.0, le=1.0)
    drill_radius_m: float = Field(default=0.18, gt=0.0, le=1.0)
    drill_length_m: float = Field(default=1.1, gt=0.0, le=5.0)


class CarrierConfig(StrictModel):
    """The whole carrier data set (module docstring)."""

    name: str = Field(min_length=1, max_length=128)
    description: str = Field(default="", max_length=4000)
    rig: str = Field(default="default", min_length=1, max_length=4096)
    boom: str = Field(default="default", min_length=1, max_length=4096)
    body: Body
    booms: list[CarrierBoom] = Field(min_length=1, max_length=MAX_BOOMS)
    pumps: list[CarrierPump] = Field(min_length=1, max_length=MAX_BOOMS)
    proximity: ProximitySpec = Field(default_factory=ProximitySpec)
    envelope: Envelope = Field(default_factory=Envelope)
    _source: Path | None = PrivateAttr(default=None)
    _cache: dict[str, Any] = PrivateAttr(default_factory=dict)

    @model_validator(mode="after")
    def _refs(self) -> CarrierConfig:
        names = [b.name for b in self.booms]
        for k, n in enumerate(names):
            if n in names[:k]:
                raise ParameterError(f"booms.{k}.name", n, "each boom name once")
        pnames = [p.name for p in self.pumps]
        for k, n in enumerate(pnames):
            if n in pnames[:k]:
                raise ParameterError(f"pumps.{k}.name", n, "each pump name once")
        for k, b in enumerate(self.booms):
            if b.pump not in pnames:
                raise ParameterError(f"booms.{k}.pump", b.pump, " | ".join(pnames))
        for k, p in enumerate(self.pumps):
            if p.name not in (b.pump for b in self.booms):
                raise ParameterError(f"pumps.{k}.name", p.name, "a station some boom draws from")
        gap = 2.0 * self.envelope.boom_radius_m
        for i, a in enumerate(self.booms):
            for j in range(i):
                b = self.booms[j]
                d = math.dist((a.mount.x, a.mount.y, a.mount.z), (b.mount.x, b.mount.y, b.mount.z))
                if d <= gap:
                    raise ParameterError(
                        f"booms.{i}.mount", (a.mount.x, a.mount.y, a.mount.z),
                        f"a pivot more than 2 x boom_radius_m = {gap:g} m from boom "
                        f"{b.name!r}'s ({d:.3f} m)",
                    )  # fmt: skip
        return self

    # ---- per boom ----------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of booms."""
        return len(self.booms)

    def _resolve(self, name: str) -> str:
        """A data-set name, or a path (relative paths from the carrier file's folder)."""
        p = Path(name)
        if p.suffix and not p.is_absolute() and self._source is not None:
            q = self._source.parent / p
            if q.exists():
                return str(q)
        return name

    def boom_index(self, name: str) -> int:
        """Index of the boom called ``name``."""
        for i, b in enumerate(self.booms):
            if b.name == name:
                return i
        raise ParameterError("boom", name, " | ".join(b.name for b in self.booms))

    def pump_of(self, i: int) -> CarrierPump:
        """Boom i's pump station."""
        name = self.booms[i].pump
        return next(p for p in self.pumps if p.name == name)

    def sharing(self, i: int) -> list[int]:
        """The booms drawing from boom i's pump station (boom indices, i included)."""
        return [k for k, b in enumerate(self.booms) if b.pump == self.booms[i].pump]

    def boom_name(self, i: int) -> str:
        """The boom-model data set of boom i (name or path)."""
        return self._resolve(self.booms[i].boom or self.boom)

    def boom_model(self, i: int) -> Boom:
        """Boom i's boom model (jumboctl.boom.Boom)."""
        name = self.boom_name(i)
        key = f"boom:{name}"
        if key not in self._cache:
            try:
                self._cache[key] = load_boom(None if name == "default" else name)
            except (OSError, ConfigFormatError) as exc:
                raise ParameterError(
                    f"booms.{i}.boom", name, f"'default' or a boom TOML path ({exc})", self._source
                ) from None
        return self._cache[key]  # type: ignore[no-any-return]

    def rig_config(self, i: int) -> RigConfig:
        """Boom i's rig data set: the per-boom rig with its station's pump table, the boom
        model of the carrier, the flow share divided among the booms on the station, and
        straight synchronised moves (the path the carrier's collision check models)."""
        key = f"rig:{i}"
        if key in self._cache:
            return self._cache[key]  # type: ignore[no-any-return]
        b = self.booms[i]
        name = self._resolve(b.rig or self.rig)
        key_rig = f"booms.{i}.rig" if b.rig else "rig"
        try:
            base, _p = load_rig(name)
        except ParameterError as exc:
            if exc.key != "rig":
                raise
            raise ParameterError(key_rig, name, exc.allowed, self._source) from None
        except (OSError, ConfigFormatError) as exc:
            raise ParameterError(
                key_rig, name, f"a rig data set name or TOML path ({exc})", self._source
            ) from None
        share = base.motion.flow_share / len(self.sharing(i))
        cfg = base.model_copy(
            update={
                "name": f"{self.name}.{b.name}",
                "boom": self.boom_name(i),
                "pump": self.pump_of(i).as_pump(),
                "motion": base.motion.model_copy(
                    update={"flow_share": share, "sync_path": "straight"}
                ),
            }
        )
        check_rig_semantics(cfg, self._source)
        self._cache[key] = cfg
        return cfg

    def base_T(self, i: int) -> np.ndarray:
        """T_R←B (4, 4): boom i's base frame B in the rig frame R."""
        m = self.booms[i].mount
        return homogeneous(rotation_hpr(m.yaw, 0.0, 0.0), np.array([m.x, m.y, m.z]))

    @property
    def source(self) -> Path | None:
        """The file the data set was loaded from (None if built in code)."""
        return self._source


def load_carrier(name_or_path: str | Path = "two_boom") -> tuple[CarrierConfig, Path]:
    """Load a carrier data set by bundled name (one_boom, two_boom, three_boom, ...) or path;
    returns (config, path). Every boom's rig data set is loaded and checked too."""
    p = data_set_path(name_or_path, CARRIER_DIR, "carrier")
    data = load_toml(p)
    if not isinstance(data, dict) or "booms" not in data:
        raise ConfigFormatError(p, None, "missing the [[booms]] tables")
    cfg = validate(CarrierConfig, data, source=p)
    cfg._source = p
    for i in range(cfg.n):
        cfg.boom_model(i)
        cfg.rig_config(i)
    return cfg, p
