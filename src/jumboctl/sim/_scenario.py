"""Scenario files: a closed-loop experiment as validated data (TOML, SI units, extra keys rejected).

A scenario names the joint parameter set (jumboctl.hydraulics), the sensors (jumboctl.sensors), the
controller settings shared by both controllers (jumboctl.control: base PID gains Kp0, Ki0, Kd0 and
the fuzzy correction), the setpoint and disturbance profiles, the metric definitions, and the
tolerance bands that `jumboctl reproduce` checks. Shipped scenarios live in jumboctl/sim/scenarios.

``assumption_values`` names the assumptions a result depends on and the alternative values that
`jumboctl reproduce` re-runs (its report states what each does to every check): dotted scenario
keys with a list of values; a key ending in ``*`` lists factors of the scenario's own value;
``controller.pid.u_max`` sets the symmetric output limit (u_min = -u_max).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, model_validator

from jumboctl._config import load_toml, validate
from jumboctl._limits import check_run_memory
from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.sim._result import COLUMNS

SCENARIO_DIR = Path(__file__).parent / "scenarios"

#: Memory one controller sample of a run holds (bytes): the result columns and the sampled t, r,
#: f arrays (float64), twice for the copies made by the metrics and the CSV/Parquet writers.
SAMPLE_BYTES = (len(COLUMNS) + 3) * 8 * 2

#: Tables a scenario file must have (a missing one would silently mean default gains); the
#: fuzzy table is required as well when 'fuzzy' is among the scenario's controllers.
REQUIRED_TABLES = ("plant", "setpoint", "controller", "controller.pid")

ControllerName = Literal["fuzzy", "pid"]
MetricName = Literal[
    "rise_time",
    "overshoot_pct",
    "settling_time",
    "steady_state_error",
    "disturbance_peak",
    "disturbance_settling_time",
]
METRIC_NAMES: tuple[str, ...] = get_args(MetricName)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SetpointSpec(_Strict):
    """Piston-position setpoint: kind, start time t0 (s), amplitude (m, the step height x_ref)."""

    kind: Literal["step", "ramp", "three_phase", "constant"] = "step"
    t0: float = Field(0.0, ge=0.0, le=3600.0)
    amplitude: float = Field(..., ge=-5.0, le=5.0)
    rate: float | None = Field(None, gt=0.0, le=10.0)
    profile: dict[str, float] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _check(self) -> SetpointSpec:
        if self.kind != "constant" and self.amplitude == 0.0:
            raise ValueError("amplitude must be non-zero for a step, ramp or three_phase setpoint")
        if self.kind == "ramp" and self.rate is None:
            raise ValueError("a ramp setpoint needs rate (m/s)")
        return self


class DisturbanceSpec(_Strict):
    """External rod force: kind, start t0 (s), force (N, + outward), duration (s, pulse only)."""

    kind: Literal["step", "pulse", "impulse", "none"] = "none"
    t0: float = Field(0.0, ge=0.0, le=3600.0)
    force: float = Field(0.0, ge=-1.0e6, le=1.0e6)
    duration: float | None = Field(None, gt=0.0, le=3600.0)


class PlantSpec(_Strict):
    """Joint parameter set (name in jumboctl/hydraulics/data or a path), start position x0 (m),
    extra load mass (kg), substeps, and a linear load spring K (N/m) acting on the rod about x0
    (Merritt's load model A_p p_L = m x'' + B x' + K x + F_L; 0 = none).

    model: 'nonlinear' (the joint set's valve-cylinder model) or 'linear' (Merritt's linear
    model with a leakage pole, jumboctl.sim._linear_plant, parameters in the table `linear`;
    the joint set then supplies only the spool dynamics)."""

    joint: str
    model: Literal["nonlinear", "linear"] = "nonlinear"
    linear: dict[str, float] = Field(default_factory=dict)
    x0: float = Field(..., ge=0.0, le=10.0)
    m_load: float = Field(0.0, ge=0.0, le=1.0e6)
    load_stiffness: float = Field(0.0, ge=0.0, le=1.0e9)
    n_sub: int = Field(10, ge=1, le=1000)


class SensorSpec(_Strict):
    """Sensor parameter tables passed to jumboctl.sensors (empty = that module's defaults)."""

    position: dict[str, Any] = Field(default_factory=dict)
    pressure: dict[str, Any] = Field(default_factory=dict)
    seed: int = Field(0, ge=0, le=2**31 - 1)


class ControllerSpec(_Strict):
    """Sample period dt (s), feedback gain Kf (controller units per m), PID and fuzzy tables.

    The controllers see r_c = Kf * r and y_c = Kf * y (seed Figure 4: feedback gain Kf).
    fuzzy_error: sign convention of the fuzzy inputs e, ec: 'r-y' (the FIS as built) or 'y-r'
    (the FIS with mirrored inputs, i.e. Table 2 read with e = y - r); the PID law always uses
    r - y.
    """

    dt: float = Field(1.0e-3, gt=0.0, le=0.1)
    feedback_gain: float = Field(1.0, gt=0.0, le=1.0e6)
    fuzzy_error: Literal["r-y", "y-r"] = "r-y"
    pid: dict[str, Any]
    fuzzy: dict[str, Any] = Field(default_factory=dict)


class MetricSpec(_Strict):
    """Metric definitions: stepinfo settling band, disturbance band (fractions of x_ref)."""

    settling_threshold: float = Field(0.02, gt=0.0, lt=1.0)
    disturbance_band: float = Field(0.02, gt=0.0, lt=1.0)
    rise_limits: tuple[float, float] = (0.1, 0.9)
    signal: Literal["x", "y"] = "x"


class CheckSpec(_Strict):
    """A tolerance band: |metric(controller) - target| <= tol."""

    controller: ControllerName
    metric: MetricName
    target: float
    tol: float = Field(..., ge=0.0)


class OrderingSpec(_Strict):
    """An ordering: metric(smaller) < metric(larger)."""

    metric: MetricName
    smaller: ControllerName = "fuzzy"
    larger: ControllerName = "pid"


class Scenario(_Strict):
    """A closed-loop experiment (see the module docstring)."""

    name: str = Field(..., min_length=1, max_length=64)
    description: str = ""
    duration: float = Field(..., gt=0.0, le=3600.0)
    controllers: tuple[ControllerName, ...] = ("fuzzy", "pid")
    setpoint: SetpointSpec
    disturbance: DisturbanceSpec = DisturbanceSpec()
    plant: PlantSpec
    sensors: SensorSpec = SensorSpec()
    controller: ControllerSpec
    metrics: MetricSpec = MetricSpec()
    checks: tuple[CheckSpec, ...] = ()
    orderings: tuple[OrderingSpec, ...] = ()
    paper: dict[str, dict[str, float | str]] = Field(default_factory=dict)
    assumptions: tuple[str, ...] = ()
    assumption_values: dict[str, tuple[float, ...]] = Field(default_factory=dict)
    calibration: dict[str, Any] = Field(default_factory=dict)
    source: str | None = None

    @property
    def x_ref(self) -> float:
        """Step height used to normalise the output (m)."""
        return abs(self.setpoint.amplitude)

    @property
    def t_dist(self) -> float | None:
        """Disturbance time (s), or None without a disturbance."""
        return None if self.disturbance.kind == "none" else self.disturbance.t0

    @property
    def n_steps(self) -> int:
        """Number of controller samples."""
        return round(self.duration / self.controller.dt)

    def resolve_joint(self) -> str:
        """The joint set as a name, or an absolute path if given relative to the scenario file."""
        j = self.plant.joint
        if ("/" in j or j.endswith(".toml")) and self.source is not None:
            p = Path(j)
            if not p.is_absolute():
                p = Path(self.source).parent / p
            return str(p)
        return j

    def with_updates(self, updates: dict[str, Any]) -> Scenario:
        """A copy with dotted-key updates, e.g. {"controller.pid.kp": 2.0}, validated again."""
        data = self.model_dump(mode="python")
        for key, value in updates.items():
            parts = key.split(".")
            node = data
            for part in parts[:-1]:
                if part not in node or not isinstance(node[part], dict):
                    raise ParameterError(key, value, "a dotted path to an existing table")
                node = node[part]
            node[parts[-1]] = value
        # the bad value came from `updates`, not from the file: say so (as joint.with_changes)
        return _validated(data, f"{self.source or self.name} (modified)")


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """Path of a shipped scenario by name, or the given path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    cand = SCENARIO_DIR / f"{name_or_path}.toml"
    if not cand.exists():
        raise ParameterError(
            "scenario", str(name_or_path), f"one of {', '.join(list_scenarios())} or a .toml path"
        )
    return cand


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario (name or path); errors name key, value, allowed range."""
    path = scenario_path(name_or_path)
    data = load_toml(path)
    check_required_tables(data, path)
    data.setdefault("source", str(path))
    return _validated(data, path)


def check_required_tables(data: dict[str, Any], path: str | Path) -> None:
    """ConfigFormatError naming the file and the table if a required table is missing.

    Required: REQUIRED_TABLES, and [controller.fuzzy] when 'fuzzy' is among the controllers
    (the default list has both).
    """
    required = list(REQUIRED_TABLES)
    controllers = data.get("controllers", ("fuzzy", "pid"))
    if isinstance(controllers, list | tuple) and "fuzzy" in controllers:
        required.append("controller.fuzzy")
    for dotted in required:
        node: Any = data
        for part in dotted.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            raise ConfigFormatError(
                path, None, f"missing table [{dotted}] (required: {', '.join(required)})"
            )


def _validated(data: dict[str, Any], source: str | Path | None) -> Scenario:
    """Validate a scenario dict, then the cross-field rules (each naming its key)."""
    sc = validate(Scenario, data, source=source)
    dt = sc.controller.dt
    check_run_memory(
        "duration / controller.dt",
        sc.duration / dt,
        SAMPLE_BYTES,
        f"{sc.duration:g} s / {dt:g} s",
        None if source is None else str(source),
    )
    d = sc.disturbance
    if d.kind != "none" and d.t0 >= sc.duration:
        raise ParameterError("disturbance.t0", d.t0, f"< duration = {sc.duration}", source)
    if d.kind == "pulse" and d.duration is None:
        raise ParameterError("disturbance.duration", None, "> 0 (s) for a pulse", source)
    if sc.setpoint.t0 >= sc.duration:
        raise ParameterError("setpoint.t0", sc.setpoint.t0, f"< duration = {sc.duration}", source)
    return sc
