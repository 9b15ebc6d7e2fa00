"""Command frames: limits checked on the header, malformed bodies refused, the door's bucket."""

from __future__ import annotations

import struct

import pytest

from jumboctl.runtime import _wire as wire


def test_a_frame_round_trips() -> None:
    f = wire.encode({"op": "cmd", "name": "reset", "args": {}})
    kind, n = wire.head(f)
    assert kind == b"C" and n == len(f) - wire.HEAD_SIZE
    assert wire.decode(f[wire.HEAD_SIZE :]) == {"op": "cmd", "name": "reset", "args": {}}


def test_limits_are_checked_on_the_header_before_any_body() -> None:
    with pytest.raises(wire.WireError, match="16384"):
        wire.head(struct.pack(">cI", b"C", wire.CMD_MAX + 1))
    assert wire.head(struct.pack(">cI", b"P", wire.CMD_MAX + 1))[1] == wire.CMD_MAX + 1
    with pytest.raises(wire.WireError, match="unknown frame kind"):
        wire.head(struct.pack(">cI", b"Z", 1))
    with pytest.raises(wire.WireError):
        wire.encode({"x": "y" * wire.CMD_MAX})


@pytest.mark.parametrize(
    "body", [b"[1, 2]", b"not json", b"\xff\xfe", b"[" * 100_000 + b"]" * 100_000]
)
def test_a_malformed_body_is_refused(body: bytes) -> None:
    with pytest.raises(wire.WireError):
        wire.decode(body)


def test_the_bucket_refills_at_its_rate() -> None:
    b = wire.Bucket(rate=10.0, burst=3.0)
    t0 = b.t
    assert [b.take(t0) for _ in range(4)] == [True, True, True, False]
    assert b.take(t0 + 0.15) and not b.take(t0 + 0.15)  # one token per 0.1 s
