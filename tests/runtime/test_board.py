"""The status board: the sequence lock, the e-stop word, the scan ring, refusals."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np
import pytest

from jumboctl.runtime import BoardError, StatusBoard
from jumboctl.runtime._board import RING, TEXT_MAX


def test_a_snapshot_reads_back_whole(tmp_path: Path) -> None:
    w = StatusBoard.create(tmp_path / "board")
    r = StatusBoard.attach(tmp_path / "board")
    assert r.seq == 0
    w.publish(b'{"a": 1}', 123.5)
    assert r.read() == (1, 123.5, b'{"a": 1}')
    w.publish(b"x" * 1000, 124.0)
    seq, t, text = r.read()
    assert (seq, t, text) == (2, 124.0, b"x" * 1000)
    with pytest.raises(ValueError, match="bytes"):
        w.publish(b"y" * (TEXT_MAX + 1), 0.0)
    r.close()
    w.close()


def _writer(path: str, n: int) -> None:
    w = StatusBoard.attach(path)
    for k in range(n):
        body = (str(k) * (1 + k % 5000)).encode()
        w.publish(body + hashlib.sha256(body).hexdigest().encode(), float(k))
        if k % 10 == 0:
            time.sleep(1e-4)  # the runtime publishes once per tick at most
    w.close()


def test_a_reader_never_sees_a_torn_snapshot(tmp_path: Path) -> None:
    """A writer in another process publishes texts whose last 64 bytes are the SHA-256 of
    the rest, of changing lengths; every text a reader gets must check."""
    import multiprocessing as mp

    StatusBoard.create(tmp_path / "board").close()
    r = StatusBoard.attach(tmp_path / "board")
    p = mp.get_context("fork").Process(target=_writer, args=(str(tmp_path / "board"), 5_000))
    p.start()
    seen = set()
    try:
        while p.is_alive() or not seen:
            seq, _, text = r.read()
            if seq == 0:
                continue
            body, digest = text[:-64], text[-64:]
            assert hashlib.sha256(body).hexdigest().encode() == digest, seq
            seen.add(seq)
    finally:
        p.join(30)
    assert p.exitcode == 0
    assert len(seen) > 10  # the writer did overlap the reads
    r.close()


def test_the_estop_word_is_taken_once_with_its_reason(tmp_path: Path) -> None:
    w = StatusBoard.create(tmp_path / "board")
    r = StatusBoard.attach(tmp_path / "board")
    assert w.take_estop() is None
    r.request_estop("viewer pressed E-STOP")
    assert w.take_estop() == "viewer pressed E-STOP"
    assert w.take_estop() is None  # taken: not again
    r.request_estop("x" * 1000)  # cut to the slot, not spilled past it
    assert w.take_estop() == "x" * 255
    r.close()
    w.close()


def test_the_scan_ring_keeps_the_newest_entries(tmp_path: Path) -> None:
    w = StatusBoard.create(tmp_path / "board")
    for k in range(RING + 10):
        w.record(float(k), float(-k))
    scan, late = w.ring()
    assert scan.size == RING and scan[0] == 10.0 and scan[-1] == RING + 9.0
    scan, late = w.ring(3)
    np.testing.assert_array_equal(late, [-(RING + 7.0), -(RING + 8.0), -(RING + 9.0)])
    w.close()


def test_a_file_that_is_not_a_board_is_refused_by_name(tmp_path: Path) -> None:
    p = tmp_path / "not-a-board"
    p.write_bytes(b"hello")
    with pytest.raises(BoardError, match="not-a-board"):
        StatusBoard.attach(p)
    with pytest.raises(BoardError, match="no runtime board"):
        StatusBoard.attach(tmp_path / "missing")
    link = tmp_path / "link"
    StatusBoard.create(tmp_path / "board").close()
    link.symlink_to(tmp_path / "board")
    with pytest.raises(BoardError):  # a board is never opened through a link
        StatusBoard.attach(link)
