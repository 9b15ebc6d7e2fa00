"""Measure-while-drilling (MWD): the recorder, the per-hole log, Parquet and IREDES-style files.

Fields (`MWD_FIELDS`, fixed by the contract of issue 24; units in `UNITS`, SI): values as the
rig's SENSORS read them (the input image after scaling), depth from the drill-travel sensor
relative to the collar; ``phase`` is a small int (`PHASES`).

`MwdRecorder(hole_id, rate_hz=20)` keeps the samples offered to `sample` on a fixed grid of
1/rate_hz from the first one (a sample is taken at the first offer at or after each grid time,
so a 50 Hz supervision task gives 20 Hz on average); `finish` returns the `HoleMwd`.

Files
    Parquet, one file per hole (`write_mwd_parquet`, `read_mwd_parquet`): the columns of
    MWD_FIELDS, each with its unit in the field metadata (``unit``); the schema metadata
    ``jumboctl.mwd`` is JSON with the hole id, plan id, round id, the as-drilled end point
    (tunnel frame, m), status and reason.
    IREDES-style MWD log, one file per round (`write_mwd_iredes`, `read_mwd_iredes`); see
    `mwd_iredes_bytes` for what is IREDES and what is jumboctl's extension.

The side model (jumboctl.plan._drilling, a 0.25 s step) has no percussion, flushing or rotation
speed signal: `side_model_samples` evaluates its piecewise-constant trajectory on the
recorder's grid (depth linear within a step, the other values held) and leaves the fields it
does not model NaN.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from jumboctl.errors import ConfigFormatError, ParameterError, PlanFormatError

MWD_FIELDS = (
    "t_s", "depth_m", "penetration_rate_m_s", "feed_pressure_Pa", "percussion_pressure_Pa",
    "rotation_pressure_Pa", "flushing_pressure_Pa", "flushing_flow_m3_s",
    "rotation_speed_rad_s", "feed_force_N", "phase",
)  # fmt: skip
UNITS = {
    "t_s": "s", "depth_m": "m", "penetration_rate_m_s": "m/s", "feed_pressure_Pa": "Pa",
    "percussion_pressure_Pa": "Pa", "rotation_pressure_Pa": "Pa", "flushing_pressure_Pa": "Pa",
    "flushing_flow_m3_s": "m3/s", "rotation_speed_rad_s": "rad/s", "feed_force_N": "N",
    "phase": "1",
}  # fmt: skip
PHASES = (
    "idle", "collaring", "drilling", "anti-jam retract", "re-feed", "retract",
    "stuck-bit sequence", "stopped on fault",
)  # fmt: skip
META_KEY = b"jumboctl.mwd"
MIN_RATE_HZ = 10.0


class MwdRecorder:
    """The MWD samples of one hole at ``rate_hz`` (10 .. 1000 Hz; module docstring)."""

    def __init__(self, hole_id: str, rate_hz: float = 20.0) -> None:
        if not (isinstance(rate_hz, int | float) and MIN_RATE_HZ <= rate_hz <= 1000.0):
            raise ParameterError("mwd.rate_hz", rate_hz, f"{MIN_RATE_HZ:g} .. 1000 Hz")
        self.hole_id = str(hole_id)
        self.rate = float(rate_hz)
        self._period = 1.0 / self.rate
        self._due = -math.inf
        self._t0 = math.nan
        self._k = 0
        self._cols: dict[str, list[float]] = {f: [] for f in MWD_FIELDS}
        self.last: dict[str, float] | None = None

    @property
    def n(self) -> int:
        """Samples kept so far."""
        return len(self._cols["t_s"])

    def sample(self, t: float, values: Mapping[str, float]) -> bool:
        """Offer a sample at time ``t`` (s); kept (True) when a grid time has come, else
        dropped. Missing fields are NaN; ``t_s`` is ``t``; a ``t`` before the last kept
        sample is a ParameterError."""
        t = float(t)
        if not math.isfinite(t):
            raise ParameterError("mwd.t", t, "a finite time in s")
        if self.n and t < self._cols["t_s"][-1]:
            raise ParameterError("mwd.t", t, f">= the last sample's {self._cols['t_s'][-1]} s")
        if t < self._due - 1e-9 * max(1.0, abs(t)):
            return False
        if math.isnan(self._t0):
            self._t0 = t
        self._k = max(self._k + 1, math.floor((t - self._t0) / self._period + 1e-6) + 1)
        self._due = self._t0 + self._k * self._period
        row: dict[str, float] = {}
        for f in MWD_FIELDS:
            v = t if f == "t_s" else values.get(f, math.nan)
            v = float(v) if v is not None else math.nan
            self._cols[f].append(v)
            row[f] = v
        self.last = row
        return True

    def finish(
        self, end_point_tunnel_m: Any | None, status: str, reason: str | None = None
    ) -> HoleMwd:
        """The hole's log (the recorder can go on sampling; finish again for a newer one)."""
        cols = {f: np.asarray(v, dtype=float) for f, v in self._cols.items()}
        cols["phase"] = np.nan_to_num(cols["phase"], nan=0.0).astype(np.int8)
        return HoleMwd(self.hole_id, cols, _point(end_point_tunnel_m), str(status),
                       None if reason is None else str(reason), self.rate)  # fmt: skip


