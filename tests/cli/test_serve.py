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
    proc, ready = _start(tmp_path, "--tokens", str(f))
    err = ""
    try:
        assert ready["tokens"] == 1
        url = str(ready["url"])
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
        err = _stop(proc)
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


def _start(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen[str], dict[str, object]]:
    cmd = [sys.executable, "-m", "jumboctl.cli.main", "serve", "--port", "0", "--json",
           "--plan", "none", "--db", str(tmp_path / "hmi.db"), *extra]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if not line:
        proc.kill()
        raise AssertionError(proc.stderr.read() if proc.stderr else "serve did not start")
    return proc, json.loads(line)


def _stop(proc: subprocess.Popen[str]) -> str:
    proc.terminate()
    _, err = proc.communicate(timeout=120)  # a loaded machine may take its time to stop
    return err


def test_a_first_start_makes_a_token_and_shows_its_address_once(tmp_path: Path) -> None:
    """Issue 19: a token on loopback too; the first start makes one (Jupyter-like)."""
    proc, ready = _start(tmp_path)
    try:
        open_url = str(ready["open_url"])
        tok = open_url.split("#token=", 1)[1]
        f = tmp_path / "tokens.toml"
        assert ready["token_file"] == str(f) and f.stat().st_mode & 0o777 == 0o600
        assert tok not in f.read_text()  # only its digest is kept
        assert TokenStore.from_file(f).authenticate(tok) is not None
        try:
            urllib.request.urlopen(f"{ready['url']}api/v1/info", timeout=10)
            raise AssertionError("a client without a token was let in on loopback")
        except urllib.error.HTTPError as exc:
            assert exc.code == 401
        req = urllib.request.Request(f"{ready['url']}api/v1/info",
                                     headers={"Authorization": f"Bearer {tok}"})  # fmt: skip
        with urllib.request.urlopen(req, timeout=10) as resp:
            assert json.loads(resp.read())["role"] == "operator"
    finally:
        _stop(proc)
    proc, ready = _start(tmp_path)  # the second start: the same file, no new token shown
    try:
        assert ready["open_url"] is None and ready["tokens"] == 1
    finally:
        _stop(proc)


def test_the_cab_kiosk_is_loopback_only_and_anonymous_operators_need_it(tmp_path: Path) -> None:
    db = str(tmp_path / "x.db")
    r = runner.invoke(app, ["serve", "--cab", "--host", "10.0.0.5", "--db", db])
    assert r.exit_code == 2 and "--cab" in r.output and "loopback" in r.output
    r = runner.invoke(app, ["serve", "--anonymous", "operator", "--db", db])
    assert r.exit_code == 2 and "--cab" in r.output
    proc, ready = _start(tmp_path, "--cab")
    try:
        with urllib.request.urlopen(f"{ready['url']}api/v1/info", timeout=10) as resp:
            info = json.loads(resp.read())
        assert (info["role"], info["station"]) == ("operator", "cab")
    finally:
        _stop(proc)


def test_serve_over_tls(tmp_path: Path) -> None:
    """--tls-cert/--tls-key: https with a self-signed pair (made here with `cryptography`)."""
    import datetime
    import ssl

    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "localhost")])
    now = datetime.datetime.now(datetime.UTC)
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now).not_valid_after(now + datetime.timedelta(days=1))
            .add_extension(x509.SubjectAlternativeName([x509.DNSName("localhost")]), False)
            .sign(key, hashes.SHA256()))  # fmt: skip
    (tmp_path / "cert.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    (tmp_path / "key.pem").write_bytes(key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption()))  # fmt: skip
    r = runner.invoke(app, ["serve", "--tls-cert", str(tmp_path / "cert.pem"),
                            "--db", str(tmp_path / "x.db")])  # fmt: skip
    assert r.exit_code == 2 and "--tls-key" in r.output
    proc, ready = _start(tmp_path, "--cab", "--tls-cert", str(tmp_path / "cert.pem"),
                         "--tls-key", str(tmp_path / "key.pem"))  # fmt: skip
    try:
        url = str(ready["url"])
        assert url.startswith("https://")
        ctx = ssl.create_default_context(cafile=str(tmp_path / "cert.pem"))
        ctx.check_hostname = False  # the server prints its address, 127.0.0.1
        with urllib.request.urlopen(f"{url}api/v1/info", timeout=10, context=ctx) as resp:
            assert json.loads(resp.read())["station"] == "cab"
        try:  # plain http on the TLS port is not served
            urllib.request.urlopen(url.replace("https://", "http://") + "api/v1/info", timeout=10)
            raise AssertionError("plain http answered on the TLS port")
        except (urllib.error.URLError, ConnectionError, OSError):
            pass
    finally:
        _stop(proc)
