"""What a runtime process runs: the rig, its plan, its pacing and its real-time measures."""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from jumboctl.errors import ParameterError


@dataclass(frozen=True)
class RuntimeConfig:
    """The runtime process's settings (SI; the plan is a file path, 'example' or None).

    rt_priority: SCHED_FIFO priority of the runtime process (0: normal scheduling);
    cpus: the CPUs the runtime is pinned to (empty: not pinned); mlock: lock its memory
    (mlockall); publish_hz: status snapshots per wall second; deadman: wall seconds a remote
    jog lives without a refresh; control_timeout: wall seconds a hand-over request waits for
    the holder; door_rate / door_burst: frames per second a client connection may send;
    drill_model: 'rig' (each hole drilled on the rig, the 1 ms fast task, in rig time) or
    'side' (the side model, whose drilling time drill_time_scale < 1 shortens for a
    demonstration); carrier: a carrier data set (jumboctl.rig.load_carrier: a bundled name
    such as two_boom or three_boom, or a TOML path) to run N booms on one carrier
    (jumboctl.rig.CarrierRig; None: the single boom of ``rig``), whose round is the carrier
    round (jumboctl.plan.CarrierRoundRunner, drilling with the side model: drill_model 'side');
    allocation: the carrier round's hole allocation, 'ortools' or the simple 'split'.
    """

    speed: float = 1.0
    rig: str = "default"
    controller: str | None = None
    plan: str | None = "example"
    db: str | None = "out/hmi/hmi.db"
    seed: int = 0
    publish_hz: float = 50.0
    deadman: float = 0.5
    drill_time_scale: float = 1.0
    drill_model: str = "rig"
    rt_priority: int = 0
    cpus: tuple[int, ...] = ()
    mlock: bool = False
    bus: str | None = None
    control_timeout: float = 10.0
    max_clients: int = 32
    door_rate: float = 400.0
    door_burst: float = 800.0
    carrier: str | None = None
    allocation: str = "ortools"

    def __post_init__(self) -> None:
        checks: list[tuple[str, float, float, float]] = [
            ("speed", self.speed, 0.1, 20.0),
            ("publish_hz", self.publish_hz, 1.0, 200.0),
            ("deadman", self.deadman, 0.05, 5.0),
            ("drill_time_scale", self.drill_time_scale, 0.001, 1.0),
            ("control_timeout", self.control_timeout, 1.0, 600.0),
            ("door_rate", self.door_rate, 1.0, 10_000.0),
            ("door_burst", self.door_burst, 1.0, 100_000.0),
        ]
        for key, v, lo, hi in checks:
            if not (isinstance(v, int | float) and math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(key, v, f"{lo:g} <= {key} <= {hi:g}")
        if self.drill_model not in ("rig", "side"):
            raise ParameterError("drill_model", self.drill_model, "rig | side")
        if self.drill_model == "rig" and self.drill_time_scale != 1.0:
            raise ParameterError("drill_time_scale", self.drill_time_scale, "1 when drilling on "
                                 "the rig (drill_model side shortens drilling)")  # fmt: skip
        if self.bus not in (None, "virtual"):
            raise ParameterError("bus", self.bus, "none | virtual (CANopen on a virtual channel)")
        if not (isinstance(self.rt_priority, int) and 0 <= self.rt_priority <= 99):
            raise ParameterError("rt_priority", self.rt_priority, "0 (normal) .. 99 (SCHED_FIFO)")
        if not (isinstance(self.max_clients, int) and 1 <= self.max_clients <= 1024):
            raise ParameterError("max_clients", self.max_clients, "1..1024")
        n = os.cpu_count() or 1
        for c in self.cpus:
            if not (isinstance(c, int) and 0 <= c < n):
                raise ParameterError("cpus", self.cpus, f"CPU numbers 0..{n - 1}")
        if 2.0 * self.deadman * self.speed > 60.0:
            why = (f"<= {30.0 / self.speed:g} s at speed {self.speed:g} (the program's jog "
                   "hold, 2 x deadman x speed, is at most 60 s)")  # fmt: skip
            raise ParameterError("deadman", self.deadman, why)
        if self.allocation not in ("ortools", "split"):
            raise ParameterError("allocation", self.allocation, "ortools | split")
        if self.carrier is not None:
            self._check_carrier()
        if self.plan is not None and self.plan != "none" and self.db is None:
            raise ParameterError("db", None, "a status memory file when a plan is loaded (the "
                                 "round records every hole there)")  # fmt: skip

    def _check_carrier(self) -> None:
        """The carrier names a data set; the settings a carrier runtime does not have are
        refused (each boom's rig and controller come from the carrier's data)."""
        import jumboctl  # the data folder of jumboctl.rig._carrier, without importing the rig

        c = self.carrier
        folder = Path(jumboctl.__file__).parent / "rig" / "data" / "carriers"
        names = sorted(p.stem for p in folder.glob("*.toml"))
        if not isinstance(c, str) or not c or (
            c not in names and not (Path(c).suffix == ".toml" and Path(c).is_file())
        ):
            raise ParameterError("carrier", c, " | ".join(names) + " | a carrier TOML file")
        if self.bus is not None:
            raise ParameterError("bus", self.bus, "none with a carrier (the CANopen bus serves "
                                 "one boom's process image)")  # fmt: skip
        if self.rig != "default":
            raise ParameterError("rig", self.rig, "default with a carrier (the carrier data "
                                 "set names each boom's rig)")  # fmt: skip
        if self.controller is not None:
            raise ParameterError("controller", self.controller, "none with a carrier (each "
                                 "boom runs its rig data's controller)")  # fmt: skip
        if self.drill_model != "side":
            raise ParameterError("drill_model", self.drill_model, "side with a carrier (the "
                                 "carrier round drills with the side model)")  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (the runtime process's command line carries it)."""
        d = asdict(self)
        d["cpus"] = list(self.cpus)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RuntimeConfig:
        """Inverse of `to_dict` (unknown keys: ParameterError)."""
        known = set(cls.__dataclass_fields__)
        bad = sorted(set(d) - known)
        if bad:
            raise ParameterError("runtime config", bad[0], ", ".join(sorted(known)))
        d = dict(d)
        d["cpus"] = tuple(d.get("cpus", ()))
        return cls(**d)


def default_run_dir(name: str = "rig") -> Path:
    """Where a runtime named ``name`` keeps its socket and board: $XDG_RUNTIME_DIR/jumboctl/
    <name>, else <tmp>/jumboctl-<uid>/<name> (made 0700: only this user's clients reach it)."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    if base:
        root = Path(base) / "jumboctl"
    else:
        root = Path(tempfile.gettempdir()) / f"jumboctl-{os.getuid()}"
    return root / name
