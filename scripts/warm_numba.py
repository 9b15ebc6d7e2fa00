"""Compile numba's cache of the main kernels once, before the test suite, in two processes.

Usage: .venv/bin/python scripts/warm_numba.py   (dev.sh test runs it before pytest)

numba compiles a kernel on its first call in each process and writes it to the cache
(jumboctl._cachedir: one folder per source version, keyed by the source files' paths), so on a
fresh clone every process that starts before a kernel is cached compiles it again: the rig
runtime's kernels take ~70 s of one core, drilling ~12 s more, and the test suite starts many
runtime, CLI and HMI processes at once. Here each kernel is compiled once (two processes on
disjoint sets, one per core); the suite's processes then load it from the cache (~10-50 ms).
Nothing is tested here; a failure is printed and the suite compiles as before.
"""

from __future__ import annotations

import subprocess
import sys
import time

RIG = """
from jumboctl.rig import AlarmManager, RigProgram, Runtime, SimulatedRig, load_rig
cfg, _ = load_rig()
pg = RigProgram(cfg, alarms=AlarmManager())
rt = Runtime(pg, SimulatedRig(cfg), record=True)
assert rt.start_up()
for _ in range(5):
    rt.tick()
rt.warm_drilling()
"""

SIM = """
from jumboctl.sim import load_scenario, simulate
for name in ("paper", "paper_linear"):
    sc = load_scenario(name)
    for controller in ("fuzzy", "pid"):
        simulate(sc, controller)
"""


def main() -> int:
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", code]) for code in (RIG, SIM)]
    rcs = [p.wait() for p in procs]
    print(f"warm_numba: {time.perf_counter() - t0:.0f} s, exit codes {rcs}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
