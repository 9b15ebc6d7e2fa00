"""Monte Carlo studies: N runs of a scenario with sampled parameters, stored as Parquet, resumable.

A study varies dotted keys (scenario keys such as ``controller.pid.kp``, joint keys such as
``joint.load.mass``, or ``t_oil``: the oil temperature in K, applied as in
jumboctl.tune._conditions.temperature_changes) with distributions written ``KEY=DIST(ARGS)``:

- ``uniform(a, b)``, ``loguniform(a, b)`` (0 < a < b), ``normal(mu, sd)``,
  ``triangular(a, mode, b)``; inverse-CDF sampling of seeded uniforms u ∈ (0, 1), drawn by
  numpy's PCG64 ('random') or a scrambled Latin hypercube (scipy.stats.qmc, 'lhs'). Run i's
  inputs depend only on (seed, sampler, N, the distributions), not on the executor.

Each run gives one row: ``run_id``, ``param.<key>`` (the sampled inputs), ``status`` ('ok',
'diverged', 'failed'), ``reason`` and ``metric.<name>`` (jumboctl.tune._objective.run_metrics:
rise, overshoot, settling, disturbance peak and recovery, ITAE, valve usage, saturation,
chattering, pump volume; NaN for a run that did not finish). The store is rewritten atomically
after each checkpoint block, with the study's identity in the Parquet metadata; ``resume``
reads it and runs only the run_ids it lacks (a store of another study is refused).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.tune._executor import auto_chunk, default_workers, map_chunked
from jumboctl.tune._objective import evaluate_run

#: Distributions and their number of arguments.
DISTRIBUTIONS = {"uniform": 2, "loguniform": 2, "normal": 2, "triangular": 3}
#: Metrics stored per run (NaN when the run did not finish).
MC_METRICS = (
    "rise_time",
    "overshoot_pct",
    "settling_time",
    "steady_state_error",
    "disturbance_peak",
    "disturbance_settling_time",
    "itae_step",
    "itae_dist",
    "iae_step_n",
    "iae_dist",
    "saturation_time",
    "chattering",
    "valve_usage",
    "pump_volume",
)
_META_KEY = b"jumboctl.study"
_DIST_RE = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*=\s*([a-z]+)\s*\(([^()]*)\)\s*$")


@dataclass(frozen=True)
class Dist:
    """A one-dimensional distribution (module docstring) given by name and arguments."""

    name: str
    args: tuple[float, ...]

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF at u ∈ (0, 1)."""
        a = self.args
        if self.name == "uniform":
            return a[0] + (a[1] - a[0]) * u
        if self.name == "loguniform":
            return a[0] * (a[1] / a[0]) ** u
        if self.name == "normal":
            from scipy.stats import norm

            return a[0] + a[1] * norm.ppf(np.clip(u, 1e-12, 1 - 1e-12))
        lo, mode, hi = a
        c = (mode - lo) / (hi - lo)
        left = lo + np.sqrt(u * (hi - lo) * (mode - lo))
        right = hi - np.sqrt((1.0 - u) * (hi - lo) * (hi - mode))
        return np.where(u < c, left, right)

    def text(self) -> str:
        """The distribution as written (canonical form)."""
        return f"{self.name}({', '.join(repr(x) for x in self.args)})"


def parse_vary(text: str) -> tuple[str, Dist]:
    """'KEY=DIST(ARGS)' -> (key, Dist); ParameterError naming the key and the allowed forms."""
    m = _DIST_RE.match(text)
    allowed = "KEY=uniform(a,b) | loguniform(a,b) | normal(mu,sd) | triangular(a,mode,b)"
    if m is None:
        raise ParameterError("vary", text, allowed)
    key, name, argtext = m.group(1), m.group(2), m.group(3)
    if name not in DISTRIBUTIONS:
        raise ParameterError(f"vary.{key}", name, ", ".join(DISTRIBUTIONS))
    try:
        args = tuple(float(x) for x in argtext.split(",")) if argtext.strip() else ()
    except ValueError:
        raise ParameterError(f"vary.{key}", argtext, allowed) from None
    if len(args) != DISTRIBUTIONS[name] or not all(math.isfinite(x) for x in args):
        raise ParameterError(f"vary.{key}", text, f"{name} takes {DISTRIBUTIONS[name]} numbers")
    ok = {
        "uniform": len(args) == 2 and args[0] < args[1],
        "loguniform": len(args) == 2 and 0 < args[0] < args[1],
        "normal": len(args) == 2 and args[1] > 0,
        "triangular": len(args) == 3 and args[0] <= args[1] <= args[2] and args[0] < args[2],
    }[name]
    if not ok:
        need = {
            "uniform": "a < b",
            "loguniform": "0 < a < b",
            "normal": "sd > 0",
            "triangular": "a <= mode <= b, a < b",
        }[name]
        raise ParameterError(f"vary.{key}", text, f"{name} with {need}")
    return key, Dist(name, args)


