"""The status board: the runtime's shared memory (a memory-mapped file), read by every client.

Layout (little-endian, offsets in bytes; one writer, the runtime, except the e-stop words):

    0    magic 'JBRT', u32 layout version
    8    u64 seq          snapshot sequence lock: odd while the runtime writes the snapshot
    16   u64 length       bytes of the snapshot text
    24   f64 t_wall       wall time (time.time) of the snapshot
    32   f64 heartbeat    wall time of the runtime's newest tick (liveness)
    40   u64 ticks        supervision ticks run
    48   u64 overruns     watchdog overruns
    56   u64 ring_k       scan ring entries written (the newest is (ring_k - 1) % RING)
    64   u64 estop        e-stop request word: any client writes a new value (time_ns)
    72   u64 estop_seen   the value the runtime last acted on
    80   u64 pid          the runtime's process id
    88   f64 t_rig        rig time (s) of the newest tick
    96   u64 state_code   0 off, 1 running, 2 stopped (the runtime left its loop)
    128  u8[256] estop_reason   UTF-8, NUL-padded (the last writer wins)
    384  f64[RING] scan_s       per-tick scan time (program + plant + commands + publish)
    384+8R f64[RING] late_s     per-tick lateness behind the tick's due wall time
    384+16R text[TEXT_MAX]      the snapshot (JSON, UTF-8)

A reader copies the text between two reads of `seq` and retries when they differ or are odd
(a sequence lock, as the Linux kernel's seqlock_t: the writer never waits for a reader). An
aligned 8-byte store is atomic on the x86-64 and AArch64 processors this runs on, so the
header words and the e-stop word are read and written whole. The e-stop word is the path no
queue can delay: a client's store is seen by the runtime at its next tick.
"""

from __future__ import annotations

import mmap
import os
import time
from pathlib import Path

import numpy as np

from jumboctl.errors import JumboctlError

MAGIC = b"JBRT"
VERSION = 1
RING = 4096
TEXT_MAX = 1 << 20  # bytes of the largest snapshot
_TEXT = 384 + 16 * RING
SIZE = _TEXT + TEXT_MAX
# u64/f64 word indices of the header
W_SEQ, W_LEN, W_TWALL, W_BEAT, W_TICKS, W_OVR, W_RINGK, W_ESTOP, W_SEEN, W_PID = range(1, 11)
W_TRIG, W_STATE = 11, 12
STATE_OFF, STATE_RUNNING, STATE_STOPPED = 0, 1, 2


class BoardError(JumboctlError, RuntimeError):
    """The board file is missing, of another layout, or not a runtime's board."""