def _point(p: Any | None) -> np.ndarray | None:
    if p is None:
        return None
    a = np.asarray(p, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ParameterError("mwd.end_point", p, "3 finite coordinates (m) or None")
    return a


@dataclass
class HoleMwd:
    """The MWD log of one hole: columns (MWD_FIELDS -> arrays, UNITS), the as-drilled end
    point (tunnel frame, m; None when not drilled), status, reason, nominal rate (Hz)."""

    hole_id: str
    columns: dict[str, np.ndarray]
    end_point: np.ndarray | None
    status: str
    reason: str | None = None
    nominal_rate_hz: float = 20.0
    meta: dict[str, Any] = field(default_factory=dict)  # plan_id, round_id as read from a file

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.columns["t_s"])

    def rate_hz(self) -> float:
        """Mean sample rate (Hz): (n - 1) / (t_last - t_first); 0 below two samples."""
        t = self.columns["t_s"]
        if len(t) < 2 or t[-1] <= t[0]:
            return 0.0
        return float((len(t) - 1) / (t[-1] - t[0]))

    def summary(self) -> dict[str, Any]:
        """JSON-able: samples, rate, duration, depth, penetration and pressure figures."""
        c = self.columns
        drill = np.isin(c["phase"], (1, 2, 4))
        pr = c["penetration_rate_m_s"][drill]
        pr = pr[np.isfinite(pr)]

        def top(name: str) -> float | None:
            v = c[name][np.isfinite(c[name])]
            return float(v.max()) if len(v) else None

        d = c["depth_m"][np.isfinite(c["depth_m"])]
        return {
            "hole_id": self.hole_id, "status": self.status, "reason": self.reason,
            "samples": self.n, "rate_hz": round(self.rate_hz(), 3),
            "duration_s": float(c["t_s"][-1] - c["t_s"][0]) if self.n else 0.0,
            "depth_max_m": float(d.max()) if len(d) else None,
            "penetration_rate_mean_m_s": float(pr.mean()) if len(pr) else None,
            "feed_pressure_max_Pa": top("feed_pressure_Pa"),
            "percussion_pressure_max_Pa": top("percussion_pressure_Pa"),
            "rotation_pressure_max_Pa": top("rotation_pressure_Pa"),
            "end_point_m": None if self.end_point is None else self.end_point.tolist(),
        }  # fmt: skip


