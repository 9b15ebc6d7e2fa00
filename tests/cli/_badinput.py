"""Harness for the bad-input corpus: run the CLI in a bounded subprocess, expect one error line.

`assert_one_line_error(args, stdin=None)` runs ``python -m jumboctl.cli.main ARGS`` in a child
process with an address-space limit (RLIMIT_AS, `MEMORY_LIMIT_BYTES`) and a wall-clock timeout
(`TIMEOUT_S`), so a reader that does not stop on /dev/zero fails the test instead of filling the
machine. It asserts exit status 2, exactly one non-empty line on stderr that starts with
``error:`` (or names the problem), and no 'Traceback' anywhere; it returns that line so a test can
check what it names. Test modules in tests/cli import it as ``from _badinput import ...`` (the
conftest.py beside this file puts tests/cli on sys.path).

`invoke(args)` runs the same entry point in-process (jumboctl.cli.main.run, which formats
the usage errors of the argument parser as the subprocess does) and returns exit code, stdout
and stderr separately; `error_line(result)` asserts the same one-line contract on it.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass

MEMORY_LIMIT_BYTES = 2 * 1024**3
TIMEOUT_S = 120.0


def _limit_memory() -> None:  # runs in the child before exec
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))


def run_cli(
    args: Sequence[str], stdin: str | bytes | None = None, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """Run the CLI with ``args`` under the memory limit and timeout; text stdout/stderr."""
    child_env = dict(os.environ)
    child_env.setdefault("MPLBACKEND", "Agg")
    child_env["COLUMNS"] = "200"
    if env:
        child_env.update(env)
    data = stdin.decode() if isinstance(stdin, bytes) else stdin
    return subprocess.run(
        [sys.executable, "-m", "jumboctl.cli.main", *args],
        input=data if data is not None else "",
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        env=child_env,
        preexec_fn=_limit_memory,
        check=False,
    )


def assert_one_line_error(
    args: Sequence[str], stdin: str | bytes | None = None, env: dict[str, str] | None = None
) -> str:
    """Assert ``jumboctl ARGS`` exits 2 with one stderr line and no traceback; return it."""
    proc = run_cli(args, stdin=stdin, env=env)
    where = (
        f"jumboctl {' '.join(args)}\nstdout: {proc.stdout[-2000:]}\nstderr: {proc.stderr[-2000:]}"
    )
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, where
    assert proc.returncode == 2, f"exit {proc.returncode}\n{where}"
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, f"{len(lines)} stderr lines\n{where}"
    assert lines[0].startswith("error: "), where
    return lines[0]


@dataclass(frozen=True)
class Invoked:
    """Outcome of `invoke`: exit status, stdout, stderr (separate), and an escaped exception."""

    exit_code: int
    stdout: str
    stderr: str
    exception: BaseException | None = None


def invoke(args: Sequence[str], input: str | None = None) -> Invoked:
    """Run ``jumboctl ARGS`` in-process through jumboctl.cli.main.run (as the console script)."""
    from typer.testing import CliRunner

    from jumboctl.cli.main import run

    runner = CliRunner()
    exc: BaseException | None = None
    with runner.isolation(input=input, env={"COLUMNS": "200"}) as streams:
        try:
            code = run(list(args))
        except SystemExit as e:  # run() returns; a SystemExit would be a bug to report
            code, exc = (e.code if isinstance(e.code, int) else 1), e
        except Exception as e:
            code, exc = 1, e
        out = streams[0].getvalue().decode()
        err = streams[1].getvalue().decode()
    return Invoked(code, out, err, exc)


def error_line(res: Invoked) -> str:
    """Assert exit 2, exactly one stderr line ``error: ...``, no traceback; return the line."""
    where = f"exit {res.exit_code}\nstdout: {res.stdout[-2000:]}\nstderr: {res.stderr[-2000:]}"
    assert res.exception is None, f"{res.exception!r}\n{where}"
    assert "Traceback" not in res.stderr and "Traceback" not in res.stdout, where
    assert res.exit_code == 2, where
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, where
    assert lines[0].startswith("error: "), where
    return lines[0]


_BATCH_CHILD = r"""
import contextlib, io, json, sys, traceback
from jumboctl.cli.main import run
rows = json.load(sys.stdin)
out = []
for args in rows:
    o, e = io.StringIO(), io.StringIO()
    exc = None
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        try:
            code = run(list(args))
        except BaseException as x:  # an escaped exception is a failure of the row
            code, exc = 1, "".join(traceback.format_exception(x))
    out.append({"code": code, "stdout": o.getvalue(), "stderr": e.getvalue(), "exc": exc})
json.dump(out, sys.stdout)
"""


def run_rows(rows: Sequence[Sequence[str]], timeout: float = 600.0) -> list[Invoked]:
    """Run many command lines in ONE child process (one interpreter start-up for all) under
    the same address-space limit as `run_cli` and one overall timeout; each row's exit code,
    stdout and stderr are captured separately (jumboctl.cli.main.run, as the console script)."""
    import json

    child_env = dict(os.environ)
    child_env.setdefault("MPLBACKEND", "Agg")
    child_env["COLUMNS"] = "200"
    proc = subprocess.run(
        [sys.executable, "-c", _BATCH_CHILD],
        input=json.dumps([list(r) for r in rows]),
        capture_output=True,
        text=True,
        timeout=timeout,
        env=child_env,
        preexec_fn=_limit_memory,
        check=False,
    )
    assert proc.returncode == 0, f"the corpus child died: {proc.stderr[-3000:]}"
    return [
        Invoked(r["code"], r["stdout"], r["stderr"], None if r["exc"] is None else
                RuntimeError(r["exc"]))
        for r in json.loads(proc.stdout)
    ]  # fmt: skip
