"""Plan files written by hand: the JSON form and the CSV form; `load_plan`/`save_plan` by suffix.

JSON form: the object of `DrillPlan.to_dict` ("format": "jumboctl-drillplan", "version": 1;
hole fields id, type, name, collar_m, toe_m, diameter_mm, order, lookout_deg, mwd).

CSV form (UTF-8): optional leading ``# key = value`` lines for the plan (plan_id, name,
round_length_m, profile_shape, profile_width_m, profile_height_m, profile_arch_radius_m), then
a header row with the columns

    id,type,collar_x_m,collar_y_m,collar_z_m,toe_x_m,toe_y_m,toe_z_m,diameter_mm[,order][,lookout_deg]

and one row per hole. Every error names the file and the line.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from jumboctl._io import atomic_write_text, check_count, json_from_text, read_text_capped
from jumboctl.errors import ConfigFormatError, ParameterError, PlanFormatError
from jumboctl.plan._model import _ID, MAX_HOLES, DrillPlan, Hole
from jumboctl.plan._profile import TunnelProfile

CSV_COLUMNS = (
    "id", "type", "collar_x_m", "collar_y_m", "collar_z_m", "toe_x_m", "toe_y_m", "toe_z_m",
    "diameter_mm", "order", "lookout_deg",
)  # fmt: skip
_REQUIRED = CSV_COLUMNS[:9]
_META_KEYS = (
    "plan_id", "name", "round_length_m", "profile_shape", "profile_width_m", "profile_height_m",
    "profile_arch_radius_m",
)  # fmt: skip


def _read_text(path: Path) -> str:
    try:
        return read_text_capped(path)
    except PlanFormatError:
        raise
    except ConfigFormatError as exc:
        raise PlanFormatError(path, exc.line, exc.problem) from exc


def _num(v: Any, where: str, path: Path, line: int | None) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float | str):
        raise PlanFormatError(path, line, f"{where}: {v!r} is not a number")
    try:
        x = float(v)
    except ValueError:
        raise PlanFormatError(path, line, f"{where}: {v!r} is not a number") from None
    if not math.isfinite(x):
        raise PlanFormatError(path, line, f"{where}: {v!r} is not a finite number")
    return x


def _profile_from(d: Any, path: Path, line: int | None) -> TunnelProfile | None:
    if d is None:
        return None
    if not isinstance(d, dict):
        raise PlanFormatError(path, line, "profile: an object {shape, width_m, height_m} expected")
    unknown = set(d) - {"shape", "width_m", "height_m", "arch_radius_m"}
    if unknown:
        raise PlanFormatError(path, line, f"profile: unknown keys {sorted(unknown)}")
    ar = d.get("arch_radius_m")
    try:
        return TunnelProfile(
            shape=str(d.get("shape", "horseshoe")),  # type: ignore[arg-type]
            width=_num(d.get("width_m"), "profile.width_m", path, line),
            height=_num(d.get("height_m"), "profile.height_m", path, line),
            arch_radius=None if ar is None else _num(ar, "profile.arch_radius_m", path, line),
        )
    except ParameterError as exc:
        raise PlanFormatError(path, line, str(exc)) from exc


# ------------------------------------------------------------------------------------ JSON


def plan_from_dict(data: Any, path: str | Path = "<dict>") -> DrillPlan:
    """DrillPlan from its JSON form; PlanFormatError naming the hole and field otherwise."""
    p = Path(path)
    if not isinstance(data, dict) or data.get("format") != "jumboctl-drillplan":
        raise PlanFormatError(p, None, "not a jumboctl drill plan (format 'jumboctl-drillplan')")
    if data.get("version") != 1:
        raise PlanFormatError(p, None, f"version {data.get('version')!r}; supported: 1")
    holes_in = data.get("holes")
    if not isinstance(holes_in, list):
        raise PlanFormatError(p, None, "holes: a list expected")
    holes = []
    for k, hd in enumerate(holes_in):
        where = f"holes[{k}]"
        if not isinstance(hd, dict):
            raise PlanFormatError(p, None, f"{where}: an object expected")
        try:
            coll = [_num(v, f"{where}.collar_m", p, None) for v in _list3(hd, "collar_m", where, p)]
            toe = [_num(v, f"{where}.toe_m", p, None) for v in _list3(hd, "toe_m", where, p)]
            lo = hd.get("lookout_deg")
            order = hd.get("order")
            if order is not None and (isinstance(order, bool) or not isinstance(order, int)):
                raise PlanFormatError(p, None, f"{where}.order: {order!r} is not an integer")
            holes.append(
                Hole(
                    hole_id=str(hd.get("id", "")),
                    hole_type=hd.get("type", "stoping"),
                    collar=coll,
                    toe=toe,
                    diameter=_num(hd.get("diameter_mm", 45.0), f"{where}.diameter_mm", p, None)
                    / 1000.0,
                    order=order,
                    lookout=None if lo is None else math.radians(_num(lo, where, p, None)),
                    name=str(hd.get("name", "")),
                    mwd=bool(hd.get("mwd", True)),
                )
            )
        except ParameterError as exc:
            raise PlanFormatError(p, None, f"{where}: {exc}") from exc
    try:
        return DrillPlan(
            holes=tuple(holes),
            plan_id=str(data.get("plan_id", "PLAN")),
            name=str(data.get("name", "")),
            comment=str(data.get("comment", "")),
            project=str(data.get("project", "")),
            work_order=str(data.get("work_order", "")),
            round_length=_num(data.get("round_length_m", 4.5), "round_length_m", p, None),
            profile=_profile_from(data.get("profile"), p, None),
            reference_point=data.get("reference_point_m", [0.0, 0.0, 0.0]),
            reference_direction=data.get("reference_direction", [1.0, 0.0, 0.0]),
        )
    except ParameterError as exc:
        raise PlanFormatError(p, None, str(exc)) from exc


def _list3(hd: dict[str, Any], key: str, where: str, p: Path) -> list[Any]:
    v = hd.get(key)
    if not isinstance(v, list) or len(v) != 3:
        raise PlanFormatError(p, None, f"{where}.{key}: 3 coordinates (m) expected, got {v!r}")
    return v


def read_json_plan(path: str | Path) -> DrillPlan:
    """Read a plan in the JSON form (size-capped)."""
    p = Path(path)
    text = _read_text(p)
    try:
        data = json_from_text(text, p)  # the input policy: nesting, overflow, NaN
    except ConfigFormatError as exc:
        raise PlanFormatError(p, exc.line, exc.problem) from exc
    return plan_from_dict(data, p)


def plan_json_text(plan: DrillPlan) -> str:
    """The JSON form's text."""
    from jumboctl._json import dump_json

    return dump_json(plan.to_dict(), indent=1) + "\n"


