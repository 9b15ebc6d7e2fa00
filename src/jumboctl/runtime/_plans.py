"""The plan worker: drill plans parsed, positioned, solved (IK) and sequenced (LKH-3) in a
process of their own; only the prepared plan crosses over to the runtime.

`prepare_upload` runs in the worker (`PlanWorker`: one spawned process at nice 10 and
SCHED_BATCH, owned by a client): it parses the bytes as a file named upload.<fmt> (safe XML, no
entities, no network; errors name the line), prepares the round exactly as `RoundRunner.prepare`
does (`jumboctl.plan.prepare_round`, from the rig's measured joints that the client read off the
status board), and returns JSON-able data: the plan (its JSON form), the `PreparedRound`, the
plan view and the validation findings. The runtime re-reads the plan from that JSON and checks
the prepared data against it, so a worker's output is input like any other. The worker is a
plain `multiprocessing` process on a pipe, not a ProcessPoolExecutor: a request that outlives
its timeout, and the client's close, kill it, and every wait is bounded (an executor's shutdown
joins threads that can hang when its worker is killed during start-up).
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


class PlanRefusedError(ValueError):
    """A plan that does not parse or that the rig cannot prepare (one line, no paths)."""


@functools.lru_cache(maxsize=4)
def _program(rig: str, controller: str | None) -> Any:
    """A rig program of the data set (the worker's; only its layout and limits are used)."""
    from jumboctl.rig import RigProgram, load_rig, with_controller

    rcfg, _ = load_rig(rig)
    if controller is not None:
        rcfg = with_controller(rcfg, controller)
    return RigProgram(rcfg)


def background() -> None:
    """The worker's scheduling (its first step): nice 10 and, on Linux, SCHED_BATCH, so that
    preparing a plan yields the CPU to the runtime, the HMI and the bus (sched(7))."""
    with contextlib.suppress(OSError, AttributeError):
        os.nice(10)
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))


def warm(rig: str, controller: str | None) -> None:
    """Load the worker's modules and the rig program of the data set (a warm-up)."""
    import jumboctl.plan  # noqa: F401

    _program(rig, controller)


class PlanWorker:
    """The plan worker process (module docstring): spawned at once, it lowers its priority,
    warms up (`warm`) and then runs one call at a time from its pipe. `call` is bounded by its
    timeout (TimeoutError: the worker is killed and the next call starts a new one); `close`
    kills it."""

    def __init__(self, rig: str, controller: str | None) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, rig, controller), daemon=True,
                                 name="jumboctl-plan-worker")  # fmt: skip
        self._proc.start()
        child.close()
        self._lock = threading.Lock()

    @property
    def pid(self) -> int | None:
        return self._proc.pid

    def alive(self) -> bool:
        return self._proc.is_alive()

    def call(self, fn: Callable[..., Any], *args: Any, timeout: float = 120.0) -> Any:
        """fn(*args) in the worker (fn and args picklable); its result or its exception."""
        t_end = time.monotonic() + timeout
        if not self._lock.acquire(timeout=timeout):
            raise TimeoutError(f"plan worker busy for {timeout:g} s")
        late = False
        try:
            if not self._proc.is_alive():
                raise RuntimeError("plan worker ended")
            self._conn.send((fn, args))
            while not self._conn.poll(min(0.5, max(0.0, t_end - time.monotonic()))):
                if time.monotonic() >= t_end:
                    late = True
                    break
                if not self._proc.is_alive():
                    raise RuntimeError("plan worker ended")
            if not late:
                ok, value = self._conn.recv()
        except (EOFError, ConnectionError):
            raise RuntimeError("plan worker ended") from None
        finally:
            self._lock.release()
        if late:
            self.close()  # its answer would come to the next call: end it
            raise TimeoutError(f"plan worker: no answer in {timeout:g} s")
        if ok:
            return value
        raise value

    def close(self) -> None:
        """Kill the worker (whatever it is doing) and wait for it, at most 5 s."""
        with contextlib.suppress(Exception):
            self._proc.kill()
            self._proc.join(5.0)
        with contextlib.suppress(Exception):
            self._conn.close()


def _serve(conn: Any, rig: str, controller: str | None) -> None:
    """The worker process's main: priority, warm-up, then calls until the pipe closes."""
    background()
    with contextlib.suppress(Exception):  # a failed warm-up fails the first call instead
        warm(rig, controller)
    while True:
        try:
            fn, args = conn.recv()
        except (EOFError, OSError):
            return
        try:
            out: tuple[bool, Any] = (True, fn(*args))
        except Exception as exc:  # the caller re-raises it
            out = (False, exc)
        try:
            conn.send(out)
        except Exception as exc:  # an unpicklable result: say so
            conn.send((False, RuntimeError(f"plan worker: {type(exc).__name__}: {exc}")))


