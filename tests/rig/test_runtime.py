"""The runtime's real-time pacing: it waits for the wall clock and trips the watchdog on overrun.

The wall clock is a fake one (monkeypatched time.perf_counter / time.sleep): the tests check the
runtime's decisions, not how long anything takes.
"""

from __future__ import annotations

import pytest

from jumboctl.rig import _motion as mo
from jumboctl.rig import _runtime


class FakeClock:
    def __init__(self) -> None:
        self.now = 1000.0
        self.slept = 0.0

    def perf_counter(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.slept += s
        self.now += s


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeClock:
    c = FakeClock()
    monkeypatch.setattr(_runtime.time, "perf_counter", c.perf_counter)
    monkeypatch.setattr(_runtime.time, "sleep", c.sleep)
    return c


def test_realtime_waits_for_the_wall_clock(make_rig, clock: FakeClock) -> None:
    rig = make_rig()
    rt = rig.rt
    rt.realtime, rt.speed = True, 2.0
    t0 = rt.t
    rt.run(1.0)
    # 1 s of rig time at speed 2 takes 0.5 s of (fake) wall time, all of it spent waiting
    assert clock.slept == pytest.approx((rt.t - t0) / 2.0 - rig.pg.ts / 2.0, abs=1e-9)
    assert rt.overruns == 0 and rig.pg.state == "active"


def test_a_scan_overrun_trips_the_watchdog(make_rig, clock: FakeClock, q_short) -> None:
    rig = make_rig()
    rt = rig.rt
    rt.realtime = True
    rig.pg.move_joints(q_short)
    rt.run(0.2)
    clock.now += 0.5  # the process was held up for 0.5 s: far beyond 3 supervision periods
    rt.tick()
    assert rt.overruns == 1 and rig.pg.gs[mo.GS_WATCHDOG] == 1.0
    rt.tick()
    assert rig.pg.state == "safe_stop" and "watchdog" in rig.pg.state_reason
    wd = next(a for a in rig.pg.alarms.alarms() if a.code == "WATCHDOG")
    # the measured wall-time lateness: the tick after the hold-up was due one period later
    assert wd.value == pytest.approx(0.5 - rig.pg.ts, abs=1e-9)
    assert "0.48 s late" in wd.text
    assert rig.pg.moves[-1].state == "aborted"


_ALLOC_PROBE = """
import numpy as np
from numba.core.runtime import rtsys
from jumboctl.rig import RigProgram, Runtime, SimulatedRig, load_rig
from jumboctl.rig._runtime import fused_tick
cfg, _ = load_rig()
rt = Runtime(RigProgram(cfg), SimulatedRig(cfg))
assert rt.start_up()
pg, sim = rt.program, rt.provider
assert pg.move_joints(np.array([0.1, 0.25, 1.0, 0.0, -0.25, -0.1, 0.8]), mode="sync").accepted
rt.run(0.5)
tab = rt._table
out = []
for loads in (False, True):
    s0 = rtsys.get_allocation_stats()
    fused_tick(tab.address, tab.size, 20, rt.t, pg.dt, sim.n_sub, sim.n_boom, rt.k_trace,
               sim.i_travel, sim.travel, loads)
    s1 = rtsys.get_allocation_stats()
    out.append((s1.alloc - s0.alloc, s1.free - s0.free))
print(out)
"""


def test_the_fast_cycles_allocate_nothing() -> None:
    """numba's allocation counter (NUMBA_NRT_STATS) over one fused tick of a move in progress:
    the 20 fast cycles (controllers, 8 actuators, pump, 29 sensors with noise) allocate nothing;
    the pose loads once per tick allocate and free their small arrays (no leak)."""
    import ast
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_NRT_STATS="1")
    r = subprocess.run(
        [sys.executable, "-c", _ALLOC_PROBE], env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr[-2000:]
    (a_fast, f_fast), (a_loads, f_loads) = ast.literal_eval(r.stdout.strip().splitlines()[-1])
    assert (a_fast, f_fast) == (0, 0)
    assert a_loads == f_loads > 0
