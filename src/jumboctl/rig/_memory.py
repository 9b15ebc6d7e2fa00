"""Operating-status memory of the rig: an append-only log in SQLite (WAL mode).

`StatusMemory` writes (the supervision task holds one); `MemoryReader` reads (the HMI,
``jumboctl log``, reports). The schema is described in docs/status_memory.md; its version is
`SCHEMA_VERSION`, stored both as ``PRAGMA user_version`` and in the ``meta`` table.

Tables (schema version 1)
-------------------------
==========  ========================================================================
runs        id, started (wall clock, ISO 8601 UTC), rig, config (JSON), software
events      id, run, t, wall, kind, source, text, data (JSON)
alarms      id, run, t, wall, code, source, old, new, priority, value, user
modes       id, run, t, wall, source, old, new, reason
moves       id, run, t, wall, move_id, phase (start | done | aborted), target (JSON),
            result (JSON)
snapshots   id, run, t, wall, data (JSON); at most one per ``snapshot_period`` of rig time
rounds      id, run, t, wall, round_id, phase (start | hole | done | aborted), hole,
            data (JSON); written by the drilling-round issue, created now
meta        key, value: schema name, schema_version, created
==========  ========================================================================

Units: t is rig time in s (the program's clock; every run starts its own clock), wall is the
wall clock in s since 1970-01-01 UTC (Unix time), values are SI. JSON columns are strict JSON
(NaN and infinities become null).

Schema changes
--------------
A new schema bumps `SCHEMA_VERSION` and adds an entry to `_MIGRATIONS` (the SQL that takes a
database from version n to n + 1). A writer opening an older database applies the registered
steps in one transaction; a database of a version with no path to this one (older without a
migration, or newer) is refused with ConfigFormatError naming the file and both versions.
Version 1 has no predecessor, so `_MIGRATIONS` is empty.

Buffering and durability
------------------------
Record calls append a tuple to an in-memory buffer (no SQL, no I/O). `maybe_commit(t)`, which
the supervision task calls every tick, hands the buffers to a writer thread once
``commit_period`` s of rig time have passed since the last hand-over; the writer writes each
batch with ``executemany`` in one transaction. `commit` hands over and waits until everything
is written. So the supervision task never waits for the disk: SQLite's WAL checkpoints (which
copy the WAL into the database and fsync both, 10-25 ms on a plain disk, more than a
supervision tick) run in the writer thread, and SQLite releases the GIL while it does I/O.

The database runs with ``journal_mode=WAL`` and ``synchronous=NORMAL``:

- a process crash (kill -9, an exception that kills the interpreter) loses only the records
  not yet committed (the last ``commit_period`` of rig time, plus a batch the writer was
  writing); every committed transaction is in the WAL file and is read back on the next open,
  and the file passes ``integrity_check``;
- a power loss or OS crash can in addition lose the transactions committed since the last WAL
  checkpoint (in NORMAL mode SQLite syncs the WAL only when it checkpoints, at most every
  ``wal_autocheckpoint`` = 1000 pages, about 4 MB); the database stays consistent (it rolls
  back to a checkpointed state, never to a torn one).

A failed write (disk full, I/O error, lock held by another writer) rolls back and keeps the
records (nothing is lost; the next batch retries them first); `commit` raises OSError naming the
file; otherwise the next `maybe_commit` raises it (once per failure, not every tick).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import queue
import sqlite3
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import Any, Literal

from jumboctl._io import atomic_write, atomic_write_text, check_sqlite_file
from jumboctl._json import dump_json
from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.rig._alarms import AlarmTransition

__all__ = [
    "FILTERS",
    "MOVE_PHASES",
    "ROUND_PHASES",
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "TABLES",
    "UNITS",
    "MemoryReader",
    "StatusMemory",
]

SCHEMA_NAME = "jumboctl.status_memory"
SCHEMA_VERSION = 1
MOVE_PHASES = ("start", "done", "aborted")
ROUND_PHASES = ("start", "hole", "done", "aborted")

#: Units of the columns that carry numbers (the same in every table).
UNITS: dict[str, str] = {
    "t": "s (rig time since the run started)",
    "wall": "s since 1970-01-01 UTC (Unix time)",
    "value": "SI unit of the alarm's condition (K, Pa, m, rad, s)",
    "priority": "1 critical, 2 high, 3 medium, 4 low",
}

_DDL: tuple[str, ...] = (
    """CREATE TABLE meta (
        key   TEXT PRIMARY KEY,
        value TEXT NOT NULL
    )""",
    """CREATE TABLE runs (
        id       INTEGER PRIMARY KEY,
        started  TEXT NOT NULL,
        rig      TEXT NOT NULL,
        config   TEXT NOT NULL,
        software TEXT NOT NULL
    )""",
    """CREATE TABLE events (
        id     INTEGER PRIMARY KEY,
        run    INTEGER NOT NULL REFERENCES runs(id),
        t      REAL NOT NULL,
        wall   REAL NOT NULL,
        kind   TEXT NOT NULL,
        source TEXT NOT NULL,
        text   TEXT NOT NULL,
        data   TEXT
    )""",
    """CREATE TABLE alarms (
        id       INTEGER PRIMARY KEY,
        run      INTEGER NOT NULL REFERENCES runs(id),
        t        REAL NOT NULL,
        wall     REAL NOT NULL,
        code     TEXT NOT NULL,
        source   TEXT NOT NULL,
        old      TEXT NOT NULL,
        new      TEXT NOT NULL,
        priority INTEGER NOT NULL,
        value    REAL,
        user     TEXT NOT NULL
    )""",
    """CREATE TABLE modes (
        id     INTEGER PRIMARY KEY,
        run    INTEGER NOT NULL REFERENCES runs(id),
        t      REAL NOT NULL,
        wall   REAL NOT NULL,
        source TEXT NOT NULL,
        old    TEXT NOT NULL,
        new    TEXT NOT NULL,
        reason TEXT NOT NULL
    )""",
    """CREATE TABLE moves (
        id      INTEGER PRIMARY KEY,
        run     INTEGER NOT NULL REFERENCES runs(id),
        t       REAL NOT NULL,
        wall    REAL NOT NULL,
        move_id TEXT NOT NULL,
        phase   TEXT NOT NULL CHECK (phase IN ('start', 'done', 'aborted')),
        target  TEXT,
        result  TEXT
    )""",
    """CREATE TABLE snapshots (
        id   INTEGER PRIMARY KEY,
        run  INTEGER NOT NULL REFERENCES runs(id),
        t    REAL NOT NULL,
        wall REAL NOT NULL,
        data TEXT NOT NULL
    )""",
    """CREATE TABLE rounds (
        id       INTEGER PRIMARY KEY,
        run      INTEGER NOT NULL REFERENCES runs(id),
        t        REAL NOT NULL,
        wall     REAL NOT NULL,
        round_id TEXT NOT NULL,
        phase    TEXT NOT NULL CHECK (phase IN ('start', 'hole', 'done', 'aborted')),
        hole     TEXT,
        data     TEXT
    )""",
    "CREATE INDEX events_run_t ON events (run, t)",
    "CREATE INDEX alarms_run_t ON alarms (run, t)",
    "CREATE INDEX modes_run_t ON modes (run, t)",
    "CREATE INDEX moves_run_t ON moves (run, t)",
    "CREATE INDEX snapshots_run_t ON snapshots (run, t)",
    "CREATE INDEX rounds_run_t ON rounds (run, t)",
)

#: SQL steps from schema version n to n + 1 (none yet: version 1 is the first).
_MIGRATIONS: Mapping[int, tuple[str, ...]] = MappingProxyType({})

#: Record tables and their columns after (id, run); the INSERT order of the buffers.
_COLUMNS: dict[str, tuple[str, ...]] = {
    "events": ("t", "wall", "kind", "source", "text", "data"),
    "alarms": ("t", "wall", "code", "source", "old", "new", "priority", "value", "user"),
    "modes": ("t", "wall", "source", "old", "new", "reason"),
    "moves": ("t", "wall", "move_id", "phase", "target", "result"),
    "snapshots": ("t", "wall", "data"),
    "rounds": ("t", "wall", "round_id", "phase", "hole", "data"),
}

#: Tables `MemoryReader.query` and ``jumboctl log`` know, in display order.
TABLES: tuple[str, ...] = ("runs", "events", "alarms", "modes", "moves", "snapshots", "rounds")

#: JSON-text columns, decoded by `MemoryReader.query`.
_JSON_COLUMNS = frozenset({"config", "data", "target", "result"})

#: The column each generic filter means in each table (absent: the filter does not apply).
FILTERS: dict[str, dict[str, str]] = {
    "runs": {},
    "events": {"source": "source", "kind": "kind"},
    "alarms": {"source": "source", "kind": "code"},
    "modes": {"source": "source"},
    "moves": {"source": "move_id", "kind": "phase"},
    "snapshots": {},
    "rounds": {"source": "round_id", "kind": "phase"},
}

_FILTER_NAMES = ("run", "since", "until", "source", "kind", "limit")

_INSERT = {
    table: f"INSERT INTO {table} (run, {', '.join(cols)}) VALUES (?{', ?' * len(cols)})"
    for table, cols in _COLUMNS.items()
}


def _dumps(obj: Any) -> str:
    """`dump_json(obj)`, without its NaN-free copy of obj when every float is finite (the
    usual case: json.dumps refuses a non-finite float with ValueError, and only then is the
    copy made); the same text either way."""
    try:
        return json.dumps(obj, allow_nan=False)
    except ValueError:
        return dump_json(obj)


def _json_text(obj: Any) -> str | None:
    return None if obj is None else _dumps(obj)


def _software() -> str:
    from jumboctl import __version__

    return f"jumboctl {__version__}"


def _db_error(path: Path, exc: sqlite3.Error) -> ConfigFormatError:
    msg = str(exc)
    if "not a database" in msg or "malformed" in msg:
        return ConfigFormatError(path, None, f"not an SQLite database ({msg})")
    return ConfigFormatError(path, None, f"cannot open the status memory ({msg})")


def _check_schema(conn: sqlite3.Connection, path: Path, *, writable: bool) -> int:
    """Schema version of an open database; 0 for a new, empty file. Raises ConfigFormatError."""
    try:
        version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    except sqlite3.Error as exc:
        raise _db_error(path, exc) from exc
    if version == 0 and not names:
        return 0
    if "meta" not in names:
        raise ConfigFormatError(
            path, None, "an SQLite database but not a jumboctl status memory (no meta table)"
        )
    meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
    if meta.get("schema") != SCHEMA_NAME:
        raise ConfigFormatError(
            path, None, f"not a jumboctl status memory (meta schema = {meta.get('schema')!r})"
        )
    if str(version) != meta.get("schema_version"):
        raise ConfigFormatError(
            path,
            None,
            f"inconsistent schema version: user_version {version}, "
            f"meta.schema_version {meta.get('schema_version')!r}",
        )
    migratable = (
        writable
        and version < SCHEMA_VERSION
        and all(v in _MIGRATIONS for v in range(version, SCHEMA_VERSION))
    )
    if version != SCHEMA_VERSION and not migratable:
        raise ConfigFormatError(
            path,
            None,
            f"status memory schema version {version}; this jumboctl "
            f"{'writes' if writable else 'reads'} version {SCHEMA_VERSION}",
        )
    return version


class StatusMemory:
    """Writer of the operating-status memory; one run per instance (see the module docstring).

    path: database file (created if missing; an existing one gets a new run appended).
    rig: rig name; config: the run's configuration (stored as JSON). snapshot_period: least
    rig time between stored snapshots (s, >= 0). commit_period: rig time between the hand-overs
    made by `maybe_commit` (s, >= 0). Raises ConfigFormatError for a file that is not a status
    memory of this schema version, OSError for a file that cannot be opened.

    Record calls only append to buffers. `maybe_commit` hands the buffers to a writer thread
    (no I/O in the caller); `commit` hands them over and waits until they are written.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        rig: str = "",
        config: Mapping[str, Any] | None = None,
        snapshot_period: float = 1.0,
        commit_period: float = 0.2,
    ) -> None:
        for key, v in (("snapshot_period", snapshot_period), ("commit_period", commit_period)):
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0.0):
                raise ParameterError(key, v, "a finite number of seconds >= 0")
        self.path = Path(path)
        self.snapshot_period = float(snapshot_period)
        self.commit_period = float(commit_period)
        self._conn: sqlite3.Connection | None = self._open()
        self._new_buffers()
        self._t_commit = -math.inf
        self._t_snapshot = -math.inf
        self._lock = threading.Lock()
        self._queued = 0  # records handed to the writer and not yet written (under _lock)
        self._committed = 0
        self._failed: list[tuple[str, list[tuple[Any, ...]]]] = []  # batches to retry, in order
        self._error: OSError | None = None
        self._queue: queue.Queue[list[tuple[str, list[tuple[Any, ...]]]] | None] = queue.Queue()
        started = datetime.now(UTC).isoformat(timespec="milliseconds")
        with self._transaction(self._conn):
            cur = self._conn.execute(
                "INSERT INTO runs (started, rig, config, software) VALUES (?, ?, ?, ?)",
                (started, rig, dump_json(dict(config or {})), _software()),
            )
        self.run_id: int = int(cur.lastrowid or 0)
        self._writer = threading.Thread(
            target=self._write_loop, name=f"jumboctl-memory-{self.path.name}", daemon=True
        )
        self._writer.start()

    # -- opening ----------------------------------------------------------------------------
    def _open(self) -> sqlite3.Connection:
        p = self.path
        if p.is_dir():
            raise OSError(errno.EISDIR, "is a directory (give a file name)", str(p))
        if p.exists():
            check_sqlite_file(p)  # the input policy (jumboctl._io) before SQLite looks at it
        try:
            # used by this thread until the writer thread starts, then only by the writer
            conn = sqlite3.connect(p, isolation_level=None, check_same_thread=False)
        except sqlite3.Error as exc:
            raise OSError(errno.EIO, f"cannot open database ({exc})", str(p)) from exc
        try:
            version = _check_schema(conn, p, writable=True)
            try:
                mode = conn.execute("PRAGMA journal_mode=WAL").fetchone()[0]
                conn.execute("PRAGMA synchronous=NORMAL")
            except sqlite3.Error as exc:
                raise _db_error(p, exc) from exc
            if str(mode).lower() != "wal":
                raise ConfigFormatError(p, None, f"cannot use WAL journal mode (got {mode!r})")
            if version == 0:
                self._create(conn)
            elif version < SCHEMA_VERSION:
                self._migrate(conn, version)
        except BaseException:
            conn.close()
            raise
        return conn

    def _create(self, conn: sqlite3.Connection) -> None:
        created = datetime.now(UTC).isoformat(timespec="milliseconds")
        conn.execute("BEGIN IMMEDIATE")
        try:
            for stmt in _DDL:
                conn.execute(stmt)
            conn.executemany(
                "INSERT INTO meta (key, value) VALUES (?, ?)",
                [
                    ("schema", SCHEMA_NAME),
                    ("schema_version", str(SCHEMA_VERSION)),
                    ("created", created),
                    ("units", json.dumps(UNITS)),
                ],
            )
            conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise

    def _migrate(self, conn: sqlite3.Connection, version: int) -> None:
        conn.execute("BEGIN IMMEDIATE")
        try:
            for v in range(version, SCHEMA_VERSION):
                for stmt in _MIGRATIONS[v]:
                    conn.execute(stmt)
            conn.execute(
                "UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),)
            )
            conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise

    @contextlib.contextmanager
    def _transaction(self, conn: sqlite3.Connection) -> Iterator[None]:
        try:
            conn.execute("BEGIN IMMEDIATE")
            yield
            conn.execute("COMMIT")
        except sqlite3.Error as exc:
            with contextlib.suppress(sqlite3.Error):
                conn.execute("ROLLBACK")
            raise OSError(errno.EIO, f"cannot write status memory ({exc})", str(self.path)) from exc
        except BaseException:
            with contextlib.suppress(sqlite3.Error):
                conn.execute("ROLLBACK")
            raise

    # -- records (buffered; no I/O) ---------------------------------------------------------
    def _new_buffers(self) -> None:
        self._buf: dict[str, list[tuple[Any, ...]]] = {table: [] for table in _COLUMNS}
        self._events = self._buf["events"]
        self._alarms = self._buf["alarms"]
        self._modes = self._buf["modes"]
        self._n_buffered = 0

    def event(
        self, t: float, kind: str, source: str, text: str, data: Mapping[str, Any] | None = None
    ) -> None:
        """Buffer an event at rig time t (s): kind (e.g. "safety", "operator"), source, text."""
        self._events.append((t, time.time(), kind, source, text, _json_text(data)))

    def alarm(self, tr: AlarmTransition) -> None:
        """Buffer one alarm transition (from `AlarmManager.drain`)."""
        self._alarms.append(
            (
                tr.t,
                time.time(),
                tr.code,
                tr.source,
                tr.old.value,
                tr.new.value,
                int(tr.priority),
                tr.value,
                tr.user,
            )
        )

    def alarms(self, transitions: Iterable[AlarmTransition]) -> None:
        """Buffer several alarm transitions (e.g. ``memory.alarms(manager.drain())``)."""
        for tr in transitions:
            self.alarm(tr)

    def mode(self, t: float, source: str, old: str, new: str, reason: str = "") -> None:
        """Buffer a mode change of source (a joint, the pump, the supervisor) at rig time t."""
        self._modes.append((t, time.time(), source, str(old), str(new), reason))

    def move(
        self,
        t: float,
        move_id: str,
        phase: Literal["start", "done", "aborted"],
        target: Mapping[str, Any] | None = None,
        result: Mapping[str, Any] | None = None,
    ) -> None:
        """Buffer a move record; phase is one of start, done, aborted (ParameterError else)."""
        if phase not in MOVE_PHASES:
            raise ParameterError("phase", phase, " | ".join(MOVE_PHASES))
        self._buf["moves"].append(
            (t, time.time(), str(move_id), phase, _json_text(target), _json_text(result))
        )

    def round(
        self,
        t: float,
        round_id: str,
        phase: Literal["start", "hole", "done", "aborted"],
        hole: str | None = None,
        data: Mapping[str, Any] | None = None,
    ) -> None:
        """Buffer a drilling-round record (for the drilling-round issue); phase in ROUND_PHASES."""
        if phase not in ROUND_PHASES:
            raise ParameterError("phase", phase, " | ".join(ROUND_PHASES))
        self._buf["rounds"].append((t, time.time(), str(round_id), phase, hole, _json_text(data)))

    def snapshot(self, t: float, data: Mapping[str, Any]) -> bool:
        """Buffer a snapshot unless one was stored less than snapshot_period ago; True if stored."""
        if t - self._t_snapshot < self.snapshot_period:
            return False
        self._t_snapshot = t
        self._buf["snapshots"].append((t, time.time(), _dumps(data)))
        return True

    # -- hand-over and writing --------------------------------------------------------------
    @property
    def committed(self) -> int:
        """Records written to the database by committed transactions so far."""
        return self._committed

    @property
    def pending(self) -> int:
        """Records not yet committed: buffered, queued for the writer, or kept after a failure."""
        with self._lock:
            failed = sum(len(rows) for _, rows in self._failed)
            queued = self._queued
        return sum(len(b) for b in self._buf.values()) + queued + failed

    def _hand_over(self) -> int:
        """Queue the non-empty buffers for the writer thread; returns the number of records."""
        if self._conn is None:
            raise ValueError(f"{self.path}: status memory is closed")
        batch = [(table, rows) for table, rows in self._buf.items() if rows]
        if not batch:
            with self._lock:
                retry = bool(self._failed)
            if retry:
                self._queue.put([])  # an empty batch retries the failed records
            return 0
        self._new_buffers()
        n = sum(len(rows) for _, rows in batch)
        with self._lock:
            self._queued += n
        self._queue.put(batch)
        return n

    def _write_loop(self) -> None:
        """Writer thread: one transaction per batch (earlier failed batches first)."""
        conn = self._conn
        assert conn is not None
        while True:
            batch = self._queue.get()
            try:
                if batch is None:
                    return
                with self._lock:  # failed records stay in _failed until they are written
                    work = [*self._failed, *batch]
                n = sum(len(rows) for _, rows in batch)
                try:
                    with self._transaction(conn):
                        for table, rows in work:
                            conn.executemany(_INSERT[table], [(self.run_id, *r) for r in rows])
                except Exception as exc:  # kept and reported; the thread must not die
                    err = exc if isinstance(exc, OSError) else OSError(errno.EIO, str(exc))
                    with self._lock:
                        self._failed = work
                        self._queued -= n
                        self._error = OSError(err.errno, err.strerror, str(self.path))
                    continue
                with self._lock:
                    self._failed = []
                    self._queued -= n
                    self._committed += sum(len(rows) for _, rows in work)
                    self._error = None
            finally:
                self._queue.task_done()

    def _raise_error(self, clear: bool) -> None:
        with self._lock:
            exc = self._error
            if clear:
                self._error = None
        if exc is not None:
            raise OSError(exc.errno, exc.strerror, exc.filename)

    def maybe_commit(self, t: float) -> int:
        """Hand the buffers to the writer if commit_period of rig time passed since the last.

        Returns the number of records handed over (0 if not yet time). Never waits for I/O.
        Raises OSError (naming the file) once after the writer failed; nothing is lost: the
        failed records are retried with the next batch.
        """
        if t - self._t_commit < self.commit_period:
            return 0
        self._t_commit = t
        if self._error is not None:
            self._raise_error(clear=True)
        return self._hand_over()

    def commit(self) -> int:
        """Hand the buffers over and wait until everything queued is written.

        Returns the number of records this call handed over. On a write failure the
        transaction rolls back, the records are kept for the next commit and OSError names
        the file.
        """
        n = self._hand_over()
        self._queue.join()
        self._raise_error(clear=True)
        return n

    def close(self) -> None:
        """Write what is buffered, stop the writer thread and close (idempotent).

        Raises OSError if the last records could not be written (the file is closed anyway).
        """
        if self._conn is None:
            return
        try:
            self.commit()
        finally:
            self._queue.put(None)
            self._writer.join()
            self._conn.close()  # the last connection checkpoints the WAL and removes it
            self._conn = None

    def __enter__(self) -> StatusMemory:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class MemoryReader:
    """Read-only access to a status memory (SQLite URI ``mode=ro``; never writes the file).

    Raises OSError for a missing file, ConfigFormatError for a file that is not a status
    memory this jumboctl reads (naming the file).
    """

    def __init__(self, path: str | Path) -> None:
        p = Path(path)
        self.path = p
        if not p.exists():
            raise OSError(errno.ENOENT, "no such file", str(p))
        check_sqlite_file(p)  # the input policy (jumboctl._io) before SQLite looks at it
        try:
            self._conn = sqlite3.connect(f"{p.resolve().as_uri()}?mode=ro", uri=True)
        except sqlite3.Error as exc:
            raise _db_error(p, exc) from exc
        try:
            version = _check_schema(self._conn, p, writable=False)
            if version == 0:
                raise ConfigFormatError(p, None, "empty database: not a jumboctl status memory")
        except BaseException:
            self._conn.close()
            raise
        self.schema_version = version

    def close(self) -> None:
        """Close the connection."""
        self._conn.close()

    def __enter__(self) -> MemoryReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def meta(self) -> dict[str, str]:
        """The meta table as a dict."""
        try:
            return dict(self._conn.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.Error as exc:
            raise _db_error(self.path, exc) from exc

    def runs(self) -> list[dict[str, Any]]:
        """Every run, oldest first (config decoded)."""
        return self.query("runs")

    def columns(self, table: str) -> list[str]:
        """Column names of ``table`` in storage order."""
        _check_table(table)
        return [r[1] for r in self._conn.execute(f"PRAGMA table_info({table})")]

    def _select(
        self,
        table: str,
        run: int | None,
        since: float | None,
        until: float | None,
        source: str | None,
        kind: str | None,
        limit: int | None,
        newest: bool = False,
    ) -> tuple[list[str], list[tuple[Any, ...]]]:
        _check_table(table)
        where: list[str] = []
        args: list[Any] = []
        if run is not None:
            where.append("id = ?" if table == "runs" else "run = ?")
            args.append(int(run))
        for name, value in (("since", since), ("until", until)):
            if value is None:
                continue
            if table == "runs":
                raise ParameterError(name, value, "no time filter on runs (use --run)")
            if not math.isfinite(value):
                raise ParameterError(name, value, "a finite rig time in s")
            where.append("t >= ?" if name == "since" else "t <= ?")
            args.append(float(value))
        for name, value in (("source", source), ("kind", kind)):
            if value is None:
                continue
            col = FILTERS[table].get(name)
            if col is None:
                known = ", ".join(t for t in TABLES if name in FILTERS[t])
                raise ParameterError(name, value, f"a filter of the tables {known}, not {table}")
            where.append(f"{col} = ?")
            args.append(value)
        sql = f"SELECT * FROM {table}"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY id DESC" if newest else " ORDER BY id"
        if limit is not None:
            if limit < 0:
                raise ParameterError("limit", limit, "an integer >= 0")
            sql += " LIMIT ?"
            args.append(int(limit))
        try:
            cur = self._conn.execute(sql, args)
            rows = cur.fetchall()
        except sqlite3.Error as exc:
            raise _db_error(self.path, exc) from exc
        names = [d[0] for d in cur.description]
        return names, rows[::-1] if newest else rows

    def query(
        self,
        table: str,
        *,
        run: int | None = None,
        since: float | None = None,
        until: float | None = None,
        source: str | None = None,
        kind: str | None = None,
        limit: int | None = None,
        newest: bool = False,
    ) -> list[dict[str, Any]]:
        """Rows of ``table`` in write order, JSON columns decoded.

        run: run id; since / until: rig time bounds in s (inclusive); source and kind: the
        columns named in `FILTERS` (kind is the alarm code in ``alarms`` and the phase in
        ``moves`` and ``rounds``); limit: at most this many rows (the first ones, or with
        newest=True the last ones, still in write order).
        """
        names, rows = self._select(table, run, since, until, source, kind, limit, newest)
        decode = [n in _JSON_COLUMNS for n in names]
        out = []
        for row in rows:
            out.append(
                {
                    n: (json.loads(v) if dec and v is not None else v)
                    for n, v, dec in zip(names, row, decode, strict=True)
                }
            )
        return out

    def counts(self) -> dict[str, int]:
        """Number of rows of every table."""
        try:
            return {
                t: int(self._conn.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0])
                for t in TABLES
            }
        except sqlite3.Error as exc:
            raise _db_error(self.path, exc) from exc

    def integrity(self) -> str:
        """Result of ``PRAGMA integrity_check``: "ok", or the problems found, one per line.

        A file so damaged that the check cannot run gives "integrity_check failed: REASON".
        """
        try:
            rows = self._conn.execute("PRAGMA integrity_check").fetchall()
        except sqlite3.DatabaseError as exc:
            return f"integrity_check failed: {exc}"
        return "\n".join(str(r[0]) for r in rows)

    def export(
        self,
        table: str,
        path: str | Path,
        fmt: Literal["csv", "parquet"] = "csv",
        **filters: Any,
    ) -> int:
        """Write the rows of `query` (same filters; JSON columns as text) to CSV or Parquet.

        Written through jumboctl._io.atomic_write; returns the number of rows.
        """
        if fmt not in ("csv", "parquet"):
            raise ParameterError("fmt", fmt, "csv | parquet")
        unknown = set(filters) - set(_FILTER_NAMES)
        if unknown:
            raise ParameterError("filters", sorted(unknown), ", ".join(_FILTER_NAMES))
        args = {k: filters.get(k) for k in _FILTER_NAMES}
        names, rows = self._select(table, **args)
        if fmt == "csv":
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(names)
            w.writerows(rows)
            atomic_write_text(path, buf.getvalue())
            return len(rows)
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {r[1]: str(r[2]).upper() for r in self._conn.execute(f"PRAGMA table_info({table})")}
        pa_type = {"INTEGER": pa.int64(), "REAL": pa.float64(), "TEXT": pa.string()}
        schema = pa.schema([(n, pa_type.get(types.get(n, "TEXT"), pa.string())) for n in names])
        columns = {n: [row[i] for row in rows] for i, n in enumerate(names)}
        tbl = pa.table(columns, schema=schema)
        tbl = tbl.replace_schema_metadata(
            {"jumboctl.table": table, "jumboctl.units": json.dumps(UNITS)}
        )
        atomic_write(path, lambda tmp: pq.write_table(tbl, tmp))
        return len(rows)


def _check_table(table: str) -> None:
    if table not in TABLES:
        raise ParameterError("table", table, " | ".join(TABLES))