# ---- the side model ---------------------------------------------------------------------------
def side_model_columns(
    rows: np.ndarray, t_retract: float, *, rate_hz: float, feed_area: float,
    collar_depth: float, v_retract: float, t0: float = 0.0,
) -> dict[str, np.ndarray]:  # fmt: skip
    """The MWD_FIELDS columns on a 1/rate_hz grid from the side model's rows (t, depth, rate,
    p_feed, p_rot; jumboctl.plan._drilling.DrillResult.mwd) and its final retract (module
    docstring); t from ``t0`` at collaring. A row holds from the previous row's time to its
    own; its phase: anti-jam retract (rate < 0), collaring (starting above collar_depth),
    re-feed (feed pressure below the full one), else drilling; then the retract. What
    `MwdRecorder` keeps of `side_model_samples` (the same grid), computed at once."""
    rows = np.asarray(rows, dtype=float).reshape(-1, 5)
    dt = 1.0 / rate_hz
    t_drill = float(rows[-1, 0]) if len(rows) else 0.0
    depth_end = float(rows[-1, 1]) if len(rows) else 0.0
    n = math.floor((t_drill + t_retract) / dt + 1e-9) + 1
    t = np.arange(n) * dt
    depth = np.maximum(0.0, depth_end - v_retract * (t - t_drill))
    v = np.full(n, -v_retract)
    pf = np.zeros(n)
    pr = np.zeros(n)
    phase = np.full(n, 5, dtype=np.int8)
    if len(rows):
        t_start = np.concatenate([[0.0], rows[:-1, 0]])
        d_start = np.concatenate([[0.0], rows[:-1, 1]])
        ph = np.where(d_start < collar_depth, 1, 2)
        ph = np.where((ph == 2) & (rows[:, 3] < 0.99 * rows[:, 3].max()), 4, ph)
        ph = np.where(rows[:, 2] < 0, 3, ph)
        m = t <= t_drill
        i = np.minimum(np.searchsorted(rows[:, 0], t[m], side="left"), len(rows) - 1)
        span = rows[i, 0] - t_start[i]
        frac = np.where(span > 0, (t[m] - t_start[i]) / np.where(span > 0, span, 1.0), 1.0)
        depth[m] = d_start[i] + frac * (rows[i, 1] - d_start[i])
        v[m], pf[m], pr[m], phase[m] = rows[i, 2], rows[i, 3], rows[i, 4], ph[i]
    nan = np.full(n, np.nan)
    return {
        "t_s": t0 + t, "depth_m": depth, "penetration_rate_m_s": v, "feed_pressure_Pa": pf,
        "percussion_pressure_Pa": nan, "rotation_pressure_Pa": pr,
        "flushing_pressure_Pa": nan.copy(), "flushing_flow_m3_s": nan.copy(),
        "rotation_speed_rad_s": nan.copy(), "feed_force_N": pf * feed_area, "phase": phase,
    }  # fmt: skip


def side_model_samples(
    rows: np.ndarray, t_retract: float, *, rate_hz: float, feed_area: float,
    collar_depth: float, v_retract: float, t0: float = 0.0,
) -> Iterator[tuple[float, dict[str, float]]]:  # fmt: skip
    """(t, values) of `side_model_columns`, one sample at a time (as a sensor would give
    them to `MwdRecorder.sample`; the fields the side model has)."""
    c = side_model_columns(rows, t_retract, rate_hz=rate_hz, feed_area=feed_area,
                           collar_depth=collar_depth, v_retract=v_retract, t0=t0)  # fmt: skip
    keys = ("depth_m", "penetration_rate_m_s", "feed_pressure_Pa", "rotation_pressure_Pa",
            "feed_force_N")  # fmt: skip
    for k in range(len(c["t_s"])):
        row: dict[str, float] = {f: float(c[f][k]) for f in keys}
        row["phase"] = int(c["phase"][k])
        yield float(c["t_s"][k]), row


# ---- Parquet ----------------------------------------------------------------------------------
_SAFE = re.compile(r"[^A-Za-z0-9._-]")


def hole_file_name(hole_id: str, taken: set[str] | None = None) -> str:
    """A file name for a hole's Parquet file (characters outside [A-Za-z0-9._-] -> '_';
    a name already in ``taken`` gets a numeric suffix)."""
    base = "hole_" + (_SAFE.sub("_", hole_id)[:80] or "_")
    name, k = f"{base}.parquet", 1
    while taken is not None and name in taken:
        k += 1
        name = f"{base}~{k}.parquet"
    if taken is not None:
        taken.add(name)
    return name


