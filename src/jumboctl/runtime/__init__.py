"""The control runtime in a process of its own, and its clients (seed Figure 6's control
computer apart from its communication and display).

    RuntimeConfig(speed, rig, controller, plan, db, rt_priority, cpus, mlock, ...)
    RuntimeHost(cfg, run_dir)       the rig program, runtime, I/O provider and round; one loop
                                    (run, stop); the only writer of the board (_host)
    start_runtime(cfg, run_dir=None, mode='process'|'thread') -> RuntimeHandle
                                    start one and wait until its loop runs (_launch)
    RuntimeClient(run_dir)          a client: snapshot, diagnostics, execute/aexecute,
                                    request_estop, prepare_plan/install_plan, read_log (_client)
    StatusBoard                     the shared-memory status board with its sequence lock (_board)
    CommandError                    a refused command: status, detail
    default_run_dir(name)           where a named runtime keeps its socket and board

The command frames and their limits: jumboctl.runtime._wire; the plan worker:
jumboctl.runtime._plans.
"""

from jumboctl.runtime._board import BoardError, StatusBoard
from jumboctl.runtime._client import RuntimeClient
from jumboctl.runtime._config import RuntimeConfig, default_run_dir
from jumboctl.runtime._host import CommandError, RuntimeHost
from jumboctl.runtime._launch import RuntimeHandle, RuntimeStartError, start_runtime

__all__ = [
    "BoardError",
    "CommandError",
    "RuntimeClient",
    "RuntimeConfig",
    "RuntimeHandle",
    "RuntimeHost",
    "RuntimeStartError",
    "StatusBoard",
    "default_run_dir",
    "start_runtime",
]
