"""Bad-input corpus, round 2 (issue 21): the newer commands under hostile and foreign input.

Every row runs the CLI in a subprocess under the 2 GiB address-space limit and the timeout of
tests/cli/_badinput.py and must end with exit 2, one stderr line naming the file or argument,
and no traceback. Rows are grouped by the kinds of the issue: targets destroyed, wrong
successes, tracebacks, injection, memory. After every row the files it was given are checked
byte for byte (nothing lost), and no file was added to the corpus directory. Files that other
tools write (a CSV with a byte-order mark, IREDES in the layout of public writers) must be
read: those rows expect exit 0.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
from pathlib import Path

import pytest
from _badinput import error_line, run_cli, run_rows

RIG = Path(__file__).resolve().parents[2] / "src" / "jumboctl" / "rig" / "data" / "default.toml"
DEEP = "[" * 200_000 + "]" * 200_000


def _plan_json(**changes: object) -> str:
    from jumboctl.plan import example_plan

    d = example_plan().to_dict()
    holes = changes.pop("holes", None)
    d.update(changes)
    if holes is not None:
        d["holes"] = holes
    return json.dumps(d)


def _files(d: Path) -> None:
    from jumboctl.plan import example_plan

    plan = example_plan().to_dict()
    h0 = dict(plan["holes"][0])
    (d / "plan.json").write_text(_plan_json())
    (d / "overflow.json").write_text(
        _plan_json(holes=[{**h0, "collar_m": [1e200, 0.0, 1.0]}, *plan["holes"][1:]])
    )
    (d / "backwards.json").write_text(_plan_json(reference_direction=[-1.0, 0.0, 0.0]))
    (d / "behind.json").write_text(
        _plan_json(holes=[{**h0, "collar_m": [-3.0, 0.0, 1.0]}, *plan["holes"][1:]])
    )
    (d / "newline_id.json").write_text(_plan_json(holes=[{**h0, "id": "A\nB,x"}]))
    (d / "deep.json").write_text(DEEP)
    (d / "deep.toml").write_text(f"a = {DEEP}\n")
    ns = 'xmlns="http://www.iredes.org/xml/DrillRig"'
    (d / "deep.xml").write_text(f"<DRPPlan {ns}>" + "<a>" * 5000 + "</a>" * 5000 + "</DRPPlan>")
    rig = RIG.read_text()
    (d / "park.toml").write_text(rig.replace("q_park = [0.0,", "q_park = [3.0,", 1))
    (d / "tank.toml").write_text(rig.replace("oil_level = 0.8", "oil_level = 0.0", 1))
    (d / "study.toml").write_text('variables = ["kp", "ki"]\n[bounds]\nkd = [0.1, 1.0]\n')
    (d / "status.db").write_bytes(b"SQLite format 3\x00" + b"\x00" * 4080)  # not ours to lose
    (d / "notadb.txt").write_text("round 1, hole 3\n")
    other = d / "other.db"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE t (x)")
    conn.close()
    (d / "empty.db").write_bytes(b"")
    from jumboctl.rig import StatusMemory

    mem = StatusMemory(d / "norounds.db", rig="test")  # a status memory without a round
    mem.close()
    with sqlite3.connect(d / "norounds.db") as conn:  # rollback journal: a read-only open
        conn.execute("PRAGMA journal_mode=DELETE")  # then adds no -wal / -shm beside it
    conn.close()
    for extra in ("norounds.db-wal", "norounds.db-shm"):
        (d / extra).unlink(missing_ok=True)
    rows = ["id,type,collar_x_m,collar_y_m,collar_z_m,toe_x_m,toe_y_m,toe_z_m,diameter_mm"]
    rows += [f"H{k},stoping,0,{k * 0.001},1,4,{k * 0.001},1,45" for k in range(6000)]
    (d / "big.csv").write_text("\n".join(rows) + "\n")
    (d / "victim.txt").write_text("keep me")
    (d / "link.csv").symlink_to(d / "victim.txt")
    (d / "out").mkdir()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("badinput2")
    _files(d)
    return d


def _snapshot(d: Path) -> dict[str, str]:
    out = {}
    for p in sorted(d.rglob("*")):
        if p.is_symlink():
            out[str(p.relative_to(d))] = "-> " + str(p.readlink())
        elif p.is_file():
            out[str(p.relative_to(d))] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[str(p.relative_to(d))] = "dir"
    return out


TO = ["--to", "0", "0", "10", "0", "0", "0", "0.1"]

# (kind, argv, phrase in the error line); {d} is the corpus directory
CORPUS: list[tuple[str, list[str], str]] = [
    # --- targets destroyed: an output that is an input, a link, a report file as the db
    ("target destroyed", ["rig", "move", *TO, "--db", "{d}/status.db", "--csv", "{d}/status.db"],
     "--csv and --db are the same file"),
    ("target destroyed", ["rig", "move", *TO, "--db", "{d}/status.db", "--plot", "{d}/status.db"],
     "--plot and --db are the same file"),
    ("target destroyed", ["log", "export", "{d}/status.db", "--table", "events",
                          "--csv", "{d}/status.db"], "input file"),
    ("target destroyed", ["round", "example", "--db", "{d}/out/summary.json", "--outdir",
                          "{d}/out"], "same file"),
    ("target destroyed", ["plan", "export", "{d}/plan.json", "-o", "{d}/plan.json"],
     "input file"),
    ("target destroyed", ["plan", "export", "example", "-o", "{d}/link.csv"], "symbolic link"),
    # --- wrong successes
    ("wrong success", ["plan", "validate", "{d}/overflow.json"], "100000 m"),
    ("wrong success", ["plan", "sequence", "{d}/overflow.json"], "100000 m"),
    ("wrong success", ["plan", "validate", "{d}/backwards.json"], "reference_direction"),
    ("wrong success", ["plan", "show", "{d}/behind.json"], "behind the face"),
    ("wrong success", ["plan", "sequence", "example", "--standoff", "1e9"], "--standoff"),
    ("wrong success", ["plan", "sequence", "example", "--standoff", "-1"], "--standoff"),
    ("wrong success", ["rig", "info", "--rig", "{d}/park.toml"], "q_park"),
    ("wrong success", ["rig", "move", *TO, "--db", "/dev/null"], "not a regular file"),
    ("wrong success", ["tune", "--config", "{d}/study.toml"], "bounds.kd"),
    ("wrong success", ["montecarlo", "paper", "--runs", "2", "--vary", "t_oil=uniform(0,1)"],
     "t_oil"),
    ("wrong success", ["montecarlo", "paper", "--runs", "2", "--vary",
                       "joint.valve.nope=uniform(1,2)"], "nope"),
    ("wrong success", ["montecarlo", "paper", "--runs", "2", "--chunk", "0", "--vary",
                       "joint.load.mass=uniform(100,200)"], "chunk"),
    ("wrong success", ["sim", "export-controller", "paper", "-o", "{d}/out", "--name", ""],
     "--name"),
    # --- tracebacks
    ("traceback", ["plan", "show", "{d}/deep.json"], "nested deeper than 32"),
    ("traceback", ["rig", "info", "--rig", "{d}/deep.toml"], "nested deeper than 32"),
    ("traceback", ["plan", "show", "{d}/deep.xml"], "Excessive depth"),
    ("traceback", ["tune", "--config", "{d}/deep.toml"], "nested deeper than 32"),
    ("traceback", ["serve", "--tokens", "{d}/deep.toml", "--port", "0"], "nested deeper"),
    ("traceback", ["round", "example", "--seed", str(2**70)], "--seed"),
    ("traceback", ["round", "--resume", "{d}/notadb.txt"], "not an SQLite database"),
    ("traceback", ["round", "--resume", "{d}/other.db"], "other.db"),
    ("traceback", ["round", "--resume", "{d}/empty.db"], "empty database"),
    ("traceback", ["round", "--resume", "{d}/norounds.db"], "no drilling round"),
    ("traceback", ["rig", "info", "--rig", "{d}/tank.toml"], "oil_level"),
    ("traceback", ["montecarlo", "paper", "--runs", "2", "--output", "/dev/null/x.parquet",
                   "--vary", "joint.load.mass=uniform(100,200)"], "/dev/null"),
    # --- code and data injection
    ("injection", ["plan", "design", "--id", "A\nB", "-o", "{d}/out/d.csv"], "plan_id"),
    ("injection", ["plan", "export", "{d}/newline_id.json", "-o", "{d}/out/n.csv"], "hole_id"),
    ("injection", ["rig", "move", *TO, "--db", "{d}/out/m.db", "--csv", "{d}/out/x.txt"],
     "does not match the file type"),
    # --- memory: refused by size and count, naming the file
    ("memory", ["plan", "show", "{d}/big.csv"], "big.csv"),
    ("memory", ["serve", "--tokens", "/dev/zero", "--port", "0"], "limit"),
]  # fmt: skip


def test_round2_bad_input_is_one_line_exit_2_and_nothing_is_lost(corpus: Path) -> None:
    """Every row in one child process (one interpreter start-up; the 2 GiB address-space
    limit of _badinput and a timeout); every file of the corpus directory is the same
    afterwards, and no file was added."""
    before = _snapshot(corpus)
    rows = [[a.replace("{d}", str(corpus)) for a in argv] for _k, argv, _p in CORPUS]
    failures = []
    for (kind, argv, phrase), res in zip(CORPUS, run_rows(rows), strict=True):
        try:
            line = error_line(res)
            assert phrase in line, f"{phrase!r} not in {line!r}"
        except AssertionError as exc:
            failures.append(f"{kind}: jumboctl {' '.join(argv)}: {str(exc)[:600]}")
    assert failures == []
    after = _snapshot(corpus)
    assert after == before, sorted(set(after.items()) ^ set(before.items()))


@pytest.mark.parametrize("name", ["bom.csv", "kirra.xml"])
def test_files_other_tools_write_are_read(tmp_path: Path, name: str) -> None:
    from jumboctl.plan import example_plan
    from jumboctl.plan._forms import plan_csv_text

    p = tmp_path / name
    if name == "bom.csv":  # a spreadsheet program's UTF-8 CSV, CRLF and a byte-order mark
        text = plan_csv_text(example_plan()).replace("\n", "\r\n")
        p.write_bytes(b"\xef\xbb\xbf" + text.encode())
        n = 47
    else:
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "plan"))
        from test_iredes import _KHOLES, _kirra_style

        p.write_bytes(_kirra_style(_KHOLES, pre="ir", checksum="hex"))
        n = 3
    proc = run_cli(["plan", "show", str(p), "--json"])
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["holes"] == n
