"""The rig data set: boom, one actuator per joint, the pump, the sensors, the task timing.

A rig TOML file (``jumboctl/rig/data/default.toml``) states units in key names or comments and
holds SI values. It is validated into frozen models (unknown keys rejected, ParameterError naming
the key, value and allowed range, the file named).

Actuators and the paper's controller groups (seed Figure 6(b); jumbo_domain.md §0, §4.6):

=================  =============================================  =======================
seed controller    actuators (jumboctl.boom.ACTUATOR_NAMES)       joints moved
=================  =============================================  =======================
rear arm           rear_left, rear_right (two cylinders)          q1 boom swing, q2 lift
middle arm         extension                                      q3 boom extension
forearm            rotation_motor, tilt, swing                    q4, q5, q6
propulsion beam    feed_extension, drill_travel                   q7, drill travel
=================  =============================================  =======================

The paper puts the middle arm's pitch cylinders (our feed tilt, q5) in the middle arm and the
tilting motor in the forearm; the domain notes (§4.6) put q5 in the forearm controller. We
group by where the actuator sits on a real boom (the wrist joints q4-q6 on the forearm), which
is what a rig's CAN node layout follows; the grouping only names the controller, every
actuator has its own drive control either way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from jumboctl._config import StrictModel, data_set_path, load_toml, validate
from jumboctl.boom import ACTUATOR_NAMES
from jumboctl.errors import ConfigFormatError, ParameterError

RIG_DIR = Path(__file__).parent / "data"
DRILL_TRAVEL = "drill_travel"
ACTUATOR_KINDS: tuple[str, ...] = (*ACTUATOR_NAMES, DRILL_TRAVEL)
GROUPS: tuple[str, ...] = ("rear_arm", "middle_arm", "forearm", "propulsion_beam")
Group = Literal["rear_arm", "middle_arm", "forearm", "propulsion_beam"]


class Timing(StrictModel):
    """Task periods (s) and plant substeps (IEC 61131-3 cyclic tasks)."""

    fast_period: float = Field(default=1e-3, ge=1e-4, le=0.01)
    supervision_period: float = Field(default=0.01, ge=0.005, le=0.1)
    n_sub: int = Field(default=5, ge=1, le=100)
    watchdog_factor: float = Field(default=3.0, ge=1.5, le=20.0)
    snapshot_period: float = Field(default=1.0, ge=0.01, le=3600.0)

    @model_validator(mode="after")
    def _ratio(self) -> Timing:
        n = self.supervision_period / self.fast_period
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            raise ParameterError(
                "timing.supervision_period",
                self.supervision_period,
                f"an integer multiple of fast_period = {self.fast_period}",
            )
        return self


class Drive(StrictModel):
    """Drive control of one actuator (units of its coordinate: m or rad; valve command V).

    kp (V/unit), ki (V/(unit s)), kd (V s/unit), tf (s): base gains Kp0, Ki0, Kd0 of the PID;
    controller: 'fuzzy' (the paper's correction on top) or 'pid'; signal_scale: signal units
    per unit for the fuzzy inputs (1000: e in mm; the paper's Ke = Kec = 0.01 apply to it);
    k1, k2, k3: the fuzzy scale factors in this joint's gain units (default Kp0/6, Ki0/6,
    Kd0/6: Table 2's outputs span +-3, so the correction spans +-K0/2; the paper's K1 = 60 is in
    units it does not state); kp_max: the fuzzy gain limit (default 1.5 Kp0, inside the gain
    margin of 2 the base gains are designed for); ec_filter_tau (s), gain_rate (per s, the
    largest change of a corrected gain per second, relative to its base gain): the fuzzy PID's
    noise treatment (jumboctl.control.FuzzyPIDParams; the defaults scale what was measured on
    jumbo_lift, tau 10 ms and Kp rate 200/s = 10 Kp0 per s, to each joint's base gains);
    v_max (unit/s), a_max (unit/s^2), v_creep
    (fraction of v_max), creep_distance, tolerance (unit): the three-phase profile; kff (V per
    unit/s): velocity feedforward (default (u_max - deadband)/v_full, v_full the unloaded
    full-spool speed of the hydraulic set by jumboctl.hydraulics.steady_motion); deadband (V):
    valve-overlap compensation (default (overlap + hysteresis/2) / amplifier gain: the command
    at which the metering edge opens); mass_ref (kg; kg m^2 for a motor): gain scheduling:
    where the actuator moves a larger effective mass m_eff (the boom model at the measured
    pose, jumboctl.boom actuator_loads) the feedback is scaled by mass_ref / m_eff, which keeps
    the P-control limit Kv < 2 zeta_h omega_h = B_p / (2 m_eff) (Merritt, viscous damping) at
    its margin at mass_ref, and a move's settling margin (motion.timeout_margin) is divided by
    the smallest factor at its target (settling time ~ 1 / loop gain) (None: fixed gains);
    jog_speed (unit/s) at full
    lever; following_error (unit) for following_time (s) stops the joint; soft_margin (unit):
    software limits inside the joint limits; stuck_time (s) / stuck_motion (unit) /
    stuck_opening (fraction of the valve span): no motion despite an open valve;
    rate_limit (unit/s): the fastest plausible change of the reading.
    """

    controller: Literal["fuzzy", "pid"] = "fuzzy"
    kp: float = Field(gt=0.0, le=1e6)
    ki: float = Field(default=0.0, ge=0.0, le=1e7)
    kd: float = Field(default=0.0, ge=0.0, le=1e4)
    tf: float = Field(default=0.01, ge=0.0, le=1.0)
    signal_scale: float = Field(default=1000.0, gt=0.0, le=1e6)
    kp_max: float | None = Field(default=None, gt=0.0)
    ec_filter_tau: float = Field(default=0.01, ge=0.0, le=1.0)
    gain_rate: float = Field(default=10.0, gt=0.0)
    k1: float | None = Field(default=None, ge=0.0)
    k2: float | None = Field(default=None, ge=0.0)
    k3: float | None = Field(default=None, ge=0.0)
    u_max: float = Field(default=10.0, gt=0.0, le=10.0)
    v_max: float = Field(gt=0.0, le=10.0)
    a_max: float = Field(gt=0.0, le=100.0)
    v_creep: float = Field(default=0.08, ge=0.0, lt=1.0)
    creep_distance: float = Field(default=0.01, ge=0.0, le=1.0)
    tolerance: float = Field(default=0.002, gt=0.0, le=0.1)
    kff: float | None = Field(default=None, ge=0.0, le=1e4)
    deadband: float | None = Field(default=None, ge=0.0, le=5.0)
    mass_ref: float | None = Field(default=None, gt=0.0, le=1e7)
    jog_speed: float = Field(default=0.0, ge=0.0, le=10.0)
    following_error: float = Field(gt=0.0, le=1.0)
    following_time: float = Field(default=0.2, gt=0.0, le=10.0)
    saturation_time: float = Field(default=2.0, gt=0.0, le=60.0)
    soft_margin: float = Field(default=0.005, ge=0.0, le=0.5)
    stuck_time: float = Field(default=1.0, gt=0.0, le=10.0)
    stuck_motion: float = Field(default=0.0005, gt=0.0, le=0.5)
    stuck_opening: float = Field(default=0.02, gt=0.0, le=1.0)
    rate_limit: float = Field(default=0.0, ge=0.0, le=100.0)


class Actuator(StrictModel):
    """One actuator: kind (jumboctl.boom.ACTUATOR_NAMES or 'drill_travel'), controller group,
    hydraulic set (jumboctl.hydraulics.load_joint name or path) with optional section changes,
    ratio: boom coordinate per unit of piston travel (ds/dx; 2 for a 1:2 rope-driven feed),
    the position sensor (jumboctl.sensors table), chamber pressure sensors, the drive (in
    piston coordinates)."""

    name: str = Field(min_length=1, max_length=64)
    group: Group
    hydraulics: str = Field(min_length=1, max_length=4096)
    hydraulics_changes: dict[str, dict[str, float]] = Field(default_factory=dict)
    ratio: float = Field(default=1.0, gt=0.0, le=100.0)
    position_sensor: dict[str, Any]
    pressure_sensor: dict[str, Any] = Field(default_factory=lambda: {"sensor": "pressure"})
    drive: Drive

    @model_validator(mode="after")
    def _kind(self) -> Actuator:
        if self.name not in ACTUATOR_KINDS:
            raise ParameterError("actuators.name", self.name, " | ".join(ACTUATOR_KINDS))
        return self


class Encoder(StrictModel):
    """A redundant joint-angle sensor (rotary encoder) on a boom joint, for plausibility
    against the cylinder draw-wire: joint (jumboctl.boom.JOINT_NAMES), the sensor table, and
    the disagreement (rad) that, held for disagree_time (s), is a sensor fault."""

    joint: str
    sensor: dict[str, Any]
    disagreement: float = Field(default=0.01, gt=0.0, le=1.0)
    disagree_time: float = Field(default=0.1, gt=0.0, le=10.0)


class PumpControl(StrictModel):
    """Pump controller: pressure setpoint (Pa), PI on supply pressure plus flow-demand
    feedforward (see jumboctl.rig._pump), start sequence limits and alarm thresholds."""

    p_set: float = Field(default=21.0e6, gt=1e6, le=4e7)
    kp: float = Field(default=4.0e-6, ge=0.0, le=1e-3)  # Hz/Pa
    ki: float = Field(default=8.0e-6, ge=0.0, le=1e-2)  # Hz/(Pa s)
    feedforward: bool = True
    start_frequency: float = Field(default=25.0, gt=0.0, le=400.0)  # Hz
    start_time_limit: float = Field(default=5.0, gt=0.0, le=120.0)  # s to reach p_ready
    p_ready: float = Field(default=18.0e6, gt=1e6, le=4e7)
    p_high: float = Field(default=24.5e6, gt=1e6, le=5e7)
    p_low: float = Field(default=14.0e6, gt=1e5, le=4e7)
    p_low_delay: float = Field(default=1.0, ge=0.0, le=60.0)
    t_oil_min: float = Field(default=263.15, gt=200.0, le=400.0)  # K (-10 degC: too cold)
    t_oil_warn: float = Field(default=343.15, gt=200.0, le=450.0)  # K (70 degC)
    t_oil_trip: float = Field(default=353.15, gt=200.0, le=450.0)  # K (80 degC)
    oil_level_min: float = Field(default=0.3, ge=0.0, le=1.0)


class Pump(StrictModel):
    """Pump station: parameter set (jumboctl.hydraulics.load_pump), thermal set, sensors,
    the supply-line conductance to the valves and the controller."""

    set: str = "power_pack"
    thermal: str = "power_pack"
    supply_line_conductance: float = Field(default=1.0e-9, gt=0.0, le=1e-6)  # m^3/(s Pa)
    pressure_sensor: dict[str, Any] = Field(default_factory=lambda: {"sensor": "pressure"})
    temperature_sensor: dict[str, Any] = Field(default_factory=lambda: {"sensor": "temperature"})
    t_ambient: float = Field(default=293.15, gt=200.0, le=350.0)  # K
    t_oil0: float = Field(default=303.15, gt=200.0, le=400.0)  # K
    oil_level: float = Field(default=0.8, ge=0.0, le=1.0)
    control: PumpControl = Field(default_factory=PumpControl)


class Motion(StrictModel):
    """Coordinated moves: collar tolerance (m), direction tolerance (rad), settle time (s),
    timeout factor and margin (s) over the planned duration, flow_share: the fraction of the
    pump's maximum flow one move may plan for (flow sharing), the park pose q_park (rad|m)
    and drill travel (m); sync_path: how a synchronised move's profiles end together
    ('time_scaled': each actuator's own profile stretched to the common time; 'straight': one
    normalised profile for all, a straight line in actuator space; jumboctl.rig._program)."""

    collar_tolerance: float = Field(default=0.02, gt=0.0, le=0.5)
    direction_tolerance: float = Field(default=0.0087, gt=0.0, le=0.5)
    settle_time: float = Field(default=0.1, ge=0.0, le=10.0)
    timeout_factor: float = Field(default=2.0, ge=1.0, le=20.0)
    timeout_margin: float = Field(default=5.0, ge=0.0, le=600.0)
    flow_share: float = Field(default=0.8, gt=0.0, le=1.0)
    q_park: list[float] = Field(min_length=7, max_length=7)
    travel_park: float = Field(default=0.0, ge=0.0, le=10.0)
    sync_path: Literal["time_scaled", "straight"] = "time_scaled"


class RigConfig(StrictModel):
    """The whole rig data set (see the module docstring)."""

    name: str = Field(min_length=1, max_length=128)
    description: str = Field(default="", max_length=4000)
    boom: str = "default"
    timing: Timing = Field(default_factory=Timing)
    actuators: list[Actuator] = Field(min_length=1, max_length=32)
    encoders: list[Encoder] = Field(default_factory=list)
    pump: Pump = Field(default_factory=Pump)
    motion: Motion

    @model_validator(mode="after")
    def _unique(self) -> RigConfig:
        names = [a.name for a in self.actuators]
        for n in names:
            if names.count(n) > 1:
                raise ParameterError("actuators.name", n, "each actuator once")
        missing = [k for k in ACTUATOR_NAMES if k not in names]
        if missing:
            raise ParameterError(
                "actuators", missing, f"every boom actuator: {', '.join(ACTUATOR_NAMES)}"
            )
        return self


def with_controller(cfg: RigConfig, controller: str) -> RigConfig:
    """The data set with every actuator's drive on ``controller`` ('fuzzy' | 'pid')."""
    if controller not in ("fuzzy", "pid"):
        raise ParameterError("controller", controller, "fuzzy | pid")
    acts = [
        a.model_copy(update={"drive": a.drive.model_copy(update={"controller": controller})})
        for a in cfg.actuators
    ]
    return cfg.model_copy(update={"actuators": acts})


def load_rig(name_or_path: str | Path = "default") -> tuple[RigConfig, Path]:
    """Load a rig data set by bundled name or path; returns (config, path)."""
    p = data_set_path(name_or_path, RIG_DIR, "rig")
    data = load_toml(p)
    if not isinstance(data, dict) or "actuators" not in data:
        raise ConfigFormatError(p, None, "missing the [[actuators]] tables")
    cfg = validate(RigConfig, data, source=p)
    check_rig_semantics(cfg, p)
    return cfg, p


def check_rig_semantics(cfg: RigConfig, source: str | Path | None = None) -> None:
    """Checks across tables that the field ranges cannot express (ParameterError naming the
    key): the park pose within the boom's joint limits, and enough oil in the tank for the
    pump controller to start (pump.oil_level above pump.control.oil_level_min)."""
    from jumboctl.boom import load_boom

    try:
        boom = load_boom(None if cfg.boom == "default" else cfg.boom)
    except (OSError, ConfigFormatError) as exc:
        raise ParameterError("boom", cfg.boom, f"'default' or a boom TOML path ({exc})",
                             source) from None  # fmt: skip
    try:
        boom.check_q(cfg.motion.q_park, "motion.q_park")
    except ParameterError as exc:
        raise ParameterError(exc.key, exc.value, f"within the boom's joint limits: {exc.allowed}",
                             source) from None  # fmt: skip
    level, low = cfg.pump.oil_level, cfg.pump.control.oil_level_min
    if level <= low:
        raise ParameterError(
            "pump.oil_level", level,
            f"above pump.control.oil_level_min = {low:g} (the pump would not start: the tank "
            "is below its low-level trip)", source,
        )  # fmt: skip
