"""`jumboctl serve`: the bind policy, token files, the --json ready line."""

from __future__ import annotations

import json
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest
from typer.testing import CliRunner

from jumboctl.cli.main import app
from jumboctl.hmi import TokenStore

runner = CliRunner()


def test_a_public_bind_without_tokens_is_refused(tmp_path: Path) -> None:
    r = runner.invoke(app, ["serve", "--host", "0.0.0.0", "--db", str(tmp_path / "x.db")])
    assert r.exit_code == 2
    assert r.output.count("\n") == 1 and "error: " in r.output and "--tokens" in r.output
    assert not (tmp_path / "x.db").exists()  # refused before anything started


def test_new_token_adds_a_holder_and_shows_the_secret_once(tmp_path: Path) -> None:
    f = tmp_path / "tokens.toml"
    r = runner.invoke(app, ["serve", "--new-token", "cab:operator", "--tokens", str(f), "--json"])
    assert r.exit_code == 0, r.output
    tok = json.loads(r.output)["token"]
    r2 = runner.invoke(app, ["serve", "--new-token", "office:viewer", "--tokens", str(f)])
    assert r2.exit_code == 0, r2.output
    tok2 = r2.output.strip().splitlines()[-1]
    text = f.read_text()
    assert tok not in text and tok2 not in text  # only the digests are stored
    store = TokenStore.from_file(f)
    a, b = store.authenticate(tok), store.authenticate(tok2)
    assert a is not None and a.role == "operator" and b is not None and b.role == "viewer"
    bad = runner.invoke(app, ["serve", "--new-token", "x:boss", "--tokens", str(f)])
    assert bad.exit_code == 2 and "NAME:viewer" in bad.output
    dup = runner.invoke(app, ["serve", "--new-token", "cab:viewer", "--tokens", str(f)])
    assert dup.exit_code == 2 and "duplicate" in dup.output
    assert TokenStore.from_file(f).authenticate(tok) is not None  # the file is unchanged


def test_serve_starts_and_answers_with_tokens(tmp_path: Path) -> None:
    f = tmp_path / "tokens.toml"
    r = runner.invoke(app, ["serve", "--new-token", "cab:operator", "--tokens", str(f), "--json"])
    tok = json.loads(r.output)["token"]
    cmd = [sys.executable, "-m", "jumboctl.cli.main", "serve", "--port", "0", "--json",
           "--plan", "none", "--tokens", str(f), "--db", str(tmp_path / "hmi.db")]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        ready = json.loads(proc.stdout.readline())
        assert ready["tokens"] == 1
        url = ready["url"]
        try:
            urllib.request.urlopen(f"{url}api/v1/info", timeout=10)
            raise AssertionError("anonymous read allowed with tokens configured")
        except urllib.error.HTTPError as exc:
            assert exc.code == 401
        req = urllib.request.Request(f"{url}api/v1/info",
                                     headers={"Authorization": f"Bearer {tok}"})  # fmt: skip
        with urllib.request.urlopen(req, timeout=10) as resp:
            assert json.loads(resp.read())["role"] == "operator"
        with urllib.request.urlopen(f"{url}index.html", timeout=10) as resp:
            assert b"<" in resp.read()
        # the e-stop's own port (--estop-port; here any free one, as --port 0)
        req = urllib.request.Request(ready["estop_url"], data=b"{}", method="POST",
                                     headers={"Authorization": f"Bearer {tok}"})  # fmt: skip
        with urllib.request.urlopen(req, timeout=10) as resp:
            assert json.loads(resp.read())["accepted"] is True
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
    assert tok not in err  # no secret in the server's output


@pytest.mark.parametrize("host", ["0", "", "::0", "[::]", "0.0.0.0"])
def test_every_spelling_of_every_interface_needs_allow_host(tmp_path: Path, host: str) -> None:
    f = tmp_path / "tokens.toml"
    runner.invoke(app, ["serve", "--new-token", "cab:operator", "--tokens", str(f)])
    db = str(tmp_path / "x.db")
    r = runner.invoke(app, ["serve", "--host", host, "--tokens", str(f), "--db", db])
    assert r.exit_code == 2 and "--allow-host" in r.output, r.output
    r = runner.invoke(app, ["serve", "--host", host, "--tokens", str(f), "--db", db,
                            "--allow-host", "*"])  # fmt: skip
    assert r.exit_code == 2 and "no wildcard" in r.output, r.output
    assert not (tmp_path / "x.db").exists()  # refused before anything started