class StatusBoard:
    """A mapped board file (module docstring). `create` for the runtime, `attach` for clients."""

    def __init__(self, path: Path, mm: mmap.mmap) -> None:
        self.path = path
        self._mm = mm
        self.u = np.frombuffer(mm, dtype="<u8", count=48)  # header words as u64
        self.f = np.frombuffer(mm, dtype="<f8", count=48)  # the same words as f64
        self.scan = np.frombuffer(mm, dtype="<f8", count=RING, offset=384)
        self.late = np.frombuffer(mm, dtype="<f8", count=RING, offset=384 + 8 * RING)
        self._last_text: tuple[int, bytes] = (-1, b"")

    @classmethod
    def create(cls, path: str | Path) -> StatusBoard:
        """A new, zeroed board file (mode 0600) at ``path`` (replaces an old one)."""
        p = Path(path)
        tmp = p.with_name(p.name + ".new")
        fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
        try:
            os.ftruncate(fd, SIZE)
            mm = mmap.mmap(fd, SIZE)
        finally:
            os.close(fd)
        mm[0:4] = MAGIC
        mm[4:8] = VERSION.to_bytes(4, "little")
        os.replace(tmp, p)
        b = cls(p, mm)
        b.u[W_PID] = os.getpid()
        return b

    @classmethod
    def attach(cls, path: str | Path) -> StatusBoard:
        """Map an existing board (read and write: clients write the e-stop word)."""
        p = Path(path)
        try:
            fd = os.open(p, os.O_RDWR | os.O_NOFOLLOW)
        except OSError as exc:
            raise BoardError(f"{p}: no runtime board ({exc.strerror})") from None
        try:
            if os.fstat(fd).st_size != SIZE:
                raise BoardError(f"{p}: not a runtime board of this version (size)")
            mm = mmap.mmap(fd, SIZE)
        finally:
            os.close(fd)
        if mm[0:4] != MAGIC or int.from_bytes(mm[4:8], "little") != VERSION:
            mm.close()
            raise BoardError(f"{p}: not a runtime board of layout version {VERSION}")
        return cls(p, mm)

    def close(self) -> None:
        """Unmap (views first)."""
        del self.u, self.f, self.scan, self.late
        self._mm.close()

    # ---- the writer (the runtime) ----------------------------------------------------------
    def publish(self, text: bytes, t_wall: float) -> None:
        """Write a snapshot under the sequence lock (text longer than TEXT_MAX: ValueError)."""
        n = len(text)
        if n > TEXT_MAX:
            raise ValueError(f"snapshot of {n} bytes > {TEXT_MAX}")
        u = self.u
        u[W_SEQ] += 1  # odd: writing
        self._mm[_TEXT : _TEXT + n] = text
        u[W_LEN] = n
        self.f[W_TWALL] = t_wall
        u[W_SEQ] += 1  # even: done

    def beat(self, t_wall: float, t_rig: float, ticks: int, overruns: int) -> None:
        """The runtime's liveness and counters, once per tick."""
        self.f[W_BEAT] = t_wall
        self.f[W_TRIG] = t_rig
        self.u[W_TICKS] = ticks
        self.u[W_OVR] = overruns

    def record(self, scan: float, late: float) -> None:
        """One tick's scan time and lateness into the ring."""
        k = int(self.u[W_RINGK])
        i = k % RING
        self.scan[i] = scan
        self.late[i] = late
        self.u[W_RINGK] = k + 1

    def take_estop(self) -> str | None:
        """The reason of an e-stop requested since the last call, or None (the runtime)."""
        v = int(self.u[W_ESTOP])
        if v == int(self.u[W_SEEN]):
            return None
        self.u[W_SEEN] = v
        raw = bytes(self._mm[128:384]).split(b"\0", 1)[0]
        return raw.decode("utf-8", "replace") or "e-stop"

    # ---- any process ------------------------------------------------------------------------
    def request_estop(self, reason: str) -> None:
        """Ask the runtime for an e-stop (never waits; seen at the runtime's next tick)."""
        raw = reason.encode("utf-8", "replace")[:255]
        self._mm[128:384] = raw + b"\0" * (256 - len(raw))
        v = time.time_ns()
        if v == int(self.u[W_ESTOP]):
            v += 1
        self.u[W_ESTOP] = v

    @property
    def seq(self) -> int:
        """The snapshot sequence number / 2 (0: none published yet)."""
        return int(self.u[W_SEQ]) // 2

    def read(self, retries: int = 2000) -> tuple[int, float, bytes]:
        """(seq, t_wall, text) of the newest whole snapshot (the sequence lock, retried; from
        the 100th try on with a 0.1 ms pause, so that a writer is never starved)."""
        u = self.u
        for k in range(retries):
            if k >= 100:
                time.sleep(1e-4)
            s1 = int(u[W_SEQ])
            if s1 & 1:
                continue
            if s1 == self._last_text[0]:
                return s1 // 2, float(self.f[W_TWALL]), self._last_text[1]
            n = int(u[W_LEN])
            t = float(self.f[W_TWALL])
            text = bytes(self._mm[_TEXT : _TEXT + min(n, TEXT_MAX)])
            if int(u[W_SEQ]) == s1:
                self._last_text = (s1, text)
                return s1 // 2, t, text
        raise BoardError(f"{self.path}: no consistent snapshot after {retries} reads")

    def counters(self) -> dict[str, float]:
        """Liveness and counters: heartbeat (wall s), t_rig, ticks, overruns, pid, state."""
        return {
            "heartbeat": float(self.f[W_BEAT]), "t_rig": float(self.f[W_TRIG]),
            "ticks": int(self.u[W_TICKS]), "overruns": int(self.u[W_OVR]),
            "pid": int(self.u[W_PID]), "state": int(self.u[W_STATE]),
        }  # fmt: skip

    def ring(self, last: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the newest ``last`` (default: all written, up to RING) scan and lateness
        entries, oldest first."""
        k = int(self.u[W_RINGK])
        n = min(k, RING) if last is None else min(k, RING, max(1, int(last)))
        idx = np.arange(k - n, k) % RING
        return self.scan[idx].copy(), self.late[idx].copy()

    def set_state(self, code: int) -> None:
        """Runtime state code (STATE_*)."""
        self.u[W_STATE] = code
