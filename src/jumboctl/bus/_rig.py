"""Wiring: a control program on the bus master, with simulated nodes in front of a simulated rig."""

from __future__ import annotations

import itertools
from typing import Any

from jumboctl.bus._master import BusLink, BusMaster
from jumboctl.bus._nodes import SimulatedNodes
from jumboctl.rig._config import RigConfig
from jumboctl.rig._program import RigProgram
from jumboctl.rig._runtime import Runtime
from jumboctl.rig._simrig import SimulatedRig

_channels = itertools.count()


class _Idle:
    """An I/O provider that does nothing (for `_warm_up`)."""

    t = 0.0

    def read_inputs(self, image: Any) -> None:
        """Nothing to read."""

    def step(self, outputs: Any) -> None:
        """Nothing to write."""


def _warm_up(cfg: RigConfig, compiled: bool) -> None:
    """Two ticks of a throw-away program on an idle provider: the JIT-compiled kernels are
    ready before the bus is paced by the wall clock (a first tick that compiles would hold up
    the bus cycle, and with it the master's heartbeat, for seconds)."""
    rt = Runtime(RigProgram(cfg), _Idle(), compiled=compiled, record=False)
    rt.tick()
    rt.tick()


def open_bus_rig(
    cfg: RigConfig,
    *,
    sim: SimulatedRig | None = None,
    bus: dict[str, Any] | None = None,
    simulate_nodes: bool = True,
    program: RigProgram | None = None,
    compiled: bool = True,
    record: bool = True,
    layout: str = "devices",
    **master_kw: Any,
) -> tuple[RigProgram, Runtime, BusMaster]:
    """(program, runtime, master), started up (boot-up checks, NMT start). Default bus: a
    fresh virtual channel (so that several rigs in one process do not share one bus);
    simulate_nodes=False: real nodes on ``bus``; layout: 'devices' | 'axis' (bus_profile)."""
    if bus is None:
        bus = {"interface": "virtual", "channel": f"jumboctl-{next(_channels)}"}
    nodes = SimulatedNodes(cfg, sim, bus, layout=layout) if simulate_nodes else None
    try:
        master = BusMaster(cfg, nodes, bus=bus, layout=layout, **master_kw)
    except BaseException:
        if nodes is not None:
            nodes.close()
        raise
    try:
        pg = program if program is not None else RigProgram(cfg)
        if master.realtime:  # compile the program's kernels now, not in the first bus cycles
            _warm_up(cfg, compiled)
        master.start_up()
    except BaseException:
        master.close()
        if nodes is not None:
            nodes.close()
        raise
    BusLink(master, pg)
    rt = Runtime(pg, master, compiled=compiled, record=record)
    return pg, rt, master
