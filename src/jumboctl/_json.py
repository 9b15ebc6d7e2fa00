"""Strict JSON output shared by the CLI and the report writers."""

from __future__ import annotations

import json
import math
from typing import Any


def json_safe(obj: Any) -> Any:
    """Replace NaN / +-inf by None (JSON null) anywhere in dicts, lists and tuples."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj


def dump_json(obj: Any, indent: int | None = None) -> str:
    """Strict JSON text of `obj` (non-finite floats become null; never the token NaN)."""
    return json.dumps(json_safe(obj), indent=indent, allow_nan=False)


def os_error_text(exc: OSError) -> str:
    """'PATH: cannot access file: REASON' for a file-system error (no errno noise);
    'PATH: refused: REASON' for the output policy's refusals (an input as output, a symbolic
    link, a device or a suffix that does not match: EEXIST, ELOOP, EINVAL)."""
    import errno
    import os

    if exc.filename is None:
        return str(exc)
    ours = exc.errno is not None and exc.strerror and exc.strerror != os.strerror(exc.errno)
    if ours and exc.errno in (errno.EEXIST, errno.ELOOP, errno.EINVAL):
        return f"{exc.filename}: refused: {exc.strerror}"
    return f"{exc.filename}: cannot access file: {exc.strerror or exc}"
