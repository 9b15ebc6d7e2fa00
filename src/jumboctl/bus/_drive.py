"""The CiA 402 drive state machine of the pump inverter (CiA 402-2, device control), both ends.

States and their statusword (bits 0..6: ready to switch on, switched on, operation enabled,
fault, voltage enabled, quick stop, switch on disabled; bit 9 remote):

======================  ==========  ====================================================
state                   statusword  left by (controlword, bits 7 3 2 1 0)
======================  ==========  ====================================================
SWITCH ON DISABLED      0x0240      shutdown (0 x 1 1 0) -> READY TO SWITCH ON
READY TO SWITCH ON      0x0231      switch on (0 0 1 1 1) -> SWITCHED ON; disable voltage
                                    (0 x x 0 x) or quick stop (0 x 0 1 x) -> SW. ON DISABLED
SWITCHED ON             0x0233      enable operation (0 1 1 1 1) -> OPERATION ENABLED;
                                    shutdown -> READY; disable voltage, quick stop -> S.O.D.
OPERATION ENABLED       0x0237      disable operation (0 0 1 1 1) -> SWITCHED ON; shutdown ->
                                    READY; quick stop -> QUICK STOP ACTIVE; disable voltage
QUICK STOP ACTIVE       0x0217      disable voltage -> SWITCH ON DISABLED (the drive stops)
FAULT                   0x0238      fault reset (bit 7 rising) -> SWITCH ON DISABLED, once the
                                    cause is gone
======================  ==========  ====================================================

A fault (the inverter's own) takes the drive to FAULT from any state (FAULT REACTION ACTIVE is
passed at once). The motor turns only in OPERATION ENABLED. Left out: the NOT READY TO SWITCH ON
start (the drive is in SWITCH ON DISABLED at boot), the quick-stop option codes (quick stop
always ends in SWITCH ON DISABLED), halt (bit 8) and every mode but profile velocity (0x6060 = 3;
a write of another mode is refused with abort 0x06090030).
"""

from __future__ import annotations

SOD, READY, SWITCHED_ON, ENABLED, QUICK_STOP, FAULT = range(6)
STATE_NAMES = ("SWITCH ON DISABLED", "READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED",
               "QUICK STOP ACTIVE", "FAULT")  # fmt: skip
_SW = (0x0240, 0x0231, 0x0233, 0x0237, 0x0217, 0x0238)
CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE = 0x06, 0x07, 0x0F
CW_DISABLE_VOLTAGE, CW_FAULT_RESET = 0x00, 0x80


def statusword(state: int) -> int:
    """The statusword of a state (module docstring)."""
    return _SW[state]


def state_of(sw: int) -> int:
    """The state a statusword shows (CiA 402's masks); SOD for an unknown word."""
    if sw & 0x4F == 0x08:
        return FAULT
    if sw & 0x4F == 0x40:
        return SOD
    if sw & 0x6F == 0x21:
        return READY
    if sw & 0x6F == 0x23:
        return SWITCHED_ON
    if sw & 0x6F == 0x27:
        return ENABLED
    if sw & 0x6F == 0x07:
        return QUICK_STOP
    return SOD


class Drive:
    """The drive's side: its state from each controlword received (`command`) and its fault
    input (`fault`)."""

    def __init__(self) -> None:
        self.state = SOD
        self._cw = 0

    def command(self, cw: int, fault: bool) -> int:
        """Apply controlword ``cw`` (and the drive's fault condition); the new state."""
        rising_reset = bool(cw & 0x80) and not self._cw & 0x80
        self._cw = cw
        s = self.state
        if fault:
            self.state = FAULT
            return FAULT
        if s == FAULT:
            self.state = SOD if rising_reset else FAULT
            return self.state
        if s == QUICK_STOP and cw & 0x0F != 0x0F:  # the quick stop has ended: drive stopped
            s = self.state = SOD
        if cw & 0x02 == 0:  # disable voltage
            self.state = SOD
        elif cw & 0x04 == 0:  # quick stop
            self.state = QUICK_STOP if s == ENABLED else SOD
        elif cw & 0x07 == 0x06:  # shutdown
            self.state = READY if s in (SOD, READY, SWITCHED_ON, ENABLED) else s
        elif cw & 0x0F == 0x07:  # switch on / disable operation
            self.state = SWITCHED_ON if s in (READY, SWITCHED_ON, ENABLED) else s
        elif cw & 0x0F == 0x0F:  # enable operation
            self.state = ENABLED if s in (SWITCHED_ON, ENABLED, QUICK_STOP) else s
        return self.state

    @property
    def statusword(self) -> int:
        return statusword(self.state)


class DriveMaster:
    """The master's side: the controlword that leads the drive to OPERATION ENABLED while the
    program asks the pump to run (and back to READY TO SWITCH ON when it does not), from the
    last statusword; a fault is reset (rising bit 7) once the program has dropped its run
    request."""

    def __init__(self) -> None:
        self.status = statusword(SOD)
        self._last = 0

    def controlword(self, run: bool) -> int:
        """The controlword for this bus cycle."""
        s = state_of(self.status)
        if s == FAULT:
            cw = CW_DISABLE_VOLTAGE if run or self._last == CW_FAULT_RESET else CW_FAULT_RESET
        elif not run or s in (SOD, QUICK_STOP):
            cw = CW_SHUTDOWN
        elif s == READY:
            cw = CW_SWITCH_ON
        else:
            cw = CW_ENABLE
        self._last = cw
        return cw

    @property
    def running(self) -> bool:
        return state_of(self.status) == ENABLED

    @property
    def fault(self) -> bool:
        return state_of(self.status) == FAULT