def prepare_upload(
    data: bytes, fmt: str, rig: str, controller: str | None, seed: int, q_meas: list[float],
    max_holes: int,
) -> dict[str, Any]:  # fmt: skip
    """Parse and prepare an uploaded plan (module docstring); PlanRefusedError with the reason."""
    from jumboctl.errors import ConfigFormatError, ParameterError
    from jumboctl.plan import RoundSettings, load_plan, plan_json_text, prepare_round, validate_plan

    pg = _program(rig, controller)
    with tempfile.TemporaryDirectory(prefix="jumboctl-plan-") as tmp:
        path = Path(tmp) / f"upload.{fmt}"
        path.write_bytes(data)
        try:
            plan = load_plan(path)
            if len(plan.holes) > max_holes:
                raise ParameterError("plan.holes", len(plan.holes), f"at most {max_holes} holes")
            settings = RoundSettings(seed=seed, controller=controller or "fuzzy")
            rng = np.random.default_rng(settings.seed)  # as RoundRunner seeds its own
            prep = prepare_round(plan, settings, pg, rng, q_start=np.asarray(q_meas, float))
        except (ConfigFormatError, ParameterError, ValueError) as exc:
            raise PlanRefusedError(str(exc).replace(str(path.parent) + "/", "")) from None
    if not prep.order or len(prep.targets.index) == 0:
        raise PlanRefusedError(f"plan {plan.plan_id}: no hole the boom can reach")
    return {
        "plan": json.loads(plan_json_text(plan)),
        "prepared": prep.to_dict(),
        "view": view_of(plan, prep),
        "findings": [f.to_dict() for f in validate_plan(plan)],
        "holes": len(plan.holes),
        "plan_id": plan.plan_id,
    }


def view_of(plan: Any, prep: Any) -> dict[str, Any]:
    """The plan view of a prepared plan (as `plan_view` of a runner)."""
    from jumboctl.boom import BoomMount
    from jumboctl.boom._placement import tunnel_to_base

    T = tunnel_to_base(prep.estimated_pose, BoomMount.for_boom(prep.targets.boom))
    skipped = dict(prep.targets.skipped)
    return _view(plan, T, prep.q, skipped, prep.order)


def plan_view(plan: Any, rn: Any) -> dict[str, Any]:
    """The plan's holes in the face (tunnel) frame and in the boom base frame, the contour,
    the drilling order (JSON-able); from a prepared RoundRunner."""
    if plan is None or rn is None:
        return {"plan_id": None, "holes": [], "profile_face_m": [], "order": []}
    q = {h.hole_id: rn.targets_q(h.hole_id) for h in plan.holes}
    reach = {k: v for k, v in q.items() if v is not None}
    return _view(plan, np.asarray(rn.base_from_tunnel, float), reach, rn.skipped_ik, rn.order)


def _view(plan: Any, T: np.ndarray, q: dict[str, Any], skipped: dict[str, str],
          order: list[str]) -> dict[str, Any]:  # fmt: skip
    from jumboctl.boom._placement import transform_points

    holes = []
    for h in plan.holes:
        ok = h.hole_id in q
        holes.append({
            "hole_id": h.hole_id, "type": str(h.hole_type),
            "collar_face_m": [float(h.collar[1]), float(h.collar[2])],
            "collar_base_m": transform_points(T, h.collar).tolist(),
            "toe_base_m": transform_points(T, h.toe).tolist(),
            "reachable": ok, "reason": "" if ok else skipped.get(h.hole_id, ""),
        })  # fmt: skip
    prof = plan.profile
    contour = prof.outline(91) if prof is not None else np.zeros((0, 2))
    face_x = float(transform_points(T, plan.holes[0].collar)[0]) if holes else 0.0
    return clean({
        "plan_id": plan.plan_id, "holes": holes,
        "profile_face_m": np.asarray(contour).tolist(), "face_x_base_m": face_x,
        "order": list(order),
    })  # fmt: skip


def clean(obj: Any) -> Any:
    """JSON-safe copy: NaN/inf -> None, numpy scalars and arrays -> Python."""
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean(v) for v in obj]
    if isinstance(obj, float | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    return obj


def json_default(o: Any) -> Any:
    """json.dumps default: numpy values made plain, anything else its str."""
    if isinstance(o, np.ndarray | np.generic):
        return clean(o)
    return str(o)