def mwd_table(hole: HoleMwd, plan_id: str = "", round_id: str = "") -> Any:
    """The hole as a pyarrow Table (units in the field metadata, the hole in the schema's)."""
    import pyarrow as pa

    fields, arrays = [], []
    for f in MWD_FIELDS:
        typ = pa.int8() if f == "phase" else pa.float64()
        fields.append(pa.field(f, typ, metadata={b"unit": UNITS[f].encode()}))
        arrays.append(pa.array(hole.columns[f], type=typ))
    meta = {
        "hole_id": hole.hole_id, "plan_id": plan_id, "round_id": round_id,
        "end_point_tunnel_m": None if hole.end_point is None else hole.end_point.tolist(),
        "status": hole.status, "reason": hole.reason, "rate_hz": hole.nominal_rate_hz,
        "fields": list(MWD_FIELDS), "phases": list(PHASES),
    }  # fmt: skip
    schema = pa.schema(fields, metadata={META_KEY: json.dumps(meta).encode()})
    return pa.Table.from_arrays(arrays, schema=schema)


def write_mwd_parquet(
    holes: Iterable[HoleMwd], directory: str | Path, *, plan_id: str = "", round_id: str = ""
) -> dict[str, Path]:
    """One Parquet file per hole into ``directory``; {hole id: path}."""
    import pyarrow.parquet as pq

    from jumboctl._io import atomic_write

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    taken: set[str] = set()
    for h in holes:
        t = mwd_table(h, plan_id, round_id)
        p = d / hole_file_name(h.hole_id, taken)
        atomic_write(p, lambda tmp, t=t: pq.write_table(t, tmp))
        out[h.hole_id] = p
    return out