# ------------------------------------------------------------------------------------- CSV


def read_csv_plan(path: str | Path) -> DrillPlan:
    """Read a plan in the CSV form (module docstring); errors name the line."""
    p = Path(path)
    text = _read_text(p)
    try:  # before any row is parsed: a 64 MiB plan would otherwise fill memory with holes
        check_count(text.count("\n"), MAX_HOLES + 64, "lines (holes)", p)
    except ConfigFormatError as exc:
        raise PlanFormatError(p, None, exc.problem) from exc
    lines = text.splitlines()
    meta: dict[str, str] = {}
    k = 0
    while k < len(lines) and (lines[k].startswith("#") or not lines[k].strip()):
        body = lines[k].lstrip("#").strip()
        if body:
            if "=" not in body:
                raise PlanFormatError(p, k + 1, "comment line is not 'key = value'")
            key, _, val = body.partition("=")
            key = key.strip()
            if key not in _META_KEYS:
                raise PlanFormatError(
                    p, k + 1, f"unknown key {key!r}; known: {', '.join(_META_KEYS)}"
                )
            meta[key] = val.strip()
        k += 1
    if k >= len(lines):
        raise PlanFormatError(p, k, "no header row and no holes")
    header_line = k + 1
    reader = csv.reader(io.StringIO("\n".join(lines[k:])))
    header = [c.strip() for c in next(reader)]
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise PlanFormatError(p, header_line, f"header lacks columns {missing}")
    unknown = [c for c in header if c not in CSV_COLUMNS]
    if unknown:
        raise PlanFormatError(p, header_line, f"unknown columns {unknown}")
    col = {c: header.index(c) for c in header}
    holes = []
    for r, row in enumerate(reader, start=header_line + 1):
        if not row or not "".join(row).strip():
            continue
        if len(row) != len(header):
            raise PlanFormatError(p, r, f"{len(row)} fields, the header has {len(header)}")

        def f(name: str, row: list[str] = row, r: int = r) -> float:
            return _num(row[col[name]].strip(), name, p, r)

        def opt(name: str, row: list[str] = row) -> str | None:
            if name not in col:
                return None
            v = row[col[name]].strip()
            return v or None

        try:
            order_s = opt("order")
            lo_s = opt("lookout_deg")
            if order_s is not None and not order_s.isdigit():
                raise PlanFormatError(p, r, f"order: {order_s!r} is not an integer >= 0")
            holes.append(
                Hole(
                    hole_id=row[col["id"]].strip(),
                    hole_type=row[col["type"]].strip(),  # type: ignore[arg-type]
                    collar=[f("collar_x_m"), f("collar_y_m"), f("collar_z_m")],
                    toe=[f("toe_x_m"), f("toe_y_m"), f("toe_z_m")],
                    diameter=f("diameter_mm") / 1000.0,
                    order=None if order_s is None else int(order_s),
                    lookout=None if lo_s is None else math.radians(_num(lo_s, "lookout_deg", p, r)),
                )
            )
        except ParameterError as exc:
            raise PlanFormatError(p, r, str(exc)) from exc
    if not holes:
        raise PlanFormatError(p, header_line, "no hole rows")
    prof = None
    if "profile_shape" in meta:
        prof = _profile_from(
            {
                "shape": meta["profile_shape"],
                "width_m": meta.get("profile_width_m"),
                "height_m": meta.get("profile_height_m"),
                "arch_radius_m": meta.get("profile_arch_radius_m") or None,
            },
            p,
            None,
        )
    try:
        return DrillPlan(
            holes=tuple(holes),
            plan_id=meta.get("plan_id", p.stem if _ID.fullmatch(p.stem) else "PLAN"),
            name=meta.get("name", ""),
            round_length=_num(meta.get("round_length_m", "4.5"), "round_length_m", p, None),
            profile=prof,
        )
    except ParameterError as exc:
        raise PlanFormatError(p, None, str(exc)) from exc


