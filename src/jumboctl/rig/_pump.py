"""The hydraulic pump controller (seed Figure 6(b)): pressure processing, inverter speed
control, start/stop. Runs in the supervision task.

Speed law: flow-demand feedforward plus PI on the supply pressure,

    Q_dem = sum_i Q_nom,i · min(|u_i|/u_full, 1) · sqrt(p_set / (3 dp_nom,i))
    Q_ff  = max(Q_dem, Q_plan)     Q_plan: the peak flow of the move being planned, announced
                                   by the program when a move phase starts (`anticipate`)
    f_ff  = Q_ff / D_p · n_poles / (1 - slip)                    (pump flow = D_p · n, V/f drive)
    f     = clip(max(f_ff + Kp (p_set - p) + I, f_plan), f_min, f_max),  I += Ki Ts (p_set - p)
            unless the output is clamped and the error pushes further (conditional
            integration, Astrom & Hagglund §3.5); f_plan = Q_plan / D_p · n_poles / (1 - slip)
            is a floor while a move is planned: at idle the relief holds the supply above
            p_set, and the P term would keep the inverter at f_min until the valves open

Why both: the PI alone sees a supply sag only after it happened (the node's capacity is small,
the inverter ramps at a finite rate, 25 Hz/s on the default power pack), while the move plan
announces the demand before the flow is drawn and the valves' openings one supervision tick
before; the feedforward takes that lead and the PI removes its error (the orifice estimate
assumes a load pressure of a third of p_set, hydraulics_anchors
§1.1 power-matching point; it is only a lead, the PI makes the pressure exact). With no demand
the pump idles at f_min and the relief valve limits the pressure (fixed pump).

States (one supervision tick each decision):

=========  ===============================================  =========
from       event                                            to
=========  ===============================================  =========
OFF        start command                                    CHECKS
CHECKS     oil level >= min, oil temperature in range,      STARTING
           no inverter fault
CHECKS     a check fails                                    FAULT (PUMP_START_FAILED)
STARTING   unloaded for t_unload, then loaded; p >= p_ready RUNNING
STARTING   start_time_limit passed without p_ready          FAULT (PUMP_START_FAILED)
RUNNING    stop command                                     STOPPING
STARTING,  inverter fault, oil temperature trip, e-stop     FAULT / STOPPING
RUNNING
STOPPING   inverter below 0.5 Hz                            OFF
FAULT      reset, causes gone                               OFF
=========  ===============================================  =========

Outputs: pump.run, pump.frequency_set (Hz), pump.unload (1 in OFF, STOPPING, FAULT and the
first t_unload of STARTING: the motor starts without load, and a stopped pump leaves the supply
unloaded to tank, seed §2.2 "start/stop", jumbo_domain.md §6.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from jumboctl.hydraulics import JointParams, PumpParams
from jumboctl.rig._config import PumpControl

PUMP_STATES = ("off", "checks", "starting", "running", "stopping", "fault")
_T_UNLOAD = 0.5  # s, start unloaded [E]


@dataclass(slots=True)
class PumpReadings:
    """Engineering values the pump controller works on (SI)."""

    p_supply: float  # Pa
    t_oil: float  # K
    oil_level: float  # fraction
    frequency: float  # Hz, inverter feedback
    running: bool
    inverter_fault: bool
    pressure_ok: bool  # transmitter plausible
    temperature_ok: bool


class PumpController:
    """Pump-station controller (module docstring). ``tick`` once per supervision period."""

    def __init__(self, ctl: PumpControl, pump: PumpParams, valves: list[JointParams]) -> None:
        self.ctl = ctl
        self.pump = pump
        self.state = "off"
        self.reason = ""
        self.t_state = 0.0
        self.integral = 0.0
        self.f_cmd = 0.0
        self.run = False
        self.unload = True
        self.q_demand = 0.0
        self.q_plan = 0.0
        q = np.array([v.valve.q_nominal for v in valves])
        dp = np.array([v.valve.dp_nominal for v in valves])
        self._q_nom = q * np.sqrt(ctl.p_set / (3.0 * dp))
        self._u_full = np.array([v.amplifier.u_max / v.amplifier.gain for v in valves])
        self._q_nom_l = self._q_nom.tolist()
        self._u_full_l = self._u_full.tolist()
        m = pump.motor
        self._f_per_q = m.pole_pairs / ((1.0 - m.slip) * pump.pump.displacement)
        self._start_req = False
        self._stop_req = False

    # ---- commands --------------------------------------------------------------------------
    def start(self) -> str | None:
        """Request a start; returns None if accepted, else the reason it is refused."""
        if self.state in ("starting", "running", "checks"):
            return None
        if self.state == "fault":
            return f"pump in fault ({self.reason}); reset first"
        if self.state == "stopping":
            return "pump is stopping"
        self._start_req = True
        return None

    def stop(self) -> None:
        """Request a stop (any state)."""
        self._stop_req = True

    def anticipate(self, q_plan: float) -> None:
        """Announce the planned peak flow (m^3/s) of the move now starting (0 when it ends)."""
        self.q_plan = max(0.0, float(q_plan))

    def spin_up_time(self, q: float, f_now: float) -> float:
        """Time (s) the inverter needs from f_now (Hz) to the frequency that delivers q
        (m^3/s; pump flow D_p n, capped at f_max), at its ramp rate."""
        inv = self.pump.inverter
        f = min(q * self._f_per_q, inv.f_max)
        return max(0.0, (f - f_now) / inv.ramp)

    def reset(self) -> None:
        """Leave FAULT (the causes are checked again at the next start)."""
        if self.state == "fault":
            self._enter("off", 0.0, "reset")

    def trip(self, t: float, reason: str) -> None:
        """Safety stop (e-stop, trip): inverter off, supply unloaded, at once."""
        self._enter("fault", t, reason)
        self._outputs_off()

    # ---- cyclic ----------------------------------------------------------------------------
    def _enter(self, state: str, t: float, reason: str) -> None:
        self.state = state
        self.reason = reason
        self.t_state = t

    def _outputs_off(self) -> None:
        self.run = False
        self.f_cmd = 0.0
        self.unload = True
        self.integral = 0.0

    def demand(self, valve_cmd: NDArray[np.float64]) -> float:
        """Flow-demand estimate Q_dem (m^3/s) from the valve commands (V)."""
        q = 0.0
        for qn, uf, u in zip(self._q_nom_l, self._u_full_l, valve_cmd.tolist(), strict=True):
            q += qn * min(abs(u) / uf, 1.0)
        return q

    def tick(
        self,
        t: float,
        ts: float,
        r: PumpReadings,
        valve_cmd: NDArray[np.float64],
        demand: float | None = None,
    ) -> list[str]:
        """One supervision tick; returns the start-failure reasons raised this tick (if any).

        demand: `demand(valve_cmd)` if the caller has computed it already (the program's
        compiled supervision scan does), else None."""
        ctl = self.ctl
        failures: list[str] = []
        if self._stop_req:
            self._stop_req = False
            self._start_req = False
            if self.state in ("checks", "starting", "running"):
                self._enter("stopping", t, "stop command")
        if r.inverter_fault and self.state in ("checks", "starting", "running"):
            self._enter("fault", t, "inverter fault")
        if self.state == "off":
            self._outputs_off()
            if self._start_req:
                self._start_req = False
                self._enter("checks", t, "start command")
        if self.state == "checks":
            why = ""
            if r.oil_level < ctl.oil_level_min:
                why = f"oil level {r.oil_level:.2f} below {ctl.oil_level_min:.2f}"
            elif not r.temperature_ok or not r.pressure_ok:
                why = "pressure or temperature transmitter faulty"
            elif r.t_oil < ctl.t_oil_min:
                why = f"oil too cold ({r.t_oil - 273.15:.1f} degC)"
            elif r.t_oil >= ctl.t_oil_trip:
                why = f"oil too hot ({r.t_oil - 273.15:.1f} degC)"
            elif r.inverter_fault:
                why = "inverter fault"
            if why:
                self._enter("fault", t, why)
                failures.append(why)
            else:
                self._enter("starting", t, "checks passed")
        if self.state == "starting":
            self.run = True
            self.unload = (t - self.t_state) < _T_UNLOAD
            self.f_cmd = ctl.start_frequency
            if not self.unload and r.p_supply >= ctl.p_ready:
                self._enter("running", t, "pressure established")
                self.integral = 0.0
            elif t - self.t_state > ctl.start_time_limit:
                why = (
                    f"pressure {r.p_supply / 1e6:.1f} MPa not established "
                    f"({ctl.p_ready / 1e6:.1f} MPa) within {ctl.start_time_limit:g} s"
                )
                self._enter("fault", t, why)
                failures.append(why)
        if self.state == "running":
            self.run = True
            self.unload = False
            if ctl.feedforward:
                q_dem = self.demand(valve_cmd) if demand is None else demand
                self.q_demand = max(q_dem, self.q_plan)
            else:
                self.q_demand = 0.0
            f_ff = self.q_demand * self._f_per_q
            err = ctl.p_set - r.p_supply
            inv = self.pump.inverter
            v = f_ff + ctl.kp * err + self.integral
            lo = max(inv.f_min, self.q_plan * self._f_per_q) if ctl.feedforward else inv.f_min
            f = min(max(v, lo), inv.f_max)
            di = ctl.ki * ts * err
            if not ((v > inv.f_max and di > 0.0) or (v < lo and di < 0.0)):
                self.integral += di
            self.f_cmd = f
        if self.state in ("stopping", "fault"):
            self._outputs_off()
            if self.state == "stopping" and r.frequency < 0.5:
                self._enter("off", t, "stopped")
        if not math.isfinite(self.f_cmd):
            self.trip(t, "non-finite frequency command")
        return failures
