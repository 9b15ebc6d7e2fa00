"""The runtime's command socket: frames, their limits, and the door's rate limit.

A frame is one byte of kind, a 4-byte big-endian length and that many bytes of UTF-8 JSON (an
object). Kind ``C``: a command or a control message, at most `CMD_MAX` bytes; kind ``P``: a
prepared drill plan, at most `PLAN_MAX` bytes. A frame over its limit, of another kind, or not
a JSON object closes the connection after one error frame: the runtime never buffers more than
a frame's limit for a client, nor parses anything deeper than CPython's recursion limit (a
RecursionError is caught as malformed JSON).
"""

from __future__ import annotations

import json
import struct
import time
from typing import Any

CMD_MAX = 16 * 1024  # bytes of a command frame
PLAN_MAX = 2 * 1024 * 1024  # bytes of a prepared plan frame
_HEAD = struct.Struct(">cI")
HEAD_SIZE = _HEAD.size
LIMITS = {b"C": CMD_MAX, b"P": PLAN_MAX}


class WireError(ValueError):
    """A frame that breaks the protocol (the connection is closed)."""


def encode(obj: dict[str, Any], kind: bytes = b"C") -> bytes:
    """One frame of ``obj`` (WireError if it exceeds the kind's limit)."""
    body = json.dumps(obj, separators=(",", ":"), allow_nan=False, default=_default).encode()
    if len(body) > LIMITS[kind]:
        raise WireError(f"frame of {len(body)} bytes > {LIMITS[kind]} ({kind.decode()})")
    return _HEAD.pack(kind, len(body)) + body


def head(buf: bytes | bytearray) -> tuple[bytes, int]:
    """(kind, length) of a frame header; WireError for an unknown kind or an oversize length."""
    kind, n = _HEAD.unpack_from(buf)
    if kind not in LIMITS:
        raise WireError(f"unknown frame kind {kind!r}")
    if n > LIMITS[kind]:
        raise WireError(f"frame of {n} bytes > {LIMITS[kind]} ({kind.decode()})")
    return kind, n


def decode(body: bytes | bytearray) -> dict[str, Any]:
    """The JSON object of a frame body; WireError when it is not one."""
    try:
        obj = json.loads(body)
    except (ValueError, RecursionError):
        raise WireError("frame is not JSON (or nested too deeply)") from None
    if not isinstance(obj, dict):
        raise WireError("frame must be a JSON object")
    return obj


def _default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"{type(o).__name__} is not JSON")


class Bucket:
    """A token bucket: ``rate`` per second, at most ``burst`` at once (monotonic clock)."""

    def __init__(self, rate: float, burst: float) -> None:
        self.rate = rate
        self.burst = burst
        self.level = burst
        self.t = time.monotonic()

    def take(self, now: float | None = None) -> bool:
        """Take one token; False when the bucket is empty."""
        now = time.monotonic() if now is None else now
        self.level = min(self.burst, self.level + (now - self.t) * self.rate)
        self.t = now
        if self.level >= 1.0:
            self.level -= 1.0
            return True
        return False