def read_mwd_parquet(path: str | Path, limit: int | None = None) -> HoleMwd:
    """A hole's MWD from its Parquet file (size-capped as every input, jumboctl._io);
    ConfigFormatError naming the file and the problem."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from jumboctl._io import read_bytes_capped

    p = Path(path)
    data = read_bytes_capped(p, limit)
    try:
        t = pq.read_table(pa.BufferReader(data))
    except (OSError, pa.ArrowException) as exc:
        raise ConfigFormatError(p, None, f"not a readable Parquet file: {exc}") from None
    raw = (t.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise ConfigFormatError(p, None, "no jumboctl.mwd schema metadata (not an MWD file)")
    try:
        meta = json.loads(raw)
        hole_id = str(meta["hole_id"])
    except (ValueError, KeyError, TypeError):
        raise ConfigFormatError(p, None, "jumboctl.mwd metadata: JSON with hole_id") from None
    cols: dict[str, np.ndarray] = {}
    for f in MWD_FIELDS:
        if f not in t.column_names:
            raise ConfigFormatError(p, None, f"missing column {f!r}")
        unit = (t.schema.field(f).metadata or {}).get(b"unit", b"").decode()
        if unit != UNITS[f]:
            raise ConfigFormatError(p, None, f"column {f!r}: unit {unit!r}, expected {UNITS[f]!r}")
        a = t.column(f).to_numpy(zero_copy_only=False)
        cols[f] = a.astype(np.int8) if f == "phase" else a.astype(float)
    try:
        end = _point(meta.get("end_point_tunnel_m"))
    except ParameterError:
        raise ConfigFormatError(p, None, "end_point_tunnel_m: 3 finite numbers or null") from None
    return HoleMwd(hole_id, cols, end, str(meta.get("status", "")), meta.get("reason"),
                   float(meta.get("rate_hz", 20.0)),
                   {"plan_id": meta.get("plan_id", ""), "round_id": meta.get("round_id", "")})


# ---- IREDES-style MWD log ---------------------------------------------------------------------
#: MWD_FIELDS -> (IREDES parameter name ``Full``, short code, unit written, SI per unit written,
#: IREDES (True) or jumboctl's own name (False)); the names of the DRMWD example of
#: jumbo_domain.md §2.2 where it has one.
IREDES_PARAMS: dict[str, tuple[str, str, str, float, bool]] = {
    "depth_m": ("LengthTag", "LT", "m", 1.0, True),
    "penetration_rate_m_s": ("PenetrRate", "PR", "m/min", 1.0 / 60.0, True),
    "percussion_pressure_Pa": ("PercPressure", "PP", "Bar", 1e5, True),
    "feed_pressure_Pa": ("FeedPressure", "FP", "Bar", 1e5, True),
    "rotation_pressure_Pa": ("RotPressure", "RP", "Bar", 1e5, True),
    "flushing_pressure_Pa": ("FlushPressure", "FLP", "Bar", 1e5, True),
    "flushing_flow_m3_s": ("FlushFlow", "FLF", "l/min", 1e-3 / 60.0, False),
    "rotation_speed_rad_s": ("RotSpeed", "RS", "rpm", 2.0 * math.pi / 60.0, False),
    "feed_force_N": ("FeedForce", "FF", "kN", 1e3, False),
    "phase": ("DrillPhase", "PH", "1", 1.0, False),
}
_FULL = {v[0].lower(): k for k, v in IREDES_PARAMS.items()}
#: units a reader accepts -> SI factor (case-insensitive)
_UNIT_SI = {
    "m": 1.0, "mm": 1e-3, "cm": 1e-2, "m/min": 1 / 60.0, "m/s": 1.0, "mm/s": 1e-3,
    "cm/min": 1e-2 / 60, "bar": 1e5, "pa": 1.0, "kpa": 1e3, "mpa": 1e6, "psi": 6894.757293168,
    "rpm": 2 * math.pi / 60, "rad/s": 1.0, "l/min": 1e-3 / 60, "m3/s": 1.0, "n": 1.0,
    "kn": 1e3, "1": 1.0, "": 1.0,
}  # fmt: skip


@dataclass
class MwdLog:
    """An MWD log as read from an IREDES-style file: plan id, report (round) id, holes."""

    plan_id: str
    report_id: str
    holes: list[HoleMwd]
    warnings: list[str] = field(default_factory=list)


def _iso(t: datetime) -> str:
    return t.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")


def mwd_iredes_bytes(
    holes: Sequence[HoleMwd], plan: Any, *, round_id: str = "", origin: datetime | None = None
) -> bytes:
    """An IREDES-style MWD log of a round as UTF-8 XML bytes (CRC-32 in IR:ChkSum).

    IREDES (jumbo_domain.md §2.1-2.2; the DRMWD element names as the public files and parsers
    cited there use them, not validated against an XSD): the root ``DRMWD`` in the DrillRig
    namespace with IRVersion / IRDownwCompat / DRMWDVersion, IR:GenHead, IR:ReportId,
    IR:StartLogTime, IR:EndLogTime, IR:PlanIdRef, IR:GenTrailer{FileCloseDate, ChkSum}; per
    hole MWDholeId and CompactMWDdata{MWDparams{Parameter@Unit@Full = code}*, Sample{TiStamp,
    Val}*} (Val: the values space-separated in the order of the parameters), with the
    parameter names LengthTag, PenetrRate, PercPressure, FeedPressure, RotPressure,
    FlushPressure (units m, m/min, Bar) and the as-drilled end point as EndPoint{IR:PointX,Y,Z}
    (the DRPPlan Hole's element; file axes of jumboctl.plan._iredes).
    jumboctl's extension (namespace `JC_NS`): a DRMWD file holds one hole; ours holds the
    round: one ``jc:MWDhole`` per hole wrapping MWDholeId, EndPoint, jc:HoleStatus,
    jc:HoleComment and CompactMWDdata; jc:RoundId and jc:TimeOrigin (TiStamp = TimeOrigin +
    t_s) in the header; the parameters FlushFlow (l/min), RotSpeed (rpm), FeedForce (kN) and
    DrillPhase (`PHASES` index), our names. NaN values are written as ``NaN``;
    values with 10 significant digits.
    """
    from lxml import etree

    from jumboctl.plan._iredes import (
        _CHK,
        DR_NS,
        IR_NS,
        IR_VERSION,
        JC_NS,
        NSMAP,
        _sub,
        plan_to_file,
    )

    t_origin = origin or datetime.now(UTC).replace(microsecond=0)
    t_min = min((float(h.columns["t_s"][0]) for h in holes if h.n), default=0.0)
    t_max = max((float(h.columns["t_s"][-1]) for h in holes if h.n), default=0.0)
    when = _iso(datetime.now(UTC))
    root = etree.Element(f"{{{DR_NS}}}DRMWD", nsmap=NSMAP)
    for k in ("IRVersion", "IRDownwCompat", "DRMWDVersion"):
        root.set(k, IR_VERSION)
    head = _sub(root, IR_NS, "GenHead")
    _sub(head, IR_NS, "FileCreateDate", when[:19])
    _sub(head, IR_NS, "IRversion", IR_VERSION).set("DownwCompat", IR_VERSION)
    _sub(root, IR_NS, "ReportId", round_id or plan.plan_id)
    _sub(root, IR_NS, "StartLogTime", _iso(t_origin + timedelta(seconds=t_min)))
    _sub(root, IR_NS, "EndLogTime", _iso(t_origin + timedelta(seconds=t_max)))
    _sub(root, IR_NS, "PlanIdRef", plan.plan_id)
    _sub(root, JC_NS, "RoundId", round_id)
    _sub(root, JC_NS, "TimeOrigin", _iso(t_origin))
    fields = [f for f in MWD_FIELDS if f in IREDES_PARAMS]
    for h in holes:
        he = _sub(root, JC_NS, "MWDhole")
        _sub(he, DR_NS, "MWDholeId", h.hole_id)
        if h.end_point is not None:
            ep = _sub(he, DR_NS, "EndPoint")
            for name, v in zip(("PointX", "PointY", "PointZ"), plan_to_file(h.end_point),
                               strict=True):  # fmt: skip
                _sub(ep, IR_NS, name, repr(float(v)))
        _sub(he, JC_NS, "HoleStatus", h.status)
        if h.reason:
            _sub(he, JC_NS, "HoleComment", h.reason)
        data = _sub(he, DR_NS, "CompactMWDdata")
        params = _sub(data, DR_NS, "MWDparams")
        for f in fields:
            full, code, unit, _, _ = IREDES_PARAMS[f]
            pe = _sub(params, DR_NS, "Parameter", code)
            pe.set("Unit", unit)
            pe.set("Full", full)
        _sub(data, JC_NS, _MARK)  # the samples go here (`_sample_lines`, as text: fast)
    tr = _sub(root, IR_NS, "GenTrailer")
    _sub(tr, IR_NS, "FileCloseDate", when[:19])
    _sub(tr, IR_NS, "ChkSum", "0")
    out = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    parts = out.split(f"<jc:{_MARK}/>".encode())
    assert len(parts) == len(holes) + 1
    chunks = [parts[0]]
    for h, rest in zip(holes, parts[1:], strict=True):
        chunks.append(_sample_lines(h, fields, t_origin).encode())
        chunks.append(rest)
    out = b"".join(chunks)
    import zlib

    crc = zlib.crc32(out) & 0xFFFFFFFF
    m = _CHK.search(out)
    assert m is not None
    return out[: m.start(2)] + str(crc).encode() + out[m.end(2) :]


_MARK = "SamplesGoHere"


def _sample_lines(h: HoleMwd, fields: list[str], origin: datetime) -> str:
    """The hole's Sample elements as XML text (numbers and ISO times only: nothing to escape);
    values with 10 significant digits, NaN as ``NaN``."""
    scaled = np.column_stack([np.asarray(h.columns[f], dtype=float) / IREDES_PARAMS[f][3]
                              for f in fields])  # fmt: skip
    fmt = " ".join(["%.10g"] * len(fields))
    base = origin.astimezone(UTC).replace(tzinfo=None)
    out = []
    for t, row in zip(h.columns["t_s"].tolist(), scaled.tolist(), strict=True):
        ts = (base + timedelta(seconds=t)).isoformat(timespec="microseconds")
        out.append(f"<Sample><TiStamp>{ts}</TiStamp><Val>{fmt % tuple(row)}</Val></Sample>")
    text = "\n      ".join(out).replace("nan", "NaN")
    return text + "\n    " if out else ""


def write_mwd_iredes(
    holes: Sequence[HoleMwd], path: str | Path, plan: Any, *, round_id: str = "",
    origin: datetime | None = None,
) -> Path:  # fmt: skip
    """The round's IREDES-style MWD log (`mwd_iredes_bytes`) to ``path``."""
    from jumboctl._io import atomic_write_bytes

    return Path(atomic_write_bytes(path, mwd_iredes_bytes(holes, plan, round_id=round_id,
                                                          origin=origin)))  # fmt: skip


def _parse_time(s: str) -> datetime | None:
    s = s.strip()
    if s.endswith("Z"):
        s = s[:-1] + "+00:00"
    try:
        t = datetime.fromisoformat(s)
    except ValueError:
        return None
    return t if t.tzinfo else t.replace(tzinfo=UTC)


def read_mwd_iredes(path: str | Path, limit: int | None = None) -> MwdLog:
    """Read an MWD log: ours (one jc:MWDhole per hole) or a standard one-hole DRMWD file
    (MWDholeId and CompactMWDdata under the root). Parameters are matched by their ``Full``
    name (unknown ones are listed in the warnings and skipped) and converted to SI by their
    Unit; t_s = TiStamp - jc:TimeOrigin (else the hole's first TiStamp). Safe as
    jumboctl.plan._iredes (no DTD, no entities, no network); malformed input raises
    PlanFormatError naming the file, the line and the problem."""
    from jumboctl._io import check_count, read_bytes_capped
    from jumboctl.plan._iredes import DR_NS, JC_NS, _children, _parse, _Reader

    p = Path(path)
    try:
        data = read_bytes_capped(p, limit)
    except ConfigFormatError as exc:
        raise PlanFormatError(p, exc.line, exc.problem) from exc
    if b"<!DOCTYPE" in data[:4096] or b"<!ENTITY" in data:
        line = data[: max(data.find(b"<!DOCTYPE"), data.find(b"<!ENTITY"), 0)].count(b"\n") + 1
        raise PlanFormatError(p, line, "DOCTYPE / entity declarations are not allowed (refused)")
    try:
        check_count(data.count(b"<"), 20_000_000, "XML tags", p)
    except ConfigFormatError as exc:
        raise PlanFormatError(p, None, exc.problem) from exc
    root = _parse(data, p)
    rd = _Reader(p)
    qn = root.tag.split("}")[-1]
    if qn != "DRMWD":
        raise rd.fail(root, f"root element {qn!r}: an MWD log is DRMWD")
    plan_id = rd.text(root, DR_NS, "PlanIdRef", default="")
    report_id = rd.text(root, DR_NS, "ReportId", default="")
    origin = None
    for c in root:
        if isinstance(c.tag, str) and c.tag == f"{{{JC_NS}}}TimeOrigin":
            origin = _parse_time(c.text or "")
            if origin is None:
                raise rd.fail(c, f"{(c.text or '').strip()!r} is not an ISO date-time")
    blocks = [c for c in root if isinstance(c.tag, str) and c.tag == f"{{{JC_NS}}}MWDhole"]
    if not blocks:
        if not _children(root, "MWDholeId"):
            raise rd.fail(root, "missing MWDholeId (or jc:MWDhole)")
        blocks = [root]
    holes = [_read_mwd_hole(b, rd, origin) for b in blocks]
    for h in holes:
        h.meta = {"plan_id": plan_id, "round_id": report_id}
    return MwdLog(plan_id, report_id, holes, rd.warnings)


def _val_of(s: Any) -> Any:
    """The Val child of a Sample (for an error's line)."""
    vals = [e for e in s if isinstance(e.tag, str) and e.tag.rsplit("}", 1)[-1] in ("Val", "val")]
    return vals[0]


def _read_mwd_hole(el: Any, rd: Any, origin: datetime | None) -> HoleMwd:
    from jumboctl.plan._iredes import DR_NS, JC_NS, _children

    hid = rd.text(el, DR_NS, "MWDholeId")
    if not hid:
        raise rd.fail(rd.child(el, DR_NS, "MWDholeId"), "empty MWDholeId")
    ep = rd.child(el, DR_NS, "EndPoint", required=False)
    end = None if ep is None else rd.point(ep)
    status, reason = "drilled", None
    for c in el:
        if isinstance(c.tag, str) and c.tag == f"{{{JC_NS}}}HoleStatus":
            status = (c.text or "").strip()
        if isinstance(c.tag, str) and c.tag == f"{{{JC_NS}}}HoleComment":
            reason = (c.text or "").strip()
    data = rd.child(el, DR_NS, "CompactMWDdata")
    params = rd.child(data, DR_NS, "MWDparams")
    cols: list[tuple[str | None, float]] = []
    for pe in _children(params, "Parameter"):
        full = (pe.get("Full") or (pe.text or "")).strip()
        unit = (pe.get("Unit") or "").strip()
        f = _FULL.get(full.lower())
        if f is None:
            rd.warnings.append(f"line {pe.sourceline}: parameter {full!r} ({unit}) not read")
            cols.append((None, 1.0))
            continue
        si = _UNIT_SI.get(unit.lower())
        if si is None:
            raise rd.fail(pe, f"unit {unit!r} of {full}: one of {', '.join(sorted(_UNIT_SI))}")
        cols.append((f, si))
    if not cols:
        raise rd.fail(params, "no Parameter")
    k = len(cols)
    times: list[float] = []
    rows: list[list[str]] = []
    t_first: datetime | None = None
    extra = 0
    for s in data:
        if not (isinstance(s.tag, str) and s.tag.rsplit("}", 1)[-1] == "Sample"):
            continue
        ts_el = val = None
        for e in s:
            if isinstance(e.tag, str):
                name = e.tag.rsplit("}", 1)[-1]
                if name == "TiStamp":
                    ts_el = e
                elif name in ("Val", "val"):
                    if val is not None:
                        raise rd.fail(e, "one Val expected in a Sample")
                    val = e
        if ts_el is None:
            raise rd.fail(s, "missing TiStamp")
        if val is None:
            raise rd.fail(s, "one Val expected in a Sample")
        t = _parse_time(ts_el.text or "")
        if t is None:
            raise rd.fail(ts_el, f"{(ts_el.text or '').strip()!r} is not an ISO date-time")
        if t_first is None:
            t_first = t
        base = origin if origin is not None else t_first
        times.append((t - base).total_seconds())
        parts = (val.text or "").split()
        if len(parts) < k:
            raise rd.fail(val, f"{len(parts)} values for {k} parameters")
        if len(parts) > k:
            extra += 1
            if extra == 1:
                rd.warnings.append(f"line {val.sourceline}: {len(parts) - k} extra values "
                                   "(and in every later such sample; not read)")  # fmt: skip
            parts = parts[:k]
        rows.append(parts)
    try:
        a = np.array(rows, dtype=float).reshape(len(rows), k)
    except ValueError:
        a = None
    if a is None or np.any(np.isinf(a)):  # find the sample and the value for the message
        for s, parts in zip([x for x in data if isinstance(x.tag, str)
                             and x.tag.endswith("Sample")], rows, strict=False):  # fmt: skip
            for txt in parts:
                try:
                    v = float(txt)
                except ValueError:
                    raise rd.fail(_val_of(s), f"{txt!r} is not a number") from None
                if math.isinf(v):
                    raise rd.fail(_val_of(s), f"{txt!r} is not a finite number")
    assert a is not None
    c = {f: np.full(len(rows), np.nan) for f in MWD_FIELDS}
    c["t_s"] = np.asarray(times, dtype=float)
    for j, (f, si) in enumerate(cols):
        if f is not None:
            c[f] = a[:, j] * si
    c["phase"] = np.nan_to_num(c["phase"], nan=0.0).astype(np.int8)
    if len(c["t_s"]) > 1 and np.any(np.diff(c["t_s"]) < 0):
        raise rd.fail(data, "TiStamp goes back in time")
    rate = 0.0 if len(c["t_s"]) < 2 else (len(c["t_s"]) - 1) / max(1e-9, np.ptp(c["t_s"]))
    return HoleMwd(hid, c, end, status, reason, float(rate))