def sample_inputs(
    vary: Mapping[str, Dist], n: int, seed: int = 0, sampler: str = "random"
) -> dict[str, np.ndarray]:
    """{key: (n,) sampled values} (module docstring)."""
    if sampler not in ("random", "lhs"):
        raise ParameterError("sampler", sampler, "'random' or 'lhs'")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10_000_000:
        raise ParameterError("runs", n, "an integer 1..10000000")
    keys = list(vary)
    d = len(keys)
    if d == 0:
        return {}
    if sampler == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed)).random(n)
    else:
        u = np.random.default_rng(seed).random((n, d))
    u = np.clip(u, 1e-12, 1.0 - 1e-12)
    return {k: vary[k].ppf(u[:, j]) for j, k in enumerate(keys)}


def _mc_task(task: tuple[int, Any, dict[str, Any], str]) -> dict[str, Any]:
    run_id, scenario, point, controller = task
    out = evaluate_run(scenario, point, controller)
    row: dict[str, Any] = {"run_id": run_id, "status": out["status"], "reason": out["reason"]}
    for k in MC_METRICS:
        v = out["metrics"].get(k, math.nan)
        row[f"metric.{k}"] = float(v) if v is not None else math.nan
    return row


@dataclass
class MCResult:
    """Rows of a study (sorted by run_id), the rows run now, and the store path."""

    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    path: Path | None

    def column(self, name: str) -> np.ndarray:
        """One column as a float array (NaN where missing)."""
        return np.array([float(r.get(name, math.nan)) for r in self.rows])

    def status_counts(self) -> dict[str, int]:
        """Number of runs per status."""
        out: dict[str, int] = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out


def study_id(scenario: Any, vary: Mapping[str, Dist], n: int, seed: int, sampler: str,
             controller: str) -> str:  # fmt: skip
    """A hash of what determines every run's inputs (resume refuses a store of another study)."""
    ident = {
        "scenario": scenario.model_dump(mode="json"),
        "vary": {k: d.text() for k, d in vary.items()},
        "n": n,
        "seed": seed,
        "sampler": sampler,
        "controller": controller,
    }
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:16]


def read_store(path: Path) -> tuple[str | None, list[dict[str, Any]]]:
    """(study id, rows) of a Parquet store (ConfigFormatError naming the file if unreadable)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from jumboctl._io import read_bytes_capped

    data = read_bytes_capped(path)
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (pa.ArrowInvalid, OSError) as exc:
        raise ConfigFormatError(path, None, f"not a readable Parquet store ({exc})") from None
    meta = table.schema.metadata or {}
    sid = meta.get(_META_KEY)
    return (sid.decode() if sid is not None else None), table.to_pylist()


def write_store(path: Path, rows: Sequence[dict[str, Any]], sid: str) -> Path:
    """Write rows (one per run) to Parquet atomically, with the study id in the metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from jumboctl._io import atomic_write

    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    cols = {k: [r.get(k) for r in rows] for k in keys}
    table = pa.table(cols).replace_schema_metadata({_META_KEY: sid.encode()})
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda tmp: pq.write_table(table, tmp))


