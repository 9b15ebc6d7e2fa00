"""The operating-status memory: schema, buffering, rate limits, errors, export, and a kill -9."""

from __future__ import annotations

import csv
import itertools
import json
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from jumboctl.errors import ConfigFormatError, ParameterError
from jumboctl.rig import (
    SCHEMA_VERSION,
    AlarmManager,
    AlarmState,
    MemoryReader,
    StatusMemory,
    _memory,
)

HERE = Path(__file__).parent


def fill(path: Path, **kw: object) -> int:
    """A run with one record of every kind; returns its run id."""
    with StatusMemory(path, rig="sim7", config={"dt": 0.001, "joints": 7}, **kw) as m:
        m.event(0.5, "safety", "boom_lift", "joint stopped", {"why": "sensor", "x": float("nan")})
        m.mode(0.5, "boom_lift", "auto", "fault", "SENSOR_FAULT")
        m.move(1.0, "mv1", "start", target={"q": [0.1] * 7})
        m.move(2.0, "mv1", "done", result={"collar_error": 0.004})
        m.snapshot(1.0, {"p_supply": 2.0e7})
        m.round(3.0, "r1", "hole", hole="h12", data={"depth": 4.2})
        return m.run_id


def test_every_record_kind_round_trips(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    run = fill(db)
    with MemoryReader(db) as r:
        assert r.schema_version == SCHEMA_VERSION
        meta = r.meta()
        assert meta["schema"] == "jumboctl.status_memory"
        assert meta["schema_version"] == str(SCHEMA_VERSION)
        assert "rig time" in json.loads(meta["units"])["t"]
        (row,) = r.runs()
        assert row["id"] == run and row["rig"] == "sim7" and row["config"]["joints"] == 7
        assert row["started"].endswith("+00:00")
        (ev,) = r.query("events")
        assert (ev["t"], ev["kind"], ev["source"], ev["text"]) == (
            0.5,
            "safety",
            "boom_lift",
            "joint stopped",
        )
        assert ev["data"] == {"why": "sensor", "x": None}  # strict JSON: NaN is null
        assert ev["wall"] > 1.6e9
        (mo,) = r.query("modes")
        assert (mo["old"], mo["new"], mo["reason"]) == ("auto", "fault", "SENSOR_FAULT")
        mv = r.query("moves")
        assert [m["phase"] for m in mv] == ["start", "done"]
        assert mv[0]["target"] == {"q": [0.1] * 7} and mv[1]["result"]["collar_error"] == 0.004
        assert r.query("snapshots")[0]["data"] == {"p_supply": 2.0e7}
        (rd,) = r.query("rounds")
        assert (rd["round_id"], rd["phase"], rd["hole"]) == ("r1", "hole", "h12")
        assert r.integrity() == "ok"
        assert r.counts() == {
            "runs": 1,
            "events": 1,
            "alarms": 0,
            "modes": 1,
            "moves": 2,
            "snapshots": 1,
            "rounds": 1,
        }
    raw = sqlite3.connect(db)
    assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert raw.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    raw.close()


def test_writer_uses_synchronous_normal(tmp_path: Path) -> None:
    with StatusMemory(tmp_path / "m.db") as m:
        assert m._conn is not None
        assert m._conn.execute("PRAGMA synchronous").fetchone()[0] == 1  # NORMAL


def test_alarm_transitions_are_stored_as_drained(tmp_path: Path) -> None:
    am = AlarmManager()
    am.update(0.0, "ESTOP", "cabin", True)
    am.acknowledge(0.2, user="kim")
    am.update(0.4, "ESTOP", "cabin", False)
    am.reset(0.6, user="kim")
    trs = am.drain()
    db = tmp_path / "m.db"
    with StatusMemory(db) as m:
        m.alarms(trs)
    rows = MemoryReader(db).query("alarms")
    got = [(r["t"], r["code"], r["old"], r["new"], r["priority"], r["user"]) for r in rows]
    assert got == [(tr.t, tr.code, tr.old.value, tr.new.value, 1, tr.user) for tr in trs]
    assert [r["new"] for r in rows] == [AlarmState.UNACK, AlarmState.ACKED, AlarmState.NORMAL]


def test_records_are_buffered_until_commit(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    m = StatusMemory(db, commit_period=0.2)
    m.event(0.0, "info", "s", "a")
    r = MemoryReader(db)  # a reader beside the writer (WAL)
    assert r.query("events") == []
    assert m.pending == 1 and m.committed == 0
    assert m.maybe_commit(0.0) == 1  # the first call hands over
    assert m.commit() == 0  # nothing new to hand over: waits for the writer
    assert len(r.query("events")) == 1 and m.committed == 1 and m.pending == 0
    m.event(0.1, "info", "s", "b")
    assert m.maybe_commit(0.1) == 0 and m.pending == 1  # < commit_period since the last
    assert m.maybe_commit(0.2) == 1
    m.commit()
    assert m.committed == 2
    assert [e["text"] for e in r.query("events")] == ["a", "b"]
    m.event(0.3, "info", "s", "c")
    m.close()  # close commits
    m.close()  # idempotent
    assert len(r.query("events")) == 3
    with pytest.raises(ValueError, match="closed"):
        m.commit()
    r.close()


def test_snapshots_are_rate_limited(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    with StatusMemory(db, snapshot_period=1.0) as m:
        stored = [m.snapshot(k * 0.01, {"k": k}) for k in range(500)]
    ts = [s["t"] for s in MemoryReader(db).query("snapshots")]
    assert sum(stored) == len(ts) == 5
    assert ts[0] == 0.0
    assert all(b - a >= 1.0 - 1e-9 for a, b in itertools.pairwise(ts))


def test_reopen_appends_a_run_and_filters_select(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    r1 = fill(db)
    with StatusMemory(db, rig="second") as m:
        r2 = m.run_id
        for k in range(10):
            m.event(k * 0.1, "tick" if k % 2 else "info", f"j{k % 3}", f"e{k}")
    assert r2 == r1 + 1
    r = MemoryReader(db)
    assert [x["rig"] for x in r.runs()] == ["sim7", "second"]
    assert len(r.query("events")) == 11
    assert len(r.query("events", run=r2)) == 10
    assert [e["text"] for e in r.query("events", run=r2, since=0.25, until=0.55)] == [
        "e3",
        "e4",
        "e5",
    ]
    assert {e["source"] for e in r.query("events", source="j1")} == {"j1"}
    assert all(e["kind"] == "tick" for e in r.query("events", kind="tick", run=r2))
    assert len(r.query("events", run=r2, kind="tick")) == 5
    assert [e["text"] for e in r.query("events", run=r2, limit=2)] == ["e0", "e1"]
    assert [m["phase"] for m in r.query("moves", kind="done")] == ["done"]  # kind = phase
    assert r.query("runs", run=r2)[0]["rig"] == "second"


def test_reader_errors(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    fill(db)
    r = MemoryReader(db)
    with pytest.raises(ParameterError, match="table"):
        r.query("nope")
    with pytest.raises(ParameterError, match="kind"):
        r.query("modes", kind="x")  # modes have no kind
    with pytest.raises(ParameterError, match="since"):
        r.query("runs", since=1.0)
    with pytest.raises(ParameterError, match="limit"):
        r.query("events", limit=-1)
    with pytest.raises(sqlite3.OperationalError, match="readonly"):
        r._conn.execute("INSERT INTO meta VALUES ('x', 'y')")
    with pytest.raises(FileNotFoundError, match=r"nope\.db"):
        MemoryReader(tmp_path / "nope.db")


def test_bad_records_refused(tmp_path: Path) -> None:
    with StatusMemory(tmp_path / "m.db") as m:
        with pytest.raises(ParameterError, match="phase"):
            m.move(0.0, "m", "halfway")  # type: ignore[arg-type]
        with pytest.raises(ParameterError, match="phase"):
            m.round(0.0, "r", "later")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="commit_period"):
        StatusMemory(tmp_path / "n.db", commit_period=-1.0)


def test_not_a_database_names_the_file(tmp_path: Path) -> None:
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"this is no database, just a text file\n" * 200)
    before = junk.read_bytes()
    for opener in (StatusMemory, MemoryReader):
        with pytest.raises(ConfigFormatError, match=r"junk\.db.*not an SQLite database"):
            opener(junk)
    assert junk.read_bytes() == before  # refused without touching it


def test_foreign_sqlite_database_refused(tmp_path: Path) -> None:
    other = tmp_path / "other.db"
    c = sqlite3.connect(other)
    c.execute("CREATE TABLE t (x)")
    c.commit()
    c.close()
    for opener in (StatusMemory, MemoryReader):
        with pytest.raises(ConfigFormatError, match=r"other\.db.*no meta table"):
            opener(other)


def test_other_schema_version_refused(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    fill(db)
    c = sqlite3.connect(db)
    c.execute("PRAGMA user_version = 99")
    c.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    c.commit()
    c.close()
    for opener in (StatusMemory, MemoryReader):
        with pytest.raises(ConfigFormatError, match=r"m\.db.*version 99.*version 1"):
            opener(db)


def test_migration_mechanism(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    db = tmp_path / "m.db"
    fill(db)
    monkeypatch.setattr(_memory, "SCHEMA_VERSION", 2)
    with pytest.raises(ConfigFormatError, match=r"version 1.*version 2"):
        MemoryReader(db)  # a reader never migrates
    with pytest.raises(ConfigFormatError, match=r"version 1.*writes version 2"):
        StatusMemory(db)  # no registered step from 1 to 2
    step = ("ALTER TABLE events ADD COLUMN operator TEXT",)
    monkeypatch.setattr(_memory, "_MIGRATIONS", {1: step})
    with StatusMemory(db) as m:
        m.event(9.0, "info", "s", "after migration")
    r = MemoryReader(db)
    assert r.schema_version == 2 and r.meta()["schema_version"] == "2"
    assert "operator" in r.columns("events")
    assert len(r.query("events")) == 2 and len(r.runs()) == 2


def test_failed_commit_keeps_the_buffers(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    m = StatusMemory(db)
    assert m._conn is not None
    m._conn.execute("PRAGMA busy_timeout = 0")
    m.event(0.0, "info", "s", "one")
    m.event(0.1, "info", "s", "two")
    blocker = sqlite3.connect(db, isolation_level=None)
    blocker.execute("BEGIN IMMEDIATE")  # another writer holds the lock
    with pytest.raises(OSError, match=r"locked.*m\.db"):
        m.commit()
    assert m.pending == 2 and m.committed == 0
    m.event(0.2, "info", "s", "three")
    assert m.maybe_commit(0.2) == 1  # the failure is retried behind the scenes...
    m._queue.join()  # (let the writer thread try, deterministically)
    with pytest.raises(OSError, match=r"m\.db"):
        m.maybe_commit(1.0)  # ...and reported once by the next maybe_commit
    assert m.maybe_commit(2.0) == 0  # reported once, not every tick
    assert m.pending == 3
    blocker.execute("ROLLBACK")
    blocker.close()
    m.commit()  # retries the kept records first
    assert m.committed == 3 and m.pending == 0
    m.close()
    assert [e["text"] for e in MemoryReader(db).query("events")] == ["one", "two", "three"]


def test_export_csv_and_parquet(tmp_path: Path) -> None:
    db = tmp_path / "m.db"
    fill(db)
    with StatusMemory(db) as m:
        for k in range(6):
            m.event(k * 1.0, "info", "j1" if k % 2 else "j2", f"e{k}", {"k": k})
    r = MemoryReader(db)
    out_csv = tmp_path / "ev.csv"
    assert r.export("events", out_csv, source="j1") == 3
    with out_csv.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [x["text"] for x in rows] == ["e1", "e3", "e5"]
    assert json.loads(rows[0]["data"]) == {"k": 1} and float(rows[1]["t"]) == 3.0
    out_pq = tmp_path / "ev.parquet"
    assert r.export("events", out_pq, fmt="parquet", run=2) == 6
    tbl = pq.read_table(out_pq)
    assert tbl.column("t").to_pylist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert str(tbl.schema.field("t").type) == "double"
    assert str(tbl.schema.field("run").type) == "int64"
    assert b"rig time" in tbl.schema.metadata[b"jumboctl.units"]
    empty = tmp_path / "none.parquet"
    assert r.export("alarms", empty, fmt="parquet") == 0
    assert pq.read_table(empty).num_rows == 0
    assert "priority" in pq.read_table(empty).column_names
    with pytest.raises(ParameterError, match="fmt"):
        r.export("events", tmp_path / "x.xlsx", fmt="xlsx")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="filters"):
        r.export("events", tmp_path / "x.csv", colour="red")
    with pytest.raises(OSError, match="directory"):
        r.export("events", tmp_path)  # a directory target is refused


def test_kill_9_loses_nothing_committed(tmp_path: Path) -> None:
    """A writer killed with SIGKILL mid-run: the file is intact and holds every committed record."""
    db = tmp_path / "crash.db"
    proc = subprocess.Popen(
        [sys.executable, str(HERE / "crash_writer.py"), str(db)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    reported: list[int] = []
    try:
        for _ in range(8):
            line = proc.stdout.readline()
            assert line, "the writer stopped before it was killed"
            reported.append(int(line))
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    last = reported[-1]
    print(f"reported {reported}")
    raw = sqlite3.connect(db)
    assert raw.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    raw.close()
    with MemoryReader(db) as r:
        assert r.integrity() == "ok"
        events = r.query("events")
        modes = r.query("modes")
    n = len(events)
    print(f"committed {last}, found {n}")
    assert n >= last
    assert n % 200 == 0  # whole commits only: a transaction is all or nothing
    for i, e in enumerate(events):  # contiguous and uncorrupted: 0, 1, 2, ...
        assert e["text"] == f"record {i}" and e["data"] == {"i": i, "sq": i * i}
        assert e["t"] == i * 1e-3
    assert len(modes) == (n + 24) // 25  # one mode record per 25 events, same transactions


def test_json_columns_are_dump_json_text_with_and_without_non_finite_values() -> None:
    from jumboctl._json import dump_json
    from jumboctl.rig._memory import _dumps

    for obj in (
        {"a": 1.5, "b": [1, 2.25, (3.0, "x")], "c": {"d": None, "e": True}},
        {"a": float("nan"), "b": [float("inf"), (1.0, -float("inf"))], "c": {"d": 2.0}},
        {"n": np.float64(0.1), "m": [np.float64("nan")]},
    ):
        assert _dumps(obj) == dump_json(obj)
    assert _dumps({"a": float("nan")}) == '{"a": null}'
