"""A client of a running runtime: the status board (read), the command socket (frames), the
e-stop word (write), and the plan worker.

`RuntimeClient(run_dir)` attaches to the runtime whose socket and board are in ``run_dir``.
Reads never reach the runtime: `snapshot` copies the newest status off the board under its
sequence lock (parsed once per new snapshot), `diagnostics` reads the scan ring. Commands are
frames on one connection (`execute`, `aexecute`), answered by id; a reader thread matches the
answers. `request_estop` writes the board's e-stop word first (seen at the runtime's next tick,
whatever its socket or any queue holds) and then sends the e-stop frame for the record.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import itertools
import json
import os
import socket
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl._io import load_json
from jumboctl.runtime import _wire as wire
from jumboctl.runtime._board import STATE_RUNNING, StatusBoard
from jumboctl.runtime._host import MAX_HOLES, CommandError


class RuntimeClient:
    """A connection to the runtime in ``run_dir`` (module docstring)."""

    def __init__(self, run_dir: str | Path, *, timeout: float = 5.0) -> None:
        self.run_dir = Path(run_dir)
        self.board = StatusBoard.attach(self.run_dir / "board")
        self._info = load_json(self.run_dir / "info.json")
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(timeout)
        try:
            self.sock.connect(str(self.run_dir / "cmd.sock"))
        except OSError as exc:
            self.board.close()
            raise ConnectionError(f"{self.run_dir}: runtime not reachable ({exc})") from None
        self.sock.settimeout(None)
        self._ids = itertools.count(1)
        self._pending: dict[int, concurrent.futures.Future[dict[str, Any]]] = {}
        self._plock = threading.Lock()
        self._slock = threading.Lock()
        self._closed = False
        self._lost: str | None = None
        self._snap: tuple[int, float, dict[str, Any], str] = (0, 0.0, {}, "")
        self._snap_lock = threading.Lock()
        self._plan_view: tuple[int, dict[str, Any]] = (-1, {})
        self._plan_seq_seen = 0  # the newest plan_seq an install reply named
        self._worker: Any = None  # the plan worker (plan_worker)
        self._reader = threading.Thread(target=self._read_loop, name="jumboctl-rt-client",
                                        daemon=True)  # fmt: skip
        self._reader.start()

    # ---- the connection -------------------------------------------------------------------
    def _read_loop(self) -> None:
        buf = bytearray()
        try:
            while True:
                data = self.sock.recv(1 << 16)
                if not data:
                    break
                buf += data
                while len(buf) >= wire.HEAD_SIZE:
                    _, n = wire.head(buf)
                    if len(buf) < wire.HEAD_SIZE + n:
                        break
                    msg = wire.decode(bytes(buf[wire.HEAD_SIZE : wire.HEAD_SIZE + n]))
                    del buf[: wire.HEAD_SIZE + n]
                    mid = msg.get("id")
                    with self._plock:
                        fut = self._pending.pop(mid, None) if isinstance(mid, int) else None
                    if fut is not None and fut.set_running_or_notify_cancel():
                        fut.set_result(msg)
        except (OSError, ValueError):
            pass
        self._lost = "the connection to the runtime closed"
        with self._plock:
            todo, self._pending = self._pending, {}
        for fut in todo.values():
            if fut.set_running_or_notify_cancel():
                fut.set_exception(CommandError(503, self._lost))

    def _send(self, obj: dict[str, Any], kind: bytes = b"C") -> None:
        if self._lost is not None or self._closed:
            raise CommandError(503, self._lost or "client closed")
        frame = wire.encode(obj, kind)
        try:
            with self._slock:
                self.sock.sendall(frame)
        except OSError as exc:
            raise CommandError(503, f"runtime not reachable: {exc}") from None

    def _request(self, obj: dict[str, Any], kind: bytes = b"C"
                 ) -> concurrent.futures.Future[dict[str, Any]]:  # fmt: skip
        mid = next(self._ids)
        fut: concurrent.futures.Future[dict[str, Any]] = concurrent.futures.Future()
        with self._plock:
            self._pending[mid] = fut
        try:
            self._send({"id": mid, **obj}, kind)  # the id first: the runtime reads it unparsed
        except CommandError:
            with self._plock:
                self._pending.pop(mid, None)
            raise
        return fut

    @staticmethod
    def _result(msg: dict[str, Any], key: str) -> Any:
        if not msg.get("ok"):
            raise CommandError(int(msg.get("status", 500)), str(msg.get("detail", "refused")))
        return msg.get(key)

    def call(self, obj: dict[str, Any], key: str = "ack", timeout: float = 5.0,
             kind: bytes = b"C") -> Any:  # fmt: skip
        """Send a frame and wait for its answer's ``key`` (CommandError when refused, 503 when
        the runtime does not answer within ``timeout`` s)."""
        fut = self._request(obj, kind)
        try:
            return self._result(fut.result(timeout), key)
        except concurrent.futures.TimeoutError:
            self._forget(fut)
            raise CommandError(503, f"runtime busy: no answer within {timeout:g} s") from None

    def _forget(self, fut: concurrent.futures.Future[dict[str, Any]]) -> None:
        """Drop a request nobody waits for any more (its late answer is then ignored)."""
        with self._plock:
            for k, v in list(self._pending.items()):
                if v is fut:
                    del self._pending[k]

    async def acall(self, obj: dict[str, Any], key: str = "ack", timeout: float = 5.0,
                    kind: bytes = b"C") -> Any:  # fmt: skip
        """`call` from an event loop, without blocking it."""
        fut = self._request(obj, kind)
        try:
            msg = await asyncio.wait_for(asyncio.wrap_future(fut), timeout)
        except TimeoutError:
            self._forget(fut)
            raise CommandError(503, f"runtime busy: no answer within {timeout:g} s") from None
        return self._result(msg, key)

    # ---- commands -------------------------------------------------------------------------
    def execute(self, name: str, args: Any, who: dict[str, Any], client: str = "",
                timeout: float = 5.0) -> dict[str, Any]:  # fmt: skip
        """Run a command (jumboctl.hmi._commands) as ``who`` ({name, role, station, source});
        the ack {command, accepted, reason, move_id}; CommandError when refused."""
        return self.call(_cmd(name, args, who, client), timeout=timeout)  # type: ignore[no-any-return]

    async def aexecute(self, name: str, args: Any, who: dict[str, Any], client: str = "",
                       timeout: float = 5.0) -> dict[str, Any]:  # fmt: skip
        """`execute` from an event loop; an e-stop is also written to the board first."""
        if name == "estop":
            self.request_estop(f"e-stop ({who.get('source') or who.get('name')})")
        return await self.acall(_cmd(name, args, who, client), timeout=timeout)  # type: ignore[no-any-return]

    def request_estop(self, reason: str, source: str = "client") -> None:
        """E-stop: the board's word (never waits), then a frame for the record (best effort)."""
        self.board.request_estop(reason)
        with contextlib.suppress(CommandError):
            self._send({"op": "estop", "reason": reason, "source": source})

    def heartbeat(self, client: str, who: dict[str, Any] | None = None) -> None:
        """Refresh ``client``'s jogs (the dead-man) and its holder's presence (no answer)."""
        with contextlib.suppress(CommandError):
            self._send({"op": "heartbeat", "client": client, "who": who})

    def drop_client(self, client: str) -> None:
        """``client``'s session ended: the runtime stops its jogs (no answer)."""
        with contextlib.suppress(CommandError):
            self._send({"op": "drop", "client": client})

    def log_event(self, kind: str, source: str, text: str) -> None:
        """An event record in the runtime's status memory (no answer)."""
        with contextlib.suppress(CommandError):
            self._send({"op": "log", "kind": kind, "source": source, "text": text[:500]})

    def shutdown(self, source: str = "client", timeout: float = 10.0) -> None:
        """Ask the runtime to stop (it leaves the rig safe and closes its memory)."""
        with contextlib.suppress(CommandError):
            self.call({"op": "shutdown", "source": source}, key="ok", timeout=timeout)

    # ---- plans ------------------------------------------------------------------------------
    def prepare_plan(self, data: bytes, fmt: str, timeout: float = 120.0) -> dict[str, Any]:
        """Parse and prepare a plan in the worker process (blocking; PlanRefused)."""
        from jumboctl.runtime._plans import prepare_upload

        cfg = self._info["config"]
        q = self.snapshot_data.get("q_measured")
        if q is None:
            raise CommandError(503, "runtime: no measured joints yet")
        out: dict[str, Any] = self.plan_worker().call(
            prepare_upload, data, fmt, cfg["rig"], cfg["controller"], cfg["seed"], list(q),
            MAX_HOLES, timeout=timeout,
        )  # fmt: skip
        return out

    def plan_worker(self) -> Any:
        """The plan worker (jumboctl.runtime._plans.PlanWorker), started if there is none or
        the last one ended."""
        from jumboctl.runtime._plans import PlanWorker

        if self._worker is None or not self._worker.alive():
            if self._worker is not None:
                self._worker.close()
            cfg = self._info["config"]
            self._worker = PlanWorker(cfg["rig"], cfg["controller"])
        return self._worker

    def warm_worker(self) -> None:
        """Start the plan worker, which loads what it needs (the rig data set, the plan
        readers, IK and LKH) by itself, without waiting: the first upload then costs only its
        own work."""
        self.plan_worker()

    def install_plan(self, prepared: dict[str, Any], who: dict[str, Any],
                     timeout: float = 10.0) -> dict[str, Any]:  # fmt: skip
        """Send a prepared plan (from `prepare_plan`) to the runtime; its summary."""
        frame = {"op": "plan", "who": who, "plan": prepared["plan"],
                 "prepared": prepared["prepared"], "view": prepared["view"]}  # fmt: skip
        out: dict[str, Any] = self.call(frame, key="result", timeout=timeout, kind=b"P")
        self._plan_seq_seen = max(self._plan_seq_seen, int(out.get("plan_seq", 0)))
        return out

    def plan_view(self) -> dict[str, Any]:
        """The loaded plan's view (holes in the face and base frames), re-read on a new plan."""
        # an install's reply may come before the next snapshot names its plan_seq
        seq = max(int(self.snapshot_data.get("plan_seq", 0)), self._plan_seq_seen)
        if seq != self._plan_view[0]:
            try:
                d = load_json(self.run_dir / "plan_view.json")
                self._plan_view = (int(d["plan_seq"]), d["view"])
            except (OSError, ValueError, KeyError):
                return {"plan_id": None, "holes": [], "profile_face_m": [], "order": []}
        return self._plan_view[1]

    # ---- reads ------------------------------------------------------------------------------
    @property
    def snapshot(self) -> tuple[int, float, dict[str, Any], str]:
        """(seq, wall time, data, JSON text) of the newest status (parsed once per snapshot)."""
        seq = self.board.seq
        snap = self._snap
        if seq == snap[0]:
            return snap
        with self._snap_lock:
            seq, t_wall, raw = self.board.read()
            if seq != self._snap[0]:
                text = raw.decode("utf-8")
                self._snap = (seq, t_wall, json.loads(text)["data"], text)
            return self._snap

    @property
    def snapshot_data(self) -> dict[str, Any]:
        """The newest status data."""
        return self.snapshot[2]

    @property
    def seq(self) -> int:
        """Sequence number of the newest snapshot."""
        return self.board.seq

    @property
    def running(self) -> bool:
        """True while the runtime's loop runs, beats and answers on this connection."""
        c = self.board.counters()
        period = float(self._info["supervision_period_s"]) / float(self._info["speed"])
        fresh = time.time() - c["heartbeat"] < max(2.0, 20.0 * period)
        return self._lost is None and c["state"] == STATE_RUNNING and fresh

    def info(self) -> dict[str, Any]:
        """The rig's static description (runtime/_host.RuntimeHost.info)."""
        return dict(self._info)

    def mwd_index(self) -> dict[str, Any]:
        """The MWD of the round's drilled holes as the runtime's MWD thread wrote it
        (run_dir/mwd/index.json: round_id, plan_id, seq, holes: summaries with their file);
        an empty list before the first hole."""
        try:
            d = load_json(self.run_dir / "mwd" / "index.json")
        except (OSError, ValueError):
            return {"round_id": None, "plan_id": None, "seq": 0, "holes": []}
        return d if isinstance(d, dict) else {"round_id": None, "holes": []}

    def mwd_hole(self, hole_id: str) -> Any | None:
        """A drilled hole's MWD log (jumboctl.plan.mwd.HoleMwd) from its Parquet file; None
        for a hole not in `mwd_index` (files are looked up there, never built from the id)."""
        from jumboctl.plan.mwd import read_mwd_parquet

        for h in self.mwd_index().get("holes", []):
            if isinstance(h, dict) and h.get("hole_id") == hole_id:
                base = (self.run_dir / "mwd").resolve()
                p = (self.run_dir / str(h.get("file", ""))).resolve()
                if not p.is_relative_to(base):
                    return None
                return read_mwd_parquet(p)
        return None

    def diagnostics(self, last: int | None = None) -> dict[str, Any]:
        """Scan time and lateness over the last ``last`` ticks (s; default: up to 4096), ticks,
        overruns, the runtime's scheduling (read off the board)."""
        scan, late = self.board.ring(last)
        c = self.board.counters()

        def stats(v: np.ndarray) -> dict[str, float] | None:
            if v.size == 0:
                return None
            return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)),
                    "max": float(v.max()), "mean": float(v.mean())}  # fmt: skip

        data = self.snapshot_data
        rtb = data.get("runtime") or {}
        return {
            "ticks": c["ticks"], "window": int(scan.size), "overruns": c["overruns"],
            "period_s": self._info["supervision_period_s"] / self._info["speed"],
            "speed": self._info["speed"], "scan_s": stats(scan), "lateness_s": stats(late),
            "rig_time_s": c["t_rig"], "scheduling": rtb.get("scheduling", "?"),
            "runtime": rtb, "state": data.get("state"), "pid": c["pid"],
        }  # fmt: skip

    def read_log(self, limit: int = 100) -> list[dict[str, Any]]:
        """The newest ``limit`` events of the runtime's run that are on disk (a read-only
        connection to its status memory)."""
        from jumboctl.rig import MemoryReader

        db, run = self._info.get("db"), self._info.get("run_id")
        if not db or run is None or not os.path.exists(db):
            return []
        with MemoryReader(db) as rd:
            rows = rd.query("events", run=run, limit=limit, newest=True)
        return [{"t_s": r["t"], "kind": r["kind"], "source": r["source"], "text": r["text"]}
                for r in rows]  # fmt: skip

    def close(self) -> None:
        """Close the connection, the board and the worker (the runtime goes on)."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(OSError):
            self.sock.shutdown(socket.SHUT_RDWR)
        self.sock.close()
        self._reader.join(2.0)
        if self._worker is not None:  # a worker busy with a plan is not waited for: killed
            self._worker.close()
            self._worker = None
        with contextlib.suppress(Exception):
            self.board.close()


def _cmd(name: str, args: Any, who: dict[str, Any], client: str) -> dict[str, Any]:
    if hasattr(args, "model_dump"):
        args = args.model_dump()
    return {"op": "cmd", "name": name, "args": args, "who": who, "client": client}