def montecarlo(
    scenario: Any,
    vary: Mapping[str, Dist] | Sequence[str],
    n: int,
    executor: Executor,
    controller: str = "fuzzy",
    seed: int = 0,
    sampler: str = "random",
    store: str | Path | None = None,
    resume: bool = False,
    chunk: int | None = None,
    workers: int | None = None,
    checkpoint: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
) -> MCResult:
    """Run the study (module docstring) on ``executor``; rows sorted by run_id.

    vary: {key: Dist} or strings 'KEY=DIST(ARGS)'. store: Parquet path written after each
    checkpoint block (default 4 chunks per worker); resume: skip the run_ids already in store.
    progress(done, total) is called after each chunk. stop_after: stop after that many new runs
    (the store then holds a partial study, as after an interruption; for tests and batching).
    """
    from jumboctl.sim._batch import configure

    if controller not in ("fuzzy", "pid"):
        raise ParameterError("controller", controller, "'fuzzy' or 'pid'")
    for key, v, low in (("chunk", chunk, 1), ("workers", workers, 1), ("checkpoint", checkpoint, 1),
                        ("runs", n, 1)):  # fmt: skip
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < low):
            raise ParameterError(key, v, f"an integer >= {low}")
    dists = dict(parse_vary(v) for v in vary) if not isinstance(vary, Mapping) else dict(vary)
    _, joint = configure(scenario, {})
    for key, d in dists.items():
        # names a bad key early, and a distribution whose median is outside the variable's
        # range (physically meaningless: most runs would fail); draws partly outside it run
        # and are kept as failed runs with the reason
        v = _probe_value(d)
        if key == "t_oil":
            if not 200.0 < v < 450.0:
                why = "oil temperatures around 200 .. 450 K (SI: kelvin; median outside)"
                raise ParameterError(f"vary.{key}", f"{d.name}{d.args}", why)
        else:
            configure(scenario, {key: v})
    samples = sample_inputs(dists, n, seed, sampler)
    sid = study_id(scenario, dists, n, seed, sampler, controller)
    path = Path(store) if store is not None else None
    done: dict[int, dict[str, Any]] = {}
    if path is not None and resume and path.exists():
        old_sid, old_rows = read_store(path)
        if old_sid != sid:
            raise ParameterError(
                "resume", str(path), "a store written by the same study (scenario, vary, runs, "
                "seed, sampler, controller)"
            )  # fmt: skip
        done = {int(r["run_id"]): r for r in old_rows}
    todo = [i for i in range(n) if i not in done]
    if stop_after is not None:
        todo = todo[: max(0, stop_after)]
    nw = workers or default_workers()
    size = chunk or min(256, auto_chunk(len(todo), nw))
    block = checkpoint or size * nw * 4
    rows = dict(done)
    ran = 0
    count = [len(done)]

    def tick(_start: int, res: list[dict[str, Any]]) -> None:
        count[0] += len(res)
        if progress is not None:
            progress(count[0], n)

    def inputs(i: int) -> dict[str, Any]:
        return {f"param.{k}": float(samples[k][i]) for k in dists}

    def point(i: int) -> dict[str, Any]:
        p: dict[str, Any] = {}
        for k in dists:
            v = float(samples[k][i])
            if k == "t_oil":
                p.update(_temperature(joint, v))
            else:
                p[k] = v
        return p

    for start in range(0, len(todo), block):
        ids = todo[start : start + block]
        tasks = [(i, scenario, point(i), controller) for i in ids]

        out = map_chunked(executor, _mc_task, tasks, size, on_chunk=tick)
        for r in out:
            rows[r["run_id"]] = {"run_id": r["run_id"], **inputs(r["run_id"]), **r}
        ran += len(out)
        if path is not None:
            write_store(path, [rows[i] for i in sorted(rows)], sid)
    return MCResult([rows[i] for i in sorted(rows)], ran, len(done), path)


def _temperature(joint: Any, t_oil: float) -> dict[str, float]:
    from jumboctl.tune._conditions import temperature_changes

    if not (math.isfinite(t_oil) and 200.0 < t_oil < 450.0):
        return {"joint.oil.t_ref": t_oil}  # rejected by the joint set: recorded as failed
    return temperature_changes(joint, t_oil)


def _probe_value(d: Dist) -> float:
    return float(d.ppf(np.array([0.5]))[0])

