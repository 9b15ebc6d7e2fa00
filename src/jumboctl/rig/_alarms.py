"""Alarm device of the rig: the ANSI/ISA-18.2-2016 (IEC 62682:2014) alarm life cycle.

Each alarm *instance* is one (code, source) pair: ``("SENSOR_FAULT", "boom_lift")``. Instances are
created on first use from the definition of their code in the catalogue (`ALARM_CATALOGUE`).

Condition filter (ISA-18.2 / IEC 62682: alarm deadband, on-delay and off-delay)
------------------------------------------------------------------------------
The caller reports the raw *condition* every supervision tick (`AlarmManager.update`), or an
analogue value and its limit (`AlarmManager.update_limit`):

- deadband (limit alarms): a Schmitt trigger on the value. With ``above=True`` the condition sets
  when ``value > limit`` and clears only when ``value <= limit - deadband`` (mirror image for
  ``above=False``). Noise smaller than the deadband cannot make it chatter.
- on-delay: the condition must stay set for ``on_delay`` s of rig time before the alarm activates;
  off-delay: it must stay clear for ``off_delay`` s before the alarm returns to normal. A
  condition that toggles faster than the delay never changes the alarm.

The result is the *filtered condition*; the life cycle below sees only that.

Life cycle (the ISA-18.2 / IEC 62682 alarm state transition diagram)
--------------------------------------------------------------------
================  ===============================  ================  ==============================
state             event                            next state        notes
================  ===============================  ================  ==============================
NORMAL            condition sets                   UNACK             count += 1, t_active; first-out
UNACK             acknowledge                      ACKED             t_ack, user recorded
UNACK             condition clears (not latched)   RTN_UNACK         t_rtn
UNACK             condition clears (latched)       UNACK             stays active until `reset`
UNACK             reset, condition clear (latched) RTN_UNACK         t_rtn
ACKED             condition clears (not latched)   NORMAL            t_rtn
ACKED             condition clears (latched)       ACKED             stays active until `reset`
ACKED             reset, condition clear (latched) NORMAL            t_rtn
RTN_UNACK         acknowledge                      NORMAL            t_ack
RTN_UNACK         condition sets again             UNACK             count += 1, new t_active
any               reset while condition set        (unchanged)       reset never hides a condition
NORMAL, ACKED     acknowledge                      (unchanged)       nothing to acknowledge
A-D (not safety)  shelve [duration]                SHELVED           no annunciation, not listed
SHELVED           unshelve / duration over, set    UNACK             count += 1 (a new activation)
SHELVED           unshelve / duration over, clear  NORMAL
A-D (not safety)  remove_from_service              OUT_OF_SERVICE    e.g. a sensor under repair
OUT_OF_SERVICE    return_to_service, set / clear   UNACK / NORMAL    as for unshelve
SHELVED, O-O-S    condition, ack, reset            (unchanged)       the condition is still followed
================  ===============================  ================  ==============================

"Active" means UNACK or ACKED (the alarm is annunciated as present). Safety alarms cannot be
shelved or taken out of service (ParameterError). ISA-18.2's designed suppression (suppression
by plant state) is left to the caller: it simply reports the condition as clear.
Every transition, shelving included, is recorded by `AlarmManager.drain`.

Annunciation (as ISA-18.2 recommends for the states above)
----------------------------------------------------------
- `horn`: any UNACK instance of priority CRITICAL, HIGH or MEDIUM (``horn_priority``); a new
  alarm sounds, acknowledging silences it; LOW alarms and returned-to-normal ones are silent.
- `lamp`: any active instance (steady light); `flashing`: any unacknowledged instance (UNACK or
  RTN_UNACK), the blinking light of ISA-18.2. Shelved and out-of-service instances count for
  none of them.

First-out
---------
The first instance to enter UNACK after `reset_first_out` (or since the manager was made) is
the first-out; within one tick that is the first one whose update call activated it. With
``first_out_safety_only`` only alarms with a safety reaction qualify.

Cost
----
`update` on an unchanged condition with no delay running is one dict lookup and two
comparisons; horn, lamp and flashing are counters kept as states change, so reading them is O(1).
A caller in a hot loop may hold the instance from `AlarmManager.instance` and call
``manager.update_instance(inst, t, active, value)`` to skip the key lookup.

Times are rig time in s (the program's clock, not the wall clock). Values are SI (K, Pa, m, rad, s);
each definition names a display unit for its text.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, StrEnum

from jumboctl.errors import ParameterError

__all__ = [
    "ALARM_CATALOGUE",
    "AlarmDef",
    "AlarmHandle",
    "AlarmManager",
    "AlarmState",
    "AlarmTransition",
    "AlarmView",
    "Priority",
    "catalogue_by_code",
]

#: Tolerance on rig-time comparisons (s): a delay of 0.1 s expires after ten 0.01 s ticks
#: even though 10 * 0.01 is not exactly 0.1 in binary floating point.
_T_EPS = 1e-9


class Priority(IntEnum):
    """Alarm priority; a smaller number is more urgent (ISA-18.2 advises 3 or 4 priorities)."""

    CRITICAL = 1
    HIGH = 2
    MEDIUM = 3
    LOW = 4


class AlarmState(StrEnum):
    """Life-cycle state of an alarm instance (ISA-18.2 / IEC 62682 alarm states); a str."""

    NORMAL = "NORMAL"  # condition clear, nothing to acknowledge
    UNACK = "UNACK"  # active, unacknowledged
    ACKED = "ACKED"  # active, acknowledged
    RTN_UNACK = "RTN_UNACK"  # returned to normal, unacknowledged
    SHELVED = "SHELVED"  # suppressed by the operator, for a time or until unshelved
    OUT_OF_SERVICE = "OUT_OF_SERVICE"  # removed from service (maintenance)


_ACTIVE = (AlarmState.UNACK, AlarmState.ACKED)
_UNACKED = (AlarmState.UNACK, AlarmState.RTN_UNACK)
_HIDDEN = (AlarmState.NORMAL, AlarmState.SHELVED, AlarmState.OUT_OF_SERVICE)


@dataclass(frozen=True, slots=True)
class AlarmDef:
    """Definition of one alarm code (ISA-18.2 "alarm rationalization" record).

    code: identifier, e.g. "SENSOR_FAULT". text: template with ``{source}`` and ``{value}``
    (the value in the display unit, with the unit). action: what the operator should do.
    on_delay, off_delay: s of rig time (>= 0). deadband: in the condition's SI unit (>= 0),
    used by `AlarmManager.update_limit`. latched: stays active until `AlarmManager.reset` even
    if the condition clears. safety: the program makes a safe-stop reaction for it.
    unit, scale, offset: display unit of the value, display = value * scale + offset
    (e.g. "MPa", 1e-6, 0; "degC", 1, -273.15). reason: why the priority and delays were chosen.
    """

    code: str
    text: str
    action: str
    priority: Priority
    on_delay: float = 0.0
    off_delay: float = 0.0
    deadband: float = 0.0
    latched: bool = False
    safety: bool = False
    unit: str = ""
    scale: float = 1.0
    offset: float = 0.0
    reason: str = ""

    def __post_init__(self) -> None:
        if not self.code or not self.code.replace("_", "").isalnum():
            raise ParameterError("code", self.code, "a non-empty identifier (A-Z, 0-9, _)")
        for key in ("on_delay", "off_delay", "deadband"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and v >= 0.0 and v < float("inf")):
                raise ParameterError(f"{self.code}.{key}", v, "a finite number >= 0")
        if not isinstance(self.priority, Priority):
            raise ParameterError(f"{self.code}.priority", self.priority, "a Priority")

    def format_value(self, value: float | None) -> str:
        """The value in the display unit, e.g. '27.3 MPa'; '-' when there is none."""
        if value is None:
            return "-"
        v = value * self.scale + self.offset
        return f"{v:.4g} {self.unit}".rstrip()

    def format_text(self, source: str, value: float | None) -> str:
        """The alarm text with ``{source}`` and ``{value}`` filled in."""
        return self.text.format(source=source, value=self.format_value(value))


@dataclass(frozen=True, slots=True)
class AlarmView:
    """One row of the alarm list an HMI reads (times in s of rig time, None if not yet)."""

    code: str
    source: str
    text: str
    action: str
    priority: Priority
    state: AlarmState
    t_active: float | None
    t_ack: float | None
    t_rtn: float | None
    value: float | None
    first_out: bool
    count: int
    # additions to the list:
    condition: bool  # filtered condition now set (a latched alarm can be reset only if False)
    latched: bool
    safety: bool
    shelf_until: float | None  # end of a timed shelf (rig time, s), None otherwise


@dataclass(frozen=True, slots=True)
class AlarmTransition:
    """One life-cycle transition, as the status memory stores it (t in s of rig time).

    value: the condition's value at the transition (SI), if one was given. user: who
    acknowledged or reset ("" for transitions made by the condition).
    """

    t: float
    code: str
    source: str
    old: AlarmState
    new: AlarmState
    value: float | None
    priority: Priority
    user: str = ""


class AlarmHandle:
    """State of one (code, source) alarm instance; an opaque handle for the caller.

    Obtained from `AlarmManager.instance` and passed back to `AlarmManager.update_instance`;
    read the state through `AlarmManager.state` / `alarms`, never change its fields.
    """

    __slots__ = (
        "count",
        "d",
        "filtered",
        "key",
        "pending",
        "raw",
        "shelf_until",
        "state",
        "t_ack",
        "t_active",
        "t_raw",
        "t_rtn",
        "value",
    )

    def __init__(self, d: AlarmDef, key: tuple[str, str]) -> None:
        self.d = d
        self.key = key
        self.raw = False  # raw condition as last reported (after the deadband)
        self.t_raw = 0.0  # rig time the raw condition last changed
        self.filtered = False  # condition after the on/off delays
        self.pending = False  # raw != filtered: a delay is running
        self.state = AlarmState.NORMAL
        self.t_active: float | None = None
        self.t_ack: float | None = None
        self.t_rtn: float | None = None
        self.value: float | None = None  # value at the last activation
        self.count = 0
        self.shelf_until: float | None = None  # end of a timed shelf (rig time, s)


def catalogue_by_code(catalogue: tuple[AlarmDef, ...]) -> dict[str, AlarmDef]:
    """Definitions keyed by code; ParameterError on a duplicate code."""
    out: dict[str, AlarmDef] = {}
    for d in catalogue:
        if d.code in out:
            raise ParameterError("catalogue", d.code, "unique alarm codes")
        out[d.code] = d
    return out


class AlarmManager:
    """The alarm device: instances keyed by (code, source), life cycle, annunciation, list.

    See the module docstring for the state-transition table. ``horn_priority``: the least
    urgent priority that sounds the horn (default MEDIUM). ``first_out_safety_only``: only
    alarms with a safety reaction can become the first-out (default: any alarm).
    """

    def __init__(
        self,
        catalogue: tuple[AlarmDef, ...] | None = None,
        *,
        horn_priority: Priority = Priority.MEDIUM,
        first_out_safety_only: bool = False,
    ) -> None:
        self._defs = catalogue_by_code(ALARM_CATALOGUE if catalogue is None else catalogue)
        self._horn_priority = Priority(horn_priority)
        self._first_out_safety_only = bool(first_out_safety_only)
        self._inst: dict[tuple[str, str], AlarmHandle] = {}
        self._transitions: list[AlarmTransition] = []
        self._first_out: AlarmHandle | None = None
        self._n_active = 0
        self._n_unacked = 0
        self._n_horn = 0
        self._n_safety_active = 0

    # -- condition input ------------------------------------------------------------------
    def definition(self, code: str) -> AlarmDef:
        """The definition of ``code``; ParameterError naming the known codes if unknown."""
        try:
            return self._defs[code]
        except KeyError:
            raise ParameterError("code", code, "one of " + ", ".join(sorted(self._defs))) from None

    def instance(self, code: str, source: str) -> AlarmHandle:
        """The handle of (code, source), created NORMAL on first use (for `update_instance`)."""
        key = (code, source)
        inst = self._inst.get(key)
        if inst is None:
            inst = AlarmHandle(self.definition(code), key)
            self._inst[key] = inst
        return inst

    def update(
        self, t: float, code: str, source: str, active: bool, value: float | None = None
    ) -> None:
        """Report the raw condition of (code, source) at rig time t (s); once per tick.

        Applies the on/off delays; value (SI) is kept for the text and the transition record.
        """
        inst = self._inst.get((code, source))
        if inst is None:
            inst = self.instance(code, source)
        if active is inst.raw and not inst.pending:
            return
        self._filter(inst, t, bool(active), value)

    def update_instance(
        self, inst: AlarmHandle, t: float, active: bool, value: float | None = None
    ) -> None:
        """`update` for an instance held from `instance` (skips the key lookup)."""
        if active is inst.raw and not inst.pending:
            return
        self._filter(inst, t, bool(active), value)

    def update_limit(
        self,
        t: float,
        code: str,
        source: str,
        value: float,
        limit: float,
        above: bool = True,
    ) -> None:
        """A limit alarm: condition ``value > limit`` (``above``) or ``value < limit``.

        Once set, the condition clears only when the value is back past the limit by the
        definition's deadband (same SI unit as value). Then the delays apply as in `update`.
        A NaN value holds the condition as it was (a missing reading neither sets nor clears).
        """
        inst = self._inst.get((code, source))
        if inst is None:
            inst = self.instance(code, source)
        self.update_limit_instance(inst, t, value, limit, above)

    def update_limit_instance(
        self, inst: AlarmHandle, t: float, value: float, limit: float, above: bool = True
    ) -> None:
        """`update_limit` for an instance held from `instance` (skips the key lookup)."""
        db = inst.d.deadband
        if value != value:  # NaN (no valid reading): hold the condition; SENSOR_FAULT says why
            active = inst.raw
        elif above:
            active = value > (limit - db if inst.raw else limit)
        else:
            active = value < (limit + db if inst.raw else limit)
        if active is inst.raw and not inst.pending:
            return
        self._filter(inst, t, active, value)

    def _filter(self, inst: AlarmHandle, t: float, active: bool, value: float | None) -> None:
        if active is not inst.raw:
            inst.raw = active
            inst.t_raw = t
        if inst.raw is inst.filtered:
            inst.pending = False
        else:
            delay = inst.d.on_delay if inst.raw else inst.d.off_delay
            if t - inst.t_raw + _T_EPS < delay:
                inst.pending = True
            else:
                inst.pending = False
                inst.filtered = inst.raw
                if inst.filtered:
                    self._on_set(inst, t, value)
                else:
                    self._on_clear(inst, t, value)
        if inst.shelf_until is not None:  # a timed shelf: look at the clock every tick
            if t + _T_EPS >= inst.shelf_until:
                self._unsuppress(inst, t, value, "")  # made by the clock: no user
            else:
                inst.pending = True

    # -- life cycle -----------------------------------------------------------------------
    def _on_set(self, inst: AlarmHandle, t: float, value: float | None) -> None:
        if inst.state is AlarmState.NORMAL or inst.state is AlarmState.RTN_UNACK:
            self._activate(inst, t, value, "")
        # UNACK / ACKED: a latched alarm whose condition came back; it is still active.
        # SHELVED / OUT_OF_SERVICE: suppressed; looked at again when it returns.

    def _activate(self, inst: AlarmHandle, t: float, value: float | None, user: str) -> None:
        inst.count += 1
        inst.t_active = t
        inst.t_ack = None
        inst.t_rtn = None
        inst.value = value
        if self._first_out is None and (inst.d.safety or not self._first_out_safety_only):
            self._first_out = inst
        self._move(inst, t, AlarmState.UNACK, value, user)

    def _on_clear(self, inst: AlarmHandle, t: float, value: float | None) -> None:
        if inst.d.latched:  # stays active until `reset`
            return
        # SHELVED / OUT_OF_SERVICE: no change (the filtered condition is kept for the return)
        if inst.state is AlarmState.UNACK:
            inst.t_rtn = t
            self._move(inst, t, AlarmState.RTN_UNACK, value, "")
        elif inst.state is AlarmState.ACKED:
            inst.t_rtn = t
            self._move(inst, t, AlarmState.NORMAL, value, "")

    def _move(
        self, inst: AlarmHandle, t: float, new: AlarmState, value: float | None, user: str
    ) -> None:
        old = inst.state
        if old is new:
            return
        horn = inst.d.priority <= self._horn_priority
        safety = inst.d.safety
        if old in _ACTIVE:
            self._n_active -= 1
            self._n_safety_active -= safety
        if new in _ACTIVE:
            self._n_active += 1
            self._n_safety_active += safety
        if old in _UNACKED:
            self._n_unacked -= 1
        if new in _UNACKED:
            self._n_unacked += 1
        if old is AlarmState.UNACK and horn:
            self._n_horn -= 1
        if new is AlarmState.UNACK and horn:
            self._n_horn += 1
        inst.state = new
        code, source = inst.key
        self._transitions.append(
            AlarmTransition(t, code, source, old, new, value, inst.d.priority, user)
        )

    def _select(self, code: str | None, source: str | None) -> list[AlarmHandle]:
        if code is not None:
            self.definition(code)  # unknown code: ParameterError, not a silent 0
        return [
            i
            for i in self._inst.values()
            if (code is None or i.key[0] == code) and (source is None or i.key[1] == source)
        ]

    def acknowledge(
        self,
        t: float,
        code: str | None = None,
        source: str | None = None,
        user: str = "operator",
    ) -> int:
        """Acknowledge the matching instances (None matches all); returns how many changed."""
        n = 0
        for inst in self._select(code, source):
            if inst.state is AlarmState.UNACK:
                inst.t_ack = t
                self._move(inst, t, AlarmState.ACKED, inst.value, user)
                n += 1
            elif inst.state is AlarmState.RTN_UNACK:
                inst.t_ack = t
                self._move(inst, t, AlarmState.NORMAL, inst.value, user)
                n += 1
        return n

    def reset(
        self,
        t: float,
        code: str | None = None,
        source: str | None = None,
        user: str = "operator",
    ) -> int:
        """Reset latched instances whose filtered condition is clear; returns how many changed.

        UNACK -> RTN_UNACK (still to be acknowledged), ACKED -> NORMAL. An instance whose
        condition is still set is left as it is.
        """
        n = 0
        for inst in self._select(code, source):
            if not inst.d.latched or inst.filtered or inst.pending:
                continue
            if inst.state is AlarmState.UNACK:
                inst.t_rtn = t
                self._move(inst, t, AlarmState.RTN_UNACK, inst.value, user)
                n += 1
            elif inst.state is AlarmState.ACKED:
                inst.t_rtn = t
                self._move(inst, t, AlarmState.NORMAL, inst.value, user)
                n += 1
        return n

    # -- suppression (ISA-18.2 shelving and out of service) ---------------------------------
    def shelve(
        self,
        t: float,
        code: str,
        source: str,
        duration: float | None = None,
        user: str = "operator",
    ) -> None:
        """Shelve (code, source): no annunciation until `unshelve` or ``duration`` s have passed.

        The condition is still followed; on return an alarm whose condition is set comes back
        as UNACK (a new activation). The shelf time is checked by the update calls of this
        instance (the supervision task makes one every tick). Safety alarms cannot be shelved
        (ParameterError).
        """
        if duration is not None and not (duration > 0.0 and duration < float("inf")):
            raise ParameterError("duration", duration, "None or a finite number of s > 0")
        self._suppress(t, code, source, AlarmState.SHELVED, user)
        inst = self._inst[(code, source)]
        inst.shelf_until = None if duration is None else t + duration
        inst.pending = inst.pending or duration is not None

    def unshelve(self, t: float, code: str, source: str, user: str = "operator") -> bool:
        """Return a shelved (code, source) to service; True if it was shelved."""
        inst = self._inst.get((code, source))
        if inst is None or inst.state is not AlarmState.SHELVED:
            self.definition(code)
            return False
        self._unsuppress(inst, t, inst.value, user)
        return True

    def remove_from_service(self, t: float, code: str, source: str, user: str = "operator") -> None:
        """Take (code, source) out of service (a sensor under repair); not for safety alarms."""
        self._suppress(t, code, source, AlarmState.OUT_OF_SERVICE, user)
        self._inst[(code, source)].shelf_until = None

    def return_to_service(self, t: float, code: str, source: str, user: str = "operator") -> bool:
        """Return an out-of-service (code, source) to service; True if it was out of service."""
        inst = self._inst.get((code, source))
        if inst is None or inst.state is not AlarmState.OUT_OF_SERVICE:
            self.definition(code)
            return False
        self._unsuppress(inst, t, inst.value, user)
        return True

    def _suppress(self, t: float, code: str, source: str, state: AlarmState, user: str) -> None:
        inst = self.instance(code, source)
        if inst.d.safety:
            raise ParameterError(
                "code", code, "an alarm without a safety reaction (safety alarms stay in service)"
            )
        self._move(inst, t, state, inst.value, user)

    def _unsuppress(self, inst: AlarmHandle, t: float, value: float | None, user: str) -> None:
        inst.shelf_until = None
        if inst.filtered:
            self._activate(inst, t, value, user)
        else:
            self._move(inst, t, AlarmState.NORMAL, value, user)

    # -- outputs --------------------------------------------------------------------------
    def _view(self, inst: AlarmHandle) -> AlarmView:
        d = inst.d
        code, source = inst.key
        return AlarmView(
            code=code,
            source=source,
            text=d.format_text(source, inst.value),
            action=d.action,
            priority=d.priority,
            state=inst.state,
            t_active=inst.t_active,
            t_ack=inst.t_ack,
            t_rtn=inst.t_rtn,
            value=inst.value,
            first_out=inst is self._first_out,
            count=inst.count,
            condition=inst.filtered,
            latched=d.latched,
            safety=d.safety,
            shelf_until=inst.shelf_until,
        )

    def alarms(self, include_suppressed: bool = False) -> list[AlarmView]:
        """The alarm list: every non-NORMAL instance, by priority, then activation time.

        Shelved and out-of-service instances are left out unless ``include_suppressed``.
        """
        hide = (AlarmState.NORMAL,) if include_suppressed else _HIDDEN
        rows = [i for i in self._inst.values() if i.state not in hide]
        rows.sort(key=lambda i: (i.d.priority, i.t_active or 0.0, i.key))
        return [self._view(i) for i in rows]

    def state(self, code: str, source: str) -> AlarmState:
        """State of (code, source); NORMAL for an instance never reported."""
        inst = self._inst.get((code, source))
        if inst is None:
            self.definition(code)
            return AlarmState.NORMAL
        return inst.state

    def first_out(self) -> AlarmView | None:
        """The first alarm activated since the last `reset_first_out` (any state now)."""
        return None if self._first_out is None else self._view(self._first_out)

    def reset_first_out(self) -> None:
        """Forget the first-out; the next activation becomes the new one."""
        self._first_out = None

    def drain(self) -> list[AlarmTransition]:
        """Transitions since the last drain, oldest first; each is returned once."""
        out = self._transitions
        self._transitions = []
        return out

    @property
    def horn(self) -> bool:
        """Any UNACK instance of priority <= horn_priority (silenced by acknowledging)."""
        return self._n_horn > 0

    @property
    def lamp(self) -> bool:
        """Any active (UNACK or ACKED) instance."""
        return self._n_active > 0

    @property
    def flashing(self) -> bool:
        """Any unacknowledged (UNACK or RTN_UNACK) instance."""
        return self._n_unacked > 0

    def any_active(self, code: str | None = None, safety_only: bool = False) -> bool:
        """Any active (UNACK or ACKED) instance, of ``code`` if given, safety alarms only if set."""
        if code is None:
            return (self._n_safety_active if safety_only else self._n_active) > 0
        self.definition(code)
        return any(
            i.key[0] == code and i.state in _ACTIVE and (i.d.safety or not safety_only)
            for i in self._inst.values()
        )


# --------------------------------------------------------------------------------------------
# The catalogue. Thresholds live in the callers (pump controller, joint controllers); the
# values quoted in the reasons are the placeholders of jumbo_domain.md §6.2 [K].
# --------------------------------------------------------------------------------------------
_MPA = {"unit": "MPa", "scale": 1e-6}
_DEGC = {"unit": "degC", "offset": -273.15}

ALARM_CATALOGUE: tuple[AlarmDef, ...] = (
    AlarmDef(
        "ESTOP",
        "Emergency stop active at {source}.",
        "Make the area safe and find out why the e-stop was pressed; release it, then reset.",
        Priority.CRITICAL,
        latched=True,
        safety=True,
        reason="Category 0/1 stop (ISO 18758-2, ISO 13850); no delay, latched so that motion "
        "cannot restart without an explicit reset.",
    ),
    AlarmDef(
        "WATCHDOG",
        "Task {source} missed its deadline ({value} late).",
        "Stop and check the controller load; reset once the task keeps its period.",
        Priority.CRITICAL,
        latched=True,
        safety=True,
        unit="s",
        reason="A late control task means stale outputs: safe stop at once, latched. The "
        "value is the measured lateness behind the task's due time.",
    ),
    AlarmDef(
        "BUS_NODE_MISSING",
        "Field-bus node {source} is missing (no heartbeat).",
        "Check the node's cable, connector and supply; reset after it is back.",
        Priority.CRITICAL,
        latched=True,
        safety=True,
        reason="Loss of CAN heartbeat leads to a safe stop (jumbo_domain §6.1); the consumer "
        "heartbeat time is the delay, so none is added here.",
    ),
    AlarmDef(
        "BUS_NODE_STATE",
        "Field-bus node {source} left OPERATIONAL (NMT state {value}; 0 = boot-up).",
        "Find who stopped or reset the node (a tool on the bus, a supply dip); reset after "
        "the master has started it again.",
        Priority.CRITICAL,
        latched=True,
        safety=True,
        reason="A node that is not OPERATIONAL neither acts on its outputs nor sends its "
        "inputs although its heartbeat goes on: the same reaction as a lost node, at the "
        "first heartbeat that shows the state (CiA 301 heartbeat state).",
    ),
    AlarmDef(
        "BUS_NODE_EMCY",
        "Field-bus node {source} reports an emergency (EMCY code {value}).",
        "Read the node's error register and fault code; clear the cause, then reset.",
        Priority.HIGH,
        latched=True,
        safety=True,
        reason="A CANopen EMCY (CiA 301) is the node's own fault report: the joint it serves "
        "stops at once; latched until reset.",
    ),
    AlarmDef(
        "OIL_TEMP_TRIP",
        "Hydraulic oil temperature {value} at {source}: pump stopped.",
        "Let the oil cool; check the cooler, its fan and the oil level, then reset.",
        Priority.HIGH,
        on_delay=2.0,
        deadband=5.0,
        latched=True,
        safety=True,
        **_DEGC,
        reason="Trip at ~80 degC [K]; oil temperature changes over minutes, so a 2 s on-delay "
        "only rejects sensor noise. Latched: the pump stays off until reset.",
    ),
    AlarmDef(
        "PUMP_START_FAILED",
        "Pump {source} did not establish pressure in time (reached {value}).",
        "Check the inverter, the motor, the suction line and the unloading valve; then reset.",
        Priority.HIGH,
        latched=True,
        safety=True,
        **_MPA,
        reason="The start sequence's time limit is the delay; latched so a failed start is not "
        "retried automatically.",
    ),
    AlarmDef(
        "INVERTER_FAULT",
        "Pump inverter {source} reports a fault.",
        "Read the fault code on the inverter display; clear its cause, then reset.",
        Priority.HIGH,
        latched=True,
        safety=True,
        reason="The pump has stopped: motion loses its supply. Latched.",
    ),
    AlarmDef(
        "OIL_LEVEL_LOW",
        "Hydraulic oil level low at {source}.",
        "Look for leaks and refill the tank; the pump cannot start until the level is back.",
        Priority.HIGH,
        on_delay=2.0,
        off_delay=5.0,
        safety=True,
        reason="Protects the pump from cavitation; 2 s on-delay and 5 s off-delay ride out "
        "sloshing while the boom moves.",
    ),
    AlarmDef(
        "SENSOR_FAULT",
        "Sensor fault on {source} (out of range, open wire or implausible rate; {value}).",
        "Joint stopped. Inspect the sensor, its cable and connector; reset after repair.",
        Priority.HIGH,
        latched=True,
        safety=True,
        reason="The joint controller's plausibility checks filter already; an extra delay "
        "here would only slow the safe stop of that joint. Latched.",
    ),
    AlarmDef(
        "SENSOR_DISAGREE",
        "Draw-wire and encoder disagree on {source} (difference {value}).",
        "Joint stopped. Check both sensors' mounting and calibration; reset after repair.",
        Priority.HIGH,
        on_delay=0.2,
        latched=True,
        safety=True,
        reason="Redundant signals differ briefly while the cable of a draw-wire swings; 0.2 s "
        "rides that out.",
    ),
    AlarmDef(
        "FOLLOWING_ERROR",
        "Following error too large on {source} ({value}).",
        "Joint stopped. Check the load, the valve and the supply pressure; reset to go on.",
        Priority.HIGH,
        on_delay=0.1,
        latched=True,
        safety=True,
        reason="A runaway or a blocked joint; 0.1 s on-delay rejects a single noisy sample "
        "while keeping the stop fast.",
    ),
    AlarmDef(
        "PUMP_PRESSURE_HIGH",
        "Supply pressure high at {source} ({value}).",
        "Stop the motion and check the relief valve setting and the pump controller.",
        Priority.HIGH,
        on_delay=0.5,
        off_delay=1.0,
        deadband=1.0e6,
        **_MPA,
        reason="Pressure peaks of tens of ms when valves close are normal; 0.5 s persistence "
        "and a 1 MPa deadband keep them out. The relief valve is the hydraulic protection.",
    ),
    AlarmDef(
        "PUMP_PRESSURE_LOW",
        "Supply pressure low at {source} ({value}) while the pump runs.",
        "Reduce the number of joints moving at once; check the pump, the inverter and leaks.",
        Priority.MEDIUM,
        on_delay=1.0,
        off_delay=1.0,
        deadband=0.5e6,
        **_MPA,
        reason="Supply sags for a moment when several joints start together; 1 s on-delay and "
        "a 0.5 MPa deadband separate a real loss from that sag.",
    ),
    AlarmDef(
        "OIL_TEMP_HIGH",
        "Hydraulic oil temperature high at {source} ({value}).",
        "Reduce the load; check the cooler and its fan before the trip level is reached.",
        Priority.MEDIUM,
        on_delay=5.0,
        off_delay=10.0,
        deadband=3.0,
        **_DEGC,
        reason="Warning at ~70 degC [K]; slow process, long delays and a 3 K deadband avoid "
        "chattering around the threshold.",
    ),
    AlarmDef(
        "BOOM_PROXIMITY",
        "Boom {source} stopped short of another boom, the carrier or the tunnel ({value}).",
        "Look at the booms; move the boom away (or the other boom first), then retry the move.",
        Priority.HIGH,
        off_delay=0.5,
        safety=True,
        unit="m",
        reason="Collision avoidance of a multi-boom carrier (jumboctl.rig.CarrierRig): the boom "
        "was stopped before the stop distance; HIGH because a boom, feed or drill would "
        "otherwise hit; a safety function, so it cannot be shelved; not latched, the boom "
        "may move away at once; 0.5 s off-delay against chatter at the zone's edge.",
    ),
    AlarmDef(
        "POSITION_TIMEOUT",
        "Move of {source} not finished in time (remaining error {value}).",
        "Check for an obstacle, a low supply pressure or a sticking valve; then retry.",
        Priority.MEDIUM,
        reason="The move's time limit is itself the delay. Not latched: a new move clears it.",
    ),
    AlarmDef(
        "SATURATION",
        "Controller output of {source} saturated too long.",
        "The joint cannot follow its profile: check the load and the supply pressure.",
        Priority.MEDIUM,
        on_delay=2.0,
        off_delay=0.5,
        reason="Saturation during acceleration is normal for a moment; 2 s means the joint "
        "is not able to follow.",
    ),
    AlarmDef(
        "END_OF_STROKE",
        "{source} at the end of its stroke.",
        "Jog the joint back from its limit.",
        Priority.LOW,
        off_delay=0.5,
        reason="Information: the controller already stops there. 0.5 s off-delay avoids a "
        "new alarm each time the joint bounces off the limit.",
    ),
    AlarmDef(
        "DRILL_ANTIJAM",
        "Anti-jamming retract at {source} (rotation pressure {value}).",
        "None needed: the drill backs off and re-feeds. Frequent retracts: check the rock "
        "log, the feed force and the flushing.",
        Priority.LOW,
        off_delay=1.0,
        **_MPA,
        reason="Information: the drilling control already reacts (retract, re-feed at reduced "
        "force); jumbo_domain.md §6.2 'feed or rotation pressure high (anti-jamming trip)'.",
    ),
    AlarmDef(
        "DRILL_ANTIJAM_LIMIT",
        "Too many anti-jamming retracts at {source} ({value}); hole given up.",
        "Inspect the hole and the rock; redrill or mark the hole for the blaster.",
        Priority.MEDIUM,
        latched=True,
        safety=True,
        reason="Repeated jamming: the drill is retracted and drilling stops (protective stop).",
    ),
    AlarmDef(
        "DRILL_STUCK",
        "Drill bit stuck at {source} (depth {value} m); drilling stopped.",
        "Free the drill string by hand (percussion and pull-back did not), then reset.",
        Priority.HIGH,
        latched=True,
        safety=True,
        reason="The stuck-bit sequence failed; feed, percussion and rotation are stopped.",
    ),
    AlarmDef(
        "FLUSHING_LOW",
        "Flushing low at {source} (pressure {value}); drilling stopped.",
        "Check the water supply, the flushing hose and the bit's nozzles (a blocked bit).",
        Priority.HIGH,
        on_delay=0.0,
        latched=True,
        safety=True,
        **_MPA,
        reason="Drilling without flushing jams the bit and wears it (jumbo_domain.md §6.2 "
        "'flushing water pressure low'); the control's own t_fault is the delay.",
    ),
    AlarmDef(
        "NOT_ENABLED",
        "Motion requested on {source} while not enabled.",
        "Hold the enabling device (dead-man switch) before moving the boom.",
        Priority.LOW,
        off_delay=1.0,
        reason="An operator hint, not a fault: motion only while enabled (ISO 18758-2).",
    ),
)
