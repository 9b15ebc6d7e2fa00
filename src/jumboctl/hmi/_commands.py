"""The HMI's commands: one pydantic model each (unknown keys, NaN and out-of-range refused).

Every command maps onto the rig program's command interface (jumboctl.rig.RigProgram), the
simulated cab panel (e-stop button, enabling device) or the round (jumboctl.plan.RoundRunner);
`jumboctl.runtime.RuntimeHost.execute` runs it in the runtime process. Units SI.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class _Cmd(BaseModel):
    # strict: no coercion (true is not a lever of 1.0, "1" is not a number); ints are floats
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True)


class Empty(_Cmd):
    """A command without arguments."""


class Acknowledge(_Cmd):
    """Acknowledge one alarm (code and source) or, with both null, every alarm (boom: of one
    boom of a carrier, its index; null: of every boom)."""

    code: str | None = Field(default=None, max_length=64)
    source: str | None = Field(default=None, max_length=64)
    boom: int | None = None  # checked by the runtime against its booms (0..n-1)


class Operation(_Cmd):
    """Operator mode."""

    mode: Literal["auto", "manual"]


class Enable(_Cmd):
    """The simulated enabling device (held or released)."""

    on: bool


class Jog(_Cmd):
    """Remote jog: lever -1..1 of the actuator's jog speed; repeat within 0.5 s to keep it."""

    actuator: str = Field(max_length=64)
    lever: float = Field(ge=-1.0, le=1.0)
    boom: int = 0  # a carrier's boom index (0 first), checked by the runtime (0..n-1)


class JogStop(_Cmd):
    """End a remote jog (actuator null: all) of one boom of a carrier (boom null: every
    boom's)."""

    actuator: str | None = Field(default=None, max_length=64)
    boom: int | None = None


class Stop(_Cmd):
    """Stop motion: every boom (boom null), or one boom of a carrier (its index)."""

    boom: int | None = None  # checked by the runtime against its booms (0..n-1)


class MoveToHole(_Cmd):
    """Coordinated move to a hole of the loaded plan (boom: a carrier's boom index, 0 first)."""

    hole_id: str = Field(max_length=64)
    mode: Literal["sequenced", "sync"] = "sequenced"
    boom: int = 0  # checked by the runtime against its booms (0..n-1)


class MoveJoints(_Cmd):
    """Coordinated move to joints q (rad|m, 7) and the drill to travel_m (null: keep); boom: a
    carrier's boom index (0 first)."""

    q: list[float] = Field(min_length=7, max_length=7)
    mode: Literal["sequenced", "sync"] = "sync"
    travel_m: float | None = None
    boom: int = 0  # checked by the runtime against its booms (0..n-1)


class SelectHole(_Cmd):
    """Select a hole of the plan (null: none)."""

    hole_id: str | None = Field(default=None, max_length=64)


class InjectFault(_Cmd):
    """Simulated rig only (training, tests): a sensor fault on an actuator's position sensor
    (or 'enc.<joint>') of boom ``boom`` (a carrier's; 0 on one boom), from delay_s after now."""

    actuator: str = Field(max_length=64)
    kind: Literal["open_wire", "stuck", "drift", "spikes"]
    delay_s: float = Field(default=0.0, ge=0.0, le=3600.0)
    boom: int = 0  # a carrier's boom index (0 first), checked by the runtime (0..n-1)


class ClearFault(_Cmd):
    """Simulated rig only: repair the injected faults of an actuator (its sensor and valve),
    an encoder 'enc.<joint>', or, with null, every one, of boom ``boom`` (a carrier's); a
    reset then clears the joint."""

    actuator: str | None = Field(default=None, max_length=64)
    boom: int = 0  # a carrier's boom index (0 first), checked by the runtime (0..n-1)


#: command name -> (argument model, role needed: 'viewer' for any client, else 'operator')
COMMANDS: dict[str, tuple[type[_Cmd], str]] = {
    "reset": (Empty, "operator"),
    "acknowledge": (Acknowledge, "operator"),
    "pump_start": (Empty, "operator"),
    "pump_stop": (Empty, "operator"),
    "operation": (Operation, "operator"),
    "stop": (Stop, "operator"),
    "estop": (Empty, "viewer"),
    "estop_release": (Empty, "operator"),
    "enable": (Enable, "operator"),
    "jog": (Jog, "operator"),
    "jog_stop": (JogStop, "operator"),
    "move_to_hole": (MoveToHole, "operator"),
    "move_joints": (MoveJoints, "operator"),
    "select_hole": (SelectHole, "operator"),
    "round_start": (Empty, "operator"),
    "round_pause": (Empty, "operator"),
    "round_resume": (Empty, "operator"),
    "round_abort": (Empty, "operator"),
    "inject_fault": (InjectFault, "operator"),
    "clear_fault": (ClearFault, "operator"),
    # the control location (jumboctl.runtime._host): one station holds control at a time
    "control_take": (Empty, "operator"),
    "control_accept": (Empty, "operator"),
    "control_refuse": (Empty, "operator"),
    "control_release": (Empty, "operator"),
}

#: commands never rate-limited (stopping is always possible)
UNLIMITED = frozenset({"estop", "stop", "jog_stop"})
