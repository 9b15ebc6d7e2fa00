"""Loading of TOML parameter files and translation of validation errors.

Parameter files state their units in key names or comments; values inside are SI.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from jumboctl._io import check_depth, check_nesting, read_text_capped
from jumboctl.errors import ConfigFormatError, ParameterError

M = TypeVar("M", bound=BaseModel)
_AT_LINE = re.compile(r"\(at line (\d+), column \d+\)")


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a syntax error raises ConfigFormatError with file and line.

    The read is capped (jumboctl._io.read_text_capped: $JUMBOCTL_MAX_INPUT_BYTES, default 64 MiB),
    so /dev/zero or a huge file is refused with the limit instead of filling memory; brackets
    and tables nested deeper than jumboctl._io.MAX_NESTING are refused before and after parsing
    (tomllib recurses); a leading byte-order mark is dropped.
    """
    p = Path(path)
    text = read_text_capped(p)
    check_nesting(text, p)
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise ConfigFormatError(p, None, "nested too deeply; refused") from None
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)
        msg = getattr(exc, "msg", str(exc))
        m = _AT_LINE.search(str(exc))
        if line is None and m:  # Python 3.11's tomllib puts the position only in the message
            line = int(m.group(1))
            msg = str(exc)[: m.start()].strip()
        raise ConfigFormatError(p, line, f"TOML syntax error: {msg}") from exc
    check_depth(data, p)
    return data


def text_line_of_offset(data: bytes, offset: int) -> int:
    """1-based line number of byte `offset` in `data`."""
    return data.count(b"\n", 0, offset) + 1


def _allowed_from_error(err: dict[str, Any]) -> str:
    ctx = err.get("ctx") or {}
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        return "no such key (unknown keys are rejected)"
    bounds = []
    for k, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if k in ctx:
            bounds.append(f"{sym} {ctx[k]}")
    if bounds:
        return " and ".join(bounds)
    return str(err.get("msg", "invalid"))


def _field_bounds(model: type[BaseModel], loc: tuple[Any, ...]) -> str | None:
    """The declared range of the field at `loc` (walking nested models), e.g. '> 0.0 and <= 1.0'."""
    current: Any = model
    info = None
    for part in loc:
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return None
        info = current.model_fields.get(str(part))
        if info is None:
            return None
        current = info.annotation
    if info is None:
        return None
    bounds = []
    for meta in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            val = getattr(meta, attr, None)
            if val is not None:
                bounds.append(f"{sym} {val}")
    return " and ".join(bounds) if bounds else None


def parameter_error(
    model: type[BaseModel], exc: ValidationError, source: str | Path | None = None
) -> ParameterError:
    """The first error of `exc` as a ParameterError (key, value, allowed range)."""
    err = exc.errors()[0]
    inner = (err.get("ctx") or {}).get("error")
    loc = tuple(err.get("loc", ()))
    prefix = ".".join(str(x) for x in loc)
    if isinstance(inner, ParameterError):  # from a validator or a nested StrictModel
        key = inner.key
        if prefix and not (key == prefix or key.startswith(prefix + ".")):
            key = f"{prefix}.{key}"
        return ParameterError(key, inner.value, inner.allowed, source or inner.source)
    key = prefix or "<root>"
    if err.get("type") == "missing":
        bounds = _field_bounds(model, loc)
        need = f"a value is required ({bounds})" if bounds else "a value is required"
        return ParameterError(key, "<missing>", need, source)
    allowed = _allowed_from_error(err)
    if err.get("type") != "extra_forbidden":
        allowed = _field_bounds(model, loc) or allowed
    return ParameterError(key, err.get("input"), allowed, source)


def validate(model: type[M], data: dict[str, Any], source: str | Path | None = None) -> M:
    """Build a pydantic model; the first error becomes a ParameterError (key, value, allowed).

    `allowed` is the field's whole declared range where it has one, else pydantic's message.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise parameter_error(model, exc, source) from exc


class StrictModel(BaseModel):
    """Frozen parameter model that rejects unknown keys; direct construction with bad values
    raises ParameterError (key, value, allowed range) instead of pydantic's ValidationError."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise parameter_error(type(self), exc) from exc


def load_model(model: type[M], path: str | Path, table: str | None = None) -> M:
    """Load `path` (optionally one [table] of it) into `model`, validated."""
    data = load_toml(path)
    if table is not None:
        if table not in data:
            raise ConfigFormatError(path, None, f"missing table [{table}]")
        data = data[table]
    return validate(model, data, source=path)


def data_set_path(name_or_path: str | Path, folder: Path, key: str) -> Path:
    """A bundled data set by name (``folder``/NAME.toml) or a path; ParameterError naming
    ``key`` and the bundled names when a bare name is not one of them."""
    p = Path(name_or_path)
    if not p.suffix and not p.exists():
        p = folder / f"{name_or_path}.toml"
        if not p.exists():
            avail = ", ".join(sorted(x.stem for x in folder.glob("*.toml")))
            raise ParameterError(key, str(name_or_path), f"a TOML path or one of: {avail}")
    return p
