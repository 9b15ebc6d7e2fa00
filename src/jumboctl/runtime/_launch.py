"""Starting a runtime: in a process of its own (the deployment), or on a thread (fast tests).

`start_runtime(cfg)` makes a run directory (0700), starts ``python -m jumboctl.runtime run``
in a new session (a Ctrl-C or a crash of the starter does not reach the rig: it stops when
asked, by `RuntimeHandle.stop`, `jumboctl runtime stop` or SIGTERM; a starter that dies
leaves it running for ``orphan_grace`` s, for a new client to attach, after which it stops
the rig safe and ends), waits until its loop runs, and returns a handle.
``mode='thread'`` runs the same host on a thread of this process: the
same socket, board and commands, but sharing this process's interpreter (tests only; its scan
watchdog allows 0.5 s, jumboctl.runtime._host.THREAD_WATCHDOG).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from jumboctl._io import read_text_capped
from jumboctl.runtime._board import STATE_RUNNING, STATE_STOPPED, BoardError, StatusBoard
from jumboctl.runtime._client import RuntimeClient
from jumboctl.runtime._config import RuntimeConfig, default_run_dir


class RuntimeStartError(RuntimeError):
    """The runtime did not start (its log's last lines say why)."""


class RuntimeHandle:
    """A runtime this process started (`start_runtime`)."""

    def __init__(self, run_dir: Path, mode: str, proc: subprocess.Popen[bytes] | None = None,
                 host: Any = None, thread: threading.Thread | None = None) -> None:  # fmt: skip
        self.run_dir = run_dir
        self.mode = mode
        self.proc = proc
        self.host = host  # thread mode: the RuntimeHost itself (for white-box tests)
        self.thread = thread

    @property
    def pid(self) -> int:
        """The runtime's process id."""
        return self.proc.pid if self.proc is not None else os.getpid()

    def client(self) -> RuntimeClient:
        """A new connection to this runtime."""
        return RuntimeClient(self.run_dir)

    @property
    def alive(self) -> bool:
        """True while the runtime's process (or thread) runs."""
        if self.proc is not None:
            return self.proc.poll() is None
        return self.thread is not None and self.thread.is_alive()

    def stop(self, timeout: float = 15.0) -> None:
        """Stop the runtime (a shutdown frame, then SIGTERM, then SIGKILL) and wait."""
        if self.host is not None:
            self.host.stop()
            if self.thread is not None:
                self.thread.join(timeout)
            return
        if self.proc is None or self.proc.poll() is not None:
            return
        with contextlib.suppress(Exception):
            c = RuntimeClient(self.run_dir, timeout=2.0)
            try:
                c.shutdown("launcher", timeout=min(5.0, timeout))
            finally:
                c.close()
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)


def start_runtime(
    cfg: RuntimeConfig, run_dir: str | Path | None = None, *, mode: str = "process",
    ready_timeout: float = 120.0, orphan_grace: float = 30.0,
) -> RuntimeHandle:  # fmt: skip
    """Start a runtime for ``cfg`` in ``run_dir`` (default: a new directory under
    `default_run_dir`'s root) and wait until its loop runs (module docstring). A process
    runtime outlives this process by ``orphan_grace`` s at most unless a client attaches."""
    if mode not in ("process", "thread"):
        raise ValueError(f"mode: {mode!r}; allowed: process, thread")
    if run_dir is None:
        root = default_run_dir("x").parent
        root.mkdir(parents=True, exist_ok=True, mode=0o700)
        run_dir = tempfile.mkdtemp(prefix="rt-", dir=root)
    d = Path(run_dir)
    d.mkdir(parents=True, exist_ok=True, mode=0o700)
    with contextlib.suppress(FileNotFoundError):
        (d / "board").unlink()
    if mode == "thread":
        from jumboctl.runtime._host import RuntimeHost

        host = RuntimeHost(cfg, d, in_thread=True)
        th = threading.Thread(target=host.run, name="jumboctl-runtime", daemon=True)
        th.start()
        h = RuntimeHandle(d, mode, host=host, thread=th)
    else:
        log = open(d / "runtime.log", "ab")  # noqa: SIM115 - the child's stdout and stderr
        cmd = [sys.executable, "-m", "jumboctl.runtime", "run", "--dir", str(d),
               "--config", json.dumps(cfg.to_dict()), "--parent", str(os.getpid()),
               "--orphan-grace", f"{orphan_grace:g}"]  # fmt: skip
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                                start_new_session=True)  # fmt: skip
        log.close()
        h = RuntimeHandle(d, mode, proc=proc)
    _wait_running(h, ready_timeout)
    return h


def _wait_running(h: RuntimeHandle, timeout: float) -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if not h.alive:
            break
        with contextlib.suppress(BoardError, FileNotFoundError):
            b = StatusBoard.attach(h.run_dir / "board")
            try:
                st = b.counters()["state"]
            finally:
                b.close()
            if st == STATE_RUNNING and (h.run_dir / "cmd.sock").exists():
                return
            if st == STATE_STOPPED:
                break
        time.sleep(0.05)
    tail = ""
    with contextlib.suppress(OSError, ValueError):
        tail = read_text_capped(h.run_dir / "runtime.log", 1 << 20)[-2000:]
    h.stop(5.0)
    raise RuntimeStartError(f"runtime in {h.run_dir} did not start: {tail.strip() or 'no output'}")
