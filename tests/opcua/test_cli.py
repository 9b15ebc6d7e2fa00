"""`jumboctl opcua`: bad options end with one line and exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from jumboctl.cli.main import run


@pytest.mark.parametrize(("args", "words"), [
    (["--host", "0.0.0.0"], "--tokens"),
    (["--host", "10.0.0.5", "--insecure-loopback", "--tokens", "{tok}"], "loopback"),
    (["--user-cert", "alice:root:x.pem"], "NAME:viewer|operator"),
    (["--update-hz", "500"], "update_hz"),
    ([], "no session can log in"),
    (["--anonymous", "--carrier", "four_wheels"], "two_boom"),
    (["--anonymous", "--carrier", "two_boom", "--drill-model", "rig"], "drill_model"),
])  # fmt: skip
def test_bad_options_are_one_line_and_exit_2(
    args: list[str], words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tok = tmp_path / "tokens.toml"
    tok.write_text('[[token]]\nname = "cab"\nrole = "operator"\ntoken = "0123456789abcdefgh"\n')
    argv = ["opcua", "--pki", str(tmp_path / "pki"), "--db", str(tmp_path / "x.db")]
    assert run(argv + [a.replace("{tok}", str(tok)) for a in args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and words in err
    assert not (tmp_path / "pki").exists()  # refused before anything was made