def plan_csv_text(plan: DrillPlan) -> str:
    """The CSV form's text (metadata lines, header, one row per hole; full float precision)."""
    buf = io.StringIO()
    buf.write(f"# plan_id = {plan.plan_id}\n")
    if plan.name:
        buf.write(f"# name = {plan.name}\n")
    buf.write(f"# round_length_m = {plan.round_length!r}\n")
    if plan.profile is not None:
        pr = plan.profile
        buf.write(f"# profile_shape = {pr.shape}\n# profile_width_m = {pr.width!r}\n")
        buf.write(f"# profile_height_m = {pr.height!r}\n")
        if pr.arch_radius is not None:
            buf.write(f"# profile_arch_radius_m = {pr.arch_radius!r}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for h in plan.holes:
        w.writerow(
            [h.hole_id, h.hole_type, *(repr(float(v)) for v in h.collar),
             *(repr(float(v)) for v in h.toe), repr(h.diameter * 1000.0),
             "" if h.order is None else h.order,
             "" if h.lookout is None else repr(math.degrees(h.lookout))]
        )  # fmt: skip
    return buf.getvalue()


# ---------------------------------------------------------------------------- by file suffix

FORMATS = ("xml", "json", "csv")


def plan_format(path: str | Path, fmt: str | None = None) -> str:
    """'xml' | 'json' | 'csv' from ``fmt`` or the file suffix; ParameterError otherwise."""
    f = (fmt or Path(path).suffix.lstrip(".")).lower()
    if f in ("iredes", "drp"):
        f = "xml"
    if f not in FORMATS:
        raise ParameterError("format", f or str(path), "xml (IREDES) | json | csv")
    return f


def load_plan(path: str | Path, fmt: str | None = None) -> DrillPlan:
    """Read a plan: IREDES XML, JSON or CSV by suffix (or ``fmt``)."""
    f = plan_format(path, fmt)
    if f == "xml":
        from jumboctl.plan._iredes import read_iredes

        return read_iredes(path)
    if f == "json":
        return read_json_plan(path)
    return read_csv_plan(path)


def save_plan(plan: DrillPlan, path: str | Path, fmt: str | None = None) -> Path:
    """Write a plan atomically in the format of the suffix (or ``fmt``); returns the path."""
    f = plan_format(path, fmt)
    if f == "xml":
        from jumboctl._io import atomic_write_bytes
        from jumboctl.plan._iredes import iredes_bytes

        return atomic_write_bytes(path, iredes_bytes(plan))
    text = plan_json_text(plan) if f == "json" else plan_csv_text(plan)
    return atomic_write_text(path, text)
